"""What every stage script shares: reading params.yaml, its logging, and how it fails.

A stage reads its params through its settings class (:mod:`orthobim.settings`), which checks
every value of the groups it declares in ``dvc.yaml`` before any work; :func:`load_params`
reads the file for it. :func:`stage_params` returns one group as a read-only attribute mapping
for code outside the stages. :func:`run_stage` turns the project's expected errors into one
line on stderr and exit code 2, with no traceback, and logs what a stage run by DVC cost
(:data:`TIMES_DIR`): wall time, CPU time, peak memory and its start-up.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path, PurePosixPath
from typing import Any

import yaml

from orthobim.errors import OrthobimError, ParamsError

PARAMS_FILE = "params.yaml"

#: Where :func:`run_stage` logs each stage's cost, under the project (``DVC_ROOT``): one
#: ``STAGE@NAME.json`` per stage DVC ran, as ``dvc repro`` names it (:func:`log_stage_time`). Beside the pipeline, never
#: in it: not a declared output, not in git, so the same inputs still give the same bytes
#: (dvc.lock hashes every declared output, ``cache: false`` or not). ``orthobim report`` reads it.
TIMES_DIR = Path("logs") / "times"

log = logging.getLogger("orthobim")


class Params(Mapping):
    """A read-only view of one params group; ``p.cell`` and ``p["cell"]`` both work.

    A missing key raises :class:`ParamsError` naming the group, so a stage that reads a value
    its params group lacks stops with a message rather than a ``KeyError``.
    """

    def __init__(self, data: Mapping[str, Any], where: str):
        self._data = dict(data)
        self._where = where

    def __getitem__(self, key: str) -> Any:
        try:
            value = self._data[key]
        except KeyError:
            raise ParamsError(f"params.yaml has no {self._where}.{key}: add it (see the README)") from None
        if isinstance(value, Mapping):
            return Params(value, f"{self._where}.{key}")
        return value

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        return self[key]

    def __iter__(self):
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"Params({self._where}: {self._data!r})"

    def to_dict(self) -> dict[str, Any]:
        """A plain copy of the group."""
        return dict(self._data)


def load_params(path: str | Path = PARAMS_FILE) -> dict[str, Any]:
    """Read params.yaml (the workspace copy, which ``dvc exp run -S`` edits)."""
    path = Path(path)
    if not path.is_file():
        raise ParamsError(f"{path} not found: run stages from the project folder (dvc repro does)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ParamsError(f"{path} must hold a mapping of params groups")
    return data


def stage_params(dotted: str, path: str | Path = PARAMS_FILE) -> Params | Any:
    """One params group (or value) by dotted name, e.g. ``"subsample"`` or ``"datasets.demo"``.

    Parameters
    ----------
    dotted : str
        The name as declared under the stage's ``params:`` in dvc.yaml.
    path : path-like
        The params file.
    """
    node: Any = load_params(path)
    where = []
    for part in dotted.split("."):
        where.append(part)
        if not isinstance(node, Mapping) or part not in node:
            raise ParamsError(f"params.yaml has no {'.'.join(where)}: add it (see the README)")
        node = node[part]
    return Params(node, dotted) if isinstance(node, Mapping) else node


def positive_length(value, name: str) -> float:
    """``value`` as a float if it is a positive, finite number of metres; else ParamsError naming ``name``."""
    import math

    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParamsError(f"{name} must be a number of metres, got {value!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ParamsError(f"{name} must be a positive number of metres, got {value}")
    return value


def setup_logging(verbose: bool = False) -> None:
    """Log to stderr as ``stage: message``; INFO by default, DEBUG with ``verbose``."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(name)s: %(message)s",
        stream=sys.stderr,
        force=True,
    )


def run_stage(main: Callable[[list[str] | None], None], argv: list[str] | None = None) -> int:
    """Run a stage's ``main``; expected failures become one line on stderr and exit code 2.

    A stage DVC ran successfully logs its cost (:func:`log_stage_time`, :func:`process_usage`).
    """
    setup_logging()
    startup = seconds_since_process_start()
    start = time.perf_counter()
    try:
        main(argv)
    except OrthobimError as exc:
        prog = Path(sys.argv[0]).stem or "orthobim"
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    log_stage_time(time.perf_counter() - start, usage={**process_usage(), "startup_seconds": startup})
    return 0


def seconds_since_process_start() -> float | None:
    """Wall seconds since this process started, or None where that cannot be read.

    Called as a stage's ``main`` begins, it is the stage's start-up: the interpreter and the
    imports of its script. Linux only: the process's start in clock ticks since boot
    (``/proc/self/stat``, field 22; ticks of 10 ms as a rule) against the boot-time clock it is
    counted on.
    """
    try:
        after_name = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started = int(after_name[19]) / os.sysconf("SC_CLK_TCK")  # field 22; field 3 is after_name[0]
        elapsed = time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return None
    return elapsed if 0 <= elapsed < 86_400 else None


def process_usage() -> dict[str, float | int]:
    """What this process and the children it waited for have used so far.

    Returns
    -------
    dict
        ``cpu_seconds``: user and system CPU time of the process and its children (more than
        the wall time where threads ran side by side); ``peak_memory_bytes``: the largest
        resident set of the process or of any one child (``ru_maxrss``).
    """
    import resource

    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime
    unit = 1 if sys.platform == "darwin" else 1024  # ru_maxrss is bytes on macOS, KiB on Linux
    return {"cpu_seconds": cpu, "peak_memory_bytes": max(me.ru_maxrss, children.ru_maxrss) * unit}


def stage_label(address: str) -> str:
    """``STAGE@NAME`` for a stage dvc names by its address: the stage of a dataset's own
    dvc.yaml is labelled by the dataset's folder, a stage of the project's dvc.yaml keeps its name.

    >>> stage_label("pipelines/demo/dvc.yaml:fit_model"), stage_label("report@demo")
    ('fit_model@demo', 'report@demo')
    """
    file, sep, stage = address.rpartition(":")
    if not sep:
        return address
    return f"{stage}@{PurePosixPath(file).parent.name}"


def log_stage_time(seconds: float, environ: Mapping[str, str] = os.environ,
                   usage: Mapping[str, float | int | None] | None = None) -> Path | None:
    """Log a stage's wall-clock duration (seconds) and cost to :data:`TIMES_DIR`, if DVC ran it.

    DVC names the stage (``DVC_STAGE``, e.g. ``pipelines/demo/dvc.yaml:fit_model`` or
    ``report@demo``; logged as :func:`stage_label` names it) and the project (``DVC_ROOT``)
    in the environment of every command it runs; a script run by hand, or by a test, logs
    nothing. A queued or ``--temp`` experiment logs into its temporary copy, which goes.
    ``usage`` adds fields to the record (as :func:`run_stage` logs them: ``cpu_seconds``,
    ``peak_memory_bytes``, ``startup_seconds``); ``seconds`` is the time of the stage's ``main``,
    after its start-up. Returns the file written, or None.
    """
    stage, root = environ.get("DVC_STAGE"), environ.get("DVC_ROOT")
    if not stage or not root:
        return None
    stage = stage_label(stage)
    path = Path(root) / TIMES_DIR / f"{stage}.json"
    extra = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in (usage or {}).items()}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        record = {"stage": stage, "seconds": round(seconds, 2), **extra,
                  "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        path.write_text(json.dumps(record) + "\n", encoding="utf-8")
    except OSError as exc:  # a read-only project still gets its outputs; the log is a convenience
        log.warning("could not log the stage's time to %s: %s", path, exc)
        return None
    return path
