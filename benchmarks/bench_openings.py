"""Benchmark: doors and windows found in the pipeline's fitted models, scored against the simulator's reference.

    PYTHONPATH=src python benchmarks/bench_openings.py [--data data] [--datasets demo train_1 ...]
        [-S key=value ...] [--out metrics/bench/openings.json] [--detail]

Run from a project checkout (it reads that checkout's params.yaml). For each dataset it reads
what the pipeline made before detect_openings (``DATA/NAME/spaces.parquet`` and the fitted
model, ``fitted_model.json``, or ``model.json`` of a tree that predates the stage and so holds
none), runs :func:`orthobim.openings.detect_openings` and scores the result as the evaluate
stage does (:func:`orthobim.evaluate.openings.evaluate_openings`) against
``DATA/raw/NAME/reference.json``. Printed per dataset and kind, and over all datasets: found,
reference, matched, precision, recall, F1 and the mean absolute width, sill and head errors
(metres). ``-S min_evidence=2`` changes a detect_openings param for the run; nothing is
written under DATA.

``--fresh SEED ...`` instead simulates a new one-storey building per seed (the project's layout
and scanner params, as ``bench_exterior_thickness.py`` makes them), fits it on its points' true
classes and spaces (so the classifier and the space parser are not what is measured) and scores
its openings the same way: buildings nothing was tuned on.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from orthobim.evaluate.openings import evaluate_openings
from orthobim.evaluate.settings import Evaluate
from orthobim.io import read_points, write_json
from orthobim.model import read_model
from orthobim.openings import DetectOpenings, detect_openings

KINDS = ("door", "window")


def run(data: Path, name: str, overrides: dict) -> dict:
    folder = data / name
    fitted = folder / "fitted_model.json"
    model = read_model(fitted if fitted.is_file() else folder / "model.json")
    points = read_points(folder / "spaces.parquet", required=("x", "y", "z", "class", "storey"),
                         columns=("x", "y", "z", "class", "storey"))
    start = time.perf_counter()
    found, report = detect_openings(model.__class__(**{**model.__dict__, "openings": ()}),
                                    points[["x", "y", "z"]].to_numpy(), points["class"].to_numpy(),
                                    points["storey"].to_numpy(), settings=DetectOpenings.from_params(**overrides))
    seconds = time.perf_counter() - start
    scores = evaluate_openings(read_model(data / "raw" / name / "reference.json"), found, settings=Evaluate.from_params())
    return {"dataset": name, "seconds": seconds, "edges": report["edges"], **{k: scores[k] for k in KINDS},
            "pairs": scores["pairs"]}


def run_fresh(seed: int, overrides: dict, *, rooms: int, size) -> dict:
    """A fresh simulated building: fitted on its true labels, its openings detected and scored."""
    from bench_exterior_thickness import building, fit
    from orthobim.frame import Frame
    from orthobim.model import assemble_model
    from orthobim.pipeline import load_params

    params = load_params()
    layout = params["synthesize"]["layout"]
    points, reference = building(params, seed, rooms=rooms, size=size, noise=params["synthesize"]["scanner"]["range_noise"],
                                 windows=layout["windows_per_metre"], doors=layout["entrance_doors"])
    xyz = points[["x", "y", "z"]].to_numpy()
    cls, storey = points["gt_class"].to_numpy(), points["gt_storey"].to_numpy()
    storeys = [{"id": s["id"], "floor": s["elevation"], "ceiling": s["ceiling"]} for s in reference["storeys"]]
    walls, spaces, slabs, report = fit(params, points, reference, {})
    model = assemble_model(f"seed{seed}", Frame(0.0, (0.0, 0.0, 0.0)), storeys, walls, spaces, slabs, report)
    start = time.perf_counter()
    found, report = detect_openings(model, xyz, cls, storey, settings=DetectOpenings.from_params(**overrides))
    seconds = time.perf_counter() - start
    scores = evaluate_openings(reference, found, settings=Evaluate.from_params())
    return {"dataset": f"seed {seed}", "seconds": seconds, "edges": report["edges"], **{k: scores[k] for k in KINDS},
            "pairs": scores["pairs"]}


def total(rows: list[dict]) -> dict:
    """Counts summed over datasets; errors weighted by matches."""
    out = {}
    for kind in KINDS:
        parts = [r[kind] for r in rows]
        n = {k: sum(p[k] for p in parts) for k in ("n_reference", "n_result", "n_matched")}
        precision = n["n_matched"] / n["n_result"] if n["n_result"] else None
        recall = n["n_matched"] / n["n_reference"] if n["n_reference"] else None
        f1 = 2 * precision * recall / (precision + recall) if precision and recall else 0.0
        errors = {k: (sum(p[k] * p["n_matched"] for p in parts if p[k] is not None) / n["n_matched"]
                      if n["n_matched"] else None) for k in ("width", "sill", "head", "centre")}
        out[kind] = {**n, "precision": precision, "recall": recall, "f1": f1, **errors}
    return out


def _fmt(s: dict) -> str:
    cm = lambda v: "  n/a" if v is None else f"{100 * v:5.1f}"  # noqa: E731
    num = lambda v: " n/a" if v is None else f"{v:.3f}"  # noqa: E731
    return (f"{s['n_result']:3d} found {s['n_reference']:3d} ref {s['n_matched']:3d} matched  P {num(s['precision'])} "
            f"R {num(s['recall'])} F1 {num(s['f1'])}  width {cm(s['width'])} sill {cm(s['sill'])} head {cm(s['head'])} cm")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="data", help="the pipeline's data folder (read only)")
    parser.add_argument("--datasets", nargs="+", default=["demo"])
    parser.add_argument("--fresh", type=int, nargs="+", help="simulate and fit these seeds instead (true labels)")
    parser.add_argument("--rooms", type=int, default=6, help="rooms of a fresh building")
    parser.add_argument("--size", type=float, nargs=2, default=(18.0, 12.0), help="a fresh building's size, metres")
    parser.add_argument("-S", dest="overrides", action="append", default=[], help="detect_openings key=value")
    parser.add_argument("--out", help="write the results here (JSON)")
    parser.add_argument("--detail", action="store_true", help="print every unmatched or off opening")
    args = parser.parse_args(argv)
    overrides = {k: json.loads(v) for k, v in (o.split("=", 1) for o in args.overrides)}
    rows = []
    for name in args.fresh or args.datasets:
        row = (run_fresh(name, overrides, rooms=args.rooms, size=args.size) if args.fresh
               else run(Path(args.data), name, overrides))
        rows.append(row)
        for kind in KINDS:
            print(f"{row['dataset']:18s} {kind:6s} {_fmt(row[kind])}", flush=True)
        if args.detail:
            for p in row["pairs"]:
                if not p["matched"] or max(abs(p[k]) for k in ("d_width", "d_sill", "d_head")) > 0.03:
                    print("   ", p)
    summary = total(rows)
    for kind in KINDS:
        print(f"{'all':18s} {kind:6s} {_fmt(summary[kind])}")
    if args.out:
        write_json(args.out, {"overrides": overrides, "datasets": [{k: v for k, v in r.items() if k != "pairs"} for r in rows],
                              "total": summary})


if __name__ == "__main__":
    main()
