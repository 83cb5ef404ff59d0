"""The paper's sensitivity studies (section 5.2, Figs. 25-28) as queued DVC experiments.

A study is a parameter (or a grid of two), the values the paper varied it over, the one stage
whose result it is scored by (DVC reruns that stage and what it needs, nothing else), and the
metrics read back from each experiment. :data:`STUDIES` is the one place a study is defined;
``orthobim sweep STUDY`` prints and runs its commands, and ``orthobim sweep STUDY --collect``
writes ``metrics/sweeps/STUDY.csv`` and ``.png`` from ``dvc exp show --json``.

Values are listed, never ranged: DVC's float ``range()`` gives 0.30000000000000004 and includes
its stop. The committed value of each parameter is not queued: the commit itself is that run.

Nothing here is imported by a pipeline stage, so editing it leaves every stage cached.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
import subprocess
from dataclasses import dataclass, field
from collections.abc import Callable
from pathlib import Path
from typing import Any

from orthobim.datasets import PIPELINE_FILE
from orthobim.errors import OrthobimError


class SweepError(OrthobimError):
    """A sweep could not be queued, run or collected."""


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its dotted params.yaml key, the values tried, a label with units."""

    param: str
    values: tuple
    label: str


@dataclass(frozen=True)
class Metric:
    """A number read from a metrics file of each experiment.

    ``path`` walks the JSON: a string is a key, a ``(key, value)`` pair picks the element of a
    list whose ``key`` equals ``value`` (``("buffer", 0.05)`` in model.json's ``walls``).
    ``file`` and the label may hold ``{dataset}``.
    """

    name: str
    file: str
    path: tuple
    label: str


@dataclass(frozen=True)
class PaperValue:
    """A value the paper reports for one point of the study (the text of section 5.2)."""

    metric: str
    at: tuple  # one value per axis
    value: float
    note: str


#: A per-dataset study's target: the evaluate stage of the dataset's own pipeline.
_DATASET_EVALUATE = PIPELINE_FILE.format(name="{dataset}") + ":evaluate"


@dataclass(frozen=True)
class Study:
    name: str
    figure: str
    target: str  # the stage the experiments reproduce, as dvc addresses it; may hold {dataset}
    axes: tuple[Axis, ...]
    metrics: tuple[Metric, ...]
    paper: tuple[PaperValue, ...] = ()
    panels: tuple[tuple[str, ...], ...] = field(default=())  # metrics drawn together; default: one panel each

    def points(self) -> list[tuple]:
        """Every combination of the axes' values, in order."""
        return list(itertools.product(*(axis.values for axis in self.axes)))


_TEST_ACCURACY = Metric(
    "test_accuracy", "metrics/train/classifier.json", ("overall_accuracy", "decision_tree"),
    "overall accuracy, held-out 20 % of the training buildings",
)
_WALL_METRICS = tuple(
    Metric(f"matching_{int(round(b * 100))}cm", "metrics/{dataset}/model.json", ("walls", ("buffer", b), "matching"),
           f"walls matched within {int(round(b * 100))} cm")
    for b in (0.05, 0.10, 0.20)
) + tuple(
    Metric(name, "metrics/{dataset}/model.json", ("walls", ("buffer", 0.20), name), f"mean {name} error (m)")
    for name in ("displacement", "length", "thickness", "height")
)

STUDIES: dict[str, Study] = {
    study.name: study
    for study in (
        Study(
            name="depth",
            figure="Fig. 25: depth of the decision tree against overall accuracy",
            target="train_classifier",
            axes=(Axis("train_classifier.max_depth", tuple(range(1, 21)), "max_depth of the decision tree"),),
            metrics=(_TEST_ACCURACY,),
            paper=(
                PaperValue("test_accuracy", (1,), 0.55, "paper: 55 % at depth 1"),
                PaperValue("test_accuracy", (10,), 0.80, "paper: 80 % at depth 10 (its choice)"),
                PaperValue("test_accuracy", (20,), 0.74, "paper: stabilising near 74 % beyond 10"),
            ),
        ),
        Study(
            name="radius",
            figure="Fig. 26: neighbourhood radius of the features against overall accuracy",
            target="train_classifier",
            # the paper's range, 10 cm to 200 cm; its figure's exact ticks are not in the text
            axes=(Axis("compute_features.radius", (0.10, 0.25, 0.50, 0.75, 1.00, 1.50, 2.00),
                       "feature neighbourhood radius (m)"),),
            metrics=(_TEST_ACCURACY,),
            paper=(PaperValue("test_accuracy", (0.25,), 0.80, "paper: 80 % at 0.25 m (best; others average 78 %)"),),
        ),
        Study(
            name="spaces",
            figure="Fig. 27: ceiling-to-wall distance and DBSCAN eps against the Rand Index",
            target=_DATASET_EVALUATE,
            axes=(
                Axis("parse_spaces.ceiling_wall_distance", (0.15, 0.25, 0.35, 0.45, 0.55),
                     "ceiling-to-wall points distance (m)"),
                Axis("parse_spaces.dbscan_eps", (0.25, 0.35, 0.45), "DBSCAN eps (m)"),
            ),
            metrics=(
                Metric("rand_index", "metrics/{dataset}/spaces.json", ("rand_index",), "Rand Index of the spaces ({dataset})"),
                Metric("n_spaces", "metrics/{dataset}/spaces.json", ("n_spaces",), "spaces found ({dataset})"),
                Metric("n_spaces_truth", "metrics/{dataset}/spaces.json", ("n_spaces_truth",), "true spaces"),
            ),
            paper=(PaperValue("rand_index", (0.35, 0.35), 0.935, "paper: 93.5 % at 0.35 m (best)"),),
            panels=(("rand_index",), ("n_spaces", "n_spaces_truth")),
        ),
        Study(
            name="grid",
            figure="Fig. 28: footprint grid against wall matching and errors",
            target=_DATASET_EVALUATE,
            axes=(Axis("extract_footprints.grid_size", (0.25, 0.5, 1.0), "footprint grid (m)"),),
            metrics=_WALL_METRICS,
            paper=(
                PaperValue("displacement", (0.25,), 0.07, "paper: displacement about 7 cm at 0.25 m"),
                PaperValue("thickness", (0.25,), 0.05, "paper: element parameters about 5 cm at 0.25 m"),
            ),
            panels=(tuple(m.name for m in _WALL_METRICS[:3]), tuple(m.name for m in _WALL_METRICS[3:])),
        ),
    )
}


def get_study(name: str) -> Study:
    try:
        return STUDIES[name]
    except KeyError:
        raise SweepError(f"no sweep study {name!r}: choose one of {', '.join(STUDIES)}") from None


def format_value(value) -> str:
    """A value as ``-S`` and an experiment name take it: the shortest exact decimal (0.3, not 0.30000000000000004)."""
    if isinstance(value, bool) or value is None:
        raise SweepError(f"sweep values are numbers, got {value!r}")
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def experiment_name(study: Study, point: tuple) -> str:
    """``depth-7``, ``spaces-0.35-0.25``: the study and its values (git ref names allow the dots)."""
    return "-".join([study.name, *(format_value(v) for v in point)])


def committed_point(study: Study, params: dict) -> tuple:
    """The study's parameter values in ``params`` (params.yaml as committed)."""
    out = []
    for axis in study.axes:
        node = params
        for part in axis.param.split("."):
            if not isinstance(node, dict) or part not in node:
                raise SweepError(f"params.yaml has no {axis.param} (study {study.name})")
            node = node[part]
        out.append(node)
    return tuple(out)


def _same(a, b) -> bool:
    return all(math.isclose(float(x), float(y), rel_tol=0, abs_tol=1e-12) for x, y in zip(a, b))


def queue_commands(study: Study, params: dict, dataset: str = "demo", values: list | None = None, jobs: int = 1) -> list[list[str]]:
    """The ``dvc exp run --queue`` commands of a study, then ``dvc queue start``.

    Parameters
    ----------
    study : Study
    params : dict
        params.yaml as committed: its values of the study's parameters are the baseline, not queued.
    dataset : str
        The dataset whose stages a per-dataset target names.
    values : list of tuple, optional
        A subset of :meth:`Study.points` to run (each a tuple, one value per axis).
    jobs : int
        Queue workers; 1 runs the experiments one after the other.
    """
    target = study.target.format(dataset=dataset)
    if dataset not in params.get("datasets", {}) and "{dataset}" in study.target:
        raise SweepError(f"no dataset {dataset!r} in params.yaml: choose one of {', '.join(params.get('datasets', {}))}")
    base = committed_point(study, params)
    points = study.points() if values is None else [tuple(v) for v in values]
    commands = []
    for point in points:
        if len(point) != len(study.axes):
            raise SweepError(f"study {study.name} takes {len(study.axes)} value(s) per point, got {point!r}")
        if _same(point, base):
            continue
        sets = [arg for axis, v in zip(study.axes, point) for arg in ("-S", f"{axis.param}={format_value(v)}")]
        commands.append(["dvc", "exp", "run", "--queue", target, *sets, "-n", experiment_name(study, point)])
    commands.append(["dvc", "queue", "start", "-j", str(int(jobs))])
    return commands


# -- collecting -------------------------------------------------------------------------------

def _walk(data: Any, path: tuple) -> Any:
    node = data
    for step in path:
        if isinstance(step, tuple):
            key, want = step
            if not isinstance(node, list):
                return None
            node = next((item for item in node if isinstance(item, dict)
                         and isinstance(item.get(key), (int, float)) and math.isclose(item[key], want)), None)
        elif isinstance(node, dict):
            node = node.get(step)
        else:
            return None
        if node is None:
            return None
    return node


def _param(params: dict, dotted: str) -> Any:
    node = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _files(entry: dict, kind: str) -> dict:
    """``{file: data}`` of one experiment's params or metrics in ``dvc exp show --json``."""
    return {name: (value or {}).get("data", {}) for name, value in ((entry.get("data") or {}).get(kind) or {}).items()}


def git_reader(cwd: str | Path = ".") -> Callable[[str, str], Any]:
    """``read(rev, file)``: a metrics file as committed in ``rev`` (an experiment is a commit), or None.

    ``dvc exp show --json`` drops lists from metrics (model.json's ``walls``), so the files are
    read from the experiments' commits themselves.
    """
    def read(rev: str, file: str) -> Any:
        run = subprocess.run(["git", "show", f"{rev}:{file}"], cwd=cwd, capture_output=True, text=True)
        return json.loads(run.stdout) if run.returncode == 0 and run.stdout.strip() else None

    return read


def collect(study: Study, exp_show: list, read: Callable[[str, str], Any], dataset: str = "demo") -> list[dict]:
    """One row per point of ``study`` found in ``dvc exp show --json``: values, metrics, run.

    The baseline commit is the row of the committed values (``experiment`` is ``"(commit)"``);
    an experiment is the study's if it carries the name :func:`experiment_name` gives its
    params; one still queued or running is left out. A point run twice keeps its newest experiment. Metrics come from ``read(rev, file)``
    (:func:`git_reader`). Rows come in the study's order; points never run are left out.
    """
    wanted = {experiment_name(study, point): point for point in study.points()}
    rows: dict[tuple, dict] = {}
    for commit in exp_show:
        if commit.get("rev") == "workspace":
            continue
        candidates = [("(commit)", commit)]
        for group in commit.get("experiments") or []:
            if (group.get("executor") or {}).get("state") in ("queued", "running"):
                continue  # its commit holds the baseline's metrics until it has run
            for rev in group.get("revs") or []:
                candidates.append((rev.get("name") or group.get("name") or "", rev))
        for name, entry in candidates:
            data = entry.get("data") or {}
            if entry.get("error") or not data.get("rev"):
                continue
            params = _files(entry, "params").get("params.yaml", {})
            point = committed_point(study, params) if name == "(commit)" else wanted.get(name)
            if point is None:
                continue
            if name != "(commit)" and not _same(point, tuple(_param(params, a.param) for a in study.axes)):
                continue  # the name reused for other values
            row = {"experiment": name, "rev": data["rev"][:7], "timestamp": data.get("timestamp")}
            row.update({axis.param: v for axis, v in zip(study.axes, point)})
            files: dict[str, Any] = {}
            for m in study.metrics:
                file = m.file.format(dataset=dataset)
                if file not in files:
                    files[file] = read(data["rev"], file)
                row[m.name] = _walk(files[file], m.path) if files[file] is not None else None
            key = tuple(float(v) for v in point)
            if key not in rows or (row["timestamp"] or "") > (rows[key]["timestamp"] or ""):
                rows[key] = row
    order = {tuple(float(v) for v in p): i for i, p in enumerate(study.points())}
    return [rows[k] for k in sorted(rows, key=lambda k: order.get(k, len(order)))]


def finish_times(exp_show: list) -> list[str]:
    """The sorted timestamps of every experiment that has run, of any study."""
    out = []
    for commit in exp_show:
        for group in commit.get("experiments") or []:
            if (group.get("executor") or {}).get("state") in ("queued", "running"):
                continue
            out += [r["data"]["timestamp"] for r in group.get("revs") or [] if (r.get("data") or {}).get("timestamp")]
    return sorted(out)


def run_seconds(timestamp: str, finished: list[str]) -> float | None:
    """Seconds from the experiment finished before ``timestamp`` to it: in a serial queue
    (``-j 1``) its run, the worker's start-up included (and any idle gap before it)."""
    from datetime import datetime

    before = [t for t in finished if t < timestamp]
    if not before:
        return None
    return (datetime.fromisoformat(timestamp) - datetime.fromisoformat(before[-1])).total_seconds()


def write_table(study: Study, rows: list[dict], path: str | Path) -> Path:
    """``rows`` as CSV: the parameter columns, the metrics, the experiment and its commit (then its run, if known)."""
    from orthobim.io import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = [a.param for a in study.axes] + [m.name for m in study.metrics] + ["experiment", "rev", "timestamp"]
    columns += [k for k in ("seconds", "ran") if any(k in row for row in rows)]
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
            writer.writeheader()
            for row in rows:
                writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    return path


def exp_show(cwd: str | Path = ".", commits: int = 1) -> list:
    """``dvc exp show --json`` of the project at ``cwd``: experiments of the last ``commits`` commits.

    After a commit the experiments of the one before no longer show without ``-n 2`` (or
    ``-A``, every commit of the repository, which takes minutes in a long history).
    """
    cmd = ["dvc", "exp", "show", "--json", "--no-fetch", "-n", str(int(commits))]
    run = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=dvc_env())
    if run.returncode != 0:
        raise SweepError(f"`{' '.join(cmd)}` failed: {run.stderr.strip().splitlines()[-1:] or run.returncode}")
    return json.loads(run.stdout or "[]")


_QUEUE_LINE = re.compile(r"^\s*([0-9a-f]{7})\s+(\S+)\s+.*\b(Queued|Running|Success|Failed)\s*$")


_WORKERS = re.compile(r"Worker status: (\d+) active, (\d+) idle")


def queue_status(cwd: str | Path = ".") -> dict[str, str]:
    """Experiment name -> Queued, Running, Success or Failed, from ``dvc queue status``.

    The key ``None`` holds the number of queue workers alive (active or idle).
    """
    run = subprocess.run(["dvc", "queue", "status"], cwd=cwd, capture_output=True, text=True, env=dvc_env())
    workers = _WORKERS.search(run.stdout)
    out: dict = {None: sum(int(n) for n in workers.groups()) if workers else 0}
    for line in run.stdout.splitlines():
        match = _QUEUE_LINE.match(line)
        if match:
            out[match.group(2)] = match.group(3)
    return out


# -- running ----------------------------------------------------------------------------------

_RAN = re.compile(r"^(?:Running stage '([^']+)'|Stage '([^']+)' is cached - skipping run)", re.MULTILINE)


def stages_run(name: str, cwd: str | Path = ".") -> list[str]:
    """The stages an experiment ran, from its ``dvc queue logs``; ``NAME(run-cache)`` for one
    restored from DVC's run cache (run before with the same inputs). Empty once
    ``dvc queue remove`` dropped the log."""
    run = subprocess.run(["dvc", "queue", "logs", name], cwd=cwd, capture_output=True, text=True, env=dvc_env())
    return [ran or f"{cached}(run-cache)" for ran, cached in _RAN.findall(run.stdout)]


def dvc_env() -> dict[str, str]:
    """The environment with this interpreter's bin folder first on PATH.

    A queue worker spawns ``dvc`` by name and each stage runs ``python``: both must be the
    project's own (its .venv), whether or not the caller activated it.
    """
    import os
    import sys

    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def _dvc(cmd: list[str], cwd, echo) -> subprocess.CompletedProcess:
    """Run a dvc command, its output to a file: ``dvc queue start`` leaves a worker holding
    whatever it was given as output, and a pipe would keep this call waiting until the queue
    is empty (every run then reported as taking no time)."""
    import tempfile

    echo("$ " + " ".join(cmd), flush=True)
    with tempfile.TemporaryFile(mode="w+") as out:
        run = subprocess.run(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, text=True, env=dvc_env())
        out.seek(0)
        run.stdout = out.read()
    if run.returncode != 0:
        raise SweepError(f"`{' '.join(cmd)}` failed: {run.stdout.strip()[-500:]}")
    return run


def run_study(study: Study, params: dict, cwd: str | Path = ".", dataset: str = "demo", values: list | None = None,
              jobs: int = 1, poll: float = 10.0, echo=print) -> dict[str, dict]:
    """Queue a study's experiments, start the queue, wait for them; what each ran and how long.

    An experiment of the same name from an earlier run is removed first. Returns, per
    experiment name, its status, the seconds from the previous one's end (serial runs: its own
    time, queue overhead included) and the stages it ran.
    """
    import time

    commands = queue_commands(study, params, dataset=dataset, values=values, jobs=jobs)
    names = [cmd[cmd.index("-n") + 1] for cmd in commands[:-1]]
    status = queue_status(cwd)
    waiting = {n for n in names if status.get(n) in ("Queued", "Running")}  # an interrupted call's: wait for them
    existing = subprocess.run(["dvc", "exp", "list", "--name-only"], cwd=cwd, capture_output=True, text=True,
                              env=dvc_env()).stdout.split()
    if old := [n for n in names if n in existing and n not in waiting]:
        _dvc(["dvc", "exp", "remove", *old], cwd, echo)
    if old := [n for n in names if n in status and n not in waiting]:
        _dvc(["dvc", "queue", "remove", *old], cwd, echo)  # tasks of an earlier run, done
    for cmd in commands:
        if cmd[-1] not in waiting:
            _dvc(cmd, cwd, echo)
    start = last = time.monotonic()
    runs: dict[str, dict] = {}
    while len(runs) < len(names):
        time.sleep(poll)
        status = queue_status(cwd)
        for name in names:
            if name not in runs and status.get(name) in ("Success", "Failed"):
                now = time.monotonic()
                runs[name] = {"status": status[name], "seconds": round(now - last, 1), "ran": stages_run(name, cwd)}
                last = now
                ran = ", ".join(runs[name]["ran"]) or "nothing"
                echo(f"{name}: {status[name]} after {runs[name]['seconds']:.0f} s; ran {ran}", flush=True)
        pending = [n for n in names if n not in runs and status.get(n) in ("Queued", "Running")]
        if pending and not status[None] and "Running" not in status.values():
            # a worker left idle by an earlier queue exits within 10 s and may miss new tasks
            _dvc(commands[-1], cwd, echo)
        if not pending and len(runs) < len(names):
            missing = [n for n in names if n not in runs]
            raise SweepError(f"experiments {missing} are neither queued, running nor done: see `dvc queue status`")
    echo(f"{study.name}: {len(names)} experiments in {time.monotonic() - start:.0f} s", flush=True)
    return runs
