"""Benchmark: what the pipeline costs as a user runs it, per stage, as scans grow (issue 13).

    python benchmarks/bench_speed.py [--sizes tiny 0.5M 2M 8M] [--keep DIR] [--out metrics/bench/speed.json]
                                     [--cache DIR] [--retrain | --reuse-classifier] [--no-check]

Synthetic buildings of about 0.5, 2 and 8 million raw points are grown two ways from one base
storey (9 rooms on 24 x 14 m, a ray every 1.2 degrees): by density (the same building scanned
with a finer angular step: 0.6 and 0.3 degrees) and by floor area (4 and 16 times the area and
the rooms, the same step). A tiny scan (2 rooms, 14 thousand points) measures the fixed cost.
Each is added to a scratch copy of this working tree as a user adds a building (scratch.py),
its scan made first (``dvc repro synthesize@NAME``, not timed: a user's scan exists), then
``dvc repro`` of every stage of the dataset is timed as a whole, with the trained classifier
from the DVC cache. Every stage is run afresh: the dataset's stages are dropped from the
scratch's dvc.lock first and dvc's run cache is not used (``--no-run-cache``).

Per stage, from ``logs/times/STAGE@NAME.json`` (:func:`orthobim.pipeline.run_stage`): wall
time (start-up and work), CPU time, peak resident memory, and dvc's time for it (from its
"Running stage" line to the next, so hashing and caching the outputs too); the points in and
out where the stage's metrics say. Per building: the whole ``dvc repro``, seconds per million
raw points, peak memory per million raw points. Written to ``metrics/bench/speed.json`` with
the issue's targets checked, and each met or missed by how much printed; exit code 1 if one
is missed (unless --no-check), 2 if a stage fails.

``--reuse-classifier`` takes the cached classifier even where the working tree changed code it
depends on (``dvc commit`` of the training stages, in the scratch only): the times do not
depend on the tree's exact bytes, so a change of imports or speed need not retrain first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

from scratch import DVC, ROOT, SHARED, add_building, dataset_targets, environment, repro, run_in_scratch

sys.path.insert(0, str(ROOT / "src"))
from orthobim.datasets import PIPELINE_FILE  # noqa: E402
from orthobim.pipeline import TIMES_DIR, stage_label  # noqa: E402

#: The base storey: about 0.5 million raw points.
BASE = {"seed": 1301, "storeys": 1, "rooms": 9, "size": [24.0, 14.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0],
        "scanner": {"angular_step": 1.2}}


def _grown(rooms: int | None = None, size: list[float] | None = None, step: float | None = None) -> dict:
    out = {**BASE, "scanner": dict(BASE["scanner"])}
    if rooms is not None:
        out["rooms"], out["size"] = rooms, size
    if step is not None:
        out["scanner"]["angular_step"] = step
    return out


#: name -> (size, how it grew, building entry, raw points the simulator gives it). The counts
#: are what synthesis alone gave (orthobim.synth at this commit); the run reports its own.
BUILDINGS: dict[str, tuple[str, str, dict, int]] = {
    "speed_tiny": ("tiny", "fixed cost", {**BASE, "rooms": 2, "size": [8.0, 6.0], "scanner": {"angular_step": 4.0}},
                   13_960),
    "speed_0_5m": ("0.5M", "base", _grown(), 517_537),
    "speed_2m_density": ("2M", "density", _grown(step=0.6), 2_058_361),
    "speed_2m_area": ("2M", "area", _grown(rooms=36, size=[48.0, 28.0]), 1_942_677),
    "speed_8m_density": ("8M", "density", _grown(step=0.3), 8_212_760),
    "speed_8m_area": ("8M", "area", _grown(rooms=144, size=[96.0, 56.0]), 7_551_184),
    # the large scan: the base storey twice over, scanned 48 times as densely
    "speed_50m_two_storeys": ("50M", "two storeys, density", {**_grown(step=0.168), "storeys": 2}, 50_665_710),
}
SIZES = ("tiny", "0.5M", "2M", "8M", "50M")

#: Where a stage's metrics say how many points it took and gave: file, key in, key out.
POINT_COUNTS = {
    "ingest": ("ingest.json", "n_points_read", "n_points"),
    "subsample": ("subsample.json", "n_in", "n_out"),
    "remove_noise": ("remove_noise.json", "n_in", "n_out"),
    "classify_points": ("classify_points.json", "points", "points"),
}

#: The issue's targets on this machine (2 cores), the classifier's training excluded.
SECONDS_PER_MILLION = 10.0  # end to end, at 2 M raw points and above
GB_PER_MILLION = 1.0  # peak memory, up to 10 M raw points
MEMORY_BYTES = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")  # beyond: the scan must fit the machine
AREA_RATIO = 4.4  # 4x the floor area at the same density: at most this much time
FIXED_COST = 10.0  # seconds: every stage of a tiny scan's dataset, dvc included


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def forget(work: Path, name: str) -> list[str]:
    """Drop the stages of dataset ``name`` from the scratch's dvc.lock files (its pipeline's and
    its report in the project's), and their logged times, so that ``dvc repro`` runs every one
    afresh; its synthesis stays. Returns the stages dropped, as ``STAGE@NAME``."""
    suffix, dropped = f"@{name}", []
    pipeline_lock = (work / PIPELINE_FILE.format(name=name)).with_name("dvc.lock")
    if pipeline_lock.is_file():
        dropped += [f"{s}{suffix}" for s in (yaml.safe_load(pipeline_lock.read_text()) or {}).get("stages", {})]
        pipeline_lock.unlink()
    lock_path = work / "dvc.lock"
    lock = yaml.safe_load(lock_path.read_text()) if lock_path.is_file() else None
    if lock and lock.get("stages"):
        ours = [s for s in lock["stages"] if s.endswith(suffix) and not s.startswith("synthesize@")]
        for stage in ours:
            del lock["stages"][stage]
        dropped += ours
        lock_path.write_text(yaml.safe_dump(lock, sort_keys=False))
    for log in (work / TIMES_DIR).glob(f"*{suffix}.json"):
        log.unlink()
    return dropped


def stage_rows(work: Path, name: str, order: list[str], repro_seconds: dict[str, float]) -> list[dict]:
    """One row per stage of dataset ``name`` (in ``order``): what its log and metrics say.

    ``repro_s`` is dvc's time for the stage (``repro_seconds``: its run, and hashing and caching
    its outputs), ``wall_s`` the stage's process (``startup_s``, its imports, and ``work_s``).
    """
    rows = []
    for stage in order:
        log = _read(work / TIMES_DIR / f"{stage}@{name}.json") or {}
        row = {"stage": stage, "repro_s": repro_seconds.get(stage)}
        if log:
            startup = log.get("startup_seconds")
            row.update({
                "wall_s": round(log["seconds"] + (startup or 0.0), 2),
                "startup_s": startup,
                "work_s": log["seconds"],
                "cpu_s": log.get("cpu_seconds"),
                "peak_memory_bytes": log.get("peak_memory_bytes"),
            })
        if stage in POINT_COUNTS:
            file, key_in, key_out = POINT_COUNTS[stage]
            metrics = _read(work / "metrics" / name / file) or {}
            row["points_in"], row["points_out"] = metrics.get(key_in), metrics.get(key_out)
        rows.append(row)
    return rows


def totals(rows: list[dict], repro_wall: float, raw_points: int | None) -> dict:
    """A building's totals: the whole ``dvc repro``, the stages' sums, per million raw points."""
    logged = [r for r in rows if "wall_s" in r]
    peak = max((r["peak_memory_bytes"] or 0 for r in logged), default=0)
    millions = raw_points / 1e6 if raw_points else None
    stages = round(sum(r["wall_s"] for r in logged), 2)
    return {
        "raw_points": raw_points,
        "repro_s": repro_wall,
        "stages_s": stages,
        "startup_s": round(sum(r["startup_s"] or 0.0 for r in logged), 2),
        "dvc_s": round(repro_wall - stages, 2),  # dvc's own start, hashing and caching
        "cpu_s": round(sum(r["cpu_s"] or 0.0 for r in logged), 2),
        "peak_memory_bytes": peak,
        "slowest": max(logged, key=lambda r: r["wall_s"])["stage"] if logged else None,
        "s_per_million": round(repro_wall / millions, 2) if millions else None,
        "gb_per_million": round(peak / 1e9 / millions, 3) if millions else None,
    }


def check_targets(buildings: dict[str, dict]) -> list[dict]:
    """Every issue target the measured buildings allow checking: name, value, target, met, by how much."""
    out = []

    def add(what, value, op, target):
        if value is None:
            return
        met = value <= target if op == "<=" else value >= target
        out.append({"target": what, "value": value, "op": op, "limit": target, "met": met,
                    "by": round(value - target, 3)})

    for name, b in buildings.items():
        t = b["totals"]
        if b["size"] in ("2M", "8M", "50M"):
            add(f"{name}: seconds per million raw points", t["s_per_million"], "<=", SECONDS_PER_MILLION)
        if b["size"] in ("0.5M", "2M", "8M"):
            add(f"{name}: peak GB per million raw points", t["gb_per_million"], "<=", GB_PER_MILLION)
        if b["size"] == "50M":  # completes on this machine
            add(f"{name}: peak GB", round(t["peak_memory_bytes"] / 1e9, 2), "<=", round(MEMORY_BYTES / 1e9, 2))
        if b["size"] not in ("tiny", "0.5M"):
            for r in b.get("stages", ()):
                if "library_ratio" in r:
                    add(f"{name}: {r['stage']}'s work against its library's", r["library_ratio"], "<=", LIBRARY_RATIO)
    for small, large in (("speed_0_5m", "speed_2m_area"), ("speed_2m_area", "speed_8m_area")):
        if small in buildings and large in buildings:
            ratio = buildings[large]["totals"]["repro_s"] / buildings[small]["totals"]["repro_s"]
            add(f"4x the floor area ({small} -> {large}): time ratio", round(ratio, 2), "<=", AREA_RATIO)
    if "speed_tiny" in buildings:
        add("fixed cost: dvc repro of the tiny dataset, seconds", buildings["speed_tiny"]["totals"]["repro_s"],
            "<=", FIXED_COST)
    return out


def area_ratios(buildings: dict[str, dict]) -> dict[str, float]:
    out = {}
    for small, large in (("speed_0_5m", "speed_2m_area"), ("speed_2m_area", "speed_8m_area")):
        if small in buildings and large in buildings:
            s, l = buildings[small]["totals"], buildings[large]["totals"]
            out[f"{small} -> {large}"] = {"time": round(l["repro_s"] / s["repro_s"], 2),
                                          "raw_points": round(l["raw_points"] / s["raw_points"], 2)}
    return out


def _dvc(work: Path, *args: str) -> None:
    run = subprocess.run([DVC, *args], cwd=work, env=environment(work), capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"dvc {' '.join(args)} failed:\n{(run.stdout + run.stderr)[-3000:]}")


def measure(work: Path, name: str, entry: dict) -> dict:
    """Add building ``name``, make its scan, and time ``dvc repro`` of its stages."""
    add_building(work, name, entry)
    print(f"{name}: synthesize (not timed)", flush=True)
    _dvc(work, "repro", f"synthesize@{name}")
    targets = dataset_targets(work, name)
    forget(work, name)
    print(f"{name}: dvc repro of {len(targets)} stages", flush=True)
    run = repro(work, targets, ["--no-run-cache"])
    if run.returncode != 0:
        return {"failed": run.tail[-5:]}
    if run.shared_reran:
        print(f"bench_speed: dvc reran {', '.join(run.shared_reran)} in the scratch", flush=True)
    order = [stage_label(t).split("@")[0] for t in targets]
    rows = stage_rows(work, name, order, run.of(name))
    print(f"{name}: the libraries alone on the same points", flush=True)
    for stage, floor in library_floor(work, name).items():
        row = next(r for r in rows if r["stage"] == stage)
        row["library"] = floor
        if row.get("work_s") is not None and floor["seconds"] > 0:
            row["library_ratio"] = round(row["work_s"] / floor["seconds"], 2)
    raw = (_read(work / "metrics" / name / "ingest.json") or {}).get("n_points_read")
    return {"stages": rows, "totals": totals(rows, run.wall, raw),
            "not_run": [s for s in run.of(name, "unchanged") + run.of(name, "restored") if s in order]}


#: Stages one library call does the work of, checked against it (the issue: no stage slower
#: than twice what its library can do on the same points).
LIBRARY_RATIO = 2.0
#: How orthobim.io.write_points compresses a point table: the floor writes the same file.
WRITE_COMPRESSION = "zstd"


def library_floor(work: Path, name: str) -> dict[str, dict]:
    """What the libraries take for the work of the stages one call of theirs does, on the
    points the stage had, in this process: each with the stage's own Parquet read and write
    (the table the stage wrote, compressed as orthobim.io writes it).

    - ingest: pyarrow reads the raw scan's Parquet file and writes the point table;
    - subsample: open3d's voxel grid of the points (params' cell);
    - compute_features: open3d's normals from the neighbours within params' radius (the
      covariance and eigen-decomposition the features come from; not the features themselves);
    - classify_points: the trained tree's predict on the features the model reads.
    """
    import numpy as np
    import open3d as o3d
    import pyarrow.parquet as pq

    params = yaml.safe_load((work / "params.yaml").read_text())
    data, out = work / "data" / name, {}

    def timed(stage, run, inputs):
        start = time.perf_counter()
        points = run()
        out[stage] = {"seconds": round(time.perf_counter() - start, 2), "points": points, "does": inputs}

    def round_trip(src, dst_table, op):
        table = pq.read_table(src)
        n = op(table)
        pq.write_table(dst_table, work / ".bench-floor.parquet", compression=WRITE_COMPRESSION)
        return n

    def xyz(table):
        return np.column_stack([table.column(c).to_numpy() for c in ("x", "y", "z")])

    raw = sorted((work / "data" / "raw" / name).glob("*.parquet"))
    if len(raw) == 1:  # a synthetic building's scan
        points = pq.read_table(data / "points.parquet")
        timed("ingest", lambda: round_trip(raw[0], points, lambda t: t.num_rows), "pyarrow read + write")
    cell, radius = params["subsample"]["cell"], params["compute_features"]["radius"]
    subsampled = pq.read_table(data / "subsampled.parquet")
    timed("subsample", lambda: round_trip(data / "points.parquet", subsampled, lambda t: len(
        o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz(t))).voxel_down_sample(cell).points)),
        f"pyarrow read + open3d voxel_down_sample({cell}) + write")
    features = pq.read_table(data / "features.parquet")

    def normals(table):
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz(table)))
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamRadius(radius))
        return len(cloud.normals)

    timed("compute_features", lambda: round_trip(data / "levels.parquet", features, normals),
          f"pyarrow read + open3d estimate_normals(radius {radius}) + write")
    from orthobim.classify import load_classifier

    bundle = load_classifier(work / "data" / "classifier" / "tree.joblib")
    classified = pq.read_table(data / "classified.parquet")

    def predict(table):
        matrix = np.column_stack([table.column(c).to_numpy() for c in bundle["features"]])
        return len(bundle["model"].predict(matrix[np.isfinite(matrix).all(axis=1)]))

    timed("classify_points", lambda: round_trip(data / "features.parquet", classified, predict),
          "pyarrow read + the tree's predict + write")
    (work / ".bench-floor.parquet").unlink(missing_ok=True)
    return out


def _print_building(name: str, b: dict) -> None:
    t = b["totals"]
    print(f"{name} ({b['size']}, {b['growth']}): {t['raw_points']:,} raw points, dvc repro {t['repro_s']:.1f} s "
          f"(stages {t['stages_s']:.1f} s, of it start-up {t['startup_s']:.1f} s; dvc {t['dvc_s']:.1f} s), "
          f"CPU {t['cpu_s']:.1f} s, peak {t['peak_memory_bytes'] / 1e9:.2f} GB, slowest {t['slowest']}")
    for r in b["stages"]:
        if "wall_s" not in r:
            print(f"  {r['stage']:<20} not logged")
            continue
        points = f"  points {r['points_in']} -> {r['points_out']}" if r.get("points_in") is not None else ""
        dvc = f", dvc +{r['repro_s'] - r['wall_s']:.2f}" if r.get("repro_s") is not None else ""
        if "library" in r:
            points += f"  library {r['library']['seconds']:.2f} s (x{r.get('library_ratio', float('nan')):.2f})"
        print(f"  {r['stage']:<20} {r['wall_s']:6.2f} s (start-up {r['startup_s'] or 0:.2f}{dvc})"
              f"  CPU {r['cpu_s'] or 0:6.2f} s  peak {(r['peak_memory_bytes'] or 0) / 1e9:5.2f} GB{points}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", choices=SIZES, default=list(SIZES[:-1]),
                        help="which sizes to run (each of 2M and 8M is two buildings: by density and by area; "
                             "50M, the two-storey scan, only when asked)")
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/speed.json"))
    parser.add_argument("--keep", metavar="DIR", help="keep the scratch project here (each run still times every stage afresh)")
    parser.add_argument("--cache", metavar="DIR", help="the DVC cache holding the classifier (default: the project's)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--retrain", action="store_true",
                       help="let dvc retrain the classifier in the scratch if the working tree changed what it depends on")
    group.add_argument("--reuse-classifier", action="store_true",
                       help="take the cached classifier even if the working tree changed what it depends on")
    parser.add_argument("--no-check", action="store_true", help="exit 0 even if a target is missed")
    args = parser.parse_args(argv)
    chosen = {n: b for n, b in BUILDINGS.items() if b[0] in args.sizes}
    reuse = args.reuse_classifier
    args.retrain = args.retrain or reuse  # make_scratch: no refusal; the commit below makes it current
    return run_in_scratch("bench_speed", args, lambda work: _run(work, chosen, args, reuse))


def _run(work: Path, chosen: dict, args, reuse: bool) -> int:
    if reuse:
        _dvc(work, "commit", "-f", "--with-deps", SHARED)
    results, failed = {}, []
    for name, (size, growth, entry, expected) in chosen.items():
        measured = measure(work, name, entry)
        if "failed" in measured:
            print(f"bench_speed: dvc repro of {name} failed:\n" + "\n".join(measured["failed"]), file=sys.stderr)
            failed.append(name)
            continue
        results[name] = {"size": size, "growth": growth, "building": entry, "expected_raw_points": expected, **measured}
        _print_building(name, results[name])
    targets = check_targets(results)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    report = {
        "commit": head, "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"cpus": os.cpu_count(), "memory_bytes": MEMORY_BYTES,
                    "load_average": [round(x, 2) for x in os.getloadavg()]},
        "buildings": results,
        "fixed_cost": _fixed_cost(results.get("speed_tiny"), work),
        "area_scaling": area_ratios(results),
        "targets": targets,
        "not_checked": ["no stage slower than twice its library: only ingest, subsample, compute_features and "
                        "classify_points are one library call's work; the other stages' (space parsing, footprints, "
                        "fitting, openings, IFC) are this project's own algorithms, with no library call to hold them to"],
        "failed": failed,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")
    for t in targets:
        verdict = "met" if t["met"] else f"MISSED by {abs(t['by']):g}"
        print(f"  {t['target']}: {t['value']:g} (target {t['op']} {t['limit']:g}): {verdict}")
    if failed:
        return 2
    return 1 if any(not t["met"] for t in targets) and not args.no_check else 0


def _lock_size(path: Path) -> dict:
    text = path.read_text() if path.is_file() else ""
    return {"stages": len((yaml.safe_load(text) or {}).get("stages", {})) if text else 0, "lines": len(text.splitlines())}


def _fixed_cost(tiny: dict | None, work: Path) -> dict | None:
    """The tiny dataset's whole ``dvc repro`` against the sum of its stages, and each stage's start-up.

    With the sizes of the dvc.lock files its stages are in: dvc reads and rewrites all of a lock
    for every stage it runs, so its own share grows with the stages that lock holds.
    """
    if not tiny:
        return None
    t = tiny["totals"]
    return {"dvc_repro_s": t["repro_s"], "stages_s": t["stages_s"], "startup_s": t["startup_s"], "dvc_s": t["dvc_s"],
            "dvc_lock": _lock_size(work / "dvc.lock"),
            "pipeline_lock": _lock_size((work / PIPELINE_FILE.format(name="speed_tiny")).with_name("dvc.lock")),
            "per_stage": {r["stage"]: {k: r.get(k) for k in ("repro_s", "wall_s", "startup_s")} for r in tiny["stages"]}}


if __name__ == "__main__":
    sys.exit(main())
