"""Level separation on hand-built box rooms with exactly known floors and ceilings."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
import pytest

from orthobim.errors import EmptyInputError, ParamsError
from conftest import settings
from orthobim.levels import SeparateLevels, separate_levels

SPACING = 0.05  # the paper's subsampling cell: what separate_levels sees in the pipeline


def _grid(u0, u1, v0, v1, step=SPACING):
    u, v = np.meshgrid(np.arange(u0, u1 + 1e-9, step), np.arange(v0, v1 + 1e-9, step), indexing="ij")
    return u.ravel(), v.ravel()


def box_room(x0, x1, y0, y1, z0, z1, floor=True, ceiling=True, seed=0, noise=0.003):
    """An empty rectangular room scanned from inside: floor, ceiling and four walls."""
    parts = []
    u, v = _grid(x0, x1, y0, y1)
    if floor:
        parts.append(np.c_[u, v, np.full(len(u), z0)])
    if ceiling:
        parts.append(np.c_[u, v, np.full(len(u), z1)])
    u, v = _grid(x0, x1, z0 + SPACING, z1 - SPACING)
    parts += [np.c_[u, np.full(len(u), y0), v], np.c_[u, np.full(len(u), y1), v]]
    u, v = _grid(y0 + SPACING, y1 - SPACING, z0 + SPACING, z1 - SPACING)
    parts += [np.c_[np.full(len(u), x0), u, v], np.c_[np.full(len(u), x1), u, v]]
    xyz = np.concatenate(parts)
    xyz += np.random.default_rng(seed).normal(0.0, noise, xyz.shape)
    return xyz


def table(xyz, **extra):
    return pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], **extra})


@pytest.fixture(scope="module")
def two_storeys():
    lower = box_room(0, 6, 0, 4, 0.0, 3.0, seed=1)
    upper = box_room(0, 6, 0, 4, 3.3, 6.3, seed=2)
    truth = np.r_[np.zeros(len(lower), int), np.ones(len(upper), int)]
    out, report = separate_levels(table(np.r_[lower, upper], gt_storey=truth), settings=settings(SeparateLevels))
    return out, report, truth


def test_two_storeys_are_found_at_their_elevations(two_storeys):
    _, report, _ = two_storeys
    storeys = report["storeys"]
    assert len(storeys) == 2
    assert [s["id"] for s in storeys] == [0, 1]
    assert storeys[0]["floor"] == pytest.approx(0.0, abs=0.03)
    assert storeys[0]["ceiling"] == pytest.approx(3.0, abs=0.03)
    assert storeys[1]["floor"] == pytest.approx(3.3, abs=0.03)
    assert storeys[1]["ceiling"] == pytest.approx(6.3, abs=0.03)
    assert report["warnings"] == []


def test_two_storeys_every_point_in_its_storey(two_storeys):
    out, _, truth = two_storeys
    assert out["storey"].dtype == np.int16
    assert np.array_equal(out["storey"].to_numpy(), truth)


def test_two_storeys_segments_are_classified(two_storeys):
    _, report, _ = two_storeys
    kinds = [(s["kind"], round(s["z"], 1)) for s in report["segments"]]
    assert kinds == [("floor", 0.0), ("ceiling", 3.0), ("floor", 3.3), ("ceiling", 6.3)]
    assert all(s["decided_by"] == "walls" for s in report["segments"])


def test_viewpoints_are_inside_their_storeys(two_storeys):
    _, report, _ = two_storeys
    for s in report["storeys"]:
        x, y, z = s["viewpoint"]
        assert 0 < x < 6 and 0 < y < 4
        assert s["floor"] < z < s["ceiling"]
        assert z == pytest.approx(0.5 * (s["floor"] + s["ceiling"]))
    assert sum(s["n_points"] for s in report["storeys"]) == report["n_points"]


def test_georeferenced_offset_gives_the_same_storeys():
    offset = np.array([690000.0, 5_300_000.0, 500.0])
    xyz = np.r_[box_room(0, 6, 0, 4, 0.0, 3.0, seed=1), box_room(0, 6, 0, 4, 3.3, 6.3, seed=2)] + offset
    out, report = separate_levels(table(xyz), settings=settings(SeparateLevels))
    assert [round(s["floor"] - 500, 2) for s in report["storeys"]] == pytest.approx([0.0, 3.3], abs=0.03)
    assert [round(s["ceiling"] - 500, 2) for s in report["storeys"]] == pytest.approx([3.0, 6.3], abs=0.03)
    assert report["storeys"][0]["viewpoint"][0] == pytest.approx(690003.0, abs=0.1)
    assert set(out["storey"]) == {0, 1}


def test_one_storey_box():
    out, report = separate_levels(table(box_room(0, 6, 0, 4, 0.0, 2.8)), settings=settings(SeparateLevels))
    assert len(report["storeys"]) == 1
    s = report["storeys"][0]
    assert s["floor"] == pytest.approx(0.0, abs=0.03)
    assert s["ceiling"] == pytest.approx(2.8, abs=0.03)
    assert (out["storey"] == 0).all()
    assert report["warnings"] == []


def test_rooms_of_different_ceiling_heights_stay_one_storey():
    # Two rooms side by side, ceilings at 2.6 and 3.2 m, and a second storey above at 3.65 m.
    xyz = np.r_[
        box_room(0, 5, 0, 4, 0.0, 2.6, seed=1),
        box_room(5.2, 10, 0, 4, 0.0, 3.2, seed=2),
        box_room(0, 10, 0, 4, 3.65, 6.4, seed=3),
    ]
    out, report = separate_levels(table(xyz), settings=settings(SeparateLevels))
    assert len(report["storeys"]) == 2
    lower, upper = report["storeys"]
    assert lower["floor"] == pytest.approx(0.0, abs=0.03)
    assert len(lower["ceiling_segments"]) == 2
    assert lower["top"] == pytest.approx(3.2, abs=0.03)
    assert upper["floor"] == pytest.approx(3.65, abs=0.03)
    # the high room's ceiling (3.2 m) is closer to the next floor than the dominant ceiling is,
    # and must still belong to the lower storey
    z = out["z"].to_numpy()
    assert (out["storey"][z < 3.4] == 0).all()
    assert (out["storey"][z > 3.5] == 1).all()


def test_box_without_ceiling_gives_one_storey_and_a_warning(caplog):
    with caplog.at_level(logging.WARNING, logger="orthobim.levels"):
        out, report = separate_levels(table(box_room(0, 6, 0, 4, 0.0, 3.0, ceiling=False)), settings=settings(SeparateLevels))
    assert len(report["storeys"]) == 1
    s = report["storeys"][0]
    assert s["floor"] == pytest.approx(0.0, abs=0.03)
    assert s["ceiling"] == pytest.approx(out["z"].max())
    assert s["top"] is None
    assert len(report["warnings"]) == 1 and "no ceiling" in report["warnings"][0]
    assert any("no ceiling" in r.getMessage() for r in caplog.records)


def test_box_without_floor_gives_one_storey_and_a_warning():
    out, report = separate_levels(table(box_room(0, 6, 0, 4, 0.0, 3.0, floor=False)), settings=settings(SeparateLevels))
    assert len(report["storeys"]) == 1
    s = report["storeys"][0]
    assert s["ceiling"] == pytest.approx(3.0, abs=0.03)
    assert s["floor"] == pytest.approx(out["z"].min())
    assert len(report["warnings"]) == 1 and "no floor" in report["warnings"][0]


def test_top_storey_without_ceiling_is_still_a_storey():
    xyz = np.r_[box_room(0, 6, 0, 4, 0.0, 3.0, seed=1), box_room(0, 6, 0, 4, 3.3, 6.3, ceiling=False, seed=2)]
    _, report = separate_levels(table(xyz), settings=settings(SeparateLevels))
    assert len(report["storeys"]) == 2
    assert report["storeys"][1]["floor"] == pytest.approx(3.3, abs=0.03)
    assert len(report["warnings"]) == 1 and "storey 1" in report["warnings"][0]


def test_lone_plane_falls_back_to_the_scan_centre():
    u, v = _grid(0, 6, 0, 4)
    plane = np.c_[u, v, np.zeros(len(u))]
    _, report = separate_levels(table(plane), settings=settings(SeparateLevels))
    assert len(report["segments"]) == 1
    assert report["segments"][0]["decided_by"] == "centre"
    assert len(report["storeys"]) == 1


def test_empty_table_is_refused():
    with pytest.raises(EmptyInputError):
        separate_levels(table(np.zeros((0, 3))), settings=settings(SeparateLevels))


@pytest.mark.parametrize(
    "bad", [dict(radius=0), dict(max_verticality=1.5), dict(min_segment_points=0), dict(segment_distance=-1)]
)
def test_bad_params_are_refused(bad):
    with pytest.raises(ParamsError):
        separate_levels(table(box_room(0, 2, 0, 2, 0, 2.5)), settings=settings(SeparateLevels, **bad))


def test_stray_returns_in_the_slab_gap_do_not_merge_ceiling_and_floor():
    # 300 mixed-pixel returns between the lower ceiling (3.0 m) and the upper floor (3.3 m)
    gap = np.random.default_rng(0).uniform([0, 0, 3.02], [6, 4, 3.28], (300, 3))
    xyz = np.r_[box_room(0, 6, 0, 4, 0.0, 3.0, seed=1), box_room(0, 6, 0, 4, 3.3, 6.3, seed=2), gap]
    _, report = separate_levels(table(xyz), settings=settings(SeparateLevels))
    assert [round(s["z"], 1) for s in report["segments"]] == [0.0, 3.0, 3.3, 6.3]
    assert len(report["storeys"]) == 2
    # with a plain sphere (step = distance) the stray returns chain the two into one segment
    _, sphere = separate_levels(table(xyz), settings=settings(SeparateLevels, segment_step=settings(SeparateLevels).segment_distance))
    assert len(sphere["storeys"]) == 1


def test_segment_step_larger_than_distance_is_refused():
    with pytest.raises(ParamsError, match="segment_step"):
        separate_levels(table(box_room(0, 2, 0, 2, 0, 2.5)), settings=settings(SeparateLevels, segment_step=0.5))


def _stage(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "stages" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"stage_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_four_stages_chain_through_files(tmp_path, monkeypatch):
    from pathlib import Path

    from orthobim.io import read_json, read_points, write_points

    monkeypatch.chdir(Path(__file__).resolve().parents[1])  # stages read ./params.yaml
    xyz = np.r_[box_room(0, 6, 0, 4, 0.0, 3.0, seed=1), box_room(0, 6, 0, 4, 3.3, 6.3, seed=2)]
    truth = np.r_[np.zeros(len(xyz) // 2, np.int16), np.ones(len(xyz) - len(xyz) // 2, np.int16)]
    write_points(tmp_path / "points.parquet", table(xyz, gt_storey=truth))
    f = {k: str(tmp_path / k) for k in
         ["points.parquet", "sub.parquet", "sub.json", "clean.parquet", "noise.json", "levels.parquet",
          "storeys.json", "features.parquet"]}
    _stage("subsample").main([f["points.parquet"], f["sub.parquet"], f["sub.json"]])
    _stage("remove_noise").main([f["sub.parquet"], f["clean.parquet"], f["noise.json"]])
    _stage("separate_levels").main([f["clean.parquet"], f["levels.parquet"], f["storeys.json"]])
    _stage("compute_features").main([f["levels.parquet"], f["storeys.json"], f["features.parquet"]])

    assert read_json(f["sub.json"])["n_out"] <= len(xyz)
    assert read_json(f["noise.json"])["n_dropped"] == 0
    storeys = read_json(f["storeys.json"])["storeys"]
    assert [round(s["floor"], 1) for s in storeys] == [0.0, 3.3]
    out = read_points(f["features.parquet"], required=("x", "y", "z", "storey", "normal_z", "planarity"))
    assert (out["storey"] == out["gt_storey"]).mean() > 0.999
    floor = (out["z"] < 0.02) | ((out["z"] > 3.28) & (out["z"] < 3.32))
    # all floor normals point up (near the walls they lean, their neighbourhood holds wall points)
    assert (out["normal_z"][floor] > 0).all()
    assert out["normal_z"][floor].median() > 0.99


def test_a_run_too_low_for_a_storey_joins_the_storey_below_as_ceilings():
    # what a mobile scan with cropped ceilings gave: a lower room's ceiling at 2.95 m voted a
    # floor (a taller room's walls beside it, its own walls' tops unscanned), with ceilings 2 and
    # 10 cm above it: a "storey" 0.1 m high
    from orthobim.levels import _group_storeys, _merge_low_storeys

    def seg(i, kind, z, n=6000):
        return {"id": i, "kind": kind, "z": z, "z_low": z - 0.02, "z_high": z + 0.02, "n_points": n,
                "decided_by": "walls"}

    segments = [seg(0, "floor", 0.0), seg(1, "ceiling", 2.63), seg(2, "floor", 2.95), seg(3, "ceiling", 2.97),
                seg(4, "ceiling", 3.05)]
    z = np.linspace(0.0, 3.05, 100)
    warnings = []
    groups = _merge_low_storeys(_group_storeys(segments), z, 2.0, warnings)
    assert len(groups) == 1
    assert [s["id"] for s in groups[0]["ceilings"]] == [1, 2, 3, 4]
    assert segments[2]["kind"] == "ceiling" and segments[2]["decided_by"] == "storey_height"
    assert len(warnings) == 1 and "min_storey_height" in warnings[0]
    # a real storey above a slab stays one, with or without its ceiling seen
    real = [seg(0, "floor", 0.0), seg(1, "ceiling", 2.8), seg(2, "floor", 3.1)]
    assert len(_merge_low_storeys(_group_storeys(real), np.r_[z, 3.1, 5.7], 2.0, [])) == 2
    assert len(_merge_low_storeys(_group_storeys(real), np.r_[z, 3.1, 4.0], 2.0, [])) == 1
