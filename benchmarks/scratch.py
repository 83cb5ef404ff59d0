"""A scratch copy of the project, in which a benchmark adds its datasets and runs ``dvc repro``.

The benchmarks run the pipeline as a user does, so that what they score is what ``dvc repro``
builds, with no second reading of dvc.yaml that could drift from it:

1. the scratch folder gets the project's *working tree* (the files git lists, tracked or new
   and not ignored, so uncommitted changes are benchmarked too; never data products), becomes
   a git repository of its own, and shares the project's DVC cache;
2. ``dvc checkout --with-deps train_classifier`` takes the trained classifier and the data it
   was trained on from that cache, as the dvc.lock files name them (they are not retrained; if the
   working tree changed what they depend on, the benchmark stops and says so, unless
   ``retrain`` is asked for);
3. the benchmark adds its datasets as a user adds them: synthetic buildings as entries of
   ``synthesize.buildings`` and ``datasets`` in params.yaml, scans with ``orthobim add``;
4. ``dvc repro`` of every per-dataset stage of those datasets, one dataset at a time: dvc
   decides what runs. Its output is read line by line as it comes, and each stage's time is
   the time from dvc's "Running stage" line to its next stage line (so it includes dvc's
   own hashing and caching of the stage's outputs, as a user waits for them).

A kept scratch folder (``--keep DIR`` of the benchmarks) is brought up to date the same way the
next time: the working tree's files are copied again where they differ, each dvc.lock takes the
project's entries (the scratch's own remain for the benchmark's datasets), and ``dvc repro``
reruns exactly the stages whose code, params or data changed.

Until every dvc.yaml command sets ``PYTHONPATH=src`` itself, the dvc calls made here run with
``PYTHONPATH=<scratch>/src``, so the stages import the scratch's copy of the library, not the
editable install.
"""

from __future__ import annotations

import filecmp
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
# This checkout's library (the one copied into the scratch), not whichever is installed editable.
if str(ROOT / "src") not in sys.path:
    sys.path.insert(0, str(ROOT / "src"))
from orthobim.datasets import dataset_stages, register_building, stage_address  # noqa: E402
from orthobim.pipeline import stage_label  # noqa: E402

BIN = Path(sys.executable).parent
DVC = str(BIN / "dvc")
#: The stages whose outputs every dataset shares; checked out from the cache, not rerun.
SHARED = "train_classifier"
#: The files copied last time, so that a file removed from the working tree leaves the copy too.
MANIFEST = ".bench-files"
GIT_ID = ["-c", "user.name=orthobim bench", "-c", "user.email=bench@orthobim.invalid"]


class ScratchError(RuntimeError):
    """The scratch project could not be set up or a dvc command in it failed."""


# -- the copy --------------------------------------------------------------------------------


def working_tree_files(root: Path = ROOT) -> list[str]:
    """The project's files as its working tree holds them, relative to ``root``, sorted.

    Those git tracks plus new ones it does not ignore (a module not yet added is code the
    benchmark must run too), less those deleted from the working tree. Ignored files (the
    data products DVC writes under data/ and metrics/, the virtual environment, caches) are
    never listed; neither is anything under .dvc/ but its config.
    """
    run = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root, capture_output=True, text=True, check=True,
    )
    names = sorted({n for n in run.stdout.split("\0") if n})
    return [
        n for n in names
        if (root / n).is_file() and not (n.startswith(".dvc/") and n not in (".dvc/config", ".dvc/.gitignore"))
    ]


def merge_lock(project_lock: Mapping | None, scratch_lock: Mapping | None) -> dict:
    """dvc.lock of the scratch: the project's stages, plus the scratch's own for the others.

    The project's entries (its classifier, its datasets) win, as a ``git pull`` would bring
    them; entries of stages the project has not run (the benchmark's datasets) are kept, so
    that ``dvc repro`` reruns only what changed since the scratch's last run.
    """
    project_lock = dict(project_lock or {})
    stages = dict((scratch_lock or {}).get("stages") or {})
    stages.update((project_lock.get("stages") or {}))
    return {**{k: v for k, v in project_lock.items() if k != "stages"}, "stages": stages} if stages else project_lock


def sync_files(root: Path, work: Path, files: Iterable[str]) -> list[str]:
    """Copy ``files`` from ``root`` to ``work`` where they differ; remove those copied last time
    and not listed now. A dvc.lock (the project's or a dataset's) is merged (:func:`merge_lock`),
    not copied. Returns the files written."""
    files = list(files)
    work.mkdir(parents=True, exist_ok=True)
    old = (work / MANIFEST).read_text().split("\n") if (work / MANIFEST).is_file() else []
    for name in set(old) - set(files) - {""}:
        (work / name).unlink(missing_ok=True)
    written = []
    for name in files:
        src, dst = root / name, work / name
        if Path(name).name == "dvc.lock":
            scratch_lock = yaml.safe_load(dst.read_text()) if dst.is_file() else None
            merged = merge_lock(yaml.safe_load(src.read_text()), scratch_lock)
            if merged != scratch_lock:
                dst.parent.mkdir(parents=True, exist_ok=True)
                dst.write_text(yaml.safe_dump(merged, sort_keys=False))
                written.append(name)
            continue
        if dst.is_file() and filecmp.cmp(src, dst, shallow=False):
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)
        written.append(name)
    (work / MANIFEST).write_text("\n".join(files) + "\n")
    return written


# -- running commands in it ------------------------------------------------------------------


def environment(work: Path) -> dict[str, str]:
    """The environment of every command run in the scratch project."""
    return {
        **os.environ,
        "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",  # dvc.yaml's `python` is ours
        "PYTHONPATH": str(work / "src"),  # the scratch's library, not the editable install
        "PYTHONDONTWRITEBYTECODE": "1",  # no __pycache__ in src/ (dvc hashes folder deps whole)
    }


def _run(work: Path, *cmd: str) -> str:
    run = subprocess.run(cmd, cwd=work, env=environment(work), capture_output=True, text=True)
    if run.returncode != 0:
        raise ScratchError(f"`{' '.join(cmd)}` failed in {work}:\n{(run.stdout + run.stderr)[-3000:]}")
    return run.stdout


def project_cache(root: Path = ROOT) -> Path:
    """The DVC cache folder of the project at ``root`` (``dvc cache dir`` there)."""
    return Path(_run(root, DVC, "cache", "dir").strip())


def make_scratch(keep: str | Path | None = None, root: Path = ROOT, cache: str | Path | None = None,
                 retrain: bool = False) -> Path:
    """A scratch project with ``root``'s working tree and trained classifier; ``keep``: in that
    folder (brought up to date if it holds one already), else in a new temporary folder.

    Raises :class:`ScratchError` if the cache lacks the classifier dvc.lock names, or (unless
    ``retrain``) if the working tree changed what the classifier depends on.
    """
    root = Path(root).resolve()
    if keep:
        work = Path(keep).resolve()
        if work == root or root in work.parents:
            raise ScratchError(f"the scratch folder {work} must lie outside the project {root}")
        if work.exists() and any(work.iterdir()) and not (work / MANIFEST).is_file():
            raise ScratchError(f"{work} is neither empty nor a scratch project of an earlier run: pick another folder")
    cache = Path(cache).resolve() if cache else project_cache(root)
    if not keep:
        work = Path(tempfile.mkdtemp(prefix="orthobim-bench-"))
    try:
        _set_up(work, root, cache, retrain)
    except BaseException:
        if not keep:
            remove_scratch(work)
        raise
    return work


def _set_up(work: Path, root: Path, cache: Path, retrain: bool) -> None:
    files = working_tree_files(root)
    changed = sync_files(root, work, files)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    if not (work / ".git").is_dir():
        _run(work, "git", "init", "-q")
    _run(work, DVC, "cache", "dir", "--local", str(cache))
    # the copied files only: a benchmark's scans and products are DVC's, not git's, even where a
    # .gitignore copied afresh from the project no longer lists them
    _run(work, "git", "add", "-u")
    subprocess.run(["git", "add", "--pathspec-from-file=-", "--pathspec-file-nul"], cwd=work, check=True,
                   input="\0".join(files), text=True, capture_output=True)
    _run(work, "git", *GIT_ID, "commit", "-q", "--allow-empty", "-m",
         f"working tree of {root} at {head or '?'}: {len(changed)} files changed")
    try:
        _run(work, DVC, "checkout", "--with-deps", SHARED)
    except ScratchError as exc:
        raise ScratchError(
            f"the cache {cache} lacks outputs that dvc.lock names for {SHARED}: run "
            f"`dvc repro {SHARED}` in {root} first (or pass the cache that holds them)\n{exc}"
        ) from None
    if not retrain and subprocess.run([DVC, "status", "-q", "--with-deps", SHARED], cwd=work,
                                      env=environment(work)).returncode != 0:
        raise ScratchError(
            f"the working tree changed what {SHARED} depends on (see `dvc status --with-deps {SHARED}` "
            f"in {work}): run `dvc repro {SHARED}` in {root} first, or pass --retrain to let the "
            "benchmark retrain it in its scratch folder"
        )


def remove_scratch(work: Path) -> None:
    shutil.rmtree(work, ignore_errors=True)


def run_in_scratch(prog: str, args, run) -> int:
    """``run(work)`` in a scratch project made from ``args`` (``keep``, ``cache``, ``retrain``).

    The scratch is removed afterwards unless ``args.keep`` names it; a scratch that cannot be
    made ends the benchmark with one line and exit code 2.
    """
    try:
        work = make_scratch(args.keep, cache=args.cache, retrain=args.retrain)
    except ScratchError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    print(f"{prog}: scratch project {work}", flush=True)
    try:
        return run(work)
    finally:
        if not args.keep:
            remove_scratch(work)


# -- adding datasets -------------------------------------------------------------------------


def add_building(work: Path, name: str, building: Mapping) -> None:
    """Add a synthetic building to the scratch's params.yaml, as `synthesize.buildings.NAME`
    and `datasets.NAME` (replacing an entry of an earlier run)."""
    register_building(name, dict(building), work / "params.yaml", force=True)


def add_scan(work: Path, scan: Path, name: str, labels: str = "none") -> None:
    """``orthobim add SCAN --name NAME --labels LABELS`` in the scratch project."""
    _run(work, sys.executable, "-m", "orthobim.cli", "add", str(scan), "--name", name, "--labels", labels)


def dataset_targets(work: Path, name: str) -> list[str]:
    """dvc's address of every stage dataset ``name`` runs: those of its pipeline, then those the
    scratch's dvc.yaml runs for each dataset (its report)."""
    stages = (yaml.safe_load((work / "dvc.yaml").read_text()) or {}).get("stages", {})
    return ([stage_address(stage, name, work) for stage in dataset_stages(work)]
            + [f"{stage}@{name}" for stage, body in stages.items() if body.get("foreach") == "${datasets}"])


# -- dvc repro -------------------------------------------------------------------------------

_MARKERS = [
    (re.compile(r"^Running stage '(?P<stage>[^']+)':"), "ran"),
    (re.compile(r"^Stage '(?P<stage>[^']+)' didn't change, skipping"), "unchanged"),
    (re.compile(r"^Stage '(?P<stage>[^']+)' is cached - skipping run, checking out outputs"), "restored"),
]


@dataclass
class Repro:
    """What one ``dvc repro`` did: per stage address, what happened and how long it took."""

    outcome: dict[str, str] = field(default_factory=dict)  # stage -> ran | unchanged | restored
    seconds: dict[str, float] = field(default_factory=dict)  # of those that ran or were restored
    returncode: int = 0
    wall: float = 0.0
    tail: list[str] = field(default_factory=list)  # dvc's and the stages' last lines of output

    def of(self, name: str, what: str = "ran") -> dict[str, float] | list[str]:
        """Seconds of the stages of dataset ``name`` that ran (``what="ran"``), or the names of
        those with another outcome, without the ``@name``."""
        suffix = f"@{name}"
        picked = [s for s, o in self.outcome.items() if s.endswith(suffix) and o == what]
        if what == "ran":
            return {s[: -len(suffix)]: self.seconds.get(s) for s in picked}
        return [s[: -len(suffix)] for s in picked]

    @property
    def shared_reran(self) -> list[str]:
        """Stages of no single dataset that ran (the classifier, retrained)."""
        return [s for s, o in self.outcome.items() if o == "ran" and "@" not in s]


def parse_repro_line(line: str) -> tuple[str, str] | None:
    """``(stage, outcome)`` if ``line`` is dvc's report of a stage, else None; the stage as
    :func:`orthobim.pipeline.stage_label` names it (``STAGE@NAME`` for a dataset's).

    >>> parse_repro_line("Running stage 'pipelines/bench_1/dvc.yaml:ingest':")
    ('ingest@bench_1', 'ran')
    >>> parse_repro_line("wrote 5 points") is None
    True
    """
    for pattern, outcome in _MARKERS:
        match = pattern.match(line)
        if match:
            return stage_label(match["stage"]), outcome
    return None


def repro(work: Path, targets: list[str], extra: Iterable[str] = (), echo=print, clock=time.perf_counter) -> Repro:
    """``dvc repro TARGETS`` in the scratch project; ``echo`` is told of each stage of the targets'
    datasets as it ends, and of any other stage that dvc does not find up to date."""
    result = Repro()
    start = clock()
    current: tuple[str, float] | None = None
    labels = [stage_label(t) for t in targets]
    ours = tuple({f"@{t.split('@', 1)[1]}" for t in labels if "@" in t})

    def close(now: float) -> None:
        if current is not None:
            stage, since = current
            outcome = result.outcome[stage]
            if outcome != "unchanged":
                result.seconds[stage] = round(now - since, 2)
            if outcome != "unchanged" or stage.endswith(ours):
                echo(f"  {stage}: {outcome}" + (f" in {result.seconds[stage]:.1f} s" if stage in result.seconds else ""))

    proc = subprocess.Popen([DVC, "repro", *extra, *targets], cwd=work, env=environment(work),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    for line in proc.stdout:
        line = line.rstrip("\n")
        result.tail = (result.tail + [line])[-40:]
        parsed = parse_repro_line(line)
        if parsed:
            now = clock()
            close(now)
            result.outcome[parsed[0]] = parsed[1]
            current = (parsed[0], now)
    result.returncode = proc.wait()
    end = clock()
    close(end)
    result.wall = round(end - start, 2)
    return result
