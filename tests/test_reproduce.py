"""A fresh clone reproduces what is committed: `dvc repro` leaves git and dvc clean.

The committed dvc.lock and metrics are the project's claims; a user who clones it and runs the
pipeline must get the same files, or `dvc metrics diff` shows changes nobody made. This runs the
whole default pipeline (the demo building and the classifier's training buildings) in a clone of
the last commit, so it takes a few minutes: it is the one test that does.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
    _run(["dvc", "repro", "-q"], clone, env)
    changed = _run(["git", "status", "--porcelain"], clone, env)
    diff = _run(["git", "diff", "--", "metrics"], clone, env)
    assert changed == "", f"the pipeline does not reproduce the commit:\n{changed}\n{diff[-4000:]}"
    assert _run(["dvc", "status", "--json"], clone, env).strip() == "{}"
