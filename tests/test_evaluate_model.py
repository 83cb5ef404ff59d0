"""Model evaluation (the paper's section 4.4): wall matching in buffers, errors, footprint IoU.

Every scene is a hand-built model with exactly known answers. The base building is two rooms
side by side: exterior walls (0.30 m) on the centre-lines x = 0, x = 8, y = 0, y = 4 and one
interior wall (0.15 m) on x = 4. The reference splits the two long exterior walls at the
interior junction, as the scanner simulator does.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import settings as stage_settings
from orthobim.errors import ModelError, ParamsError
from orthobim.evaluate.settings import Evaluate
from orthobim.io import dumps_json
from orthobim.evaluate.model import (
    evaluate_model,
    merge_collinear_walls,
    space_ious,
    transform_model,
    wall_pairs,
)

ERRORS = ("displacement", "length", "thickness", "height")
GEO = (690000.0, 5335000.0)


def _wall(wid, start, end, thickness=0.30, height=3.0, storey=0):
    return {
        "id": wid,
        "storey": storey,
        "start": [float(v) for v in start],
        "end": [float(v) for v in end],
        "thickness": thickness,
        "height": height,
        "base": 0.0,
        "spaces": [],
        "exterior": thickness > 0.2,
        "face_heights": [height, height],
    }


def _space(sid, x0, y0, x1, y1, storey=0):
    return {"id": sid, "storey": storey, "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "floor": 0.0, "ceiling": 2.8}


def building(split=True):
    """The two-room building; ``split`` cuts the long exterior walls at x = 4."""
    if split:
        long_walls = [
            _wall("s0a", (0, 0), (4, 0)),
            _wall("s0b", (4, 0), (8, 0)),
            _wall("n0a", (0, 4), (4, 4)),
            _wall("n0b", (4, 4), (8, 4)),
        ]
    else:
        long_walls = [_wall("s0", (0, 0), (8, 0)), _wall("n0", (0, 4), (8, 4))]
    walls = long_walls + [
        _wall("w0", (0, 0), (0, 4)),
        _wall("e0", (8, 0), (8, 4)),
        _wall("i0", (4, 0), (4, 4), thickness=0.15),
    ]
    return {
        "storeys": [{"id": 0, "elevation": 0.0, "height": 3.4}],
        "walls": walls,
        "spaces": [_space(1, 0.15, 0.15, 3.925, 3.85), _space(2, 4.075, 0.15, 7.85, 3.85)],
    }


def map_walls(model, fn):
    out = copy.deepcopy(model)
    out["walls"] = [fn(copy.deepcopy(w)) for w in out["walls"]]
    return out


def _unit(w):
    d = np.subtract(w["end"], w["start"])
    return d / np.hypot(*d)


def shifted(w, distance=0.07):
    """The wall moved sideways (to its left) by ``distance`` metres."""
    u = _unit(w)
    n = np.array([-u[1], u[0]]) * distance
    w["start"] = (np.add(w["start"], n)).tolist()
    w["end"] = (np.add(w["end"], n)).tolist()
    return w


def lengthened(w, extra=0.04):
    """The wall grown by ``extra`` metres, half at each end."""
    u = _unit(w) * extra / 2
    w["start"] = (np.subtract(w["start"], u)).tolist()
    w["end"] = (np.add(w["end"], u)).tolist()
    return w


def thicker(w, extra=0.03):
    w["thickness"] += extra
    return w


def by_buffer(metrics):
    return {row["buffer"]: row for row in metrics["walls"]}


@pytest.fixture
def reference():
    return building(split=True)


@pytest.fixture
def empty_model():
    return {"storeys": [], "walls": [], "spaces": []}


# --- walls: exact answers ---------------------------------------------------------------------


def test_identical_models_match_fully_with_zero_errors(reference):
    metrics = evaluate_model(reference, copy.deepcopy(reference), settings=stage_settings(Evaluate))
    for row in metrics["walls"]:
        assert row["matching"] == 1.0
        assert row["n_reference"] == row["n_result"] == row["n_matched"] == 5
        for key in ERRORS:
            assert row[key] == pytest.approx(0.0, abs=1e-12)
    assert metrics["normalisation"]["reference"] == {"n_walls": 7, "n_merged": 5, "n_zero_length": 0}


def test_walls_shifted_7cm_sideways_match_only_in_10_and_20cm_buffers(reference):
    metrics = by_buffer(evaluate_model(reference, map_walls(reference, shifted), settings=stage_settings(Evaluate)))
    assert metrics[0.05]["matching"] == 0.0
    assert metrics[0.05]["n_matched"] == 0
    assert all(metrics[0.05][key] is None for key in ERRORS)
    for b in (0.10, 0.20):
        assert metrics[b]["matching"] == 1.0
        assert metrics[b]["displacement"] == pytest.approx(0.07, abs=1e-12)
        assert metrics[b]["length"] == pytest.approx(0.0, abs=1e-12)
        assert metrics[b]["thickness"] == pytest.approx(0.0, abs=1e-12)
        assert metrics[b]["height"] == pytest.approx(0.0, abs=1e-12)


def test_walls_4cm_longer_give_a_length_error_of_4cm(reference):
    metrics = evaluate_model(reference, map_walls(reference, lengthened), settings=stage_settings(Evaluate))
    for row in metrics["walls"]:
        assert row["matching"] == 1.0
        assert row["length"] == pytest.approx(0.04, abs=1e-12)
        assert row["displacement"] == pytest.approx(0.02, abs=1e-12)  # 2 cm at each end
        assert row["thickness"] == pytest.approx(0.0, abs=1e-12)


def test_walls_3cm_thicker_give_a_thickness_error_of_3cm(reference):
    metrics = evaluate_model(reference, map_walls(reference, thicker), settings=stage_settings(Evaluate))
    for row in metrics["walls"]:
        assert row["matching"] == 1.0
        assert row["thickness"] == pytest.approx(0.03, abs=1e-12)
        assert row["displacement"] == pytest.approx(0.0, abs=1e-12)


def test_walls_10cm_taller_give_a_height_error_of_10cm(reference):
    def taller(w):
        w["height"] += 0.10
        return w

    metrics = evaluate_model(reference, map_walls(reference, taller), settings=stage_settings(Evaluate))
    assert [row["height"] for row in metrics["walls"]] == pytest.approx([0.10] * 3, abs=1e-12)


@pytest.mark.parametrize("ref_split, res_split", [(True, False), (False, True)])
def test_a_wall_split_at_a_junction_matches_its_unsplit_twin(ref_split, res_split):
    metrics = evaluate_model(building(ref_split), building(res_split), settings=stage_settings(Evaluate))
    for row in metrics["walls"]:
        assert (row["n_reference"], row["n_result"], row["n_matched"]) == (5, 5, 5)
        assert row["matching"] == 1.0
        for key in ERRORS:
            assert row[key] == pytest.approx(0.0, abs=1e-12)


def _merge(pieces, **kw):
    """merge_collinear_walls with the pipeline's tolerances (params.yaml's evaluate group)."""
    s = stage_settings(Evaluate)
    return merge_collinear_walls(pieces, merge_angle_deg=s.merge_angle_deg, merge_offset_fraction=s.merge_offset_fraction,
                                 merge_gap=s.merge_gap, **kw)


def test_a_wall_cut_in_three_pieces_one_reversed_is_one_wall():
    pieces = [
        _wall("a", (0, 0), (3, 0)),
        _wall("c", (8, 0), (5, 0)),  # runs the other way
        _wall("b", (3, 0), (5, 0)),
    ]
    (wall,), n_short = _merge(pieces)
    assert wall["id"] == "a+b+c"
    assert wall["merged_from"] == ["a", "b", "c"]
    assert np.allclose(wall["start"], [0, 0], atol=1e-12) and np.allclose(wall["end"], [8, 0], atol=1e-12)
    assert n_short == 0


def test_merged_attributes_are_length_weighted():
    pieces = [_wall("a", (0, 0), (6, 0), thickness=0.30, height=3.0), _wall("b", (6, 0), (8, 0), thickness=0.26, height=2.6)]
    (wall,), _ = _merge(pieces)
    assert wall["thickness"] == pytest.approx((6 * 0.30 + 2 * 0.26) / 8)
    assert wall["height"] == pytest.approx((6 * 3.0 + 2 * 2.6) / 8)


@pytest.mark.parametrize(
    "other, why",
    [
        (_wall("b", (4.05, 0), (8, 0)), "a 5 cm gap (a door jamb, not a junction) is above merge_gap"),
        (_wall("b", (4, 0.10), (8, 0.10)), "a centre-line 10 cm off is a different wall"),
        (_wall("b", (4, 0), (8, 0.2)), "2.9 degrees is not parallel"),
        (_wall("b", (4, 0), (4, 4)), "perpendicular walls meet, they do not continue"),
        (_wall("b", (4, 0), (8, 0), storey=1), "another storey"),
    ],
)
def test_walls_that_are_not_one_straight_wall_stay_apart(other, why):
    merged, _ = _merge([_wall("a", (0, 0), (4, 0)), other])
    assert len(merged) == 2, why


def test_collinear_walls_of_other_thickness_merge_only_when_thickness_is_compared():
    pieces = [_wall("a", (0, 0), (4, 0), thickness=0.30), _wall("b", (4, 0), (8, 0), thickness=0.15)]
    assert len(_merge(pieces)[0]) == 1
    assert len(_merge(pieces, merge_thickness=0.05)[0]) == 2


def test_thickness_noise_does_not_split_the_result_differently_from_the_reference():
    # two collinear interior walls 4.5 cm apart in thickness, fitted 1 cm off each: a 5 cm
    # thickness threshold merges the reference's pair but not the result's
    ref = {"walls": [_wall("a", (0, 0), (4, 0), thickness=0.120), _wall("b", (4, 0), (8, 0), thickness=0.165)]}
    res = {"walls": [_wall("a", (0, 0), (4, 0), thickness=0.130), _wall("b", (4, 0), (8, 0), thickness=0.185)]}
    default = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.05]))["walls"][0]
    assert (default["matching"], default["length"]) == (1.0, pytest.approx(0.0, abs=1e-12))
    assert default["thickness"] == pytest.approx(0.015)  # length-weighted means: 0.1575 vs 0.1425
    gated = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.05]), merge_thickness=0.05)["walls"][0]
    assert gated["length"] == pytest.approx(4.0)  # the merged reference matched by one piece


def test_an_extra_spurious_wall_leaves_matching_unchanged_and_counts_in_n_result(reference):
    result = copy.deepcopy(reference)
    result["walls"].append(_wall("spurious", (1, 2), (3, 2), thickness=0.10))
    for row in evaluate_model(reference, result, settings=stage_settings(Evaluate))["walls"]:
        assert row["matching"] == 1.0
        assert row["n_result"] == 6
        assert row["n_matched"] == 5


def test_an_empty_result_matches_nothing(reference, empty_model):
    metrics = evaluate_model(reference, empty_model, settings=stage_settings(Evaluate))
    for row in metrics["walls"]:
        assert row["matching"] == 0.0
        assert (row["n_reference"], row["n_result"], row["n_matched"]) == (5, 0, 0)
        assert all(row[key] is None for key in ERRORS)
    assert metrics["spaces"]["n_spaces"] == 0
    assert metrics["spaces"]["mean_iou"] == 0.0
    assert metrics["spaces"]["footprint_iou"] == 0.0
    assert metrics["storeys"]["only_in_reference"] == [0]
    json.loads(dumps_json(metrics))  # null, never NaN


def test_an_empty_reference_gives_undefined_matching(empty_model, reference):
    metrics = evaluate_model(empty_model, reference, settings=stage_settings(Evaluate))
    assert [row["matching"] for row in metrics["walls"]] == [None] * 3
    assert metrics["walls"][0]["n_result"] == 5
    assert metrics["spaces"]["mean_iou"] is None


def test_zero_length_walls_are_ignored_and_counted(reference):
    result = copy.deepcopy(reference)
    result["walls"].append(_wall("dot", (2, 2), (2, 2)))
    metrics = evaluate_model(reference, result, settings=stage_settings(Evaluate))
    assert metrics["normalisation"]["result"]["n_zero_length"] == 1
    assert metrics["walls"][0]["n_result"] == 5
    assert metrics["walls"][0]["matching"] == 1.0


def test_walls_on_a_storey_the_reference_lacks_never_match(reference):
    result = map_walls(reference, lambda w: {**w, "storey": 1})
    result["storeys"] = [{"id": 1, "elevation": 0.0, "height": 3.4}]
    result["spaces"] = [{**sp, "storey": 1} for sp in result["spaces"]]
    metrics = evaluate_model(reference, result, settings=stage_settings(Evaluate))
    row = metrics["walls"][0]
    assert (row["matching"], row["n_reference"], row["n_result"]) == (0.0, 5, 5)
    assert metrics["storeys"] == {"only_in_reference": [0], "only_in_result": [1]}
    assert [s["storey"] for s in row["storeys"]] == [0, 1]
    assert row["storeys"][1]["matching"] is None  # no reference walls there


def test_per_storey_breakdown_adds_up(reference):
    upper = map_walls(reference, lambda w: {**w, "storey": 1, "id": w["id"] + "'"})
    two = copy.deepcopy(reference)
    two["walls"] += upper["walls"]
    result = copy.deepcopy(two)
    result["walls"] = [w for w in result["walls"] if not (w["storey"] == 1 and w["id"].startswith("i0"))]
    row = evaluate_model(two, result, settings=stage_settings(Evaluate, buffers=[0.05]))["walls"][0]
    assert row["n_matched"] == 9 and row["n_reference"] == 10
    assert row["matching"] == pytest.approx(0.9)
    assert [(s["storey"], s["matching"]) for s in row["storeys"]] == [(0, 1.0), (1, pytest.approx(0.8))]


def test_an_end_point_outside_the_buffer_is_no_match():
    ref = {"walls": [_wall("a", (0, 0), (4, 0))]}
    res = {"walls": [_wall("a", (0, 0), (4.06, 0))]}  # 6 cm past the reference's end
    metrics = by_buffer(evaluate_model(ref, res, settings=stage_settings(Evaluate)))
    assert metrics[0.05]["matching"] == 0.0
    assert metrics[0.10]["matching"] == 1.0
    assert metrics[0.10]["length"] == pytest.approx(0.06, abs=1e-12)
    assert metrics[0.10]["displacement"] == pytest.approx(0.03, abs=1e-12)


def test_a_short_wall_across_a_short_reference_wall_is_no_match():
    ref = {"walls": [_wall("stub", (0, 0), (0.3, 0), thickness=0.1)]}
    res = {"walls": [_wall("cross", (0.15, -0.15), (0.15, 0.15), thickness=0.1)]}  # inside the 20 cm box
    assert evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.20]))["walls"][0]["matching"] == 0.0


def test_a_result_wall_drawn_the_other_way_has_zero_displacement(reference):
    result = map_walls(reference, lambda w: {**w, "start": w["end"], "end": w["start"]})
    rows = wall_pairs(reference, result, 0.05)
    assert all(r["matched"] for r in rows)
    for r in rows:
        assert r["displacement"] == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(r["result_start"], r["reference_start"], atol=1e-12)


def test_wall_pairs_lists_unmatched_walls_of_both_models(reference):
    result = map_walls(reference, shifted)
    result["walls"].append(_wall("spurious", (1, 2), (3, 2), thickness=0.10))
    rows = wall_pairs(reference, result, 0.10)
    assert sum(r["matched"] for r in rows) == 5
    unmatched = [r for r in rows if not r["matched"]]
    assert [(r["reference"], r["result"]) for r in unmatched] == [(None, "spurious")]
    s0 = next(r for r in rows if r["reference"] == "s0a+s0b")
    assert s0["d_length"] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(s0["result_start"], [0.0, 0.07]) and np.allclose(s0["result_end"], [8.0, 0.07])


def test_hungarian_keeps_a_match_that_greedy_gives_away():
    # X is closest to A but also fits B; Y fits only A. Greedy pairs A-X and leaves B alone,
    # the assignment pairs A-Y and B-X.
    ref = {"walls": [_wall("A", (0, 0), (4, 0), 0.1), _wall("B", (0, 0.3), (4, 0.3), 0.1)]}
    res = {"walls": [_wall("X", (0, 0.12), (4, 0.12), 0.1), _wall("Y", (0, -0.15), (4, -0.15), 0.1)]}
    hungarian = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.20]))["walls"][0]
    greedy = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.20]), assignment="greedy")["walls"][0]
    assert hungarian["n_matched"] == 2
    assert hungarian["displacement"] == pytest.approx((0.15 + 0.18) / 2)
    assert greedy["n_matched"] == 1
    assert greedy["displacement"] == pytest.approx(0.12)


def test_each_result_wall_matches_at_most_one_reference_wall():
    ref = {"walls": [_wall("A", (0, 0), (4, 0), 0.1), _wall("B", (0, 0.3), (4, 0.3), 0.1)]}
    res = {"walls": [_wall("X", (0, 0.15), (4, 0.15), 0.1)]}  # inside both 20 cm buffers
    row = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.20]))["walls"][0]
    assert row["n_matched"] == 1 and row["matching"] == 0.5


def test_a_fragment_matches_unless_it_must_cover_the_reference():
    ref = {"walls": [_wall("long", (0, 0), (8, 0))]}
    res = {"walls": [_wall("piece", (0, 0.02), (3, 0.02))]}
    loose = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.05]))["walls"][0]
    assert loose["matching"] == 1.0
    assert loose["length"] == pytest.approx(5.0)
    assert loose["displacement"] == pytest.approx((0.02 + np.hypot(5.0, 0.02)) / 2)
    strict = evaluate_model(ref, res, settings=stage_settings(Evaluate, buffers=[0.05], min_coverage=0.5))["walls"][0]
    assert strict["matching"] == 0.0


def _naive_feasible(r, w, buffer, angle_deg):
    """The matching rule written out for one pair, as a check on the vectorised one."""
    s, e = np.asarray(r["start"]), np.asarray(r["end"])
    length = np.hypot(*(e - s))
    u = (e - s) / length
    n = np.array([-u[1], u[0]])
    for p in (np.asarray(w["start"]), np.asarray(w["end"])):
        if not (-buffer <= (p - s) @ u <= length + buffer and abs((p - s) @ n) <= buffer):
            return False
    v = np.subtract(w["end"], w["start"])
    v = v / np.hypot(*v)
    return np.degrees(np.arccos(min(abs(u @ v), 1.0))) <= angle_deg


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_assignment_matches_as_many_walls_as_the_rule_allows(seed):
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching

    rng = np.random.default_rng(seed)
    base = rng.uniform(0, np.pi)

    def segment(wid, centre, angle, length):
        d = np.array([np.cos(angle), np.sin(angle)]) * length / 2
        return _wall(wid, centre - d, centre + d, thickness=0.1)

    # near-parallel reference walls crowded within a few buffers of each other, and result
    # walls jittered around them, so that candidates overlap and the assignment matters
    refs = [segment(f"r{k}", rng.uniform(0, 0.6, 2), base + rng.normal(0, 0.02), rng.uniform(1, 2)) for k in range(4)]
    results = []
    for k, r in enumerate(refs):
        for m in range(rng.integers(0, 3)):
            jitter = rng.normal(0, 0.08, (2, 2))
            results.append(_wall(f"x{k}{m}", np.add(r["start"], jitter[0]), np.add(r["end"], jitter[1]), thickness=0.1))
    # exactly parallel walls do not occur, so merge_angle_deg=0 keeps every wall as it is
    kwargs = dict(merge_angle_deg=0.0)
    ref_model, res_model = {"walls": refs}, {"walls": results}
    hungarian = evaluate_model(ref_model, res_model, settings=stage_settings(Evaluate, buffers=[0.20], **kwargs))["walls"][0]
    greedy = evaluate_model(ref_model, res_model, settings=stage_settings(Evaluate, buffers=[0.20], **kwargs), assignment="greedy")["walls"][0]
    feasible = np.array([[_naive_feasible(r, w, 0.20, 5.0) for w in results] for r in refs]).reshape(len(refs), len(results))
    best = int((maximum_bipartite_matching(csr_matrix(feasible.astype(int)), perm_type="column") >= 0).sum()) if results else 0
    assert hungarian["n_matched"] == best
    assert greedy["n_matched"] <= best
    assert hungarian["n_reference"] == 4 and hungarian["n_result"] == len(results)


def test_geometry_of_georeferenced_rotated_models_gives_the_same_metrics(reference):
    result = map_walls(map_walls(reference, shifted), thicker)
    expected = evaluate_model(reference, result, settings=stage_settings(Evaluate))
    moved = evaluate_model(transform_model(reference, 30.0, GEO), transform_model(result, 30.0, GEO), settings=stage_settings(Evaluate))
    for a, b in zip(expected["walls"], moved["walls"]):
        assert a["n_matched"] == b["n_matched"]
        for key in ERRORS:
            assert (a[key] is None and b[key] is None) or a[key] == pytest.approx(b[key], abs=1e-9)
    assert moved["spaces"]["mean_iou"] == pytest.approx(expected["spaces"]["mean_iou"], abs=1e-9)


# --- spaces -----------------------------------------------------------------------------------


def test_identical_spaces_have_iou_one(reference):
    spaces = evaluate_model(reference, copy.deepcopy(reference), settings=stage_settings(Evaluate))["spaces"]
    assert spaces["n_spaces"] == spaces["n_spaces_reference"] == 2
    assert spaces["mean_iou"] == pytest.approx(1.0)
    assert spaces["footprint_iou"] == pytest.approx(1.0)
    assert [(r["reference"], r["result"]) for r in space_ious(reference, reference)] == [(1, 1), (2, 2)]


def test_a_half_overlapping_square_has_iou_one_third():
    ref = {"spaces": [_space(1, 0, 0, 2, 2)]}
    res = {"spaces": [_space(7, 1, 0, 3, 2)]}
    (row,) = space_ious(ref, res)
    assert (row["result"], row["iou"]) == (7, pytest.approx(1 / 3))
    spaces = evaluate_model(ref, res, settings=stage_settings(Evaluate))["spaces"]
    assert spaces["mean_iou"] == pytest.approx(1 / 3)
    assert spaces["footprint_iou"] == pytest.approx(1 / 3)


def test_one_result_space_over_two_rooms_halves_their_iou():
    ref = {"spaces": [_space(1, 0, 0, 2, 2), _space(2, 2, 0, 4, 2)]}
    res = {"spaces": [_space(9, 0, 0, 4, 2)]}
    rows = space_ious(ref, res)
    assert [(r["result"], r["iou"]) for r in rows] == [(9, pytest.approx(0.5)), (9, pytest.approx(0.5))]
    assert evaluate_model(ref, res, settings=stage_settings(Evaluate))["spaces"]["footprint_iou"] == pytest.approx(1.0)


def test_spaces_on_another_storey_do_not_overlap():
    ref = {"spaces": [_space(1, 0, 0, 2, 2, storey=0)]}
    res = {"spaces": [_space(1, 0, 0, 2, 2, storey=1)]}
    assert space_ious(ref, res)[0]["iou"] == 0.0


def test_georeferenced_spaces_keep_their_exact_iou():
    ref = transform_model({"spaces": [_space(1, 0, 0, 2, 2)]}, 17.0, GEO)
    res = transform_model({"spaces": [_space(1, 1, 0, 3, 2)]}, 17.0, GEO)
    assert space_ious(ref, res)[0]["iou"] == pytest.approx(1 / 3, abs=1e-9)


def test_a_degenerate_space_is_left_out_and_counted():
    ref = {"spaces": [_space(1, 0, 0, 2, 2), {"id": 2, "storey": 0, "polygon": [[0, 0], [1, 0], [2, 0]], "floor": 0.0, "ceiling": 2.8}]}
    spaces = evaluate_model(ref, ref, settings=stage_settings(Evaluate))["spaces"]
    assert spaces["n_degenerate_reference"] == 1
    assert spaces["mean_iou"] == pytest.approx(1.0)


# --- transform ----------------------------------------------------------------------------------


def test_transform_rotates_counter_clockwise_then_offsets():
    model = {
        "storeys": [{"id": 0, "elevation": 0.0, "height": 3.4}],
        "walls": [_wall("a", (1, 0), (2, 0))],
        "spaces": [_space(1, 0, 0, 1, 1)],
    }
    out = transform_model(model, 90.0, (10.0, 20.0, 5.0))
    assert np.allclose(out["walls"][0]["start"], [10.0, 21.0], atol=1e-12)
    assert np.allclose(out["walls"][0]["end"], [10.0, 22.0], atol=1e-12)
    assert np.allclose(out["spaces"][0]["polygon"][1], [10.0, 21.0], atol=1e-12)
    assert out["walls"][0]["base"] == 5.0 and out["walls"][0]["height"] == 3.0
    assert out["storeys"][0]["elevation"] == 5.0 and out["spaces"][0]["ceiling"] == 7.8
    assert model["walls"][0]["start"] == [1.0, 0.0]  # the input is untouched


def test_transform_keeps_centimetres_at_georeferenced_offsets():
    model = {"walls": [_wall("a", (0, 0), (0.01, 0))], "spaces": []}
    w = transform_model(model, 0.0, GEO)["walls"][0]
    assert w["end"][0] - w["start"][0] == pytest.approx(0.01, abs=1e-9)


# --- invariance -------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(-360.0, 360.0),
    dx=st.floats(-2e6, 2e6),
    dy=st.floats(-6e6, 6e6),
    case=st.sampled_from(["shifted", "lengthened", "thicker", "unsplit"]),
)
def test_rigid_transforms_leave_the_metrics_unchanged(angle, dx, dy, case):
    reference = building(split=True)
    result = {
        "shifted": lambda: map_walls(reference, shifted),
        "lengthened": lambda: map_walls(reference, lengthened),
        "thicker": lambda: map_walls(reference, thicker),
        "unsplit": lambda: building(split=False),
    }[case]()
    result["spaces"][0]["polygon"][2] = [3.5, 3.5]  # a footprint that is not the reference's
    expected = evaluate_model(reference, result, settings=stage_settings(Evaluate))
    got = evaluate_model(transform_model(reference, angle, (dx, dy)), transform_model(result, angle, (dx, dy)), settings=stage_settings(Evaluate))
    for a, b in zip(expected["walls"], got["walls"]):
        assert (a["n_reference"], a["n_result"], a["n_matched"]) == (b["n_reference"], b["n_result"], b["n_matched"])
        for key in ERRORS:
            assert (a[key] is None and b[key] is None) or a[key] == pytest.approx(b[key], abs=1e-7)
    for key in ("mean_iou", "footprint_iou"):
        assert got["spaces"][key] == pytest.approx(expected["spaces"][key], abs=1e-7)


# --- errors that tell the fix -------------------------------------------------------------------


def test_a_wall_without_thickness_is_refused_by_name(reference):
    broken = copy.deepcopy(reference)
    del broken["walls"][2]["thickness"]
    with pytest.raises(ModelError, match="result: wall 'n0a' has no 'thickness'"):
        evaluate_model(reference, broken, settings=stage_settings(Evaluate))


def test_a_malformed_end_point_is_refused(reference):
    broken = copy.deepcopy(reference)
    broken["walls"][0]["end"] = [1.0, 2.0, 3.0]
    with pytest.raises(ModelError, match=r"must be \[x, y\]"):
        evaluate_model(broken, reference, settings=stage_settings(Evaluate))


@pytest.mark.parametrize("buffers", [[], [0.05, -0.1], [float("nan")]])
def test_bad_buffers_are_refused(reference, buffers):
    with pytest.raises(ParamsError, match="evaluate.buffers"):
        evaluate_model(reference, reference, settings=stage_settings(Evaluate, buffers=buffers))


def test_metrics_are_json_with_the_tolerances_used(reference):
    metrics = evaluate_model(reference, map_walls(reference, shifted), settings=stage_settings(Evaluate))
    parsed = json.loads(dumps_json(metrics))
    assert parsed["tolerances"]["assignment"] == "hungarian"
    assert parsed["walls"][0]["displacement"] is None


# --- exterior walls' interior faces, rooms found ----------------------------------------------


def _thinned(w, by=0.12, keep_face=True):
    """An exterior wall thinner by ``by``; with ``keep_face`` its centre-line moves toward the rooms so
    the interior face stays where it was (what a fit does that sees the wall from inside only)."""
    if not w["exterior"]:
        return w
    w["thickness"] -= by
    if keep_face:
        mid = (np.add(w["start"], w["end"])) / 2
        toward = np.array([4.0, 2.0]) - mid
        u = _unit(w)
        n = np.array([-u[1], u[0]])
        n = n if n @ toward > 0 else -n
        w["start"] = (np.add(w["start"], n * by / 2)).tolist()
        w["end"] = (np.add(w["end"], n * by / 2)).tolist()
    return w


def test_exterior_faces_score_the_interior_face_not_the_centre_line(reference):
    same_face = evaluate_model(reference, map_walls(reference, _thinned), settings=stage_settings(Evaluate))
    faces = same_face["exterior_faces"]
    # four exterior walls after merging, every one's room side known
    assert faces["n_reference"] == 4 and faces["n_matched"] == 4
    assert faces["mean_error"] == pytest.approx(0.0, abs=1e-9)
    assert faces["within"] == 1.0
    # the centre-lines are 6 cm off: not matched at 5 cm
    assert by_buffer(same_face)[0.05]["n_matched"] == 1

    moved = evaluate_model(reference, map_walls(reference, lambda w: _thinned(w, keep_face=False)),
                           settings=stage_settings(Evaluate))["exterior_faces"]
    assert moved["mean_error"] == pytest.approx(0.06, abs=1e-9)
    assert moved["within"] == 0.0


def test_rooms_found_counts_rooms_covered_by_one_space(reference):
    result = copy.deepcopy(reference)
    assert evaluate_model(reference, result, settings=stage_settings(Evaluate))["spaces"]["rooms_found"] == 1.0
    # one space over both rooms: each room's best IoU is about a half, under the 0.5 bar for the smaller share
    merged = copy.deepcopy(reference)
    merged["spaces"] = [_space(1, 0.15, 0.15, 7.85, 3.85)]
    found = evaluate_model(reference, merged, settings=stage_settings(Evaluate))["spaces"]["rooms_found"]
    assert found == 0.0
    lower = evaluate_model(reference, merged, settings=stage_settings(Evaluate, room_iou=0.45))["spaces"]["rooms_found"]
    assert lower == 1.0


def test_matching_is_also_given_for_interior_and_exterior_walls_apart(reference):
    # exterior walls 7 cm off, the interior wall right
    moved = map_walls(reference, lambda w: shifted(w) if w["exterior"] else w)
    row = by_buffer(evaluate_model(reference, moved, settings=stage_settings(Evaluate)))[0.05]
    assert row["interior"]["n_reference"] == 1 and row["interior"]["matching"] == 1.0
    assert row["exterior"]["n_reference"] == 4 and row["exterior"]["matching"] == 0.0
    assert row["matching"] == pytest.approx(1 / 5)
