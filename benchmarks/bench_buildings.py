"""Benchmark: the whole pipeline on synthetic buildings it was never trained or tuned on.

    python benchmarks/bench_buildings.py [--seeds 701 702 703 801 802 803] [--rooms N] [--no-georef]
                                         [--out metrics/bench/buildings.json] [--keep DIR] [--cache DIR]

Each building is made by the simulator with the demo building's settings and a new seed (plus
the demo building itself turned by 30 degrees and moved to georeferenced coordinates). They
are added, as a user adds buildings, to the params.yaml of a scratch copy of this working tree
that shares the project's DVC cache and takes the trained classifier from it (see scratch.py;
run `dvc repro train_classifier` first), and `dvc repro` builds them there. The scores of every
building and their means are printed and written as JSON, with the targets of the project's
issues beside them; the exit code is 1 if a target is missed (unless --no-check), 2 if a
stage fails.

With --keep DIR the scratch project stays in DIR; run again with the same DIR after a change
and `dvc repro` reruns only the stages the change affects.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from scratch import ROOT, add_building, dataset_targets, repro, run_in_scratch

#: Issue targets: (metric path, comparison, value).
TARGETS = [
    ("classification.overall_accuracy", ">=", 0.95),
    ("classification.per_class.clutter.f1", ">=", 0.85),
    ("spaces.rand_index", ">=", 0.97),
    ("spaces.count_error", "<=", 0),
    ("model.matching_10cm", ">=", 0.95),
    ("model.matching_5cm", ">=", 0.85),
    ("model.displacement_10cm", "<=", 0.03),
    ("model.length_10cm", "<=", 0.03),
    ("model.thickness_10cm", "<=", 0.02),
    ("model.height_10cm", "<=", 0.02),
]


def _get(data: dict, dotted: str):
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def summarise(work: Path, name: str) -> dict:
    """The scores of one building from its metrics files."""
    metrics = work / "metrics" / name
    cls = json.loads((metrics / "classification.json").read_text())
    spaces = json.loads((metrics / "spaces.json").read_text())
    model = json.loads((metrics / "model.json").read_text())
    rows = {round(r["buffer"] * 100): r for r in model.get("walls", [])}
    out = {
        "classification": {
            "overall_accuracy": cls.get("overall_accuracy"),
            "per_class": {k: {"f1": v.get("f1")} for k, v in cls.get("per_class", {}).items()},
        },
        "spaces": {
            "n_spaces": spaces.get("n_spaces"),
            "n_spaces_truth": spaces.get("n_spaces_truth"),
            "count_error": abs(spaces.get("n_spaces", 0) - spaces.get("n_spaces_truth", 0)),
            "rand_index": spaces.get("rand_index"),
            "adjusted_rand_index": spaces.get("adjusted_rand_index"),
        },
        "model": {"n_walls": model.get("n_walls"), "footprint_iou": _get(model, "spaces.footprint_iou")},
    }
    for cm, row in rows.items():
        for key in ("matching", "displacement", "length", "thickness", "height"):
            out["model"][f"{key}_{cm}cm"] = row.get(key)
    return out


def check(summary: dict) -> list[str]:
    missed = []
    for path, op, target in TARGETS:
        value = _get(summary, path)
        ok = value is not None and (value >= target if op == ">=" else value <= target)
        if not ok:
            missed.append(f"{path} = {value} (target {op} {target})")
    return missed


def mean_of(summaries: list[dict]) -> dict:
    def walk(items):
        first = items[0]
        if isinstance(first, dict):
            return {k: walk([i.get(k) for i in items if isinstance(i, dict)]) for k in first}
        values = [v for v in items if isinstance(v, (int, float)) and v is not None]
        return float(np.mean(values)) if values else None

    return walk(summaries)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[701, 702, 703, 801, 802, 803], help="seeds of the new buildings")
    parser.add_argument("--rooms", type=int, help="rooms per storey of the new buildings (default: the demo's)")
    parser.add_argument("--no-georef", action="store_true", help="skip the rotated, georeferenced demo building")
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/buildings.json"))
    parser.add_argument("--keep", metavar="DIR", help="keep the scratch project here; again with the same DIR: rerun what changed")
    parser.add_argument("--cache", metavar="DIR", help="the DVC cache holding the classifier (default: the project's)")
    parser.add_argument("--retrain", action="store_true",
                        help="let dvc retrain the classifier in the scratch if the working tree changed what it depends on")
    parser.add_argument("--no-run-cache", action="store_true",
                        help="run stages dvc has run before with the same inputs, to time them (dvc repro --no-run-cache)")
    parser.add_argument("--no-check", action="store_true", help="exit 0 even if a target is missed")
    args = parser.parse_args(argv)

    demo = yaml.safe_load((ROOT / "params.yaml").read_text())["synthesize"]["buildings"]["demo"]
    new = {} if args.rooms is None else {"rooms": args.rooms}
    buildings = {f"bench_{s}": {**demo, **new, "seed": s} for s in args.seeds}
    if not args.no_georef:
        buildings["demo_georef"] = {**demo, "rotation": 30.0, "offset": [690000.0, 5335000.0, 0.0]}

    return run_in_scratch("bench_buildings", args, lambda work: _run(work, buildings, args))


def _run(work: Path, buildings: dict, args) -> int:
    for name, building in buildings.items():
        add_building(work, name, building)
    results, timings, walls, reused = {}, {}, {}, {}
    for name in buildings:
        print(f"{name}: dvc repro", flush=True)
        run = repro(work, dataset_targets(work, name), ["--no-run-cache"] if args.no_run_cache else [])
        timings[name], walls[name] = run.of(name), run.wall
        reused[name] = run.of(name, "unchanged") + run.of(name, "restored")
        if run.shared_reran:
            print(f"bench_buildings: dvc reran {', '.join(run.shared_reran)} in the scratch", flush=True)
        if run.returncode != 0:
            print(f"bench_buildings: dvc repro of {name} failed:\n" + "\n".join(run.tail), file=sys.stderr)
            return 2
        results[name] = summarise(work, name)
        print(f"{name}: {json.dumps(results[name])}", flush=True)

    unseen = [results[n] for n in buildings if n.startswith("bench_")]
    report = {
        "buildings": results,
        "mean_unseen": mean_of(unseen) if unseen else None,
        "timings_s": timings,  # stages dvc ran, seconds each
        "wall_s": walls,  # the whole `dvc repro` of each building
        "reused": reused,  # stages dvc found up to date or restored from its run cache
        "targets": [{"metric": p, "op": op, "value": v} for p, op, v in TARGETS],
        "missed": {n: check(r) for n, r in results.items()},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")
    for n, missed in report["missed"].items():
        print(f"{n}: {'all targets met' if not missed else 'missed ' + '; '.join(missed)}")
    return 1 if (any(report["missed"].values()) and not args.no_check) else 0


if __name__ == "__main__":
    sys.exit(main())
