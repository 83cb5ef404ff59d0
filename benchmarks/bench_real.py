"""Benchmark: the whole pipeline on the real scans beside the checkout (../shared/data/real).

    python benchmarks/bench_real.py [--keep DIR] [--out metrics/bench/real.json]

The four scans are real and messy (see their README): one labelled S3DIS room, scored against
its labels, and three building floors with far outliers and rotations and no ground truth,
where the check is that every stage runs to a valid IFC and a plausible plan. Every stage
after the classifier runs as `dvc repro` would run it, in a scratch folder (--keep keeps it,
with every picture, for a person to look at). Exits 2 if a stage fails, 0 otherwise; skips
(exit 0, saying so) where the folder of real scans is absent.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import yaml

from orthobim.ifc import validate_ifc
from scratch import ROOT, make_scratch, remove_scratch, run_dataset

REAL = ROOT.parent / "shared" / "data" / "real"
SCANS = {
    "s3dis_room": ("s3dis_room_labelled.ply", "s3dis"),
    "sample1": ("sample1.ply", "none"),
    "sample2": ("sample2.ply", "none"),
    "registration_1": ("registration_1.ply", "none"),
}


def _read(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def summarise(work: Path, name: str) -> dict:
    m = work / "metrics" / name
    ingest, noise, cls = _read(m / "ingest.json"), _read(m / "remove_noise.json"), _read(m / "classification.json")
    spaces, model = _read(m / "spaces.json"), _read(m / "model.json")
    storeys = _read(work / "data" / name / "storeys.json")
    ifc = work / "data" / name / "model.ifc"
    out = {
        "points": ingest and ingest.get("n_points"),
        "kept_after_noise": noise and noise.get("n_out"),
        "storeys": storeys and len(storeys.get("storeys", [])),
        "storey_warnings": storeys and storeys.get("warnings"),
        "spaces": spaces and spaces.get("n_spaces"),
        "walls": model and model.get("n_walls"),
        "ifc_bytes": ifc.stat().st_size if ifc.is_file() else None,
        # IFC4 schema and EXPRESS rules, as export_ifc checks them: 0 is a valid file
        "ifc_problems": len(validate_ifc(ifc)) if ifc.is_file() else None,
    }
    if cls and cls.get("has_ground_truth"):
        out["classification"] = {
            "overall_accuracy": cls["overall_accuracy"],
            "f1": {k: v.get("f1") for k, v in cls["per_class"].items()},
        }
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/real.json"))
    parser.add_argument("--keep", help="keep the scratch folder (and its pictures) here")
    parser.add_argument("--only", nargs="+", choices=sorted(SCANS), help="run these scans only")
    args = parser.parse_args(argv)
    if not REAL.is_dir():
        print(f"bench_real: skipped: no real scans at {REAL}")
        return 0
    names = args.only or list(SCANS)
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    params["datasets"] = {n: {"unit_scale": 1.0, "labels": SCANS[n][1]} for n in names}
    work = make_scratch(params, args.keep)
    results, failures = {}, {}
    for name in names:
        raw = work / "data/raw" / name
        raw.mkdir(parents=True, exist_ok=True)
        shutil.copy(REAL / SCANS[name][0], raw / SCANS[name][0])
        timings, error = run_dataset(work, dvc, name, skip={"synthesize", "sample_training", "train_classifier"})
        results[name] = {**summarise(work, name), "timings_s": timings}
        if error:
            failures[name] = error
            print(f"bench_real: {error}", file=sys.stderr)
        print(f"{name}: {json.dumps(results[name])}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"scans": results, "failed": sorted(failures)}, indent=2) + "\n")
    print(f"wrote {out}")
    if not args.keep:
        remove_scratch(work)
    return 2 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
