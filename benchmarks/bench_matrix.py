"""Benchmark: how the pipeline holds up as scans vary, one condition at a time and all at once.

    python benchmarks/bench_matrix.py [--seed 2719] [--only CELL ...] [--keep DIR]
                                      [--out metrics/bench/matrix.json] [--no-check]

A base building (a storey of offices off a corridor, windows, full ceilings, tripod stations
every 30 m^2, 4 mm noise) is drawn with a seed the pipeline was never tuned on. Each cell of the
matrix changes one thing a real scan varies in (no windows, ceilings partly cropped or absent,
sparse, noisy, few stations, a mobile scanner's trajectory, open plan, columns, glass
partitions, furniture against the walls, two and three storeys), and the last cell changes
them all at once. Every cell is a building of its own, added to a scratch copy of this working
tree as a user adds one, and built with `dvc repro` (see scratch.py); the trained classifier
comes from the project's DVC cache (run `dvc repro train_classifier` first).

Every metric is written per cell (`metrics/bench/matrix.json`), with the issue's targets
checked per cell, so a regression in one condition cannot hide behind a mean. The exit code is
1 if a target is missed (unless --no-check), 2 if a stage fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bench_buildings import _get, summarise as summarise_building
from scratch import ROOT, add_building, dataset_targets, repro, run_in_scratch

#: The base building: one storey of the demo's kind, at a seed given on the command line.
BASE = {"storeys": 1, "rooms": 6, "size": [20.0, 12.0], "rotation": 17.0, "offset": [0.0, 0.0, 0.0]}

#: One condition per cell, as overrides of the base building's entry (see
#: orthobim.synth.params.BuildingParams for what each key does).
CELLS: dict[str, dict] = {
    "base": {},
    "no_windows": {"layout": {"windows_per_metre": 0.0}},
    "ceiling_partial": {"scanner": {"ceiling": "partial", "crop_fraction": 0.5}},
    "ceiling_none": {"scanner": {"ceiling": "none"}},
    "cropped_top": {"scanner": {"crop_top": 2.3}},  # a mobile scan's export cut below the ceiling
    "sparse": {"scanner": {"angular_step": 1.2}},
    "noisy": {"scanner": {"range_noise": 0.012}},
    "few_stations": {"scanner": {"area_per_station": 80.0}},
    "mobile": {"scanner": {"trajectory": "mobile"}},
    "open_plan": {"layout": {"open_plan": 0.5}},
    "columns": {"layout": {"columns": 4}},
    "glass": {"layout": {"glass_walls": 2}},
    "furniture_at_walls": {"layout": {"wall_clutter_per_m": 0.5}},
    "two_storeys": {"storeys": 2},
    "three_storeys": {"storeys": 3},
}
#: Everything at once.
CELLS["all"] = {
    "storeys": 2,
    "layout": {"windows_per_metre": 0.0, "open_plan": 0.5, "columns": 4, "glass_walls": 2, "wall_clutter_per_m": 0.5},
    "scanner": {"trajectory": "mobile", "ceiling": "partial", "crop_fraction": 0.5, "range_noise": 0.012},
}

#: The issue's targets per cell: (metric path, comparison, value, which cells).
#: Wall matching is asked where an exterior wall's thickness can be seen (windows), the
#: interior faces of exterior walls where it cannot.
OBSERVABLE = "windows"
TARGETS = [
    ("classification.overall_accuracy", ">=", 0.95, "all"),
    ("classification.per_class.clutter.f1", ">=", 0.85, "all"),
    ("model.rooms_found", ">=", 0.95, "all"),
    ("model.matching_10cm", ">=", 0.95, OBSERVABLE),
    ("model.matching_5cm", ">=", 0.90, OBSERVABLE),
    ("model.interior_matching_10cm", ">=", 0.95, "all"),
    ("model.exterior_faces_within", ">=", 0.95, "all"),
    # issue 14's, where the building has doors and windows
    ("openings.door.f1", ">=", 0.95, "all"),
    ("openings.door.width", "<=", 0.03, "all"),
    ("openings.door.head", "<=", 0.03, "all"),
    ("openings.window.f1", ">=", 0.90, OBSERVABLE),
    ("openings.window.width", "<=", 0.03, OBSERVABLE),
    ("openings.window.head", "<=", 0.03, OBSERVABLE),
    ("openings.window.sill", "<=", 0.03, OBSERVABLE),
]
#: Across cells: the exact number of spaces on at least this share of the buildings.
EXACT_SPACES_SHARE = 0.90


def _has_windows(cell: dict) -> bool:
    return cell.get("layout", {}).get("windows_per_metre", 1.0) > 0


def building(seed: int, cell: dict) -> dict:
    """The base building at ``seed`` with the cell's overrides (nested groups merged)."""
    out = {**BASE, "seed": seed}
    for key, value in cell.items():
        out[key] = {**out.get(key, {}), **value} if isinstance(value, dict) else value
    return out


def _read(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


_OPENING_KEYS = ("n_reference", "n_result", "n_matched", "precision", "recall", "f1", "width", "sill", "head", "centre")


def summarise(work: Path, name: str) -> dict:
    """Every score of one cell, and the choices the stages made on its evidence."""
    out = summarise_building(work, name)
    metrics = work / "metrics" / name
    model = _read(metrics / "model.json") or {}
    by_buffer = {round(r["buffer"] * 100): r for r in model.get("walls", [])}
    for cm, row in by_buffer.items():
        for kind in ("interior", "exterior"):
            out["model"][f"{kind}_matching_{cm}cm"] = _get(row, f"{kind}.matching")
    faces = model.get("exterior_faces") or {}
    out["model"]["exterior_faces_within"] = faces.get("within")
    out["model"]["exterior_faces_error"] = faces.get("mean_error")
    out["model"]["rooms_found"] = _get(model, "spaces.rooms_found")
    # the doors and windows (issue 14), per kind: P/R/F1 at 10 cm, mean errors of width, sill, head
    openings = _read(metrics / "openings.json") or {}
    out["openings"] = {
        kind: {key: openings[kind].get(key) for key in _OPENING_KEYS}
        for kind in ("door", "window") if kind in openings
    }
    # the [32] baseline beside ours, scored by the same evaluation (issue 12)
    out["baseline"] = _read(metrics / "baseline.json")
    # what each stage chose on the evidence the scan had
    out["choices"] = {
        "spaces": (_read(metrics / "parse_spaces.json") or {}).get("storeys"),
        "thickness": (_read(metrics / "fit_model.json") or {}).get("thickness_sources"),
    }
    return out


def check(cell_name: str, cell: dict, summary: dict) -> list[str]:
    missed = []
    for path, op, target, where in TARGETS:
        if where == OBSERVABLE and not _has_windows(cell):
            continue
        value = _get(summary, path)
        ok = value is not None and (value >= target if op == ">=" else value <= target)
        if not ok:
            missed.append(f"{path} = {value} (target {op} {target})")
    return missed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=2719, help="seed of the base building (a fresh one: scored once; 2719 scored matrix.json)")
    parser.add_argument("--only", nargs="+", choices=sorted(CELLS), help="run only these cells")
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/matrix.json"))
    parser.add_argument("--keep", metavar="DIR", help="keep the scratch project here; again with the same DIR: rerun what changed")
    parser.add_argument("--cache", metavar="DIR", help="the DVC cache holding the classifier (default: the project's)")
    parser.add_argument("--retrain", action="store_true",
                        help="let dvc retrain the classifier in the scratch if the working tree changed what it depends on")
    parser.add_argument("--no-check", action="store_true", help="exit 0 even if a target is missed")
    args = parser.parse_args(argv)
    cells = {name: CELLS[name] for name in (args.only or CELLS)}
    return run_in_scratch("bench_matrix", args, lambda work: _run(work, cells, args))


def _run(work: Path, cells: dict, args) -> int:
    results, walls = {}, {}
    for name, cell in cells.items():
        dataset = f"matrix_{name}"
        add_building(work, dataset, building(args.seed, cell))
        print(f"{dataset}: dvc repro", flush=True)
        run = repro(work, dataset_targets(work, dataset))
        walls[name] = run.wall
        if run.returncode != 0:
            # a cell that fails is a result, not the end of the matrix
            print(f"bench_matrix: dvc repro of {dataset} failed:\n" + "\n".join(run.tail), file=sys.stderr)
            results[name] = {"failed": run.tail[-3:]}
            continue
        results[name] = summarise(work, dataset)
        print(f"{name}: {json.dumps(results[name])}", flush=True)

    missed = {n: (["the pipeline failed"] if "failed" in r else check(n, cells[n], r)) for n, r in results.items()}
    scored = [r for r in results.values() if "failed" not in r]
    exact = sum(_get(r, "spaces.count_error") == 0 for r in scored) / len(results) if results else None
    report = {
        "seed": args.seed,
        "base": BASE,
        "cells": {n: {"overrides": cells[n], **r} for n, r in results.items()},
        "exact_spaces_share": exact,
        "wall_s": walls,
        "targets": [{"metric": p, "op": op, "value": v, "cells": w} for p, op, v, w in TARGETS]
        + [{"metric": "exact_spaces_share", "op": ">=", "value": EXACT_SPACES_SHARE, "cells": "across"}],
        "missed": missed,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")
    for n, m in missed.items():
        print(f"{n}: {'all targets met' if not m else 'missed ' + '; '.join(m)}")
    print(f"exact number of spaces on {exact:.0%} of the buildings (target {EXACT_SPACES_SHARE:.0%})")
    if any("failed" in r for r in results.values()):
        return 2
    bad = any(missed.values()) or (exact is not None and exact < EXACT_SPACES_SHARE)
    return 1 if (bad and not args.no_check) else 0


if __name__ == "__main__":
    sys.exit(main())
