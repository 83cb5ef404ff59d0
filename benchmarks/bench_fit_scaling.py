"""Benchmark: fitting time against the number of walls (issue target: no worse than linear).

    python benchmarks/bench_fit_scaling.py [--out metrics/bench/fit_scaling.json]

Builds rows of hand-sampled rooms (floor, ceiling, four walls each, 0.2 m walls between
them, seeded) with about 10, 40 and 160 walls, runs footprints, the floor plan and the model
fit on their true labels (with the settings in params.yaml), and times the fit. Prints walls, seconds and seconds per wall; exits
1 if the time per wall at 160 walls is more than twice that at 40 (unless --no-check).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import sample_room  # noqa: E402

from orthobim.fitting import FitModel, fit_model  # noqa: E402
from orthobim.floorplan import PlaceFloorplan, place_floorplan  # noqa: E402
from orthobim.footprints import ExtractFootprints, extract_footprints  # noqa: E402


def stage_settings() -> tuple[ExtractFootprints, PlaceFloorplan, FitModel]:
    """The settings of extract_footprints, place_floorplan and fit_model, as params.yaml has them."""
    params = ROOT / "params.yaml"
    return ExtractFootprints.from_params(params), PlaceFloorplan.from_params(params), FitModel.from_params(params)


def grid_building(rows: int, cols: int, rng) -> tuple[pd.DataFrame, list[tuple[int, int]]]:
    """rows x cols rooms of 4 x 3 m with 0.2 m walls between them."""
    parts, adjacent = [], []
    for r in range(rows):
        for c in range(cols):
            s = r * cols + c
            x0, y0 = c * 4.2, r * 3.2
            parts.append(sample_room(rng, x0, y0, x0 + 4.0, y0 + 3.0, 2.8, s, spacing=0.08))
            if c:
                adjacent.append((s - 1, s))
            if r:
                adjacent.append((s - cols, s))
    df = pd.concat(parts, ignore_index=True)
    df["class"], df["space"], df["storey"] = df["gt_class"], df["gt_space"], np.int16(0)
    return df, adjacent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/fit_scaling.json"))
    parser.add_argument("--no-check", action="store_true")
    args = parser.parse_args(argv)
    footprints, plan, fit = stage_settings()
    rows = []
    for shape in ((1, 3), (3, 5), (8, 10)):
        rng = np.random.default_rng(0)
        df, adjacent = grid_building(*shape, rng)
        xyz = df[["x", "y", "z"]].to_numpy()
        cls, space, storey = df["class"].to_numpy(), df["space"].to_numpy(), df["storey"].to_numpy()
        fps = extract_footprints(xyz[:, :2], xyz[:, 2], cls, space, storey, settings=footprints)
        plans, _ = place_floorplan(xyz[:, :2], cls, space, fps, adjacent, np.random.default_rng(0), settings=plan)
        start = time.perf_counter()
        walls, _, _, _ = fit_model(plans, xyz, cls, space, storey, [{"id": 0, "floor": 0.0, "ceiling": 2.8}], 0.0,
                                settings=fit)
        seconds = time.perf_counter() - start
        rows.append({"rooms": shape[0] * shape[1], "walls": len(walls), "points": len(df), "seconds": round(seconds, 3),
                     "seconds_per_wall": round(seconds / max(len(walls), 1), 5)})
        print(f"{rows[-1]['walls']:4d} walls ({rows[-1]['rooms']} rooms, {len(df):,} points): {seconds:.2f} s, "
              f"{1000 * rows[-1]['seconds_per_wall']:.1f} ms per wall", flush=True)
    ratio = rows[-1]["seconds_per_wall"] / rows[1]["seconds_per_wall"]
    report = {"runs": rows, "per_wall_ratio_largest_to_middle": round(ratio, 3), "target": "ratio <= 2"}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"time per wall at {rows[-1]['walls']} walls / at {rows[1]['walls']} walls: {ratio:.2f}")
    return 0 if (ratio <= 2 or args.no_check) else 1


if __name__ == "__main__":
    sys.exit(main())
