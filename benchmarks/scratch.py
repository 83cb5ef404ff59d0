"""Run the project's stages on datasets of a benchmark's own, in a scratch folder.

The stages run exactly as `dvc repro` would run them (the commands of dvc.yaml, ``${key}``
filled in), in a folder that holds its own params.yaml and a link to ``stages/``, with the
classifier the project trained. The classifier's own stages are left out, so a benchmark
scores the tree a user has, on data that tree never saw.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
CLASSIFIER = ROOT / "data/classifier/tree.joblib"
SKIP = {"sample_training", "train_classifier"}


def stage_commands(dvc: dict, name: str, skip=SKIP) -> list[tuple[str, str]]:
    """The (stage, command) list of one dataset, in dvc.yaml order, ``${key}`` filled in."""
    out = []
    for stage, body in dvc["stages"].items():
        if stage in skip:
            continue
        body = body.get("do", body)
        out.append((stage, " ".join(body["cmd"].split()).replace("${key}", name)))
    return out


def make_scratch(params: dict, keep: str | None = None) -> Path:
    """A scratch project folder with ``params`` and the project's trained classifier."""
    if not CLASSIFIER.is_file():
        raise SystemExit(f"error: {CLASSIFIER} not found: run `dvc repro train_classifier` first")
    work = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="orthobim-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    (work / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    if not (work / "stages").exists():
        os.symlink(ROOT / "stages", work / "stages")
    (work / "data/classifier").mkdir(parents=True, exist_ok=True)
    shutil.copy(CLASSIFIER, work / "data/classifier/tree.joblib")
    return work


def remove_scratch(work: Path) -> None:
    shutil.rmtree(work, ignore_errors=True)


def run_dataset(work: Path, dvc: dict, name: str, skip=SKIP, start: str | None = None) -> tuple[dict, str | None]:
    """Run every stage of one dataset (or those from ``start`` on, over the outputs of an
    earlier run kept in ``work``); returns seconds per stage and the error, if one failed."""
    timings = {}
    commands = stage_commands(dvc, name, skip)
    if start is not None:
        names = [stage for stage, _ in commands]
        if start not in names:
            return timings, f"no stage {start!r}: the stages are {', '.join(names)}"
        commands = commands[names.index(start):]
    for stage, cmd in commands:
        if stage == "synthesize" and (work / "data/raw" / name).exists() and not (work / "data/raw" / name / "reference.json").exists():
            continue  # a user's scan, not a synthetic building
        for out_dir in ("data", "metrics"):
            (work / out_dir / name).mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        run = subprocess.run(cmd.replace("python ", f"{sys.executable} ", 1), shell=True, cwd=work,
                             capture_output=True, text=True)
        timings[stage] = round(time.perf_counter() - start, 2)
        if run.returncode != 0:
            return timings, f"{stage}@{name} failed:\n{run.stderr[-3000:]}"
    return timings, None
