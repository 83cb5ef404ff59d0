"""The headline metrics: the few numbers `dvc exp show` compares, taken from the stages' detail.

Built from the demo building's committed metrics (the files a user's run writes), with a
two-storey storey table, and from a real scan's kind of metrics (no ground truth).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from orthobim.datasets import stage_definitions
from orthobim.evaluate.headline import buffer_key, headline
from orthobim.evaluate.settings import Evaluate
from orthobim.io import read_json

from conftest import settings

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "metrics" / "demo"
TWO_STOREYS = {"n_points": 10, "storeys": [{"id": 0}, {"id": 1}]}


def _demo(**changes):
    files = {k: read_json(DEMO / f"{k}.json") for k in ("ingest", "classification", "spaces", "model")}
    files.update(changes)
    return headline(storeys=TWO_STOREYS, buffers=settings(Evaluate).buffers, **files)


def test_headline_of_the_demo_carries_its_committed_scores():
    h = _demo()
    classification = read_json(DEMO / "classification.json")
    model = read_json(DEMO / "model.json")
    assert h["points_in"] == read_json(DEMO / "ingest.json")["n_points"] > 1_000_000
    assert h["storeys"] == 2
    assert h["overall_accuracy"] == classification["overall_accuracy"]
    assert h["clutter_f1"] == classification["per_class"]["clutter"]["f1"]
    assert h["rand_index"] == read_json(DEMO / "spaces.json")["rand_index"]
    assert (h["spaces"], h["spaces_reference"]) == (22, 22)
    assert h["walls"] == model["n_walls"]
    assert h["rooms_found"] == model["spaces"]["rooms_found"]
    for row in model["walls"]:
        assert h[buffer_key(row["buffer"])] == row["matching"]
    widest = model["walls"][-1]
    assert widest["buffer"] == max(settings(Evaluate).buffers) == 0.2
    assert (h["displacement"], h["length"], h["thickness"], h["height"]) == tuple(
        widest[k] for k in ("displacement", "length", "thickness", "height"))


def test_headline_is_small_and_flat():
    """Sixteen scalar columns in `dvc exp show`, not hundreds."""
    h = _demo()
    assert len(h) == 16
    assert all(v is None or isinstance(v, (int, float, str)) for v in h.values())
    assert {"wall_matching_5cm", "wall_matching_10cm", "wall_matching_20cm"} <= set(h)


def test_a_scan_without_ground_truth_has_the_same_keys_with_nulls():
    h = headline(
        ingest={"n_points": 1234},
        storeys={"storeys": [{"id": 0}]},
        classification={"dataset": "sample2", "has_ground_truth": False, "trained_on": False},
        spaces={"dataset": "sample2", "has_ground_truth": False, "n_spaces": 8},
        model={"dataset": "sample2", "n_walls": 31, "n_spaces": 8, "has_reference": False},
        buffers=(0.05, 0.1, 0.2),
    )
    assert set(h) == set(_demo())
    assert (h["points_in"], h["storeys"], h["spaces"], h["walls"]) == (1234, 1, 8, 31)
    scores = {k: v for k, v in h.items() if k not in ("points_in", "storeys", "spaces", "walls")}
    assert scores and all(v is None for v in scores.values()), scores


def test_instance_labels_give_clutter_f1_of_structure_against_clutter():
    classification = {"scored": "structure_vs_clutter", "trained_on": False,
                      "structure_vs_clutter": {"accuracy": 0.9, "per_class": {"clutter": {"f1": 0.42}}}}
    h = _demo(classification=classification)
    assert h["clutter_f1"] == 0.42
    assert h["overall_accuracy"] is None  # four classes never scored on instance labels


@pytest.mark.parametrize("buffer, key", [(0.05, "wall_matching_5cm"), (0.15, "wall_matching_15cm"), (1.0, "wall_matching_100cm"),
                                         (0.005, "wall_matching_0_5cm"), (0.1 + 0.2, "wall_matching_30cm")])
def test_buffer_keys_are_centimetres_without_dots(buffer, key):
    assert buffer_key(buffer) == key


def test_dvc_yaml_declares_only_the_headline_as_metrics():
    """The detail stays in outs (cache: false), so `dvc exp show` is readable; the [32] baseline
    has a headline of its own, its walls' scores beside ours."""
    metrics, detail = [], []
    for stage in stage_definitions(ROOT).values():
        body = stage.get("do", stage)
        for entry in body.get("metrics", []):
            metrics.extend(entry if isinstance(entry, dict) else [entry])
        for entry in body.get("outs", []):
            if isinstance(entry, dict) and next(iter(entry.values())).get("cache") is False:
                detail.extend(entry)
    assert sorted(metrics) == ["metrics/${key}/baseline.json", "metrics/${key}/headline.json"]
    assert "metrics/${key}/model.json" in detail and "metrics/${key}/classification.json" in detail
    assert all(p.startswith("metrics/") for p in detail), detail
