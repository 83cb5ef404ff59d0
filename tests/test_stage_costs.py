"""What a stage run by DVC logs of its cost (orthobim.pipeline.run_stage, logs/times/STAGE@NAME.json)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from orthobim.pipeline import TIMES_DIR, process_usage, seconds_since_process_start

ROOT = Path(__file__).resolve().parents[1]

#: A trivial stage: sleeps 0.4 s while it imports, then in ``main`` holds 300 MB, burns CPU for
#: 0.3 s, sleeps 0.2 s, runs a child that holds 500 MB, and writes its output.
STAGE = textwrap.dedent("""
    import sys, time
    time.sleep(0.4)  # a slow import
    import numpy as np
    from orthobim.pipeline import run_stage

    def main(argv=None):
        block = np.ones(300 * 2**20 // 8)  # 300 MB, touched
        end = time.process_time() + 0.3
        while time.process_time() < end:
            pass
        time.sleep(0.2)
        import subprocess
        subprocess.run([sys.executable, "-c", "b = bytearray(500 * 2**20)"], check=True)
        with open(sys.argv[1], "w") as f:
            f.write(f"{block.sum():.0f}\\n")

    if __name__ == "__main__":
        sys.exit(run_stage(main))
""")


def _run(tmp_path, out: str, **env):
    script = tmp_path / "trivial.py"
    script.write_text(STAGE)
    return subprocess.run([sys.executable, str(script), out], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT / "src"), **env}, timeout=120)


def test_a_stage_dvc_runs_logs_wall_cpu_memory_and_start_up(tmp_path):
    run = _run(tmp_path, "out.txt", DVC_STAGE="trivial@demo", DVC_ROOT=str(tmp_path))
    assert run.returncode == 0, run.stderr
    record = json.loads((tmp_path / TIMES_DIR / "trivial@demo.json").read_text())
    assert set(record) == {"stage", "seconds", "startup_seconds", "cpu_seconds", "peak_memory_bytes", "finished"}
    assert record["stage"] == "trivial@demo"
    assert 0.5 <= record["seconds"] < 30  # 0.3 s of CPU, 0.2 s asleep and the child
    assert 0.4 <= record["startup_seconds"] < 30  # the sleep before main, not main itself
    assert record["startup_seconds"] < 0.4 + record["seconds"]
    assert 0.3 <= record["cpu_seconds"] < 60  # the busy loop, the imports, the child's
    # the child's 500 MB are the peak: its own resident set, larger than the stage's 300 MB
    assert 500 * 2**20 <= record["peak_memory_bytes"] < 4 * 2**30


def test_the_log_stays_out_of_the_stages_output(tmp_path):
    first = _run(tmp_path, "a.txt", DVC_STAGE="trivial@demo", DVC_ROOT=str(tmp_path))
    logged = (tmp_path / TIMES_DIR / "trivial@demo.json").read_text()
    second = _run(tmp_path, "b.txt", DVC_STAGE="trivial@demo", DVC_ROOT=str(tmp_path))
    assert first.returncode == second.returncode == 0
    assert (tmp_path / "a.txt").read_bytes() == (tmp_path / "b.txt").read_bytes() == b"39321600\n"
    assert (tmp_path / TIMES_DIR / "trivial@demo.json").read_text() != logged  # rewritten, never appended
    assert sorted(p.name for p in (tmp_path / TIMES_DIR).iterdir()) == ["trivial@demo.json"]


def test_a_stage_run_by_hand_logs_nothing(tmp_path):
    run = _run(tmp_path, "out.txt", DVC_STAGE="", DVC_ROOT="")
    assert run.returncode == 0 and not (tmp_path / "logs").exists()


def test_usage_of_this_process_is_plausible():
    usage = process_usage()
    assert 0 < usage["cpu_seconds"] and 10 * 2**20 < usage["peak_memory_bytes"] < 64 * 2**30
    started = seconds_since_process_start()
    assert started is None or 0 < started < 86_400
