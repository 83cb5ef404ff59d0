"""Doors and windows scored against a reference (orthobim.evaluate.openings), on hand-built models with exact answers."""

from __future__ import annotations

import pytest

from orthobim.evaluate.openings import evaluate_openings, opening_scores
from orthobim.evaluate.settings import Evaluate
from orthobim.io import write_json
from orthobim.model import BuildingModel

SETTINGS = Evaluate.from_params()


def _wall(wid, start, end, thickness=0.2):
    return {"id": wid, "storey": 0, "start": list(start), "end": list(end), "thickness": thickness, "height": 2.8,
            "base": 0.0, "spaces": [1, -1], "exterior": True}


def _reference(openings):
    """One 10 m wall along x (two pieces, as the simulator splits walls), a parallel wall 1 m away; openings by centre."""
    return BuildingModel.from_dict({
        "storeys": [{"id": 0, "elevation": 0.0}],
        "walls": [_wall("R1", (0, 0), (4, 0)), _wall("R2", (4, 0), (10, 0)), _wall("R3", (0, 1), (10, 1))],
        "openings": openings,
    }, "reference")


def _result(openings, walls=None):
    """The same wall fitted as one piece running the other way (from x = 10 to 0), 1 cm off; openings by position."""
    return BuildingModel.from_dict({
        "storeys": [{"id": 0, "floor": 0.0}],
        "walls": walls or [_wall("f1", (10, 0.01), (0, 0.01)), _wall("f3", (0, 1.0), (10, 1.0))],
        "openings": openings,
    }, "result")


REFERENCE = _reference([
    {"wall": "R1", "kind": "door", "centre": [2.0, 0.0], "width": 0.9, "height": 2.1, "sill": 0.0},
    {"wall": "R2", "kind": "window", "centre": [6.0, 0.0], "width": 1.5, "height": 1.4, "sill": 0.9},
    {"wall": "R2", "kind": "window", "centre": [8.5, 0.0], "width": 1.0, "height": 1.4, "sill": 0.9},
])


def _opening(kind, x, width, sill, head, wall="f1", start=10.0):
    """An opening centred at x on a result wall running from x = start towards 0."""
    return {"wall": wall, "kind": kind, "position": start - x, "width": width, "sill": sill, "head": head}


def test_scores_per_kind_with_exact_errors():
    """The door within 3 cm of centre and 2 cm of width matches; one window matches, one found 20 cm off does not."""
    result = _result([
        _opening("door", 2.03, 0.92, 0.0, 2.08),
        _opening("window", 6.05, 1.45, 0.92, 2.33),
        _opening("window", 8.7, 1.0, 0.9, 2.3),
    ])
    scores = evaluate_openings(REFERENCE, result, settings=SETTINGS)
    door, window = scores["door"], scores["window"]
    assert (door["n_reference"], door["n_result"], door["n_matched"]) == (1, 1, 1)
    assert door["precision"] == door["recall"] == door["f1"] == 1.0
    assert door["width"] == pytest.approx(0.02)
    assert door["sill"] == 0.0
    assert door["head"] == pytest.approx(0.02)
    assert door["centre"] == pytest.approx((0.03 ** 2 + 0.01 ** 2) ** 0.5)
    assert (window["n_reference"], window["n_result"], window["n_matched"]) == (2, 2, 1)
    assert window["precision"] == window["recall"] == window["f1"] == 0.5
    assert window["width"] == pytest.approx(0.05)
    assert window["sill"] == pytest.approx(0.02)
    assert window["head"] == pytest.approx(0.03)
    unmatched = {(r["reference"], r["result"]) for r in scores["pairs"] if not r["matched"]}
    assert unmatched == {(None, "f1/2"), ("R2/2", None)}


def test_a_width_or_kind_off_is_no_match():
    result = _result([_opening("door", 2.0, 1.02, 0.0, 2.1), _opening("door", 6.0, 1.5, 0.0, 2.3)])
    scores = evaluate_openings(REFERENCE, result, settings=SETTINGS)
    assert scores["door"]["n_matched"] == 0 and scores["door"]["precision"] == 0.0 and scores["door"]["f1"] == 0.0
    assert scores["window"]["recall"] == 0.0 and scores["window"]["precision"] is None
    assert scores["window"]["width"] is None


def test_one_to_one_the_nearer_of_two_candidates_matches():
    result = _result([_opening("door", 2.06, 0.9, 0.0, 2.1), _opening("door", 1.98, 0.9, 0.0, 2.1)])
    scores = evaluate_openings(REFERENCE, result, settings=SETTINGS)
    assert (scores["door"]["n_matched"], scores["door"]["n_result"]) == (1, 2)
    assert scores["door"]["precision"] == 0.5 and scores["door"]["recall"] == 1.0
    assert scores["door"]["f1"] == pytest.approx(2 / 3)
    (match,) = [r for r in scores["pairs"] if r["matched"]]
    assert match["result"] == "f1/1"


def test_an_opening_counts_in_any_piece_lying_on_its_wall_and_in_no_other_wall():
    """A short piece beside the long fitted wall (which the one-to-one wall matching takes) still lies on the
    reference wall: its door matches. The same door in a wall across the reference wall, its centre exactly on
    the reference door's, does not."""
    piece = _wall("f9", (1.5, 0.08), (2.5, 0.08))
    across = _wall("f8", (2.0, -0.5), (2.0, 0.5))
    door = {"wall": "f9", "kind": "door", "position": 0.5, "width": 0.9, "sill": 0.0, "head": 2.1}  # at x = 2.0
    walls = [_wall("f1", (10, 0.01), (0, 0.01)), _wall("f3", (0, 1.0), (10, 1.0)), piece, across]
    scores = evaluate_openings(REFERENCE, _result([door], walls=walls), settings=SETTINGS)
    assert (scores["door"]["n_result"], scores["door"]["n_matched"]) == (1, 1)
    assert scores["door"]["centre"] == pytest.approx(0.08)
    scores = evaluate_openings(REFERENCE, _result([{**door, "wall": "f8"}], walls=walls), settings=SETTINGS)
    assert (scores["door"]["n_result"], scores["door"]["n_matched"]) == (1, 0)


def test_opening_scores_without_a_reference_gives_counts(tmp_path):
    result = _result([_opening("door", 2.0, 0.9, 0.0, 2.1)])
    out = opening_scores(result, tmp_path / "none.json", name="x", settings=SETTINGS)
    assert out == {"dataset": "x", "n_doors": 1, "n_windows": 0, "has_reference": False}
    write_json(tmp_path / "reference.json", REFERENCE.to_dict())
    out = opening_scores(result, tmp_path / "reference.json", name="x", settings=SETTINGS)
    assert out["has_reference"] and out["door"]["f1"] == 1.0 and out["window"]["recall"] == 0.0


def test_the_evaluate_stage_writes_openings_json(tmp_path, monkeypatch):
    """stages/evaluate.py with --openings-json: metrics/NAME/openings.json from the model and the raw folder's reference."""
    import importlib.util
    from pathlib import Path

    import numpy as np
    import pandas as pd

    from orthobim.io import read_json, write_points

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("evaluate_stage", root / "stages" / "evaluate.py")
    stage = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(__import__("sys").modules, spec.name, stage)  # its dataclass looks itself up there
    spec.loader.exec_module(stage)
    raw = tmp_path / "raw"
    raw.mkdir()
    write_json(raw / "reference.json", REFERENCE.to_dict())
    write_json(tmp_path / "model.json", _result([_opening("door", 2.03, 0.92, 0.0, 2.08)]).to_dict())
    write_points(tmp_path / "points.parquet", pd.DataFrame({"x": np.zeros(3), "y": np.zeros(3), "z": np.zeros(3),
                                                             "class": np.full(3, 2, dtype=np.int8)}))
    monkeypatch.chdir(root)
    stage.main(["--name", "tiny", str(tmp_path / "points.parquet"), str(tmp_path / "c.json"), str(tmp_path / "c.png"),
                "--model", str(tmp_path / "model.json"), "--raw", str(raw), "--openings-json", str(tmp_path / "o.json")])
    out = read_json(tmp_path / "o.json")
    assert out["has_reference"] and out["n_doors"] == 1
    assert out["door"]["f1"] == 1.0 and out["door"]["width"] == pytest.approx(0.02)
    assert out["window"]["recall"] == 0.0 and out["window"]["n_reference"] == 2


def test_a_fitted_wall_running_past_its_reference_walls_end_still_holds_their_doors():
    """The reference cuts a wall at a junction (its pieces 5 cm apart do not merge); the fitted wall runs through:
    both ends of it lie in neither piece's rectangle, yet each door in it is that piece's."""
    reference = BuildingModel.from_dict({
        "storeys": [{"id": 0, "elevation": 0.0}],
        "walls": [_wall("R1", (0, 0), (4, 0)), _wall("R2", (4.05, 0), (10, 0))],
        "openings": [{"wall": "R1", "kind": "door", "centre": [2.0, 0.0], "width": 0.9, "height": 2.1, "sill": 0.0},
                     {"wall": "R2", "kind": "door", "centre": [7.0, 0.0], "width": 0.9, "height": 2.1, "sill": 0.0}],
    }, "reference")
    result = _result([_opening("door", 2.0, 0.9, 0.0, 2.1), _opening("door", 7.02, 0.9, 0.0, 2.1)])
    scores = evaluate_openings(reference, result, settings=SETTINGS)
    assert (scores["door"]["n_matched"], scores["door"]["f1"]) == (2, 1.0)
    assert scores["door"]["centre"] == pytest.approx((0.01 + (0.02 ** 2 + 0.01 ** 2) ** 0.5) / 2)


def test_labelled_door_and_window_instances_become_the_nearest_walls_openings():
    """An S3DIS-style scan's door (an open leaf standing off the wall) and window, each on the wall it lies at."""
    import numpy as np

    from orthobim.evaluate.openings import openings_from_instances

    rng = np.random.default_rng(3)
    model = _result([])  # f1 runs from x = 10 to x = 0 on y = 0.01, f3 along y = 1

    def box(x0, x1, y0, y1, z0, z1, n=2000):
        return np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(z0, z1, n)])

    door = box(7.1, 8.0, -0.05, 0.05, 0.0, 2.1)  # its frame in f1
    leaf = box(7.1, 7.15, -0.9, 0.0, 0.0, 2.05, n=300)  # the leaf standing open on the outer side
    window = box(2.0, 3.5, 0.95, 1.05, 0.9, 2.3)  # in f3
    far = box(4.0, 5.0, 3.0, 3.1, 0.0, 2.0)  # a door standing in no wall
    xyz = np.vstack([door, leaf, window, far])
    kinds = np.array(["door"] * (len(door) + len(leaf)) + ["window"] * len(window) + ["door"] * len(far))
    instances = np.array([1] * (len(door) + len(leaf)) + [2] * len(window) + [3] * len(far))
    found = openings_from_instances(model, xyz, kinds, instances, max_distance=0.5, trim=0.01)
    (d, w) = found.openings
    assert (d.wall, d.kind, d.extra["id"]) == ("f1", "door", "door 1")
    assert d.position == pytest.approx(10 - 7.55, abs=0.02)  # f1 runs from x = 10
    assert d.width == pytest.approx(0.98 * 0.9, abs=0.02) and d.sill == 0.0 and d.head == pytest.approx(2.08, abs=0.02)
    assert (w.wall, w.kind) == ("f3", "window")
    # uniform points trimmed at their 1 % quantiles: 98 % of the span
    assert (w.position, w.width, w.head - w.sill) == pytest.approx((2.75, 0.98 * 1.5, 0.98 * 1.4), abs=0.02)
    # scored against themselves, all match
    scores = evaluate_openings(found, found, settings=SETTINGS)
    assert scores["door"]["f1"] == scores["window"]["f1"] == 1.0
