"""A fresh clone reproduces what is committed: `dvc repro` leaves git and dvc clean.

The committed dvc.lock and metrics are the project's claims; a user who clones it and runs the
pipeline must get the same files, or `dvc metrics diff` shows changes nobody made. This runs
the default building's whole pipeline in a clone of the last commit: the demo building from
its scan to its IFC and scores, and everything it depends on (the classifier, trained from
scratch on the training buildings' features). The training buildings' own reconstruction
(their spaces, models and IFC, the same code the demo runs) is left to `make run`: with it the
test took 15.5 minutes of the suite's 15 on two cores. It is the one test that takes minutes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The default building's last stages: `dvc repro` of these runs all it depends on.
TARGETS = ["pipelines/demo/dvc.yaml:export_ifc", "pipelines/demo/dvc.yaml:evaluate"]


def _run(cmd, cwd, env, timeout=1800):
    run = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if run.returncode != 0:
        errors = [line for line in (run.stdout + run.stderr).splitlines() if "error" in line.lower()]
        pytest.fail(f"{' '.join(cmd)} failed:\n" + "\n".join(errors[-20:] or [run.stderr[-3000:]]))
    return run.stdout


@pytest.mark.slow
def test_a_fresh_clone_reproduces_the_committed_lock_and_metrics(tmp_path):
    clone = tmp_path / "clone"
    env = dict(os.environ, DVC_NO_ANALYTICS="1")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.pop("PYTHONPATH", None)
    _run(["git", "clone", "-q", str(ROOT), str(clone)], tmp_path, env)
    _run(["dvc", "repro", "-q", *TARGETS], clone, env)
    changed = _run(["git", "status", "--porcelain"], clone, env)
    diff = _run(["git", "diff", "--", "metrics"], clone, env)
    assert changed == "", f"the pipeline does not reproduce the commit:\n{changed}\n{diff[-4000:]}"
    # every stage the demo's model and scores depend on matches dvc.lock, classifier included
    assert _run(["dvc", "status", "--json", "--with-deps", *TARGETS], clone, env).strip() == "{}"
