"""Benchmark: what each stage script costs before it does any work (its imports).

    python benchmarks/bench_imports.py [--repeat 3] [--root DIR] [--out FILE.json]

For every script in stages/, ``python stages/X.py --help`` is run ``--repeat`` times with
``PYTHONPATH=src`` (as dvc.yaml runs it) and its best wall time kept (the machine is shared, so
the best of a few runs is the least noisy); one more run with ``-X importtime`` tells how much
of it each heavy library took (the self time of all its modules). A table is printed; ``--out``
writes it as JSON too. ``--root`` measures another checkout's stages/ and src/ (an older
commit's, say, unpacked with ``git archive``), so that before and after run side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The libraries whose import costs a stage a noticeable share of a second (top-level names).
HEAVY = ("sklearn", "open3d", "matplotlib", "scipy", "ifcopenshell", "ifctester", "shapely", "pandas",
         "pyarrow", "laspy", "pye57", "joblib", "networkx")
_LINE = re.compile(r"^import time:\s+(\d+)\s+\|\s+(\d+)\s+\|(\s*)(\S+)")


def stage_scripts(root: Path = ROOT) -> list[Path]:
    return sorted((root / "stages").glob("*.py"))


def _env(root: Path) -> dict[str, str]:
    # bytecode cached as a user's Python caches it: the first run writes src/__pycache__, the best
    # of the repeats reads it
    return {**os.environ, "PYTHONPATH": str(root / "src")}


def help_seconds(script: Path, root: Path = ROOT, repeat: int = 3) -> float:
    """The best wall time (seconds) of ``python SCRIPT --help`` over ``repeat`` runs."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, str(script), "--help"], cwd=root, env=_env(root),
                       capture_output=True, check=True)
        best = min(best, time.perf_counter() - start)
    return best


def heavy_imports(script: Path, root: Path = ROOT) -> dict[str, float]:
    """Heavy library -> seconds its modules took in ``python -X importtime SCRIPT --help``.

    The sum of the *self* times of every module of the library (``scipy.spatial._kdtree``
    counts for scipy), so that a library imported by another (scipy by scikit-learn) is
    counted once, under its own name, and the costs add up.
    """
    run = subprocess.run([sys.executable, "-X", "importtime", str(script), "--help"], cwd=root,
                         env=_env(root), capture_output=True, text=True, check=True)
    cost: dict[str, float] = {}
    for match in map(_LINE.match, run.stderr.splitlines()):
        if match and match[4].split(".")[0] in HEAVY:
            top = match[4].split(".")[0]
            cost[top] = cost.get(top, 0.0) + int(match[1]) / 1e6
    return {k: round(v, 3) for k, v in sorted(cost.items(), key=lambda kv: -kv[1])}


def measure(root: Path = ROOT, repeat: int = 3) -> list[dict]:
    rows = []
    for script in stage_scripts(root):
        rows.append({"stage": script.stem, "help_seconds": round(help_seconds(script, root, repeat), 3),
                     "heavy": heavy_imports(script, root)})
    return rows


def table(rows: list[dict]) -> str:
    out = ["| stage | `--help` s | heavy imports (s, self time of their modules, -X importtime) |", "|---|---|---|"]
    for row in rows:
        heavy = ", ".join(f"{k} {v:.2f}" for k, v in row["heavy"].items() if v >= 0.005) or "-"
        out.append(f"| {row['stage']} | {row['help_seconds']:.2f} | {heavy} |")
    out.append(f"| **all {len(rows)}** | {sum(r['help_seconds'] for r in rows):.2f} | |")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each --help (best kept)")
    parser.add_argument("--root", type=Path, default=ROOT, help="the checkout whose stages/ and src/ are measured")
    parser.add_argument("--out", help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    rows = measure(args.root.resolve(), repeat=args.repeat)
    print(table(rows))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
