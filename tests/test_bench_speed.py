"""benchmarks/bench_speed.py: its buildings, and how it reads a scratch project's logs and metrics."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_speed  # noqa: E402

from orthobim.pipeline import TIMES_DIR  # noqa: E402


def _area(entry):
    return entry["size"][0] * entry["size"][1]


def test_the_buildings_grow_by_density_or_by_area_from_one_base():
    b = {name: entry for name, (_, _, entry, _) in bench_speed.BUILDINGS.items()}
    base = b["speed_0_5m"]
    step = base["scanner"]["angular_step"]
    # by density: the same building, rays 2x and 4x as close (4x and 16x the points)
    for name, factor in (("speed_2m_density", 2), ("speed_8m_density", 4)):
        assert {k: v for k, v in b[name].items() if k != "scanner"} == {k: v for k, v in base.items() if k != "scanner"}
        assert b[name]["scanner"]["angular_step"] == step / factor
    # by area: 4x and 16x the floor and the rooms at the base's step
    for name, factor in (("speed_2m_area", 4), ("speed_8m_area", 16)):
        assert _area(b[name]) == factor * _area(base) and b[name]["rooms"] == factor * base["rooms"]
        assert b[name]["scanner"] == base["scanner"] and b[name]["seed"] == base["seed"]
    # the large scan: the base building on two storeys, scanned densely
    large = b["speed_50m_two_storeys"]
    assert large["storeys"] == 2 and large["rooms"] == base["rooms"] and large["size"] == base["size"]
    assert {size for size, *_ in bench_speed.BUILDINGS.values()} == set(bench_speed.SIZES)
    # the counts synthesis gave them are about what their size says
    for size, _, _, points in bench_speed.BUILDINGS.values():
        nominal = {"tiny": 0.014e6, "0.5M": 0.5e6, "2M": 2e6, "8M": 8e6, "50M": 50e6}[size]
        assert 0.9 * nominal <= points <= 1.1 * nominal


def _scratch(tmp_path):
    work = tmp_path / "work"
    (work / TIMES_DIR).mkdir(parents=True)
    (work / "metrics" / "b").mkdir(parents=True)
    logs = {
        "ingest": {"seconds": 0.5, "startup_seconds": 0.5, "cpu_seconds": 0.9, "peak_memory_bytes": 2_000_000_000},
        "subsample": {"seconds": 1.0, "startup_seconds": 0.25, "cpu_seconds": 1.5, "peak_memory_bytes": 3_000_000_000},
        "report": {"seconds": 0.5, "startup_seconds": None, "cpu_seconds": 0.5, "peak_memory_bytes": 100_000_000},
    }
    for stage, log in logs.items():
        (work / TIMES_DIR / f"{stage}@b.json").write_text(json.dumps({"stage": f"{stage}@b", **log}))
    (work / TIMES_DIR / "ingest@other.json").write_text(json.dumps({"seconds": 99.0}))
    (work / "metrics/b/ingest.json").write_text(json.dumps({"n_points_read": 2_000_000, "n_points": 1_999_990}))
    (work / "metrics/b/subsample.json").write_text(json.dumps({"n_in": 1_999_990, "n_out": 500_000}))
    return work


def test_rows_and_totals_come_from_the_logs_and_metrics(tmp_path):
    work = _scratch(tmp_path)
    rows = bench_speed.stage_rows(work, "b", ["ingest", "subsample", "fit_model", "report"],
                                  {"ingest": 2.0, "subsample": 2.5, "report": 1.0})
    ingest, subsample, fit, report = rows
    assert ingest == {"stage": "ingest", "repro_s": 2.0, "wall_s": 1.0, "startup_s": 0.5, "work_s": 0.5, "cpu_s": 0.9,
                      "peak_memory_bytes": 2_000_000_000, "points_in": 2_000_000, "points_out": 1_999_990}
    assert (subsample["points_in"], subsample["points_out"], subsample["wall_s"]) == (1_999_990, 500_000, 1.25)
    assert fit == {"stage": "fit_model", "repro_s": None}  # not logged: not run
    assert report["wall_s"] == 0.5 and "points_in" not in report
    t = bench_speed.totals(rows, repro_wall=10.0, raw_points=2_000_000)
    assert t["stages_s"] == 2.75 and t["dvc_s"] == 7.25 and t["startup_s"] == 0.75 and t["cpu_s"] == 2.9
    assert t["peak_memory_bytes"] == 3_000_000_000 and t["slowest"] == "subsample"
    assert t["s_per_million"] == 5.0 and t["gb_per_million"] == 1.5


def _building(size, repro, raw, peak, stages=()):
    return {"size": size, "stages": list(stages),
            "totals": {"repro_s": repro, "raw_points": raw, "s_per_million": repro / (raw / 1e6),
                       "peak_memory_bytes": peak, "gb_per_million": peak / 1e9 / (raw / 1e6)}}


def test_each_target_is_met_or_missed_by_how_much():
    buildings = {
        "speed_tiny": _building("tiny", 40.0, 14_000, 3e8),
        "speed_0_5m": _building("0.5M", 20.0, 500_000, 4e8),
        "speed_2m_area": _building("2M", 90.0, 2_000_000, 1.2e9),
        "speed_2m_density": _building("2M", 18.0, 2_000_000, 2.4e9, stages=[
            {"stage": "subsample", "library_ratio": 1.5}, {"stage": "compute_features", "library_ratio": 2.6},
            {"stage": "fit_model"}]),
        "speed_50m_two_storeys": _building("50M", 200.0, 50_000_000, 6e9),
    }
    got = {t["target"]: t for t in bench_speed.check_targets(buildings)}
    assert got["speed_2m_density: subsample's work against its library's"]["met"]
    slow = got["speed_2m_density: compute_features's work against its library's"]
    assert not slow["met"] and slow["by"] == pytest.approx(0.6)
    assert not any("fit_model" in name for name in got)  # no library call does its work
    assert got["speed_50m_two_storeys: seconds per million raw points"]["value"] == 4.0
    assert got["speed_50m_two_storeys: peak GB"]["value"] == 6.0 and got["speed_50m_two_storeys: peak GB"]["met"]
    assert "speed_50m_two_storeys: peak GB per million raw points" not in got  # beyond 10 M: it must fit
    assert got["speed_2m_density: seconds per million raw points"]["met"]
    miss = got["speed_2m_area: seconds per million raw points"]
    assert not miss["met"] and miss["value"] == 45.0 and miss["by"] == 35.0
    assert not got["speed_2m_density: peak GB per million raw points"]["met"]
    assert got["speed_0_5m: peak GB per million raw points"]["met"]
    assert "speed_tiny: peak GB per million raw points" not in got  # the fixed memory of Python, not per point
    ratio = got["4x the floor area (speed_0_5m -> speed_2m_area): time ratio"]
    assert ratio["value"] == 4.5 and not ratio["met"] and ratio["by"] == pytest.approx(0.1)
    fixed = got["fixed cost: dvc repro of the tiny dataset, seconds"]
    assert fixed["value"] == 40.0 and fixed["by"] == 30.0 and not fixed["met"]
    assert not any("speed_8m" in name for name in got)  # only what was measured


def test_forget_drops_the_datasets_stages_but_its_scan_and_its_logs(tmp_path):
    work = _scratch(tmp_path)
    stages = {s: {"cmd": s} for s in ("synthesize@b", "report@b", "report@other", "train_classifier")}
    (work / "dvc.lock").write_text(yaml.safe_dump({"schema": "2.0", "stages": stages}, sort_keys=False))
    for name in ("b", "other"):  # each dataset's own pipeline lock
        (work / "pipelines" / name).mkdir(parents=True)
        (work / "pipelines" / name / "dvc.lock").write_text(yaml.safe_dump({"schema": "2.0", "stages": {"ingest": {}}}))
    assert bench_speed.forget(work, "b") == ["ingest@b", "report@b"]
    lock = yaml.safe_load((work / "dvc.lock").read_text())
    assert list(lock["stages"]) == ["synthesize@b", "report@other", "train_classifier"] and lock["schema"] == "2.0"
    assert not (work / "pipelines/b/dvc.lock").exists() and (work / "pipelines/other/dvc.lock").is_file()
    assert sorted(p.name for p in (work / TIMES_DIR).iterdir()) == ["ingest@other.json"]
