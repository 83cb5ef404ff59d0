"""Point classification (section 3.3.1) and its scores (section 4.3): library and stages.

The scene fixture is a furnished room sampled on its surfaces (floor z=0, ceiling z=3, four
walls, desks, chairs and a cabinet built from boxes), with features from a small local-PCA
implementation here rather than :mod:`orthobim.features`, so these tests check the classifier
and do not move when the feature code changes.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import joblib
import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree
from sklearn.metrics import accuracy_score, precision_recall_fscore_support

from conftest import settings
from orthobim.classify import (
    COMPARED,
    UNDEFINED_FEATURES_CLASS,
    ClassifyPoints,
    CompareClassifiers,
    SampleTraining,
    TrainClassifier,
    ceiling_cover,
    classify,
    train_ceiling_tree,
    classify_points,
    combine_training_tables,
    draw_seeds,
    load_classifier,
    sample_training,
    save_classifier,
    train_classifiers,
    training_features,
)
from orthobim.errors import EmptyInputError, ParamsError, ScanReadError, SchemaError
from orthobim.evaluate.classification import classification_metrics, has_ground_truth, structure_clutter_metrics
from orthobim.io import read_json, read_points, write_points
from orthobim.plots import plot_confusion
from orthobim.schema import CLASSES, PointClass

ROOT = Path(__file__).resolve().parents[1]
FEATURES = ["planarity", "verticality", "normal_z", "normal_change_rate"]


def sampling(per_class):
    """The pipeline's sample_training settings, sampling FEATURES, at most ``per_class`` rows a class."""
    return settings(SampleTraining, features=FEATURES, extra_features=[], per_class=per_class)


def training(**overrides):
    """The pipeline's train_classifier settings with leaves of any size (min_samples_leaf 1).

    These tests train on a few hundred rows, where params.yaml's leaves of 100 rows would leave
    a stump; 1 was the library's default they were written against.
    """
    return settings(TrainClassifier, **{"min_samples_leaf": 1, "ceiling_datasets": [], **overrides})


def comparing(**overrides):
    """The pipeline's compare_classifiers settings (Table 6's naive Bayes and SVM)."""
    return settings(CompareClassifiers, **{"ceiling_datasets": [], **overrides})
CEILING, FLOOR, WALL, CLUTTER, OUTLIER, UNLABELLED = (
    int(PointClass.CEILING), int(PointClass.FLOOR), int(PointClass.WALL),
    int(PointClass.CLUTTER), int(PointClass.OUTLIER), int(PointClass.UNLABELLED),
)

# --- a furnished room ---------------------------------------------------------------------------


def _plane(rng, origin, u, v, spacing):
    """Jittered grid points on the parallelogram origin + a u + b v, a, b in [0, 1]."""
    origin, u, v = (np.asarray(a, dtype=float) for a in (origin, u, v))
    nu = max(int(round(np.linalg.norm(u) / spacing)), 1)
    nv = max(int(round(np.linalg.norm(v) / spacing)), 1)
    a, b = np.meshgrid((np.arange(nu) + 0.5) / nu, (np.arange(nv) + 0.5) / nv, indexing="ij")
    a = a.ravel() + rng.uniform(-0.3, 0.3, a.size) / nu
    b = b.ravel() + rng.uniform(-0.3, 0.3, b.size) / nv
    return origin + a[:, None] * u + b[:, None] * v


def _box(rng, lo, hi, spacing, bottom=False):
    """Points on the top, four sides (and optionally the bottom) of an axis-aligned box."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    faces = [((x0, y0, z1), (dx, 0, 0), (0, dy, 0)),
             ((x0, y0, z0), (dx, 0, 0), (0, 0, dz)), ((x0, y1, z0), (dx, 0, 0), (0, 0, dz)),
             ((x0, y0, z0), (0, dy, 0), (0, 0, dz)), ((x1, y0, z0), (0, dy, 0), (0, 0, dz))]
    if bottom:
        faces.append(((x0, y0, z0), (dx, 0, 0), (0, dy, 0)))
    return np.concatenate([_plane(rng, o, u, v, spacing) for o, u, v in faces])


def _legs(rng, x0, y0, x1, y1, height, width, spacing):
    # thin parts get a finer spacing, or a 5 cm leg would get no points at all
    corners = [(x0, y0), (x1 - width, y0), (x0, y1 - width), (x1 - width, y1 - width)]
    return [_box(rng, (x, y, 0.0), (x + width, y + width, height), spacing / 2) for x, y in corners]


def _desk(rng, x, y, spacing, w=1.4, d=0.7, h=0.75):
    return np.concatenate([_box(rng, (x, y, h - 0.04), (x + w, y + d, h), spacing, bottom=True),
                           *_legs(rng, x, y, x + w, y + d, h - 0.04, 0.05, spacing)])


def _chair(rng, x, y, spacing, s=0.45):
    return np.concatenate([_box(rng, (x, y, 0.42), (x + s, y + s, 0.47), spacing, bottom=True),
                           _box(rng, (x, y + s - 0.05, 0.47), (x + s, y + s, 0.9), spacing),
                           *_legs(rng, x, y, x + s, y + s, 0.42, 0.04, spacing)])


def furnished_room(seed, size=(8.0, 6.0, 3.0), spacing=0.06, noise=0.003):
    """An 8 x 6 x 3 m room with two desks, three chairs and a cabinet: x, y, z, gt_class.

    Also returns the scanner position (room centre, 1.5 m up), towards which normals point.
    """
    rng = np.random.default_rng(seed)
    length, width, height = size
    parts = [
        (_plane(rng, (0, 0, 0), (length, 0, 0), (0, width, 0), spacing), FLOOR),
        (_plane(rng, (0, 0, height), (length, 0, 0), (0, width, 0), spacing), CEILING),
        (_plane(rng, (0, 0, 0), (length, 0, 0), (0, 0, height), spacing), WALL),
        (_plane(rng, (0, width, 0), (length, 0, 0), (0, 0, height), spacing), WALL),
        (_plane(rng, (0, 0, 0), (0, width, 0), (0, 0, height), spacing), WALL),
        (_plane(rng, (length, 0, 0), (0, width, 0), (0, 0, height), spacing), WALL),
        (_desk(rng, 1.5, 1.5, spacing), CLUTTER),
        (_desk(rng, 4.5, 3.5, spacing), CLUTTER),
        (_chair(rng, 2.0, 2.4, spacing), CLUTTER),
        (_chair(rng, 5.0, 2.8, spacing), CLUTTER),
        (_chair(rng, 6.5, 1.0, spacing), CLUTTER),
        (_box(rng, (6.8, 4.5, 0.0), (7.6, 5.0, 1.2), spacing), CLUTTER),
    ]
    xyz = np.concatenate([p for p, _ in parts])
    xyz += rng.normal(0.0, noise, xyz.shape)
    gt = np.concatenate([np.full(len(p), c, dtype=np.int8) for p, c in parts])
    table = pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "gt_class": gt})
    return table, np.array([length / 2, width / 2, 1.5])


def local_pca_features(xyz, viewpoint, radius=0.25, max_neighbours=64):
    """The four features of section 3.3.1 from the covariance of each point's neighbourhood.

    Eigenvalues l1 >= l2 >= l3; the normal is the l3 eigenvector turned towards ``viewpoint``;
    planarity (l2 - l3) / l1 (Eq. 4), verticality 1 - |n_z|, normal_z the signed n_z, normal
    change rate l3 / (l1 + l2 + l3) (CloudCompare's). NaN where fewer than 3 neighbours.
    """
    dist, idx = cKDTree(xyz).query(xyz, k=max_neighbours, distance_upper_bound=radius)
    valid = np.isfinite(dist)
    neighbours = xyz[np.where(valid, idx, 0)]
    weight = valid[..., None].astype(float)
    count = weight.sum(axis=1)
    centred = (neighbours - (neighbours * weight).sum(axis=1)[:, None, :] / count[:, None, :]) * weight
    evals, evecs = np.linalg.eigh(np.einsum("nki,nkj->nij", centred, centred) / count[..., None])
    l3, l2, l1 = evals[:, 0], evals[:, 1], evals[:, 2]
    normal = evecs[:, :, 0]
    normal[np.einsum("ni,ni->n", normal, viewpoint - xyz) < 0] *= -1
    with np.errstate(invalid="ignore", divide="ignore"):
        features = {
            "nx": normal[:, 0], "ny": normal[:, 1], "nz": normal[:, 2],
            "planarity": (l2 - l3) / l1,
            "verticality": 1.0 - np.abs(normal[:, 2]),
            "normal_z": normal[:, 2],
            "normal_change_rate": l3 / (l1 + l2 + l3),
        }
    few = count[:, 0] < 3
    return {k: np.where(few, np.nan, v).astype(np.float32) for k, v in features.items()}


def room_with_features(seed):
    table, viewpoint = furnished_room(seed)
    return table.assign(**local_pca_features(table[["x", "y", "z"]].to_numpy(), viewpoint))


@pytest.fixture(scope="module")
def room():
    """The furnished room with its features (about 55,000 points)."""
    return room_with_features(7)


@pytest.fixture(scope="module")
def sample(room):
    return sample_training(room, np.random.default_rng(1), settings=sampling(3000))


@pytest.fixture(scope="module")
def trained(sample):
    """The tree and its report, trained on a capped sample of the room."""
    return train_classifiers(sample, FEATURES, np.random.default_rng(2), settings=training())


@pytest.fixture(scope="module")
def compared(sample):
    """Table 6's naive Bayes and SVM and their report, on the same sample and seed as the tree."""
    return train_classifiers(sample, FEATURES, np.random.default_rng(2), settings=comparing(svm_max_train=2000), models=COMPARED)


def _bundle(model, features=FEATURES):
    return {"model": model, "features": list(features), "classes": list(CLASSES), "sklearn_version": "x"}


# --- metrics --------------------------------------------------------------------------------------

# Nine scored points, two outliers, one unlabelled point; rows true, columns predicted:
#   ceiling [2 1 0 0], floor [0 2 0 0], wall [0 0 2 1], clutter [0 0 0 1]
GT = [0, 0, 0, 1, 1, 2, 2, 2, 3, 4, 4, -1]
PRED = [0, 0, 1, 1, 1, 2, 3, 2, 3, 2, 0, 1]


def test_structure_against_clutter_matches_hand_computed_values():
    # truth: 4 structure (5, 5, 0, 2), 3 clutter; an outlier and an unlabelled point not scored
    gt = [5, 5, 0, 2, 3, 3, 3, 4, -1]
    pred = [2, 3, 1, 0, 3, 3, 2, 3, 3]
    m = structure_clutter_metrics(np.array(gt, dtype=np.int8), np.array(pred, dtype=np.int8))
    assert m["confusion"]["classes"] == ["structure", "clutter"] and m["confusion"]["matrix"] == [[3, 1], [1, 2]]
    assert (m["n_scored"], m["accuracy"]) == (7, pytest.approx(5 / 7))
    clutter, structure = m["per_class"]["clutter"], m["per_class"]["structure"]
    assert (clutter["precision"], clutter["recall"], clutter["f1"], clutter["support"]) == (2 / 3, 2 / 3, pytest.approx(2 / 3), 3)
    assert (structure["precision"], structure["recall"], structure["support"]) == (0.75, 0.75, 4)
    # a floor called a ceiling is right here; the four-class score sees it, and ignores STRUCTURE
    four = classification_metrics(np.array(gt, dtype=np.int8), np.array(pred, dtype=np.int8))
    assert (four["n_scored"], four["n_structure"], four["n_ignored"]) == (5, 2, 4)


def test_classification_metrics_match_hand_computed_values():
    m = classification_metrics(np.array(GT, dtype=np.int8), np.array(PRED, dtype=np.int8))
    assert m["confusion"]["matrix"] == [[2, 1, 0, 0], [0, 2, 0, 0], [0, 0, 2, 1], [0, 0, 0, 1]]
    assert m["confusion"]["classes"] == ["ceiling", "floor", "wall", "clutter"]
    assert (m["n_points"], m["n_scored"], m["n_ignored"], m["n_outliers"], m["n_unlabelled"]) == (12, 9, 3, 2, 1)
    assert m["overall_accuracy"] == pytest.approx(7 / 9)
    expected = {  # (precision, recall, f1, support)
        "ceiling": (1.0, 2 / 3, 0.8, 3),
        "floor": (2 / 3, 1.0, 0.8, 2),
        "wall": (1.0, 2 / 3, 0.8, 3),
        "clutter": (0.5, 1.0, 2 / 3, 1),
    }
    for name, (precision, recall, f1, support) in expected.items():
        got = m["per_class"][name]
        assert (got["precision"], got["recall"], got["f1"]) == pytest.approx((precision, recall, f1))
        assert got["support"] == support
    assert m["macro_f1"] == pytest.approx((0.8 * 3 + 2 / 3) / 4)
    # and the same as scikit-learn's on the scored points
    scored = np.array(GT) >= 0
    scored &= np.array(GT) < 4
    p, r, f, s = precision_recall_fscore_support(np.array(GT)[scored], np.array(PRED)[scored], labels=[0, 1, 2, 3])
    assert [m["per_class"][c]["f1"] for c in CLASSES] == pytest.approx(f)
    assert m["overall_accuracy"] == pytest.approx(accuracy_score(np.array(GT)[scored], np.array(PRED)[scored]))


def test_outliers_are_counted_and_never_scored():
    m = classification_metrics(GT, PRED)
    assert m["outliers_predicted_as"] == {"ceiling": 1, "floor": 0, "wall": 1, "clutter": 0}
    # whatever the outliers and the unlabelled point are predicted as, the scores stay the same
    other = list(PRED)
    other[9], other[10], other[11] = 3, 3, 3
    m2 = classification_metrics(GT, other)
    assert m2["confusion"] == m["confusion"] and m2["overall_accuracy"] == m["overall_accuracy"]
    assert m2["outliers_predicted_as"] == {"ceiling": 0, "floor": 0, "wall": 0, "clutter": 2}


def test_scores_with_a_zero_denominator_are_none_and_left_out_of_macro_f1():
    # no floor in the ground truth and none predicted; clutter predicted once but never true
    m = classification_metrics([0, 0, 2, 2], [0, 0, 2, 3])
    assert m["per_class"]["floor"] == {"precision": None, "recall": None, "f1": None, "support": 0}
    assert m["per_class"]["clutter"]["precision"] == 0.0 and m["per_class"]["clutter"]["recall"] is None
    assert m["per_class"]["clutter"]["f1"] == 0.0
    assert m["macro_f1"] == pytest.approx((1.0 + 2 / 3 + 0.0) / 3)
    nothing = classification_metrics([4, -1], [0, 1])
    assert nothing["n_scored"] == 0 and nothing["overall_accuracy"] is None and nothing["macro_f1"] is None


def test_metrics_refuse_unclassified_points_and_mismatched_lengths():
    with pytest.raises(SchemaError, match="classify_points"):
        classification_metrics([0, 1], [0, -1])
    with pytest.raises(ValueError, match="one of each"):
        classification_metrics([0, 1, 2], [0, 1])


def test_has_ground_truth():
    assert has_ground_truth(pd.DataFrame({"gt_class": [-1, 4, 2]}))
    assert not has_ground_truth(pd.DataFrame({"gt_class": [-1, 4]}))
    assert not has_ground_truth(pd.DataFrame({"x": [0.0]}))


# --- training samples -----------------------------------------------------------------------------


def _labelled_table(counts, seed=0):
    """Random features for the given number of points per gt code, plus a NaN row of each class."""
    rng = np.random.default_rng(seed)
    gt = np.concatenate([np.full(n, code, dtype=np.int8) for code, n in counts.items()])
    table = pd.DataFrame({"x": rng.uniform(size=gt.size), "y": rng.uniform(size=gt.size), "z": rng.uniform(size=gt.size)})
    for f in FEATURES:
        table[f] = rng.uniform(size=gt.size).astype(np.float32)
    table["gt_class"] = gt
    table["storey"] = np.zeros(gt.size, dtype=np.int16)
    nan_rows = table.groupby("gt_class").head(1).index
    table.loc[nan_rows, "planarity"] = np.nan
    return table


def test_sample_training_caps_each_class_and_skips_outliers_unlabelled_and_nan():
    table = _labelled_table({CEILING: 500, FLOOR: 80, WALL: 1000, CLUTTER: 300, OUTLIER: 400, UNLABELLED: 400})
    sample = sample_training(table, np.random.default_rng(3), settings=sampling(200))
    counts = sample["gt_class"].value_counts().to_dict()
    assert counts == {CEILING: 200, FLOOR: 79, WALL: 200, CLUTTER: 200}  # floor: all but its NaN row
    assert list(sample.columns) == ["x", "y", "z", *FEATURES, "gt_class"]
    assert np.isfinite(sample[FEATURES].to_numpy()).all()
    assert sample.index.equals(pd.RangeIndex(len(sample)))
    # the rows are input rows, unchanged
    merged = sample.merge(table, on=["x", "y", "z"], suffixes=("", "_in"))
    assert len(merged) == len(sample) and (merged["gt_class"] == merged["gt_class_in"]).all()


def test_sample_training_is_seeded():
    table = _labelled_table({CEILING: 500, FLOOR: 500, WALL: 500, CLUTTER: 500})
    a = sample_training(table, np.random.default_rng(11), settings=sampling(100))
    b = sample_training(table, np.random.default_rng(11), settings=sampling(100))
    c = sample_training(table, np.random.default_rng(12), settings=sampling(100))
    pd.testing.assert_frame_equal(a, b)
    assert not a[["x", "y", "z"]].equals(c[["x", "y", "z"]])


def test_sample_training_refuses_a_dataset_without_ground_truth():
    table = _labelled_table({CEILING: 10, WALL: 10})
    with pytest.raises(SchemaError, match="no gt_class column.*sample_training.datasets"):
        sample_training(table.drop(columns="gt_class"), np.random.default_rng(0), settings=sampling(5), name="demo")
    unlabelled = table.assign(gt_class=np.full(len(table), UNLABELLED, dtype=np.int8))
    with pytest.raises(EmptyInputError, match="demo has no point labelled"):
        sample_training(unlabelled, np.random.default_rng(0), settings=sampling(5), name="demo")
    with pytest.raises(SchemaError, match="no feature column normal_z"):
        sample_training(table.drop(columns="normal_z"), np.random.default_rng(0), settings=sampling(5))


def test_combine_training_tables_checks_that_features_agree():
    a = sample_training(_labelled_table({CEILING: 20, WALL: 20}), np.random.default_rng(0), settings=sampling(10))
    b = a.drop(columns="normal_change_rate")
    combined = combine_training_tables({"a": a, "b2": a})
    assert training_features(combined) == FEATURES
    assert combined["dataset"].tolist() == ["a"] * len(a) + ["b2"] * len(a)
    with pytest.raises(SchemaError, match="different features"):
        combine_training_tables({"a": a, "b": b})


# --- training and classifying a room ---------------------------------------------------------------


def test_the_tree_separates_a_furnished_room(room, trained):
    models, report = trained
    tree = report["models"]["decision_tree"]
    # held-out part of the capped sample
    assert tree["test"]["overall_accuracy"] > 0.9
    assert tree["depth"] <= 10 and tree["n_leaves"] > 4
    assert sum(tree["feature_importances"].values()) == pytest.approx(1.0)
    # every point of the room, with the room's own class mix (mostly walls, ceiling, floor)
    classified = classify(room, _bundle(models["decision_tree"]))
    scene = classification_metrics(room["gt_class"], classified["class"])
    assert scene["overall_accuracy"] > 0.9
    for name in ("ceiling", "floor", "wall"):
        assert scene["per_class"][name]["f1"] > 0.9
    assert scene["per_class"]["clutter"]["f1"] > 0.6


def test_training_report_says_what_was_used(trained, compared):
    _, report = trained
    _, comparison = compared
    assert report["features"] == FEATURES and report["classes"] == list(CLASSES)
    assert report["split"]["stratified"] and report["split"]["n_test"] == pytest.approx(0.2 * report["n_used"], abs=1)
    assert report["class_counts"]["used"] == {"ceiling": 3000, "floor": 3000, "wall": 3000, "clutter": 3000}
    assert set(report["models"]) == {"decision_tree"} and set(comparison["models"]) == {"gaussian_nb", "svm"}
    svm = comparison["models"]["svm"]
    assert svm["subsampled"] and svm["n_train"] == 2000 and "subsample" in svm["note"]
    for rep in (report, comparison):
        for key, model in rep["models"].items():
            assert model["class_weight"] in ("none", "balanced")
            assert set(model["class_weight_validation_macro_f1"]) == {"none", "balanced"}
            assert model["test"]["n_scored"] == rep["split"]["n_test"]
            assert rep["overall_accuracy"][key] == model["test"]["overall_accuracy"]
        json.dumps(rep, allow_nan=False)  # JSON-ready


def test_table_6_scores_every_model_on_the_trees_held_out_rows(sample, trained, compared):
    # Table 6 compares models on one test part: the comparison, fitted apart, split as the tree did
    assert compared[1]["split"] == trained[1]["split"]
    other_seed = train_classifiers(sample, FEATURES, np.random.default_rng(3), settings=comparing(), models=("gaussian_nb",))[1]
    assert other_seed["split"]["test_rows"] != trained[1]["split"]["test_rows"]  # the digest tells splits apart
    # after a ceiling tree on the same rng, draw_seeds puts the comparison where the second tree was
    rng = np.random.default_rng(4)
    train_classifiers(sample, FEATURES, rng, settings=training())
    second = train_classifiers(sample, FEATURES, rng, settings=training())[1]
    skipped = np.random.default_rng(4)
    draw_seeds(skipped)
    assert train_classifiers(sample, FEATURES, skipped, settings=comparing(), models=("gaussian_nb",))[1]["split"] == second["split"]
    # one model with or without the other beside it
    alone = train_classifiers(sample, FEATURES, np.random.default_rng(2), settings=comparing(svm_max_train=2000), models=("gaussian_nb",))[1]
    assert alone["models"]["gaussian_nb"] == compared[1]["models"]["gaussian_nb"]


def test_training_is_deterministic(room):
    sample = sample_training(room, np.random.default_rng(1), settings=sampling(500))
    _, a = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=training())
    _, b = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=training())
    assert a == b
    _, a = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=comparing(svm_max_train=300), models=COMPARED)
    _, b = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=comparing(svm_max_train=300), models=COMPARED)
    assert a == b


def test_training_needs_every_class_and_enough_rows():
    table = _labelled_table({CEILING: 50, FLOOR: 6, WALL: 50, CLUTTER: 1})
    # floor keeps 5 rows, clutter none: their one NaN row each is left out
    with pytest.raises(EmptyInputError, match=r"floor \(5\), clutter \(0\): every class needs at least 10"):
        train_classifiers(table, FEATURES, np.random.default_rng(0), settings=training())
    table = _labelled_table({CEILING: 50, FLOOR: 50, WALL: 50, CLUTTER: 50})
    with pytest.raises(EmptyInputError, match="SVM's subsample"):
        train_classifiers(table, FEATURES, np.random.default_rng(0), settings=comparing(svm_max_train=3), models=("svm",))
    with pytest.raises(ParamsError, match=r"train_classifier.test_size = 20: must be a number > 0 and < 1"):
        train_classifiers(table, FEATURES, np.random.default_rng(0), settings=training(test_size=20))


def test_min_samples_leaf_keeps_every_leaf_that_large(room):
    sample = sample_training(room, np.random.default_rng(1), settings=sampling(500))
    models, report = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=training(min_samples_leaf=40))
    tree = models["decision_tree"].tree_
    leaves = tree.children_left == -1
    # 1,600 training rows (80% of 4 x 500) in leaves of at least 40
    assert int(tree.n_node_samples[leaves].sum()) == 1600
    assert int(tree.n_node_samples[leaves].min()) >= 40
    assert report["models"]["decision_tree"]["min_samples_leaf"] == 40
    assert report["models"]["decision_tree"]["n_leaves"] <= 1600 // 40
    _, plain = train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=training())
    assert plain["models"]["decision_tree"]["min_samples_leaf"] == 1
    assert plain["models"]["decision_tree"]["n_leaves"] > report["models"]["decision_tree"]["n_leaves"]
    with pytest.raises(ParamsError, match=r"train_classifier.min_samples_leaf = 0: must be a whole number >= 1"):
        train_classifiers(sample, FEATURES, np.random.default_rng(5), settings=training(min_samples_leaf=0))


# --- the model file and classify ---------------------------------------------------------------------


def test_model_file_round_trip(tmp_path, room, trained):
    models, _ = trained
    path = tmp_path / "model" / "tree.joblib"
    save_classifier(path, models["decision_tree"], FEATURES)
    bundle = load_classifier(path)
    assert set(bundle) == {"model", "ceiling_model", "features", "classes", "sklearn_version"}
    assert bundle["ceiling_model"] is None  # one tree
    assert bundle["features"] == FEATURES and bundle["classes"] == list(CLASSES)
    np.testing.assert_array_equal(classify(room, bundle)["class"], classify(room, _bundle(models["decision_tree"]))["class"])
    assert [p.name for p in path.parent.iterdir()] == ["tree.joblib"]  # no temporary file left


def test_load_classifier_explains_a_missing_or_corrupt_file(tmp_path, trained):
    with pytest.raises(ScanReadError, match="does not exist: run train_classifier"):
        load_classifier(tmp_path / "none.joblib")
    corrupt = tmp_path / "corrupt.joblib"
    corrupt.write_bytes(b"\x80\x04 not a pickle at all")
    with pytest.raises(ScanReadError, match="not a readable classifier file"):
        load_classifier(corrupt)
    foreign = tmp_path / "foreign.joblib"
    joblib.dump({"model": trained[0]["decision_tree"]}, foreign)
    with pytest.raises(ScanReadError, match="not an orthobim classifier file"):
        load_classifier(foreign)
    wrong = tmp_path / "wrong.joblib"
    joblib.dump(_bundle(trained[0]["decision_tree"], FEATURES[:3]), wrong)
    with pytest.raises(ScanReadError, match="not a fitted classifier of 3 features"):
        load_classifier(wrong)


def test_classify_names_a_missing_feature_column(room, trained):
    with pytest.raises(SchemaError, match="no feature column normal_change_rate.*compute_features.features"):
        classify(room.drop(columns="normal_change_rate"), _bundle(trained[0]["decision_tree"]))


def test_classify_makes_points_with_undefined_features_clutter(room, trained):
    bundle = _bundle(trained[0]["decision_tree"])
    points = room.iloc[:1000].copy()
    points.loc[points.index[:10], "planarity"] = np.nan
    points.loc[points.index[10:15], "normal_z"] = np.inf
    out = classify(points, bundle)
    assert out["class"].dtype == np.int8 and len(out) == len(points)
    assert (out["class"].iloc[:15] == int(UNDEFINED_FEATURES_CLASS)).all()
    assert out["class"].between(0, 3).all()
    np.testing.assert_array_equal(out["class"].iloc[15:], classify(room.iloc[15:1000], bundle)["class"])
    assert (classify(points.assign(planarity=np.nan), bundle)["class"] == CLUTTER).all()
    assert len(classify(points.iloc[:0], bundle)) == 0


def test_classify_a_million_points_in_seconds(trained):
    rng = np.random.default_rng(0)
    points = pd.DataFrame({f: rng.uniform(-1, 1, 1_000_000).astype(np.float32) for f in FEATURES})
    start = time.perf_counter()
    out = classify(points, _bundle(trained[0]["decision_tree"]))
    assert time.perf_counter() - start < 10.0
    assert out["class"].between(0, 3).all()


def _constant_tree(code):
    """A fitted tree that calls everything ``code``."""
    from sklearn.tree import DecisionTreeClassifier

    return DecisionTreeClassifier().fit(np.zeros((4, len(FEATURES)), np.float32), np.full(4, code))


def test_ceiling_cover_is_one_under_a_seen_ceiling_and_none_where_it_was_cropped(room):
    # the ceiling scanned over x < 4 only, as where a mobile scan's export cut the rest away
    points = room[~((room["gt_class"] == CEILING) & (room["x"] > 4.0))].reset_index(drop=True)
    cover = ceiling_cover(points, settings=settings(ClassifyPoints))  # 3 m around each point
    x = points["x"].to_numpy()
    assert cover.shape == (len(points),) and ((cover >= 0) & (cover <= 1)).all()
    # every cell within 3 m is under the ceiling but the walls' top edges (a tenth of them in a corner)
    assert cover[x < 0.9].min() > 0.85 and np.median(cover[x < 0.9]) > 0.9
    assert cover[x > 7.35].max() == 0.0  # (3 m and a cell beyond the cut) none: their tops are desks, the cabinet, the floor, the walls' cut edges
    middle = cover[(x > 3.9) & (x < 4.1)]
    assert 0.35 < middle.mean() < 0.65  # half of the 6 m window is under the ceiling
    # storeys are looked at apart: the same points as a second storey leave the first's alone
    stacked = pd.concat([points.assign(storey=0), points.assign(storey=1, z=points["z"] + 10)], ignore_index=True)
    np.testing.assert_allclose(ceiling_cover(stacked, settings=settings(ClassifyPoints)), np.r_[cover, cover], atol=1e-6)
    with pytest.raises(SchemaError, match="no nz column: rerun compute_features"):
        ceiling_cover(points.drop(columns="nz"), settings=settings(ClassifyPoints))


def test_classify_takes_the_ceiling_tree_where_enough_ceiling_was_seen(room):
    bundle = {**_bundle(_constant_tree(CLUTTER)), "ceiling_model": _constant_tree(WALL)}
    points = room.iloc[:5].copy()
    points.loc[points.index[4], "planarity"] = np.nan  # undefined features: clutter, whichever tree
    cover = np.array([1.0, 0.0, 0.5, 0.49, 1.0])
    out = classify(points, bundle, cover=cover, min_ceiling_cover=0.5)["class"].tolist()
    assert out == [WALL, CLUTTER, WALL, CLUTTER, CLUTTER]
    assert classify(points, bundle)["class"].tolist() == [CLUTTER] * 5  # no cover: the tree of every dataset
    with pytest.raises(ValueError, match="cover has 2 values for 5 points"):
        classify(points, bundle, cover=cover[:2])
    # the stage's choice, on a room with its ceiling: all under it; with one tree, no cover measured
    classified, measured = classify_points(room, bundle, settings=settings(ClassifyPoints))
    assert measured.mean() > 0.9 and (classified["class"] == WALL).mean() > 0.9
    assert classify_points(room, _bundle(_constant_tree(FLOOR)), settings=settings(ClassifyPoints))[1] is None


def test_a_model_file_keeps_its_ceiling_tree_and_an_old_one_loads_as_one_tree(tmp_path, room, trained):
    tree = trained[0]["decision_tree"]
    path = tmp_path / "two.joblib"
    save_classifier(path, _constant_tree(CLUTTER), FEATURES, ceiling_model=tree)
    bundle = load_classifier(path)
    np.testing.assert_array_equal(bundle["ceiling_model"].predict(room[FEATURES].to_numpy(np.float32)[:50]),
                                  tree.predict(room[FEATURES].to_numpy(np.float32)[:50]))
    old = tmp_path / "old.joblib"
    joblib.dump(_bundle(tree), old)  # written before there were two trees
    assert load_classifier(old)["ceiling_model"] is None
    broken = tmp_path / "broken.joblib"
    joblib.dump({**_bundle(tree), "ceiling_model": "not a tree"}, broken)
    with pytest.raises(ScanReadError, match="its ceiling_model is not a fitted classifier"):
        load_classifier(broken)


def test_the_ceiling_tree_trains_on_its_datasets_rows_alone(room):
    sample = sample_training(room, np.random.default_rng(1), settings=sampling(1000))
    other = sample.assign(dataset="open", planarity=0.0)  # rows the ceiling tree must not see
    table = pd.concat([sample.assign(dataset="ceiling"), other], ignore_index=True)
    tree, report = train_ceiling_tree(table, FEATURES, np.random.default_rng(2),
                                      settings=training(datasets=["ceiling", "open"], ceiling_datasets=["ceiling"]))
    assert report["datasets"] == ["ceiling"] and report["class_counts_per_dataset"].keys() == {"ceiling"}
    assert report["n_used"] == len(sample) and report["test"]["overall_accuracy"] > 0.9
    assert tree.get_depth() == report["depth"] >= 1
    assert train_ceiling_tree(table, FEATURES, np.random.default_rng(2), settings=training()) == (None, None)


def test_the_ceiling_tree_trains_on_training_datasets_only():
    with pytest.raises(ParamsError, match=r"train_classifier.ceiling_datasets.*nowhere is not in sample_training.datasets"):
        settings(TrainClassifier, ceiling_datasets=["train_1", "nowhere"])


# --- the picture ------------------------------------------------------------------------------------


def test_plot_confusion_writes_pngs(tmp_path):
    matrix = [[5, 1, 0, 0], [0, 3, 0, 0], [0, 0, 0, 0], [1, 0, 2, 7]]  # wall row empty
    for name, confusion in [("one", matrix), ("three", {"a": matrix, "b": matrix, "c": matrix}), ("none", None)]:
        path = tmp_path / f"{name}.png"
        plot_confusion(confusion, CLASSES, path, title=name)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="expected \\(4, 4\\)"):
        plot_confusion([[1, 2], [3, 4]], CLASSES, tmp_path / "bad.png", title="bad")
    assert not (tmp_path / "bad.png").exists()


# --- the stages ---------------------------------------------------------------------------------------

PARAMS = """\
seed: 5
compute_features:
  features: [planarity, verticality, normal_z, normal_change_rate]
  extra_features: []
sample_training:
  datasets: [room_a, room_b]
  per_class: 1500
train_classifier:
  criterion: entropy
  max_depth: 10
  min_samples_leaf: 1
  test_size: 0.2
  ceiling_datasets: []
compare_classifiers:
  svm_max_train: 1000
classify_points:
  cover_cell: 0.25
  cover_radius: 3.0
  ceiling_normal_z: -0.9
  min_ceiling_cover: 0.5
evaluate:
  buffers: [0.05, 0.10, 0.20]
  match_angle_deg: 5.0
  min_coverage: 0.0
  merge_angle_deg: 1.0
  merge_offset_fraction: 0.25
  merge_gap: 0.02
  room_iou: 0.5
  face_tolerance: 0.025
  opening_centre: 0.10
  opening_width: 0.10
"""


def run_stage(cwd, stage, *args):
    return subprocess.run(
        [sys.executable, str(ROOT / "stages" / f"{stage}.py"), *map(str, args)],
        cwd=cwd, capture_output=True, text=True, timeout=300,
    )


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory, room):
    """The four stages run on two labelled rooms (trained on) and one without ground truth."""
    work = tmp_path_factory.mktemp("stages")
    (work / "params.yaml").write_text(PARAMS)
    write_points(work / "room_a.parquet", room)
    write_points(work / "room_b.parquet", room_with_features(8))
    unseen = room_with_features(9)
    write_points(work / "unseen.parquet", unseen)
    write_points(work / "bare.parquet", unseen.drop(columns="gt_class"))
    runs = {}
    for name in ("room_a", "room_b"):
        runs[f"sample_{name}"] = run_stage(work, "sample_training", "--name", name, f"{name}.parquet", f"training/{name}.parquet")
    runs["train"] = run_stage(work, "train_classifier", "training", "model/tree.joblib", "metrics/classifier.json", "model/confusion.png")
    runs["compare"] = run_stage(work, "compare_classifiers", "training", "metrics/compare.json", "model/compare.png")
    for name in ("room_a", "unseen"):
        runs[f"classify_{name}"] = run_stage(work, "classify_points", f"{name}.parquet", "model/tree.joblib",
                                             f"classified/{name}.parquet", f"metrics/classify_{name}.json")
    # a scan without ground truth: the classified unseen room without its gt_class (saves a run)
    if runs["classify_unseen"].returncode == 0:
        classified = read_points(work / "classified" / "unseen.parquet")
        write_points(work / "classified" / "bare.parquet", classified.drop(columns="gt_class"))
        # instance labels, as labels: navvis reads them: clutter, or structure of no known class
        gt = classified["gt_class"].to_numpy()
        classified["gt_class"] = np.where(gt == PointClass.CLUTTER, gt, PointClass.STRUCTURE).astype(np.int8)
        write_points(work / "classified" / "instances.parquet", classified)
    for name in ("room_a", "unseen", "bare", "instances"):
        runs[f"evaluate_{name}"] = run_stage(
            work, "evaluate", "--name", name, f"classified/{name}.parquet", f"metrics/{name}.json", f"plots/{name}.png"
        )
    return work, runs


def test_stages_run_end_to_end(pipeline):
    work, runs = pipeline
    for key, run in runs.items():
        assert run.returncode == 0, f"{key}: {run.stderr}"
    sample = read_points(work / "training" / "room_a.parquet")
    assert set(sample["dataset"]) == {"room_a"} and sample["gt_class"].value_counts().max() == 1500
    assert "sampled 6000 of" in runs["sample_room_a"].stderr
    report = read_json(work / "metrics" / "classifier.json")
    assert report["datasets"].keys() == {"room_a", "room_b"}
    assert report["models"]["decision_tree"]["test"]["overall_accuracy"] > 0.9
    comparison = read_json(work / "metrics" / "compare.json")
    assert comparison["models"]["svm"]["n_train"] == 1000 and comparison["split"] == report["split"]
    assert (work / "model" / "compare.png").stat().st_size > 0
    assert load_classifier(work / "model" / "tree.joblib")["features"] == FEATURES
    # one tree (ceiling_datasets: []), as the paper: it classified every point, no cover measured
    assert "ceiling_tree" not in report and load_classifier(work / "model" / "tree.joblib")["ceiling_model"] is None
    choice = read_json(work / "metrics" / "classify_unseen.json")
    assert choice["trees"]["every_dataset"] == choice["points"] > 0 and choice["trees"]["ceiling"] == 0
    assert choice["trees"]["storeys"]["0"]["mean_cover"] is None
    assert (work / "model" / "confusion.png").stat().st_size > 0
    classified = read_points(work / "classified" / "unseen.parquet")
    assert classified["class"].dtype == np.int8 and "classified" in runs["classify_unseen"].stderr
    unseen = read_json(work / "metrics" / "unseen.json")
    assert unseen["has_ground_truth"] and unseen["trained_on"] is False and "warning" not in unseen
    assert unseen["overall_accuracy"] > 0.9  # a room the tree never saw


def test_sample_training_is_seeded_per_dataset(pipeline):
    work, _ = pipeline
    again = run_stage(work, "sample_training", "--name", "room_a", "room_a.parquet", "again.parquet")
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(read_points(work / "again.parquet"), read_points(work / "training" / "room_a.parquet"))


def test_evaluate_flags_a_dataset_the_tree_was_trained_on(pipeline):
    work, runs = pipeline
    result = read_json(work / "metrics" / "room_a.json")
    assert result["trained_on"] is True and "optimistic" in result["warning"]
    assert result["overall_accuracy"] > 0.9 and result["n_scored"] > 0  # the scores are still written
    assert "optimistic" in runs["evaluate_room_a"].stderr


def test_evaluate_without_ground_truth_writes_that_and_a_picture(pipeline):
    work, _ = pipeline
    assert read_json(work / "metrics" / "bare.json") == {"dataset": "bare", "has_ground_truth": False, "trained_on": False}
    assert (work / "plots" / "bare.png").read_bytes()[:4] == b"\x89PNG"


def test_evaluate_scores_instance_labels_as_structure_against_clutter_only(pipeline):
    work, runs = pipeline
    result = read_json(work / "metrics" / "instances.json")
    unseen = read_json(work / "metrics" / "unseen.json")
    assert result["has_ground_truth"] and result["scored"] == "structure_vs_clutter"
    assert "overall_accuracy" not in result and "per_class" not in result  # no wall against ceiling
    # the same points and predictions as the fully labelled room: the same binary score
    assert result["structure_vs_clutter"] == unseen["structure_vs_clutter"] and unseen["scored"] == "four_classes"
    assert result["structure_vs_clutter"]["n_scored"] == unseen["n_scored"]
    assert result["structure_vs_clutter"]["per_class"]["clutter"]["f1"] > 0.8
    assert "clutter precision" in runs["evaluate_instances"].stderr
    assert (work / "plots" / "instances.png").read_bytes()[:4] == b"\x89PNG"


def test_sample_training_stage_refuses_a_dataset_without_ground_truth(pipeline):
    work, _ = pipeline
    run = run_stage(work, "sample_training", "--name", "bare", "bare.parquet", "training2/bare.parquet")
    assert run.returncode == 2
    assert "error: bare has no gt_class column" in run.stderr and "Traceback" not in run.stderr
    assert not (work / "training2" / "bare.parquet").exists()


def test_classify_points_stage_explains_a_missing_model(pipeline):
    work, _ = pipeline
    run = run_stage(work, "classify_points", "unseen.parquet", "model/none.joblib", "out.parquet", "out.json")
    assert run.returncode == 2 and "run train_classifier first" in run.stderr and "Traceback" not in run.stderr
