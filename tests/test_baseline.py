"""The baseline [32] (section 5.1): RANSAC planes, DBSCAN faces, paired into Manhattan wall boxes.

The scene is two rooms sharing a 0.2 m wall, seen from inside as a scanner sees them: the
shared wall on both faces, the four outer walls on their inner face only. It is turned by 30
degrees and moved to georeferenced-like coordinates, so the walls are found in the building's
own frame, not the scan's axes.
"""

from __future__ import annotations

import doctest

import numpy as np
import pandas as pd
import pytest

import orthobim.baseline
from conftest import settings, wall_points
from orthobim.baseline import Baseline, baseline_model
from orthobim.errors import EmptyInputError
from orthobim.frame import rotate_xy
from orthobim.schema import PointClass

TURN = np.deg2rad(30.0)
OFFSET = np.array([5000.0, 2000.0])
HEIGHT = 3.0
STOREYS = [{"id": 0, "floor": 0.0, "ceiling": HEIGHT}]


def _face(rng, x0, y0, x1, y1, normal, spacing=0.1):
    part = wall_points(rng, x0, y0, x1, y1, 0.0, HEIGHT, space=0, spacing=spacing)
    noise = rng.normal(0.0, 0.004, len(part))  # range noise, across the face
    part["x"] += noise * normal[0]
    part["y"] += noise * normal[1]
    part["nx"], part["ny"], part["nz"] = float(normal[0]), float(normal[1]), 0.0
    return part


def two_rooms_scan(rng) -> pd.DataFrame:
    """Rooms [0, 3.9] x [0, 5] and [4.1, 8] x [0, 5], 3 m high; normals face the rooms."""
    faces = [
        _face(rng, 3.9, 0.0, 3.9, 5.0, (-1, 0)),  # the shared wall's two faces
        _face(rng, 4.1, 0.0, 4.1, 5.0, (1, 0)),
        _face(rng, 0.0, 0.0, 0.0, 5.0, (1, 0)),  # outer walls, inner faces only
        _face(rng, 8.0, 0.0, 8.0, 5.0, (-1, 0)),
        _face(rng, 0.0, 0.0, 3.9, 0.0, (0, 1)),
        _face(rng, 4.1, 0.0, 8.0, 0.0, (0, 1)),
        _face(rng, 0.0, 5.0, 3.9, 5.0, (0, -1)),
        _face(rng, 4.1, 5.0, 8.0, 5.0, (0, -1)),
    ]
    local = pd.concat(faces, ignore_index=True)
    world = local.copy()
    world[["x", "y"]] = rotate_xy(local[["x", "y"]].to_numpy(), TURN) + OFFSET
    world[["nx", "ny"]] = rotate_xy(local[["nx", "ny"]].to_numpy(), TURN)
    world["class"] = np.int8(PointClass.WALL)
    world["storey"] = np.int32(0)
    return world


def _local_walls(model) -> list[dict]:
    """The model's walls back in the scene's own coordinates, each as (along axis, across, s0, s1)."""
    out = []
    for w in model.walls:
        a, b = rotate_xy(np.array([w.start, w.end]) - OFFSET, -TURN)
        axis = 0 if abs(b[0] - a[0]) > abs(b[1] - a[1]) else 1
        s0, s1 = sorted((a[axis], b[axis]))
        out.append({"axis": axis, "across": 0.5 * (a[1 - axis] + b[1 - axis]), "s0": s0, "s1": s1, "wall": w})
    return out


@pytest.fixture(scope="module")
def found():
    scan = two_rooms_scan(np.random.default_rng(7))
    model = baseline_model(scan, STOREYS, "two_rooms", settings=settings(Baseline))
    return scan, model


def test_the_shared_wall_is_one_wall_with_both_faces_measured(found):
    _, model = found
    walls = _local_walls(model)
    shared = [w for w in walls if w["wall"].thickness_source == "shared"]
    assert len(shared) == 1
    w = shared[0]
    assert w["axis"] == 1
    assert w["across"] == pytest.approx(4.0, abs=0.01)  # midway between the faces at 3.9 and 4.1
    assert w["wall"].thickness == pytest.approx(0.2, abs=0.01)
    assert (w["s0"], w["s1"]) == pytest.approx((0.0, 5.0), abs=0.1)
    assert w["wall"].height == pytest.approx(HEIGHT, abs=0.05)
    assert w["wall"].base == pytest.approx(0.0, abs=0.05)


def test_walls_seen_on_one_face_get_the_param_thickness_behind_the_face(found):
    _, model = found
    params = settings(Baseline)
    walls = _local_walls(model)
    one_face = sorted((w for w in walls if w["wall"].thickness_source == "params"), key=lambda w: (w["axis"], w["across"]))
    assert len(walls) == 5 and len(one_face) == 4
    half = params.default_thickness / 2
    # behind each inner face, away from the room its normals face (the outer walls' centre-lines)
    expected = [(0, -half), (0, 5.0 + half), (1, -half), (1, 8.0 + half)]
    assert [(w["axis"], round(w["across"], 2)) for w in one_face] == [(a, round(c, 2)) for a, c in expected]
    for w in one_face:
        assert w["wall"].thickness == params.default_thickness
        # the faces along y=0 and y=5 are two rooms' faces 0.2 m apart along: DBSCAN joins them
        assert (w["s0"], w["s1"]) == pytest.approx((0.0, 8.0 if w["axis"] == 0 else 5.0), abs=0.1)


def test_a_thickness_between_the_pairing_limits_only(found):
    """With max_pair_distance below the shared wall's 0.2 m its two faces are two one-face walls."""
    scan, _ = found
    model = baseline_model(scan, STOREYS, "two_rooms", settings=settings(Baseline, max_pair_distance=0.15))
    walls = _local_walls(model)
    assert len(walls) == 6
    assert all(w["wall"].thickness_source == "params" for w in walls)
    inner = sorted(w["across"] for w in walls if w["axis"] == 1 and 1.0 < w["across"] < 7.0)
    half = settings(Baseline).default_thickness / 2
    assert inner == pytest.approx(sorted([3.9 + half, 4.1 - half]), abs=0.01)  # each behind its own face


def test_same_scan_same_model(found):
    scan, model = found
    again = baseline_model(scan.copy(), STOREYS, "two_rooms", settings=settings(Baseline))
    assert again.to_dict() == model.to_dict()


def test_no_wall_points_says_so():
    scan = pd.DataFrame({"x": [0.0], "y": [0.0], "z": [0.0], "nx": [0.0], "ny": [0.0], "nz": [1.0],
                         "class": np.int8([PointClass.FLOOR]), "storey": np.int32([0])})
    with pytest.raises(EmptyInputError, match="no wall points"):
        baseline_model(scan, STOREYS, "empty", settings=settings(Baseline))


def test_the_examples_hold():
    result = doctest.testmod(orthobim.baseline)
    assert result.attempted >= 3 and result.failed == 0


def test_the_baseline_is_scored_as_evaluate_scores_ours(tmp_path, monkeypatch):
    """evaluate_baseline writes model_scores' result, the one evaluate writes for our model, plus its flags."""
    import importlib.util
    import json
    from pathlib import Path

    from orthobim.evaluate.model import model_scores
    from orthobim.evaluate.settings import Evaluate
    from orthobim.io import dumps_json, round_floats, write_json
    from orthobim.model import read_model

    root = Path(__file__).resolve().parents[1]
    wall = {"storey": 0, "thickness": 0.2, "height": 3.0, "base": 0.0}
    write_json(tmp_path / "raw" / "reference.json", {"storeys": [{"id": 0, "elevation": 0.0}], "walls": [
        {"id": "r", "start": [0.0, 0.0], "end": [5.0, 0.0], "exterior": False, **wall}]})
    write_json(tmp_path / "baseline_model.json", {"storeys": [{"id": 0, "floor": 0.0}], "walls": [
        {"id": "b0-0", "start": [0.0, 0.03], "end": [4.8, 0.03], "thickness_source": "shared", **wall}]})
    spec = importlib.util.spec_from_file_location("stage_evaluate_baseline", root / "stages" / "evaluate_baseline.py")
    stage = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(stage)
    monkeypatch.chdir(root)  # the stage reads params.yaml where dvc runs it
    out, headline = tmp_path / "baseline_scores.json", tmp_path / "baseline.json"
    stage.main(["--name", "two_rooms", str(tmp_path / "baseline_model.json"), str(tmp_path / "raw"), str(out),
                "--headline", str(headline)])
    scores = json.loads(out.read_text())
    small = json.loads(headline.read_text())
    assert small["walls"] == 1 and small["wall_matching_5cm"] == 1.0 and small["length"] == pytest.approx(0.2)
    assert set(small) == {"walls", "wall_matching_5cm", "wall_matching_10cm", "wall_matching_20cm",
                          "displacement", "length", "thickness", "height"}
    assert scores["method"] == "baseline [32]" and scores["trained_on"] is False and scores["has_reference"]
    rows = {round(r["buffer"], 2): r for r in scores["walls"]}
    assert rows[0.05]["matching"] == 1.0
    assert rows[0.05]["length"] == pytest.approx(0.2)
    assert rows[0.05]["displacement"] == pytest.approx(np.mean([0.03, np.hypot(0.2, 0.03)]), abs=1e-6)
    ours = model_scores(read_model(tmp_path / "baseline_model.json"), tmp_path / "raw" / "reference.json",
                        name="two_rooms", settings=settings(Evaluate))
    assert scores["walls"] == json.loads(dumps_json(round_floats(ours["walls"])))  # as write_metrics writes them
