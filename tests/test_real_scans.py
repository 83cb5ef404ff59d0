"""What the pipeline gets right today on the real scans beside the checkout (../shared/data/real).

Each scan runs once per module through the library's stage functions, in-process and with the
project's params.yaml and trained classifier (no dvc), up to the footprints (or, for the NavVis
room, whose floor and ceiling are cropped away, up to the classification). The values pinned
here were read off the plan pictures and the numbers of benchmarks/bench_real.py; each range is
what a person looking at the plan would still accept, so a change that breaks a scan fails here.

Skipped where the folder of real scans or the trained classifier (``data/classifier/tree.joblib``,
or its entry in the project's DVC cache) is absent.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml

from conftest import REAL_DATA, settings
from orthobim.classify import ClassifyPoints, classify_points, load_classifier
from orthobim.evaluate.classification import classification_metrics, structure_clutter_metrics
from orthobim.features import ComputeFeatures, compute_features
from orthobim.fitting import FitModel, fit_model
from orthobim.floorplan import PlaceFloorplan, place_floorplan
from orthobim.footprints import ExtractFootprints, extract_footprints
from orthobim.frame import manhattan_frame
from orthobim.labelling import SOURCES, LabelPoints, label_points
from orthobim.levels import SeparateLevels, separate_levels
from orthobim.model import assemble_model
from orthobim.openings import DetectOpenings, detect_openings
from orthobim.preprocess import RemoveNoise, Subsample, remove_noise, subsample
from orthobim.readers import read_scan
from orthobim.schema import PointClass
from orthobim.spaces import ParseSpaces, parse_spaces

pytestmark = [pytest.mark.real, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
MODEL = "data/classifier/tree.joblib"


def _classifier() -> Path | None:
    """The project's trained tree: in the working tree, else in the DVC cache under dvc.lock's md5."""
    if (ROOT / MODEL).is_file():
        return ROOT / MODEL
    lock = yaml.safe_load((ROOT / "dvc.lock").read_text()) if (ROOT / "dvc.lock").is_file() else {}
    outs = (lock.get("stages", {}).get("train_classifier") or {}).get("outs", [])
    md5 = next((o.get("md5") for o in outs if o.get("path") == MODEL), None)
    if not md5:
        return None
    try:
        dvc = Path(sys.executable).with_name("dvc")  # the environment's, as make puts it on PATH
        cache = subprocess.run([str(dvc) if dvc.is_file() else "dvc", "cache", "dir"], cwd=ROOT, capture_output=True, text=True, timeout=60).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    path = Path(cache) / "files" / "md5" / md5[:2] / md5[2:]
    return path if cache and path.is_file() else None


@pytest.fixture(scope="module")
def model():
    path = _classifier()
    if path is None:
        pytest.skip(f"no trained classifier: run `dvc repro train_classifier` (or `dvc pull`) to make {MODEL}")
    return load_classifier(path)


def _scan(name: str) -> Path:
    path = REAL_DATA / name
    if not path.is_file():
        pytest.skip(f"real scan not found: {path}")
    return path


def _classified(path: Path, labels: str, model) -> tuple:
    """Read, subsample (first: the rest runs on a twentieth of the points), denoise, storeys, features, classes."""
    points = subsample(read_scan(path, labels=labels), settings=settings(Subsample))
    points, _ = remove_noise(points, settings=settings(RemoveNoise))
    points, storeys = separate_levels(points, settings=settings(SeparateLevels))
    points = compute_features(points, settings=settings(ComputeFeatures), storeys=storeys["storeys"])
    return classify_points(points, model, settings=settings(ClassifyPoints))[0], storeys


def _run(path: Path, labels: str, model, fit: bool = False) -> dict:
    """The pipeline up to the footprints (and with ``fit``, the fitted walls) of one scan."""
    points, storeys = _classified(path, labels, model)
    points, graph = parse_spaces(points, settings=settings(ParseSpaces))
    xyz = points[["x", "y", "z"]].to_numpy()
    cls, space, storey = points["class"].to_numpy(), points["space"].to_numpy(), points["storey"].to_numpy()
    frame = manhattan_frame(xyz, points.loc[cls == PointClass.WALL, ["nx", "ny"]].to_numpy())
    local = frame.to_local(xyz)
    footprints = extract_footprints(local[:, :2], xyz[:, 2], cls, space, storey, settings=settings(ExtractFootprints),
                                    nz=points["nz"].to_numpy())
    run = {"points": points, "local": local, "frame": frame, "graph": graph, "footprints": footprints}
    if fit:
        place = settings(PlaceFloorplan)
        plans, _ = place_floorplan(local[:, :2], cls, space, footprints, [(int(a), int(b)) for a, b in graph.edges],
                                   np.random.default_rng(place.seed), settings=place)
        walls, spaces, slabs, report = fit_model(plans, local, cls, space, storey, storeys["storeys"], frame.origin[2],
                                                 settings=settings(FitModel))
        run["walls"] = walls
        run["model"] = assemble_model(path.stem, frame, storeys["storeys"], walls, spaces, slabs, report)
    return run


def scanned_fraction(polygon, local_xy: np.ndarray, cell: float) -> float:
    """The fraction of ``polygon``'s area on grid cells of ``cell`` metres holding a point of ``local_xy``.

    >>> round(scanned_fraction(shapely.box(0, 0, 2, 1), np.array([[0.1, 0.1], [1.2, 0.7]]), 1.0), 3)
    1.0
    >>> round(scanned_fraction(shapely.box(0, 0, 4, 1), np.array([[0.1, 0.1]]), 1.0), 3)
    0.25
    """
    x0, y0, x1, y1 = polygon.bounds
    near = (local_xy[:, 0] >= x0 - cell) & (local_xy[:, 0] <= x1 + cell) & (local_xy[:, 1] >= y0 - cell) & (local_xy[:, 1] <= y1 + cell)
    idx = np.unique(np.floor(local_xy[near] / cell).astype(np.int64), axis=0)
    cells = shapely.box(idx[:, 0] * cell, idx[:, 1] * cell, (idx[:, 0] + 1) * cell, (idx[:, 1] + 1) * cell)
    # the cells are disjoint: the sum of their overlaps is the overlap of their union
    return float(shapely.area(shapely.intersection(cells, polygon)).sum() / polygon.area)


def _footprints_on_the_scan(run: dict) -> list[float]:
    cell = settings(ExtractFootprints).grid_size
    return [scanned_fraction(fp.polygon, run["local"][:, :2], cell) for fp in run["footprints"].values()]


# --- the S3DIS room: labelled, one room ------------------------------------------------------------


@pytest.fixture(scope="module")
def s3dis(model):
    return _run(_scan("s3dis_room_labelled.ply"), "s3dis", model, fit=True)


def test_s3dis_room_classification(s3dis):
    points = s3dis["points"]
    m = classification_metrics(points["gt_class"].to_numpy(), points["class"].to_numpy())
    assert m["overall_accuracy"] >= 0.87  # 0.887 today
    f1 = {k: v["f1"] for k, v in m["per_class"].items()}
    assert f1["ceiling"] >= 0.96 and f1["floor"] >= 0.91 and f1["wall"] >= 0.83 and f1["clutter"] >= 0.84


@pytest.fixture(scope="module")
def s3dis_openings(s3dis):
    """The S3DIS room's model with its doors and windows (detect_openings)."""
    points = s3dis["points"]
    model, _ = detect_openings(s3dis["model"], points[["x", "y", "z"]].to_numpy(), points["class"].to_numpy(),
                               points["storey"].to_numpy(), settings=settings(DetectOpenings))
    return model


def test_s3dis_room_labelled_from_its_model(s3dis, s3dis_openings):
    """The classifier called strips of wall between the furniture clutter, and both doors' open
    leaves (each standing at about 85 degrees into the room from its jamb), and the sides of the
    bookcases wall: 0.887 overall. On the fitted walls' faces and on the two leaves the model
    finds, they are wall (a door is wall among the four classes); what stands free of the walls
    and short of their top, inside the room, is clutter; so are the reveals of the openings it
    finds: 0.937 today (clutter F1 0.925), where 0.90 is the target."""
    points = s3dis["points"]
    cls, source, report = label_points(s3dis_openings, points[["x", "y", "z"]].to_numpy(),
                                       points[["nx", "ny", "nz"]].to_numpy(), points["class"].to_numpy(),
                                       points["storey"].to_numpy(), settings=settings(LabelPoints),
                                       frame=points["frame"].to_numpy())
    gt = points["gt_class"].to_numpy()
    before = classification_metrics(gt, points["class"].to_numpy())["overall_accuracy"]
    after = classification_metrics(gt, cls)
    assert after["overall_accuracy"] >= 0.92 and after["overall_accuracy"] >= before + 0.03
    here = report["storeys"]["0"]
    assert here["leaves"] == 2  # both doors stand open
    f1 = {k: v["f1"] for k, v in after["per_class"].items()}
    assert f1["wall"] >= 0.91 and f1["clutter"] >= 0.90
    # what the model relabelled is nearly all right in the labels
    names = np.asarray(SOURCES)[source]
    made_wall, made_clutter = np.isin(names, ["wall_face", "door_leaf", "in_opening"]), names == "free_standing"
    assert (gt[made_wall] == PointClass.WALL).mean() >= 0.9  # 0.962
    assert 200 <= made_clutter.sum() <= 500 and (gt[made_clutter] == PointClass.CLUTTER).mean() >= 0.8
    # the room's walls bow, and what stands out of them up to the ceiling (window trims, a
    # pilaster) is the building's: few points stand out of a face short of it
    assert (names == "in_front").sum() <= 60  # 28


def test_s3dis_room_is_one_space_with_four_walls(s3dis):
    assert len(s3dis["footprints"]) == 1
    assert len(s3dis["walls"]) == 4
    (fp,) = s3dis["footprints"].values()
    x0, y0, x1, y1 = fp.polygon.bounds
    assert sorted([x1 - x0, y1 - y0]) == pytest.approx([6.0, 6.3], abs=0.35)  # the room is about 6.1 x 6.4 m
    assert min(_footprints_on_the_scan(s3dis)) >= 0.95  # 0.977


def test_s3dis_room_door_is_found_where_its_labels_are(s3dis_openings):
    """Its labelled door and window instances made the reference on the fitted walls (as bench_real scores them).

    Today both doors (one stands open, its leaf's hinged edge a line of points in the doorway:
    it was read as a low window joined to the shadow beside it) and both windows (their glass
    was scanned as a surface 13 cm behind the wall's face and outnumbers it: the wall was fitted
    to the glass, with no gap, until the face had to reach the floor), and one false window
    (a hole high in a wall where S3DIS's clutter was taken out); a change that loses a door or
    a window, calls it something else or adds false openings fails here.
    """
    from plyfile import PlyData

    from orthobim.evaluate.openings import evaluate_openings, openings_from_instances
    from orthobim.evaluate.settings import Evaluate
    from orthobim.readers.labels import S3DIS_CLASSES

    model = s3dis_openings
    vertex = PlyData.read(str(_scan("s3dis_room_labelled.ply")))["vertex"].data
    kinds = np.asarray(S3DIS_CLASSES)[vertex["class"]]  # "door" and "window" are the openings
    reference = openings_from_instances(model, np.column_stack([vertex["x"], vertex["y"], vertex["z"]]), kinds,
                                        np.asarray(vertex["instance"]), max_distance=0.5, trim=0.01)
    assert [o.kind for o in reference.openings] == ["door", "door", "window", "window"]
    scores = evaluate_openings(reference, model, settings=settings(Evaluate))
    door = scores["door"]
    assert (door["n_matched"], door["n_result"]) == (2, 2)  # the doors at y 0.7-1.6 and 4.7-5.7 m, no false door
    assert door["width"] <= 0.08 and door["head"] <= 0.10  # 7.2 and 6.5 cm today (the labels hold the casing)
    window = scores["window"]
    assert window["n_matched"] == 2 and window["n_result"] - window["n_matched"] <= 1
    # 3.7 cm today; the sill 9.7 and the head 19.5 cm off (the recess runs up to the ceiling)
    assert window["width"] <= 0.05 and window["sill"] <= 0.12
    # the windows' wall stands at its face, the piers and the wall under the sills at x = 0.33
    west = min((w for w in model.walls if abs(w.start[0] - w.end[0]) < 0.05), key=lambda w: w.start[0])
    assert (west.start[0] + west.end[0]) / 2 + west.thickness / 2 == pytest.approx(0.33, abs=0.02)


# --- the NavVis room: instance labels, no floor or ceiling --------------------------------------------


@pytest.fixture(scope="module")
def navvis(model):
    points, _ = _classified(_scan("navvis_office_room.pcd"), "navvis", model)
    return points


def test_navvis_room_structure_against_clutter(navvis):
    """Today: accuracy 0.767, clutter precision 0.797, recall 0.763 (F1 0.780), on 13,078 of the
    13,217 subsampled points. Without floor and ceiling the room falls apart into components (its
    furniture, each wall): noise removal keeps those of a tenth of the largest or more. Measured
    against the walls' tops, where no ceiling was seen, furniture no longer reaches its column's
    ceiling as a wall does (recall was 0.43 before). No ceiling is seen anywhere around these
    points, so the tree of every training building classifies them, three of which were scanned
    without or with cropped ceilings: recall 0.666 to 0.763 and F1 0.752 to 0.780 with the tree of
    the three ceiling-scanned buildings it replaced, bought with precision 0.864 to 0.797 (the
    pin below went from 0.84 to 0.78 with it; recall's from 0.63 to 0.75, F1's from 0.72 to 0.77).
    Pinned so that a change shows."""
    assert set(np.unique(navvis["gt_class"])) == {int(PointClass.CLUTTER), int(PointClass.STRUCTURE)}
    assert 12_500 <= len(navvis) <= 13_217
    m = structure_clutter_metrics(navvis["gt_class"].to_numpy(), navvis["class"].to_numpy())
    clutter = m["per_class"]["clutter"]
    assert m["n_scored"] == len(navvis) and m["accuracy"] >= 0.76
    assert clutter["precision"] >= 0.78 and clutter["recall"] >= 0.75 and clutter["f1"] >= 0.77


@pytest.fixture(scope="module")
def navvis_fitted(model):
    return _run(_scan("navvis_office_room.pcd"), "navvis", model, fit=True)


def test_navvis_room_labelled_from_its_model(navvis_fitted):
    """With no ceiling seen around it, the tree calls much of the furniture wall; against the four
    fitted walls, what stands free of them and short of their top is clutter. Today: accuracy 0.78
    before the model and 0.86 after, clutter F1 0.79 and 0.87 (recall 0.89)."""
    points = navvis_fitted["points"]
    cls, source, report = label_points(navvis_fitted["model"], points[["x", "y", "z"]].to_numpy(),
                                       points[["nx", "ny", "nz"]].to_numpy(), points["class"].to_numpy(),
                                       points["storey"].to_numpy(), settings=settings(LabelPoints),
                                       frame=points["frame"].to_numpy())
    gt = points["gt_class"].to_numpy()
    before = structure_clutter_metrics(gt, points["class"].to_numpy())
    after = structure_clutter_metrics(gt, cls)
    assert after["accuracy"] >= 0.84 and after["accuracy"] >= before["accuracy"] + 0.05
    clutter = after["per_class"]["clutter"]
    assert clutter["f1"] >= 0.85 and clutter["precision"] >= 0.83 and clutter["recall"] >= 0.86


def test_navvis_room_is_one_room_with_four_walls(navvis_fitted):
    """No floor, no ceiling, its walls seen in pieces behind the furniture: alone on its storey, the
    room is the box its walls' pieces span, 24.6 m² today for a room of about 6.4 x 3.8 m (before,
    4.8 m² around its furniture, and since noise removal kept the walls, no footprint at all)."""
    run = navvis_fitted
    assert len(run["footprints"]) == 1 and len(run["walls"]) == 4
    (fp,) = run["footprints"].values()
    x0, y0, x1, y1 = fp.polygon.bounds
    assert sorted([x1 - x0, y1 - y0]) == pytest.approx([3.8, 6.4], abs=0.3)


# --- the floor scans: no ground truth; the plan must be plausible ---------------------------------


@pytest.fixture(scope="module")
def sample1(model):
    return _run(_scan("sample1.ply"), "none", model)


@pytest.fixture(scope="module")
def sample2(model):
    return _run(_scan("sample2.ply"), "none", model)


@pytest.fixture(scope="module")
def registration_1(model):
    return _run(_scan("registration_1.ply"), "none", model)


# Today: sample1 3, sample2 8, registration_1 4 (found from free space: no ceiling segment is
# found). Before the column features changed: sample1 2 (a room, and a hall merged with the room
# beside it), registration_1 3 (its corridor with most rooms). One space more or
# less is a better or worse parse; everything in one space, or a space per scanner streak, is not.
@pytest.mark.parametrize("scan, spaces", [("sample1", (2, 8)), ("sample2", (6, 14)), ("registration_1", (1, 8))])
def test_floor_scans_parse_into_a_plausible_number_of_spaces(request, scan, spaces):
    run = request.getfixturevalue(scan)
    assert spaces[0] <= len(run["footprints"]) <= spaces[1]


# Today the least scanned footprint is 0.936 of sample1, 0.998 of sample2 and 0.816 of
# registration_1. registration_1 was 0.884 with 3 spaces, one of them most of the floor; since
# the column features measure furniture against the walls' tops where no ceiling was seen
# (db948c9), it parses into 4, and one of them takes the scanner's streaks out through an
# entrance door: the gaps between them are 16 % of its footprint. Lowered from 0.85 to 0.82 for
# that, and said so in issue 11's note; the streaks are the next thing to keep out of a room.
# Since the points with no ceiling seen around them (88 % of registration_1, whose ceiling the
# levels step could not find) take the tree of every training building, it parses into 5 spaces,
# and the least scanned footprint is 0.816: lowered again, to 0.81, and said so in the note of
# that change; the NavVis room's clutter recall rose 0.666 to 0.763 with it.
# Since a footprint's holes are filled before the opening where that keeps what the opening alone
# kept (a tripod's blind cone cut corridors in pieces), registration_1's north-west room is its
# whole floor between its walls, 55 m2, where it was a 30 m2 box inside them: 0.782 of it lies on
# scanned cells, the rest the gaps between the mobile scanner's streaks across that floor, inside
# its walls (seen on three sides). Lowered from 0.81 to 0.77 for that, and said so in issue 11's note.
# Before these pins, sample1's hall and registration_1's corridor claimed their bounding boxes,
# about half of it ground nobody scanned.
@pytest.mark.parametrize("scan, least", [("sample1", 0.92), ("sample2", 0.97), ("registration_1", 0.77)])
def test_floor_scan_footprints_lie_on_the_scanned_area(request, scan, least):
    fractions = _footprints_on_the_scan(request.getfixturevalue(scan))
    assert min(fractions) >= least, [round(f, 3) for f in fractions]
