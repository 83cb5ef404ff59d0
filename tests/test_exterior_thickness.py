"""Exterior walls on tiny simulated buildings: thickness from reveals, else a stated assumption, and its record.

The simulator scans a three-room building (seed 7: exterior walls 0.38 m thick) on a 1 degree
grid, once with windows and entrance doors and once with neither. Fitting runs on the scan's
true classes and spaces (the classifier and the space parser are tested elsewhere), so what is
tested is fit_model's thickness alone: every fitted exterior wall is matched to its reference
wall and its interior face, thickness and source are compared with the truth.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import yaml

from conftest import PARAMS_FILE, settings
from orthobim.evaluate.model import exterior_wall_pairs
from orthobim.fitting import FitModel, fit_model
from orthobim.floorplan import PlaceFloorplan, place_floorplan
from orthobim.footprints import ExtractFootprints, extract_footprints
from orthobim.frame import Frame
from orthobim.model import assemble_model
from orthobim.preprocess import Subsample, subsample
from orthobim.schema import PointClass
from orthobim.synth import Synthesize, synthesize

PROJECT = yaml.safe_load(PARAMS_FILE.read_text(encoding="utf-8"))["synthesize"]
BUILDING = {"seed": 7, "storeys": 1, "rooms": 3, "size": [10.0, 7.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


@functools.lru_cache(maxsize=2)
def _fitted(windows: bool):
    """The reference and fit_model's walls, report and model of the tiny building, with or without openings."""
    layout = {**PROJECT["layout"], **({} if windows else {"windows_per_metre": 0, "entrance_doors": 0})}
    scanner = {**PROJECT["scanner"], "angular_step": 1.0}
    params = {"synthesize": {"layout": layout, "scanner": scanner, "buildings": {"t": BUILDING}}}
    scene = synthesize(settings=Synthesize.from_dict(params, name="t"))
    ref = scene.reference
    pts = subsample(scene.points, settings=settings(Subsample))
    pts = pts[pts["gt_class"] != PointClass.OUTLIER]
    xyz = pts[["x", "y", "z"]].to_numpy()
    cls, space, storey = pts["gt_class"].to_numpy(), pts["gt_space"].to_numpy(), pts["gt_storey"].to_numpy()
    fps = extract_footprints(xyz[:, :2], xyz[:, 2], cls, space, storey, settings=settings(ExtractFootprints))
    edges = sorted({tuple(sorted(w["spaces"])) for w in ref["walls"] if -1 not in w["spaces"]})
    plans, _ = place_floorplan(xyz[:, :2], cls, space, fps, edges, np.random.default_rng(0),
                               settings=settings(PlaceFloorplan))
    storeys = [{"id": s["id"], "floor": s["elevation"], "ceiling": s["ceiling"]} for s in ref["storeys"]]
    walls, spaces, slabs, report = fit_model(plans, xyz, cls, space, storey, storeys, 0.0, settings=settings(FitModel))
    model = assemble_model("tiny", Frame(0.0, (0.0, 0.0, 0.0)), storeys, walls, spaces, slabs, report)
    return ref, walls, report, model


def _matched(walls, ref):
    """Each fitted exterior wall with its reference wall, both interior faces and its centre-line (metres, towards the room)."""
    return [(p["wall"], p["reference"], p["face"], p["face_reference"], p["centre"])
            for p in exterior_wall_pairs(walls, ref["walls"])]


def test_without_openings_every_exterior_wall_takes_the_assumption_outward_of_its_measured_face():
    ref, walls, report, _ = _fitted(windows=False)
    assumed = settings(FitModel).assumed_exterior_thickness
    matched = _matched(walls, ref)
    assert len(matched) == sum(w["exterior"] for w in walls) >= 8
    truth = ref["building"]["exterior_thickness"]
    assert abs(truth - assumed) > 0.05  # the scene can tell an assumed thickness from a measured one
    for w, r, face, face_ref, centre in matched:
        assert w["thickness_source"] == "assumed" and w["thickness"] == assumed
        assert abs(face - face_ref) <= 0.025, w["id"]
        assert centre == pytest.approx(face - assumed / 2, abs=1e-9)  # half of it outward of the face
    assert report["thickness_sources"]["assumed"] == len(matched)
    assert report["exterior_measured_median"] is None


def test_with_windows_every_exterior_wall_is_measured_at_its_reveals():
    ref, walls, report, _ = _fitted(windows=True)
    matched = _matched(walls, ref)
    assert len(matched) == sum(w["exterior"] for w in walls) >= 8
    for w, r, face, face_ref, _ in matched:
        assert w["thickness_source"] == "reveals", w["id"]
        assert w["thickness"] == pytest.approx(r["thickness"], abs=0.02), w["id"]
        assert abs(face - face_ref) <= 0.025, w["id"]
    assert report["thickness_sources"]["reveals"] == len(matched)
    assert report["thickness_sources"]["shared"] == sum(not w["exterior"] for w in walls)


@pytest.mark.parametrize("windows, source, measured", [(False, "assumed", False), (True, "reveals", True)])
def test_the_ifc_says_whether_each_thickness_was_measured_or_assumed(tmp_path, windows, source, measured):
    ifcopenshell = pytest.importorskip("ifcopenshell")
    import ifcopenshell.util.element

    from orthobim.ifc import ExportIfc, validate_ifc, write_ifc

    _, walls, _, model = _fitted(windows=windows)
    path = tmp_path / "tiny.ifc"
    write_ifc(model, path, "tiny", settings=settings(ExportIfc), rotation=math.radians(0.0))
    assert validate_ifc(path, express_rules=False) == []
    f = ifcopenshell.open(str(path))  # held: its entities die with it
    by_name = {e.Name: ifcopenshell.util.element.get_psets(e)["Orthobim_Provenance"] for e in f.by_type("IfcWall")}
    for w in walls:
        expect = (source, measured) if w["exterior"] else ("shared", True)
        assert (by_name[str(w["id"])]["ThicknessSource"], by_name[str(w["id"])]["ThicknessMeasured"]) == expect
