"""Throughput and memory of preprocessing and features on a synthetic box building.

    python benchmarks/bench_preprocess.py [--out metrics/bench/preprocess.json] [--points N]
                                          [--seed S] [--repeat R] [--no-check]

Builds a two-storey building of box rooms (floors, ceilings, walls, some furniture boxes,
far-away blobs and scattered outliers) with numpy, seeded, at the density of a raw scan,
then measures in points per second of wall-clock time:

* ``subsample`` (0.05 m) on the raw cloud, target >= 3,000,000 points/s;
* ``remove_noise`` (0.25 m) on the subsampled cloud;
* ``compute_features`` (radius 0.25 m; the paper's four features, and the pipeline's set with the
  column features) on the subsampled cloud,
  target >= 100,000 points/s;

and, in a fresh process, the peak resident memory (``ru_maxrss``: everything, interpreter,
libraries and data included) of a features run on a 1,000,000-point 5 cm cloud, target
below 2 GB. Prints a table, writes JSON to ``--out``, and exits with 1 when a target is
missed unless ``--no-check``. CPU seconds are reported too: on a shared machine the wall
clock also counts other processes' time.

The values measured here are the paper's (Table 14), not read from params.yaml on purpose:
the benchmark measures the code at fixed settings, whatever a sweep has put in params.yaml.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from orthobim.features import ComputeFeatures, compute_features
from orthobim.preprocess import RemoveNoise, Subsample, remove_noise, subsample

CELL = 0.05
DISTANCE = 0.25
MIN_POINTS = 20_000
RADIUS = 0.25
FEATURES = ["planarity", "verticality", "normal_z", "normal_change_rate"]
#: The pipeline's own set (params.yaml's compute_features.extra_features): the target is checked on it.
PIPELINE_FEATURES = FEATURES + ["column_top", "column_bottom", "column_cover"]
#: The column features' settings, fixed like the rest (params.yaml's values when this was written).
COLUMNS = {
    "column_cell": 0.125, "column_min_verticality": 0.8, "column_floor_span_cells": 4,
    "column_ceiling_span_cells": 0, "column_cover_span_cells": 2, "plane_reach": 2.0,
}
SUBSAMPLE = Subsample.from_mapping({"cell": CELL})
REMOVE_NOISE = RemoveNoise.from_mapping({"distance": DISTANCE, "min_points": MIN_POINTS})
PAPER_FEATURES = ComputeFeatures.from_mapping({"radius": RADIUS, "features": FEATURES, "extra_features": [], **COLUMNS})
ALL_FEATURES = ComputeFeatures.from_mapping(
    {"radius": RADIUS, "features": FEATURES, "extra_features": PIPELINE_FEATURES[len(FEATURES):], **COLUMNS}
)
TARGETS = {
    "subsample_points_per_second": 3_000_000,
    "features_points_per_second": 100_000,
    "features_peak_rss_bytes": 2 * 1024**3,
}


def box_building(n_points: int, seed: int, storeys: int = 2, rooms=(4, 3), room=5.0, height=3.0, slab=0.3):
    """A point table of ``storeys`` storeys of ``rooms[0] x rooms[1]`` box rooms.

    Points are spread uniformly over the surfaces (floors, ceilings, walls, furniture boxes)
    with 4 mm Gaussian noise, ``n_points`` in all (about), plus three 400-point blobs 25 to
    80 m away and 0.2 % scattered outliers, like the simulator's scans.
    """
    rng = np.random.default_rng(seed)
    width, depth = rooms[0] * room, rooms[1] * room
    rects = []  # (origin, u axis, v axis) of every planar patch, metres
    for s in range(storeys):
        z0 = s * (height + slab)
        rects.append(((0, 0, z0), (width, 0, 0), (0, depth, 0)))
        rects.append(((0, 0, z0 + height), (width, 0, 0), (0, depth, 0)))
        for i in range(rooms[0] + 1):
            rects.append(((i * room, 0, z0), (0, depth, 0), (0, 0, height)))
        for j in range(rooms[1] + 1):
            rects.append(((0, j * room, z0), (width, 0, 0), (0, 0, height)))
        for _ in range(rooms[0] * rooms[1]):  # one desk-sized box per room
            x, y = rng.uniform(0.5, room - 2.0, 2) + rng.integers(0, rooms, 2) * room
            w, d, h = 1.4, 0.7, 0.75
            rects.append(((x, y, z0 + h), (w, 0, 0), (0, d, 0)))
            rects.append(((x, y, z0), (w, 0, 0), (0, 0, h)))
            rects.append(((x, y + d, z0), (w, 0, 0), (0, 0, h)))
            rects.append(((x, y, z0), (0, d, 0), (0, 0, h)))
            rects.append(((x + w, y, z0), (0, d, 0), (0, 0, h)))
    origin, u, v = (np.array([r[k] for r in rects], dtype=np.float64) for k in range(3))
    area = np.linalg.norm(np.cross(u, v), axis=1)
    n_surface = int(n_points * 0.998) - 1200
    patch = rng.choice(len(rects), size=n_surface, p=area / area.sum())
    a, b = rng.random(n_surface), rng.random(n_surface)
    xyz = origin[patch] + a[:, None] * u[patch] + b[:, None] * v[patch]
    xyz += rng.normal(0.0, 0.004, xyz.shape)
    top = storeys * (height + slab)
    outliers = rng.uniform([0, 0, 0], [width, depth, top], (n_points - n_surface - 1200, 3))
    blobs = []
    for _ in range(3):
        angle, dist = rng.uniform(0, 2 * np.pi), rng.uniform(25, 80)
        centre = np.array([width / 2 + dist * np.cos(angle), depth / 2 + dist * np.sin(angle), 1.0])
        blobs.append(centre + rng.normal(0, 0.5, (400, 3)))
    xyz = np.concatenate([xyz, outliers, *blobs])
    xyz = xyz[rng.permutation(len(xyz))]  # scan order is not spatial order
    return pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "gt_class": np.zeros(len(xyz), np.int8)})


def timed(fn, repeat: int):
    """Best wall-clock time of ``repeat`` runs, its CPU time, and the last result."""
    best = (np.inf, np.inf, None)
    for _ in range(repeat):
        cpu0, wall0 = time.process_time(), time.perf_counter()
        result = fn()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        if wall < best[0]:
            best = (wall, cpu, result)
    return best


def _memory_child(n_points: int, seed: int, queue) -> None:
    # Roughly 5 cm spacing: the surfaces of a 5 x 4 room building per storey at 400 points/m^2.
    points = box_building(n_points, seed, storeys=2, rooms=(5, 4))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    wall0 = time.perf_counter()
    compute_features(points, settings=PAPER_FEATURES)
    wall = time.perf_counter() - wall0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    queue.put({"n_points": len(points), "peak_rss_bytes": peak, "rss_before_bytes": before, "seconds": wall})


def features_memory(n_points: int, seed: int) -> dict:
    """Peak RSS of a features run in a fresh process (so earlier runs do not count)."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    child = ctx.Process(target=_memory_child, args=(n_points, seed, queue))
    child.start()
    result = queue.get()
    child.join()
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "metrics/bench/preprocess.json"),
                        help="JSON results")
    parser.add_argument("--points", type=int, default=2_000_000, help="points of the raw cloud")
    parser.add_argument("--memory-points", type=int, default=1_000_000, help="points of the memory run")
    parser.add_argument("--seed", type=int, default=20241212)
    parser.add_argument("--repeat", type=int, default=3, help="runs of the fast steps; the best counts")
    parser.add_argument("--no-check", action="store_true", help="exit 0 even when a target is missed")
    args = parser.parse_args(argv)

    # About 2,200 m^2 of surface: 2e6 points are some 900 points/m^2, two per 5 cm cell. Real
    # raw scans are denser; fewer points per cell means more cells, the harder case.
    raw = box_building(args.points, args.seed)
    t_sub, c_sub, sub = timed(lambda: subsample(raw, settings=SUBSAMPLE), args.repeat)
    t_noise, c_noise, (clean, noise_report) = timed(lambda: remove_noise(sub, settings=REMOVE_NOISE), args.repeat)
    t_feat, c_feat, _ = timed(lambda: compute_features(clean, settings=PAPER_FEATURES), 1)
    t_full, c_full, _ = timed(lambda: compute_features(clean, settings=ALL_FEATURES), 1)
    memory = features_memory(args.memory_points, args.seed)

    results = {
        "machine": {"cpus": os.cpu_count(), "load_average": list(os.getloadavg())},
        "subsample": {
            "n_in": len(raw), "n_out": len(sub), "cell": CELL, "seconds": t_sub, "cpu_seconds": c_sub,
            "points_per_second": len(raw) / t_sub,
        },
        "remove_noise": {
            "n_in": len(sub), "n_out": len(clean), "distance": DISTANCE, "n_components": noise_report["n_components"],
            "seconds": t_noise, "cpu_seconds": c_noise, "points_per_second": len(sub) / t_noise,
        },
        "compute_features": {
            "n_points": len(clean), "radius": RADIUS, "features": FEATURES, "seconds": t_feat,
            "cpu_seconds": c_feat, "points_per_second": len(clean) / t_feat,
        },
        "compute_features_pipeline": {
            "n_points": len(clean), "radius": RADIUS, "features": PIPELINE_FEATURES, "seconds": t_full,
            "cpu_seconds": c_full, "points_per_second": len(clean) / t_full,
        },
        "features_memory": memory,
        "targets": TARGETS,
    }
    checks = {
        "subsample_points_per_second": results["subsample"]["points_per_second"] >= TARGETS["subsample_points_per_second"],
        "features_points_per_second": min(results["compute_features"]["points_per_second"],
                                          results["compute_features_pipeline"]["points_per_second"])
        >= TARGETS["features_points_per_second"],
        "features_peak_rss_bytes": memory["peak_rss_bytes"] < TARGETS["features_peak_rss_bytes"],
    }
    results["met"] = checks

    rows = [
        ("subsample", len(raw), t_sub, c_sub, f"{len(raw) / t_sub:,.0f} pts/s", checks["subsample_points_per_second"]),
        ("remove_noise", len(sub), t_noise, c_noise, f"{len(sub) / t_noise:,.0f} pts/s", None),
        ("features (paper)", len(clean), t_feat, c_feat, f"{len(clean) / t_feat:,.0f} pts/s", None),
        ("features (pipeline)", len(clean), t_full, c_full, f"{len(clean) / t_full:,.0f} pts/s",
         checks["features_points_per_second"]),
        ("features memory", memory["n_points"], memory["seconds"], float("nan"),
         f"{memory['peak_rss_bytes'] / 2**20:,.0f} MiB peak", checks["features_peak_rss_bytes"]),
    ]
    print(f"{'step':<18}{'points':>11}{'wall s':>9}{'cpu s':>9}  {'result':<22}target")
    for name, n, wall, cpu, result, ok in rows:
        mark = "" if ok is None else ("met" if ok else "MISSED")
        print(f"{name:<18}{n:>11,}{wall:>9.2f}{cpu:>9.2f}  {result:<22}{mark}")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cpus")

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if not args.no_check and not all(checks.values()):
        sys.stdout.flush()
        print("a target was missed (see above); --no-check to ignore", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
