"""Benchmark: the whole pipeline on the real scans beside the checkout (../shared/data/real).

    python benchmarks/bench_real.py [--keep DIR] [--out metrics/bench/real.json]

The five scans are real and messy (see their README): one labelled S3DIS room, scored against
its labels; three building floors with far outliers and rotations and no ground truth, where
the check is that every stage runs to a valid IFC and a plausible plan; and a NavVis office
room whose object instances are its labels, scored as structure against clutter (its floor
and ceiling are cropped away, so space parsing may stop there: it is reported as failed). Each scan is
added with `orthobim add` to a scratch copy of this working tree that shares the project's
DVC cache and takes the trained classifier from it (see scratch.py), and `dvc repro` builds it
there. --keep DIR keeps the scratch project, with every picture, for a person to look at;
again with the same DIR, `dvc repro` reruns only what changed. Exits 2 if a stage fails, 0
otherwise; skips (exit 0, saying so) where the folder of real scans is absent.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from scratch import ROOT, ScratchError, add_scan, dataset_targets, repro, run_in_scratch

from orthobim.ifc import validate_ifc  # this checkout's: scratch put its src/ first on sys.path

REAL = ROOT.parent / "shared" / "data" / "real"
SCANS = {
    "s3dis_room": ("s3dis_room_labelled.ply", "s3dis"),
    "sample1": ("sample1.ply", "none"),
    "sample2": ("sample2.ply", "none"),
    "registration_1": ("registration_1.ply", "none"),
    # mobile scanner, floor and ceiling cropped away: scored as structure against clutter only
    "navvis_office_room": ("navvis_office_room.pcd", "navvis"),
}


def _read(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


#: An S3DIS door or window instance nearer no wall than this (m) is none of its openings, and
#: its points' span is taken between these quantiles.
INSTANCE_DISTANCE, INSTANCE_TRIM = 0.5, 0.01


def s3dis_openings(work: Path, name: str, scan: Path) -> dict | None:
    """Doors and windows of a labelled S3DIS scan scored as evaluate scores them, its labelled
    instances made the reference on the fitted walls (:func:`openings_from_instances`)."""
    import numpy as np
    from plyfile import PlyData

    from orthobim.evaluate.openings import evaluate_openings, openings_from_instances
    from orthobim.evaluate.settings import Evaluate
    from orthobim.model import read_model
    from orthobim.readers.labels import S3DIS_CLASSES

    model_path = work / "data" / name / "model.json"
    if not model_path.is_file():
        return None
    vertex = PlyData.read(str(scan))["vertex"].data
    xyz = np.column_stack([vertex["x"], vertex["y"], vertex["z"]]).astype(np.float64)
    kinds = np.asarray(S3DIS_CLASSES)[vertex["class"]]  # "door" and "window" are the openings
    model = read_model(model_path)
    reference = openings_from_instances(model, xyz, kinds, np.asarray(vertex["instance"]),
                                        max_distance=INSTANCE_DISTANCE, trim=INSTANCE_TRIM)
    scores = evaluate_openings(reference, model, settings=Evaluate.from_params(work / "params.yaml"))
    return {kind: {k: scores[kind][k] for k in ("n_reference", "n_result", "n_matched", "precision", "recall", "f1",
                                                "width", "sill", "head")} for kind in ("door", "window")}


def summarise(work: Path, name: str) -> dict:
    m = work / "metrics" / name
    ingest, noise, cls = _read(m / "ingest.json"), _read(m / "remove_noise.json"), _read(m / "classification.json")
    spaces, model, found = _read(m / "spaces.json"), _read(m / "model.json"), _read(m / "detect_openings.json")
    storeys = _read(work / "data" / name / "storeys.json")
    ifc = work / "data" / name / "model.ifc"
    out = {
        "points": ingest and ingest.get("n_points"),
        "kept_after_noise": noise and noise.get("n_out"),
        "storeys": storeys and len(storeys.get("storeys", [])),
        "storey_warnings": storeys and storeys.get("warnings"),
        "spaces": spaces and spaces.get("n_spaces"),
        "walls": model and model.get("n_walls"),
        "doors": found and found.get("n_doors"),
        "windows": found and found.get("n_windows"),
        "ifc_bytes": ifc.stat().st_size if ifc.is_file() else None,
        # IFC4 schema and EXPRESS rules, as export_ifc checks them: 0 is a valid file
        "ifc_problems": len(validate_ifc(ifc)) if ifc.is_file() else None,
    }
    if cls and cls.get("has_ground_truth"):
        out["classification"] = {}
        if "per_class" in cls:  # ground truth of the four classes
            out["classification"].update(overall_accuracy=cls["overall_accuracy"],
                                         f1={k: v.get("f1") for k, v in cls["per_class"].items()})
        if "before_model" in cls:  # the classes before label_points relabelled them from the model
            out["classification"]["before_model"] = cls["before_model"]
        binary = cls.get("structure_vs_clutter")
        if binary:
            clutter = binary["per_class"]["clutter"]
            out["classification"]["structure_vs_clutter"] = {
                "accuracy": binary["accuracy"],
                "clutter": {k: clutter[k] for k in ("precision", "recall", "f1", "support")},
            }
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/real.json"))
    parser.add_argument("--keep", metavar="DIR", help="keep the scratch project (and its pictures) here")
    parser.add_argument("--only", nargs="+", choices=sorted(SCANS), help="run these scans only")
    parser.add_argument("--cache", metavar="DIR", help="the DVC cache holding the classifier (default: the project's)")
    parser.add_argument("--retrain", action="store_true",
                        help="let dvc retrain the classifier in the scratch if the working tree changed what it depends on")
    parser.add_argument("--no-run-cache", action="store_true",
                        help="run stages dvc has run before with the same inputs, to time them (dvc repro --no-run-cache)")
    args = parser.parse_args(argv)
    if not REAL.is_dir():
        print(f"bench_real: skipped: no real scans at {REAL}")
        return 0
    return run_in_scratch("bench_real", args, lambda work: _run(work, args.only or list(SCANS), args))


def _run(work: Path, names: list[str], args) -> int:
    results, failures = {}, {}
    for name in names:
        scan, labels = SCANS[name]
        try:
            add_scan(work, REAL / scan, name, labels)
        except ScratchError as exc:
            failures[name] = str(exc)
            print(f"bench_real: {exc}", file=sys.stderr)
            continue
    for name in names:
        if name in failures:
            continue
        scan, labels = SCANS[name]
        print(f"{name}: dvc repro", flush=True)
        run = repro(work, dataset_targets(work, name), ["--no-run-cache"] if args.no_run_cache else [])
        results[name] = {
            **summarise(work, name),
            **({"openings": s3dis_openings(work, name, REAL / scan)} if labels == "s3dis" else {}),
            "timings_s": run.of(name),  # stages dvc ran, seconds each
            "wall_s": run.wall,
            "reused": run.of(name, "unchanged") + run.of(name, "restored"),
        }
        if run.returncode != 0:
            failures[name] = "\n".join(run.tail)
            print(f"bench_real: dvc repro of {name} failed:\n{failures[name]}", file=sys.stderr)
        print(f"{name}: {json.dumps(results[name])}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"scans": results, "failed": sorted(failures)}, indent=2) + "\n")
    print(f"wrote {out}")
    return 2 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
