"""Benchmark: exterior wall thickness and interior faces on simulated buildings, fit_model alone.

    PYTHONPATH=src python benchmarks/bench_exterior_thickness.py [--seeds 201 ... 210] [--noise 0.004]
        [--windows 0.25] [--entrance-doors 2] [--rooms 5] [--size 16 10] [-S key=value ...] [--detail]

Run from a project checkout (it reads that checkout's params.yaml). Each building is made by
the simulator (the project's layout and scanner params, with the range noise and windows given
here), subsampled as the pipeline does, and fitted on its true classes and spaces, so that only
footprints, the floor plan and fit_model run: what is measured is the fit's thickness, not the
classifier's. Every fitted exterior wall is matched to the reference exterior wall whose
interior face is nearest (parallel, overlapping by 0.3 m, within 0.3 m); printed per building
and in total: the mean absolute and signed thickness error, how many interior faces lie within
2.5 cm and centre-lines within 5 cm of the truth, and how many walls took each thickness source.
``-S max_thickness=0.5`` changes a fit_model param for the run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import yaml

from orthobim.evaluate.model import exterior_wall_pairs
from orthobim.fitting import FitModel, fit_model
from orthobim.floorplan import PlaceFloorplan, place_floorplan
from orthobim.footprints import ExtractFootprints, extract_footprints
from orthobim.pipeline import load_params
from orthobim.preprocess import Subsample, subsample
from orthobim.schema import PointClass
from orthobim.synth import Synthesize, synthesize


def building(params: dict, seed: int, *, rooms: int, size, noise: float, windows: float, doors: int):
    """The subsampled scan (true labels, no outliers) and reference of one simulated building."""
    group = params["synthesize"]
    layout = {**group["layout"], "windows_per_metre": windows, "entrance_doors": doors}
    scanner = {**group["scanner"], "range_noise": noise}
    spec = {"seed": seed, "storeys": 1, "rooms": rooms, "size": list(size), "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
    scene = synthesize(settings=Synthesize.from_dict(
        {"synthesize": {"layout": layout, "scanner": scanner, "buildings": {"b": spec}}}, name="b"))
    points = subsample(scene.points, settings=Subsample.from_dict(params))
    return points[points["gt_class"] != PointClass.OUTLIER], scene.reference


def fit(params: dict, points, reference, overrides: dict):
    """fit_model's walls, spaces, slabs and report, on the points' true classes and spaces (local frame = scan frame)."""
    xyz = points[["x", "y", "z"]].to_numpy()
    cls, space, storey = points["gt_class"].to_numpy(), points["gt_space"].to_numpy(), points["gt_storey"].to_numpy()
    footprints = extract_footprints(xyz[:, :2], xyz[:, 2], cls, space, storey, settings=ExtractFootprints.from_dict(params))
    edges = sorted({tuple(sorted(w["spaces"])) for w in reference["walls"] if -1 not in w["spaces"]})
    plans, _ = place_floorplan(xyz[:, :2], cls, space, footprints, edges, np.random.default_rng(params["seed"]),
                               settings=PlaceFloorplan.from_dict(params))
    storeys = [{"id": s["id"], "floor": s["elevation"], "ceiling": s["ceiling"]} for s in reference["storeys"]]
    return fit_model(plans, xyz, cls, space, storey, storeys, 0.0, settings=FitModel.from_dict(params, **overrides))


def score(walls, reference) -> list[dict]:
    """Per fitted exterior wall: its reference wall's thickness and the errors of thickness, interior face, centre."""
    pairs = {id(p["wall"]): p for p in exterior_wall_pairs(walls, reference["walls"])}
    rows = []
    for w in (w for w in walls if w["exterior"] and w["length"] >= 0.5):
        p = pairs.get(id(w))
        row = {"id": w["id"], "source": w.get("thickness_source"), "thickness": w["thickness"], "matched": p is not None}
        if p is not None:
            row.update(truth=p["reference"]["thickness"], thickness_error=w["thickness"] - p["reference"]["thickness"],
                       face_error=p["face"] - p["face_reference"], centre_error=abs(p["centre"] - p["centre_reference"]))
        rows.append(row)
    return rows


def summary(rows: list[dict]) -> dict:
    m = [r for r in rows if r["matched"]]
    sources: dict[str, int] = {}
    for r in rows:
        sources[r["source"]] = sources.get(r["source"], 0) + 1
    if not m:
        return {"walls": len(rows), "matched": 0, "sources": sources}
    err = np.array([r["thickness_error"] for r in m])
    return {
        "walls": len(rows), "matched": len(m),
        "thickness_mean_abs": round(float(np.abs(err).mean()), 4), "thickness_mean": round(float(err.mean()), 4),
        "thickness_max_abs": round(float(np.abs(err).max()), 4),
        "faces_within_2.5cm": sum(abs(r["face_error"]) <= 0.025 for r in m),
        "centres_within_5cm": sum(r["centre_error"] <= 0.05 for r in m),
        "sources": dict(sorted(sources.items(), key=lambda kv: str(kv[0]))),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(201, 211)))
    parser.add_argument("--noise", type=float, default=0.004, help="range noise, metres")
    parser.add_argument("--windows", type=float, default=0.25, help="windows per metre of exterior wall (0: none)")
    parser.add_argument("--entrance-doors", type=int, default=2)
    parser.add_argument("--rooms", type=int, default=5)
    parser.add_argument("--size", type=float, nargs=2, default=(16.0, 10.0))
    parser.add_argument("-S", dest="set", action="append", default=[], help="fit_model param: key=value (YAML)")
    parser.add_argument("--detail", action="store_true", help="print every wall")
    args = parser.parse_args(argv)
    params = load_params()
    overrides = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}
    every = []
    for seed in args.seeds:
        started = time.perf_counter()
        points, reference = building(params, seed, rooms=args.rooms, size=args.size, noise=args.noise,
                                     windows=args.windows, doors=args.entrance_doors)
        walls, *_ = fit(params, points, reference, overrides)
        rows = score(walls, reference)
        every += rows
        print(f"seed {seed} (exterior {reference['building']['exterior_thickness']} m, "
              f"{time.perf_counter() - started:.0f} s): {json.dumps(summary(rows))}", flush=True)
        if args.detail:
            for r in rows:
                print("   ", {k: round(v, 4) if isinstance(v, float) else v for k, v in r.items()})
    print("all:", json.dumps(summary(every)))


if __name__ == "__main__":
    main()
