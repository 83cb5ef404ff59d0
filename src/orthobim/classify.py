"""Per-point classification into ceiling, floor, wall and clutter (section 3.3.1).

The paper classifies every point with a decision tree (entropy criterion, maximum depth 10)
on a few local geometric features (planarity, verticality, n_z, normal change rate), trained
on an 80/20 split of labelled scans, and compares it with Gaussian naive Bayes and an SVM with
a sigmoid kernel (Table 6). Here the steps are:

1. :func:`sample_training` draws a capped, seeded sample of labelled points from one dataset;
2. :func:`combine_training_tables` joins the samples of all training datasets;
3. :func:`train_classifiers` splits, fits the models asked for and scores them on the held-out
   part: the tree, the pipeline's model (stage ``train_classifier``), and Table 6's two others,
   the comparison (stage ``compare_classifiers``, which splits the rows as the tree's training
   did, so every model is scored on the same held-out rows; a tree-depth sweep leaves it cached);
4. :func:`save_classifier` / :func:`load_classifier` write and read the model file;
5. :func:`ceiling_cover` measures, per point, how much ceiling was seen overhead around it, and
   :func:`classify` gives every point of a feature table a class.

Two trees, chosen by the evidence overhead. The column features (how high the vertical
surfaces of a point's plan cell reach, against its ceiling) are what tell furniture from the
wall behind it, and they mean something else where no ceiling was seen: a cropped or missing
ceiling leaves a column topped by a desk or a wall's cut edge. One tree trained on buildings of
both kinds is worse at each than a tree of its own kind. So, unless
``train_classifier.ceiling_datasets`` is empty (the paper: one tree), the model file holds two
trees: one trained on every training dataset (``sample_training.datasets``), and one trained on
only the buildings scanned with their ceilings (``ceiling_datasets``). A point whose
surroundings show a ceiling (:func:`ceiling_cover` at least ``min_ceiling_cover``) is
classified by the second, every other point by the first.

Class balance. Scans are dominated by walls, ceilings and floors, which biases a classifier
towards them (the paper blames the SVM's 0.57 on this). Two measures, both reported:

- sampling caps every class at ``per_class`` points *per dataset*, so no class and no dataset
  dominates the pool; a class rarer than the cap keeps all its points, so the pool can remain
  somewhat unbalanced (the report gives the counts);
- for each model, plain fitting and "balanced" weighting (``class_weight="balanced"`` for the
  tree and the SVM, uniform class priors for naive Bayes, which is the same thing for it) are
  compared on an inner validation split of the *training* part only, and the one with the
  higher macro F1 is refitted on the whole training part. The held-out test part is never
  used for this choice, so its scores stay an honest estimate.

The held-out test part is a sample of the capped pool: its class mix is the pool's, not a
scan's. Per-dataset scores on all points come from the evaluate stage.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import joblib
import numpy as np
import pandas as pd
import sklearn
from sklearn.model_selection import train_test_split
from sklearn.naive_bayes import GaussianNB
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from orthobim.errors import EmptyInputError, ParamsError, ScanReadError, SchemaError
from orthobim.evaluate.classification import classification_metrics
from orthobim.io import atomic_path, read_points
from orthobim.schema import CLASSES, XYZ, PointClass
from orthobim.settings import Settings, choice, integer, names, number

log = logging.getLogger("orthobim.classify")

#: Class given to points whose features are undefined (NaN or infinite). Such points have too
#: few neighbours for a covariance (isolated returns, thin objects, scan fringes): they are not
#: on a densely sampled wall, ceiling or floor, and clutter is the class the later steps
#: (space parsing, wall fitting) ignore, so it is the safe answer.
UNDEFINED_FEATURES_CLASS: PointClass = PointClass.CLUTTER

#: Columns of a training table that are not features (``dataset`` is added by the stage).
TRAINING_NON_FEATURES: tuple[str, ...] = (*XYZ, "gt_class", "dataset")

#: The models of Table 6, by key, with the name shown in reports and pictures. The first is the
#: pipeline's model.
MODELS: dict[str, str] = {
    "decision_tree": "decision tree",
    "gaussian_nb": "Gaussian naive Bayes",
    "svm": "SVM (sigmoid kernel)",
}
#: Table 6's models beside the pipeline's tree (stage ``compare_classifiers``).
COMPARED = ("gaussian_nb", "svm")

_CODES = np.arange(len(CLASSES))
#: Fewest usable training rows per class: with an 80/20 split, then an 80/20 inner split of the
#: training part, every part still gets rows of every class.
MIN_ROWS_PER_CLASS = 10
_MODEL_FILE_KEYS = ("model", "features", "classes", "sklearn_version")
_CRITERIA = ("gini", "entropy", "log_loss")


@dataclass(frozen=True)
class SampleTraining(Settings):
    """Settings of the ``sample_training`` stage (one training sample per labelled dataset).

    Parameters
    ----------
    seed : int
        The project's seed (params ``seed``); each dataset's stream is derived from it and the
        dataset's name.
    per_class : int, rows
        At most this many training rows per class and dataset (``sample_training.per_class``).
    features, extra_features : tuple of str
        The feature columns to sample (``compute_features.features`` and
        ``compute_features.extra_features``, see :class:`orthobim.features.ComputeFeatures`).
    """

    seed: int = integer(low=0, param="seed")
    per_class: int = integer(low=1, unit="rows", param="sample_training.per_class")
    features: tuple = names(param="compute_features.features")
    extra_features: tuple = names(param="compute_features.extra_features")

    @property
    def feature_names(self) -> list[str]:
        """``features`` then ``extra_features``: the columns of the sample, in model order."""
        return list(self.features) + list(self.extra_features)


@dataclass(frozen=True)
class TrainClassifier(Settings):
    """Settings of the ``train_classifier`` stage (params group ``train_classifier``).

    Parameters
    ----------
    seed : int
        The project's seed (params ``seed``): splits, subsample, the tree's tie-breaking.
    datasets : tuple of str
        The training datasets whose samples are read (``sample_training.datasets``).
    criterion : {"gini", "entropy", "log_loss"}
        Split criterion of the tree (the paper: entropy).
    max_depth : int or None
        Maximum depth of the tree (Table 14 (5): 10); null: unlimited.
    min_samples_leaf : int, rows
        Fewest training rows in a leaf (1 reproduces the paper's tree).
    test_size : float, in (0, 1)
        Fraction held out for testing (the paper's 80/20 split: 0.2).
    ceiling_datasets : tuple of str
        Training datasets scanned with their ceilings, some of ``datasets``: a second tree is
        trained on their samples alone, for the points under a seen ceiling (see the module
        docstring). Empty: one tree for every point.
    """

    GROUP = "train_classifier"

    seed: int = integer(low=0, param="seed")
    datasets: tuple = names(param="sample_training.datasets")
    criterion: str = choice(*_CRITERIA)
    max_depth: int | None = integer(low=1, nullable=True)
    min_samples_leaf: int = integer(low=1, unit="rows")
    test_size: float = number(low=0, high=1, low_open=True, high_open=True)
    ceiling_datasets: tuple = names()

    def validate(self, fail):
        unknown = [name for name in self.ceiling_datasets if name not in self.datasets]
        if unknown:
            raise fail(
                "ceiling_datasets",
                f"{', '.join(unknown)} {'is' if len(unknown) == 1 else 'are'} not in sample_training.datasets; "
                "the ceiling tree trains on some of the training datasets",
            )


@dataclass(frozen=True)
class CompareClassifiers(Settings):
    """Settings of the ``compare_classifiers`` stage (params group ``compare_classifiers``): Table 6.

    Gaussian naive Bayes and the SVM, fitted on the rows the pipeline's tree of every dataset
    trained on and scored on the same held-out part (same seed, split and ``test_size``; the
    ceiling tree's draws skipped when there is one). A sweep of the tree's settings leaves this
    stage, by far the slower of the two (libsvm), cached.

    Parameters
    ----------
    seed : int
        The project's seed (params ``seed``).
    datasets : tuple of str
        The training datasets (``sample_training.datasets``).
    test_size : float, in (0, 1)
        The tree's held-out fraction (``train_classifier.test_size``).
    ceiling_datasets : tuple of str
        ``train_classifier.ceiling_datasets``: whether the tree stage fitted a ceiling tree first
        on the same seed, whose draws this stage skips.
    svm_max_train : int, rows
        The SVM trains on a stratified sample of at most this many rows (libsvm is quadratic).
    """

    GROUP = "compare_classifiers"

    seed: int = integer(low=0, param="seed")
    datasets: tuple = names(param="sample_training.datasets")
    test_size: float = number(low=0, high=1, low_open=True, high_open=True, param="train_classifier.test_size")
    ceiling_datasets: tuple = names(param="train_classifier.ceiling_datasets")
    svm_max_train: int = integer(low=1, unit="rows")

@dataclass(frozen=True)
class ClassifyPoints(Settings):
    """Settings of the ``classify_points`` stage (params group ``classify_points``).

    The classifier and its feature list come from ``train_classifier``'s model file; these say
    which of its two trees classifies a point (see :func:`ceiling_cover` and :func:`classify`).

    Parameters
    ----------
    cover_cell : float, metres
        Side of the plan cells whose highest points are looked at.
    cover_radius : float, metres
        The cells within this distance along each axis of a point's cell are its surroundings.
    ceiling_normal_z : float, in [-1, 0]
        A cell's highest point is a ceiling when its normal, oriented toward the scanner, has a
        z of at most this: a surface seen from below.
    min_ceiling_cover : float, in [0, 1]
        Points whose surroundings have at least this share of ceiling cells are classified by
        the ceiling tree, the others by the tree of every training dataset.
    """

    GROUP = "classify_points"

    cover_cell: float = number(low=0, low_open=True, unit="m")
    cover_radius: float = number(low=0, unit="m")
    ceiling_normal_z: float = number(low=-1, high=0)
    min_ceiling_cover: float = number(low=0, high=1)


# ---------------------------------------------------------------------------------------------
# Features
# ---------------------------------------------------------------------------------------------


def check_feature_columns(points: pd.DataFrame, feature_names: Sequence[str], name: str = "feature table") -> None:
    """Raise :class:`SchemaError` unless every named feature is a column of ``points``."""
    if not feature_names:
        raise ParamsError("the list of feature names is empty: set compute_features.features in params.yaml")
    missing = [f for f in feature_names if f not in points.columns]
    if missing:
        have = ", ".join(c for c in points.columns if c not in (*XYZ, "gt_class")) or "none"
        raise SchemaError(
            f"{name} has no feature column {', '.join(missing)} (has: {have}); compute the features "
            f"{', '.join(feature_names)} (compute_features.features) or retrain the classifier on the ones it has"
        )


def feature_matrix(points: pd.DataFrame, feature_names: Sequence[str]) -> np.ndarray:
    """The named feature columns as a float32 array of shape (n, len(feature_names)).

    float32 is what scikit-learn's trees compute in, so prediction makes no further copy.
    """
    return points.loc[:, list(feature_names)].to_numpy(dtype=np.float32)


def undefined_features(features: np.ndarray) -> np.ndarray:
    """Rows of a feature matrix with any NaN or infinite value, as a boolean array of shape (n,).

    >>> undefined_features(np.array([[0.1, 0.2], [np.nan, 0.3]]))
    array([False,  True])
    """
    return ~np.isfinite(features).all(axis=1)


def class_counts(codes) -> dict[str, int]:
    """Number of points of each of the four classes in an array of class codes."""
    codes = np.asarray(codes).astype(np.int64, copy=False)
    counts = np.bincount(codes[(codes >= 0) & (codes < len(CLASSES))], minlength=len(CLASSES))
    return {name: int(counts[c]) for c, name in enumerate(CLASSES)}


# ---------------------------------------------------------------------------------------------
# Training data
# ---------------------------------------------------------------------------------------------


def sample_training(
    features_df: pd.DataFrame,
    rng: np.random.Generator,
    *,
    settings: SampleTraining,
    name: str = "feature table",
) -> pd.DataFrame:
    """A seeded sample of labelled points, at most ``per_class`` of each of the four classes.

    Eligible are the points whose ``gt_class`` is one of the four classes (never ``OUTLIER``
    or ``UNLABELLED``) and whose features are all defined: the classifier learns nothing from
    a NaN, and :func:`classify` handles those points by rule. A class with more eligible points
    than ``per_class`` is sampled without replacement; a rarer class keeps all of them.

    Parameters
    ----------
    features_df : DataFrame
        A feature table: x, y, z, gt_class and the feature columns.
    rng : numpy.random.Generator
        The only source of randomness: the same generator state gives the same rows.
    settings : SampleTraining
        ``per_class``, the cap on the rows of each class, and the feature columns to keep
        (``feature_names``, in model order).
    name : str
        What to call the table in error messages (usually the dataset name).

    Returns
    -------
    DataFrame
        Columns x, y, z, the features, gt_class; rows grouped by class (in code order) and in
        input order within a class; index ``0..m-1``. x, y, z are kept so the sample is a
        valid point table that can be looked at.

    Raises
    ------
    SchemaError
        If ``features_df`` has no ``gt_class`` column or lacks a feature column.
    EmptyInputError
        If no point is eligible.
    """
    per_class, feature_names = settings.per_class, settings.feature_names
    if "gt_class" not in features_df.columns:
        raise SchemaError(
            f"{name} has no gt_class column: training needs ground truth; list only labelled datasets "
            "in sample_training.datasets (datasets.NAME.labels says where a scan's labels come from)"
        )
    check_feature_columns(features_df, feature_names, name=name)

    gt = features_df["gt_class"].to_numpy().astype(np.int64, copy=False)
    defined = ~undefined_features(feature_matrix(features_df, feature_names))
    chosen = []
    for code in _CODES:
        candidates = np.flatnonzero((gt == code) & defined)
        if candidates.size > per_class:
            # Sorting keeps input order within a class, so the file does not depend on draw order.
            candidates = np.sort(rng.choice(candidates, size=per_class, replace=False))
        chosen.append(candidates)
    rows = np.concatenate(chosen)
    if rows.size == 0:
        n_labelled = int(np.isin(gt, _CODES).sum())
        raise EmptyInputError(
            f"{name} has no point labelled ceiling, floor, wall or clutter with defined features "
            f"({n_labelled} labelled, {int((~defined).sum())} with undefined features): it cannot be a "
            "training dataset; remove it from sample_training.datasets"
        )
    columns = [c for c in XYZ if c in features_df.columns] + list(feature_names) + ["gt_class"]
    return features_df.iloc[rows][columns].reset_index(drop=True)


def training_features(table: pd.DataFrame) -> list[str]:
    """The feature columns of a training table written by the sample_training stage, in order.

    Every column but x, y, z, gt_class and dataset is a feature: sample_training writes exactly
    those, so the list always matches what was sampled.
    """
    return [c for c in table.columns if c not in TRAINING_NON_FEATURES]


def combine_training_tables(tables: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Concatenate per-dataset training tables that agree on their feature columns.

    Parameters
    ----------
    tables : mapping of str to DataFrame
        Dataset name to its sample (as written by sample_training), in the order wanted.

    Returns
    -------
    DataFrame
        All rows, with a ``dataset`` column (set from the mapping's keys where missing).

    Raises
    ------
    EmptyInputError
        If there are no tables.
    SchemaError
        If two tables have different feature columns, or one has no gt_class.
    """
    if not tables:
        raise EmptyInputError("no training tables: run sample_training for the datasets in sample_training.datasets")
    parts = []
    reference_name, reference = None, None
    for name, table in tables.items():
        if "gt_class" not in table.columns:
            raise SchemaError(f"training table {name} has no gt_class column: rerun sample_training for it")
        features = training_features(table)
        if reference is None:
            reference_name, reference = name, features
        elif features != reference:
            raise SchemaError(
                f"training tables {reference_name} and {name} have different features "
                f"({', '.join(reference)} vs {', '.join(features)}): rerun sample_training for every dataset"
            )
        part = table if "dataset" in table.columns else table.assign(dataset=name)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def read_training_samples(folder: str | os.PathLike, names: Sequence[str]) -> tuple[pd.DataFrame, list[str]]:
    """The training samples ``folder/NAME.parquet`` of the datasets ``names``, joined
    (:func:`combine_training_tables`), and their feature columns (:func:`training_features`).

    Only the datasets listed are read: a sample left behind by a dataset since removed is ignored.

    Raises
    ------
    EmptyInputError
        If ``names`` is empty.
    """
    if not names:
        raise EmptyInputError("sample_training.datasets in params.yaml is empty: list the labelled datasets to train on")
    tables = {name: read_points(Path(folder) / f"{name}.parquet", required=("gt_class",)) for name in names}
    for name, table in tables.items():
        log.info("read %s: %d rows", name, len(table))
    table = combine_training_tables(tables)
    return table, training_features(table)

# ---------------------------------------------------------------------------------------------
# Training
# ---------------------------------------------------------------------------------------------


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def _digest(X: np.ndarray, y: np.ndarray) -> str:
    """A short digest of rows and their classes: equal digests, the same rows in the same order."""
    digest = hashlib.sha256(np.ascontiguousarray(X).tobytes())
    digest.update(np.ascontiguousarray(y).tobytes())
    return digest.hexdigest()[:16]


def draw_seeds(rng: np.random.Generator) -> tuple[int, int, int, int, int]:
    """The seeds of one :func:`train_classifiers` call, drawn in a fixed order: split, tree, SVM,
    SVM subsample, class-weight validation. A stage that must split rows as an earlier fit on the
    same ``rng`` did (``compare_classifiers`` after the ceiling tree) draws past it with this."""
    return tuple(_seed(rng) for _ in range(5))


def _candidates(key: str, settings, seed: int | None) -> dict:
    """Factories of each model without and with class balancing, "none" first (it wins ties)."""
    if key == "decision_tree":
        criterion, max_depth, min_samples_leaf = settings.criterion, settings.max_depth, settings.min_samples_leaf

        def make(weight):
            return DecisionTreeClassifier(
                criterion=criterion, max_depth=max_depth, min_samples_leaf=min_samples_leaf, class_weight=weight,
                random_state=seed,
            )

    elif key == "gaussian_nb":

        def make(weight):
            # Class weights only rescale each class's total weight in naive Bayes, i.e. its prior.
            return GaussianNB(priors=None if weight is None else np.full(len(CLASSES), 1.0 / len(CLASSES)))

    else:

        def make(weight):
            # The sigmoid kernel needs comparable feature scales; the paper also normalises them.
            return make_pipeline(StandardScaler(), SVC(kernel="sigmoid", class_weight=weight, random_state=seed))

    return {"none": lambda: make(None), "balanced": lambda: make("balanced")}


def _stratified_split(X, y, seed, what, **size):
    """``train_test_split`` stratified by ``y``, its refusal of tiny parts turned into advice."""
    try:
        return train_test_split(X, y, stratify=y, random_state=seed, **size)
    except ValueError as exc:
        raise EmptyInputError(
            f"cannot split {y.size} rows for {what} with every class in every part ({exc}); use more "
            "training rows (sample_training.per_class) or a less extreme train_classifier.test_size / svm_max_train"
        ) from exc


def _choose_weighting(candidates: dict, X: np.ndarray, y: np.ndarray, test_size: float, seed: int):
    """Pick the candidate with the best macro F1 on an inner, stratified split of (X, y)."""
    X_fit, X_val, y_fit, y_val = _stratified_split(X, y, seed, "the class-weight validation", test_size=test_size)
    scores = {}
    for weighting, make in candidates.items():
        scores[weighting] = classification_metrics(y_val, make().fit(X_fit, y_fit).predict(X_val))["macro_f1"]
    best = max(scores, key=scores.__getitem__)  # max keeps the first of equals: "none" on a tie
    return best, scores


def train_classifiers(
    table: pd.DataFrame,
    feature_names: Sequence[str],
    rng: np.random.Generator,
    *,
    settings: TrainClassifier,
    models: Sequence[str] = ("decision_tree",),
) -> tuple[dict, dict]:
    """Fit the decision tree and/or the two comparison models of Table 6; score them on held-out data.

    The labelled rows are split once, stratified by class, into a training and a test part
    (``test_size``, 0.2 in the paper). Each model chooses between plain fitting and balanced
    class weights on an inner split of its training rows (see the module docstring), is
    refitted on them with the choice, and is scored on the same test part.

    The SVM (libsvm, at least quadratic in the number of rows, and as slow to predict as it has
    support vectors) is trained on a stratified subsample of at most ``svm_max_train`` of the
    training rows; the report says so. It is scored on the full test part, like the others.

    Parameters
    ----------
    table : DataFrame
        Rows with the feature columns and gt_class (and optionally dataset), e.g. from
        :func:`combine_training_tables`. Rows whose gt_class is not one of the four classes, or
        with an undefined feature, are left out (and counted in the report).
    feature_names : sequence of str
        Feature columns, in model order.
    rng : numpy.random.Generator
        The only source of randomness (splits, subsample, the tree's tie-breaking).
    settings : TrainClassifier or CompareClassifiers
        ``test_size`` (the fraction held out for testing, also that of the inner validation
        split that chooses the class weighting); for the tree (a :class:`TrainClassifier`)
        ``criterion``, ``max_depth`` and ``min_samples_leaf`` (fewest training rows in a leaf:
        one or two rows are a guess about a corner of feature space the training scans barely
        reach, and a real scan can land there in thousands); for the SVM (a
        :class:`CompareClassifiers`) ``svm_max_train`` (cap on its training rows).
    models : sequence of str
        Which of :data:`MODELS` to fit: the tree (the default) or :data:`COMPARED`, or all three
        with settings that have both kinds' fields. The seeds are drawn alike either way, so the
        split and each model are the same whichever others are fitted beside it; the report's
        ``split.test_rows`` (a digest of the held-out rows) shows two reports scored the same rows.

    Returns
    -------
    models : dict
        ``"decision_tree"``, ``"gaussian_nb"``, ``"svm"`` (a scaler + SVC pipeline), fitted on
        integer class codes 0..3 from float32 feature arrays.
    report : dict
        JSON-ready: features, classes, row and class counts (all, train, test, per dataset),
        the split, the class-balance decisions, and for every model its test scores (see
        :func:`orthobim.evaluate.classification_metrics`), chosen weighting and the validation
        scores behind it; for the tree also depth, n_leaves and feature_importances.

    Raises
    ------
    SchemaError
        If a feature column or gt_class is missing.
    EmptyInputError
        If a class has fewer than :data:`MIN_ROWS_PER_CLASS` usable rows, or a split leaves a
        part without some class.
    """
    test_size = settings.test_size
    if "gt_class" not in table.columns:
        raise SchemaError("the training table has no gt_class column: rerun sample_training")
    check_feature_columns(table, feature_names, name="the training table")
    feature_names = list(feature_names)

    X_all = feature_matrix(table, feature_names)
    y_all = table["gt_class"].to_numpy().astype(np.int64, copy=False)
    is_class = np.isin(y_all, _CODES)
    defined = ~undefined_features(X_all)
    keep = is_class & defined
    X, y = X_all[keep], y_all[keep].astype(np.int8)
    counts = class_counts(y)
    too_few = {name: n for name, n in counts.items() if n < MIN_ROWS_PER_CLASS}
    if too_few:
        raise EmptyInputError(
            "the training table has too few rows of "
            + ", ".join(f"{name} ({n})" for name, n in too_few.items())
            + f": every class needs at least {MIN_ROWS_PER_CLASS} for the stratified splits; add labelled "
            "datasets to sample_training.datasets or raise sample_training.per_class"
        )

    wanted = list(models)
    unknown = [key for key in wanted if key not in MODELS]
    if unknown:
        raise ValueError(f"unknown models {unknown}; the models are {', '.join(MODELS)}")

    # Every seed is drawn up front, in a fixed order, so one model's settings never shift another's.
    split_seed, tree_seed, svm_seed, subsample_seed, inner_seed = draw_seeds(rng)
    X_train, X_test, y_train, y_test = _stratified_split(X, y, split_seed, "the test split", test_size=test_size)
    log.info("split %d rows into %d training and %d test rows (stratified)", y.size, y_train.size, y_test.size)

    svm_rows = y_train.size
    X_svm, y_svm = X_train, y_train
    if "svm" in wanted and y_train.size > settings.svm_max_train:
        X_svm, _, y_svm, _ = _stratified_split(
            X_train, y_train, subsample_seed, "the SVM's subsample", train_size=settings.svm_max_train
        )
        svm_rows = y_svm.size

    seeds = {"decision_tree": tree_seed, "gaussian_nb": None, "svm": svm_seed}  # naive Bayes draws nothing
    fit_data = {"decision_tree": (X_train, y_train), "gaussian_nb": (X_train, y_train), "svm": (X_svm, y_svm)}
    models, model_reports = {}, {}
    for key in wanted:
        label = MODELS[key]
        Xk, yk = fit_data[key]
        candidates = _candidates(key, settings, seeds[key])
        log.info("%s: choosing the class weighting on an inner split of %d rows", label, yk.size)
        weighting, validation = _choose_weighting(candidates, Xk, yk, test_size, inner_seed)
        model = candidates[weighting]().fit(Xk, yk)
        metrics = classification_metrics(y_test, model.predict(X_test))
        log.info(
            "%s: class weights %s (validation macro F1: %s); test overall accuracy %.3f, macro F1 %.3f",
            label, weighting, ", ".join(f"{k} {v:.3f}" for k, v in validation.items()),
            metrics["overall_accuracy"], metrics["macro_f1"],
        )
        models[key] = model
        model_reports[key] = {
            "name": label,
            "class_weight": weighting,
            "class_weight_validation_macro_f1": validation,
            "n_train": int(yk.size),
            "train_class_counts": class_counts(yk),
            "test": metrics,
        }

    if "decision_tree" in models:
        _describe_tree(model_reports["decision_tree"], models["decision_tree"], settings, feature_names)
    if "svm" in models:
        model_reports["svm"].update(
            kernel="sigmoid",
            standardized=True,
            subsampled=bool(svm_rows < y_train.size),
            svm_max_train=int(settings.svm_max_train),
            note=(
                f"trained on a stratified subsample of {svm_rows} of the {y_train.size} training rows "
                "(libsvm is at least quadratic in the rows); scored on the full test part"
            ),
        )

    report = {
        "pipeline_model": "decision_tree",
        "features": feature_names,
        "classes": list(CLASSES),
        "sklearn_version": sklearn.__version__,
        "n_rows": int(len(table)),
        "n_used": int(y.size),
        "n_left_out": {
            "not_one_of_the_four_classes": int((~is_class).sum()),
            "undefined_features": int((is_class & ~defined).sum()),
        },
        "class_counts": {"used": counts, "train": class_counts(y_train), "test": class_counts(y_test)},
        "split": {
            "test_size": float(test_size),
            "stratified": True,
            "n_train": int(y_train.size),
            "n_test": int(y_test.size),
            "test_rows": _digest(X_test, y_test),
        },
        "class_balance": (
            "sample_training caps every class at sample_training.per_class rows per dataset; each model "
            "then chose plain or balanced class weights by macro F1 on an inner split of its training rows "
            "(never the test part). The test part has the capped pool's class mix, not a scan's."
        ),
        "overall_accuracy": {key: model_reports[key]["test"]["overall_accuracy"] for key in models},
        "macro_f1": {key: model_reports[key]["test"]["macro_f1"] for key in models},
        "models": model_reports,
    }
    if "dataset" in table.columns:
        used = table.loc[keep, ["dataset", "gt_class"]]
        report["datasets"] = {
            str(name): class_counts(group["gt_class"].to_numpy()) for name, group in used.groupby("dataset", sort=True)
        }
    return models, report


def train_ceiling_tree(table: pd.DataFrame, feature_names: Sequence[str], rng: np.random.Generator, *,
                       settings: TrainClassifier) -> tuple[DecisionTreeClassifier | None, dict | None]:
    """The tree for points under a seen ceiling: fitted on the rows of ``settings.ceiling_datasets`` only.

    As :func:`train_classifiers`' decision tree (the same settings, split and class-weight
    choice), on those rows of ``table`` (a ``dataset`` column names each row's). Returns
    ``(None, None)`` when ``ceiling_datasets`` is empty; else the tree and its report: the
    datasets, their class counts, the split and the tree's test scores.
    """
    chosen = list(settings.ceiling_datasets)
    if not chosen:
        return None, None
    if "dataset" not in table.columns:
        raise SchemaError("the training table has no dataset column: the ceiling tree trains on some datasets' rows")
    rows = table[table["dataset"].isin(chosen)]
    trees, report = train_classifiers(rows, feature_names, rng, settings=settings, models=("decision_tree",))
    return trees["decision_tree"], {
        "datasets": chosen, "n_used": report["n_used"], "split": report["split"],
        "class_counts_per_dataset": report.get("datasets", {}), **report["models"]["decision_tree"],
    }


def _describe_tree(report: dict, tree, settings: TrainClassifier, feature_names: Sequence[str]) -> None:
    report.update(
        criterion=settings.criterion,
        max_depth=settings.max_depth,
        min_samples_leaf=int(settings.min_samples_leaf),
        depth=int(tree.get_depth()),
        n_leaves=int(tree.get_n_leaves()),
        feature_importances={f: float(v) for f, v in zip(feature_names, tree.feature_importances_)},
    )


# ---------------------------------------------------------------------------------------------
# The model file
# ---------------------------------------------------------------------------------------------


def save_classifier(path: str | os.PathLike, model, feature_names: Sequence[str], ceiling_model=None) -> None:
    """Write the pipeline's classifier and what it needs to be applied, atomically.

    The file is a joblib dump of ``{"model", "ceiling_model", "features", "classes",
    "sklearn_version"}``: the fitted tree of every training dataset, the tree for points under
    a seen ceiling (or None: the first tree everywhere), their feature columns in order, the
    class names of codes 0..3, and the scikit-learn version that made them (a different version
    may unpickle them differently).
    """
    bundle = {
        "model": model,
        "ceiling_model": ceiling_model,
        "features": list(feature_names),
        "classes": list(CLASSES),
        "sklearn_version": sklearn.__version__,
    }
    _check_bundle(bundle, Path(path))
    with atomic_path(path) as tmp:
        joblib.dump(bundle, tmp)


def _check_bundle(bundle, path: Path) -> None:
    fix = "delete it and rerun train_classifier (dvc repro train_classifier)"
    if not isinstance(bundle, dict) or any(key not in bundle for key in _MODEL_FILE_KEYS):
        keys = ", ".join(_MODEL_FILE_KEYS)
        raise ScanReadError(f"{path} is not an orthobim classifier file (needs keys {keys}); {fix}")
    features = bundle["features"]
    if not isinstance(features, list) or not features or not all(isinstance(f, str) for f in features):
        raise ScanReadError(f"{path}: its feature list {features!r} is not a list of column names; {fix}")
    if list(bundle["classes"]) != list(CLASSES):
        raise ScanReadError(f"{path}: its classes {bundle['classes']!r} are not {list(CLASSES)!r}; {fix}")
    for key in ("model", "ceiling_model"):
        model = bundle.get(key)
        if model is None and key == "ceiling_model":
            continue
        if not hasattr(model, "predict") or getattr(model, "n_features_in_", None) != len(features):
            raise ScanReadError(f"{path}: its {key} is not a fitted classifier of {len(features)} features; {fix}")
        codes = np.asarray(getattr(model, "classes_", []))
        if codes.size == 0 or not np.isin(codes, _CODES).all():
            raise ScanReadError(f"{path}: its {key} predicts codes {codes.tolist()}, not the class codes 0..3; {fix}")


def load_classifier(path: str | os.PathLike) -> dict:
    """Read and check a model file written by :func:`save_classifier`.

    Only load model files you made: a joblib file is a pickle and can run code when loaded.

    Returns
    -------
    dict
        ``model``, ``ceiling_model`` (None in a file of one tree, older ones included),
        ``features``, ``classes``, ``sklearn_version``.

    Raises
    ------
    ScanReadError
        If the file is missing, unreadable, or not a classifier file.
    """
    path = Path(path)
    if not path.is_file():
        raise ScanReadError(f"{path} does not exist: run train_classifier first (dvc repro train_classifier)")
    try:
        bundle = joblib.load(path)
    except Exception as exc:  # unpickling a damaged file can fail in many ways; all mean the same
        raise ScanReadError(
            f"{path} is not a readable classifier file ({type(exc).__name__}: {exc}); "
            "delete it and rerun train_classifier (dvc repro train_classifier)"
        ) from exc
    _check_bundle(bundle, path)
    bundle.setdefault("ceiling_model", None)
    if bundle["sklearn_version"] != sklearn.__version__:
        log.warning(
            "%s was made with scikit-learn %s, this is %s: retrain it if its predictions look wrong",
            path, bundle["sklearn_version"], sklearn.__version__,
        )
    return bundle


# ---------------------------------------------------------------------------------------------
# Classification
# ---------------------------------------------------------------------------------------------


def ceiling_cover(points: pd.DataFrame, *, settings: ClassifyPoints) -> np.ndarray:
    """How much ceiling was seen around each point: the evidence that picks its tree.

    Each storey's plan is cut into square cells of ``cover_cell``; a cell is a ceiling cell
    when its highest point faces down (oriented normal z at most ``ceiling_normal_z``: a
    surface the scanner saw from below). A point's cover is the share of ceiling cells among
    the occupied cells within ``cover_radius`` of its own along each axis, in its storey. Under
    a scanned ceiling it is 1; where the ceiling was cropped away or never scanned, the highest
    points are desks, floors and the cut edges of walls, and it is 0.

    Parameters
    ----------
    points : DataFrame
        A feature table: x, y, z and the oriented normal's ``nz`` (compute_features writes
        both), and ``storey`` when there are several storeys.
    settings : ClassifyPoints
        ``cover_cell``, ``cover_radius`` and ``ceiling_normal_z``.

    Returns
    -------
    ndarray of float, shape (n,)
        Each point's cover, in [0, 1].
    """
    from scipy.ndimage import uniform_filter

    missing = [c for c in (*XYZ, "nz") if c not in points.columns]
    if missing:
        raise SchemaError(f"the feature table has no {', '.join(missing)} column: rerun compute_features")
    cover = np.zeros(len(points))
    if not len(points):
        return cover
    storey = points["storey"].to_numpy() if "storey" in points.columns else np.zeros(len(points), np.int64)
    reach = int(round(settings.cover_radius / settings.cover_cell))
    xy_all, z_all = points[["x", "y"]].to_numpy(), points["z"].to_numpy()
    faces_down = points["nz"].to_numpy() <= settings.ceiling_normal_z
    for s in np.unique(storey):
        rows = np.flatnonzero(storey == s)
        xy = xy_all[rows]
        ij = np.floor((xy - xy.min(axis=0)) / settings.cover_cell).astype(np.int64)
        shape = ij.max(axis=0) + 1
        cell = ij[:, 0] * shape[1] + ij[:, 1]
        order = np.lexsort((z_all[rows], cell))  # by cell, then height: each cell's last is its top
        top = order[np.r_[cell[order][1:] != cell[order][:-1], True]]
        occupied = np.zeros(shape, np.float32)
        ceiling = np.zeros(shape, np.float32)
        occupied.flat[cell[top]] = 1.0
        ceiling.flat[cell[top]] = faces_down[rows[top]]
        # means over the same window, so their ratio is the ceiling share of the occupied cells
        size = 2 * reach + 1
        seen = uniform_filter(ceiling, size, mode="constant")
        there = uniform_filter(occupied, size, mode="constant")
        share = np.clip(seen / np.maximum(there, np.float32(1e-12)), 0.0, 1.0)
        cover[rows] = share.flat[cell]
    return cover


def classify(
    points: pd.DataFrame, model_bundle: Mapping, *, cover: np.ndarray | None = None, min_ceiling_cover: float = 0.5,
) -> pd.DataFrame:
    """Give every point a class: ceiling, floor, wall or clutter (codes 0..3).

    Points with an undefined feature (NaN or infinite: too few neighbours for a covariance)
    get :data:`UNDEFINED_FEATURES_CLASS`, clutter, without being shown to the model.

    Parameters
    ----------
    points : DataFrame
        A feature table with every column in ``model_bundle["features"]``.
    model_bundle : mapping
        As returned by :func:`load_classifier`.
    cover : ndarray of float, shape (n,), optional
        Each point's :func:`ceiling_cover`. Where it is at least ``min_ceiling_cover``, the
        bundle's ``ceiling_model`` classifies the point; elsewhere, or without ``cover`` or a
        ceiling model, its ``model`` does.
    min_ceiling_cover : float
        See ``cover``.

    Returns
    -------
    DataFrame
        ``points`` with a ``class`` column (int8), replacing any existing one.

    Raises
    ------
    SchemaError
        If a feature column the model needs is missing.
    """
    features = list(model_bundle["features"])
    check_feature_columns(points, features, name="the feature table")
    X = feature_matrix(points, features)
    defined = ~undefined_features(X)
    codes = np.full(len(points), int(UNDEFINED_FEATURES_CLASS), dtype=np.int8)
    ceiling_model = model_bundle.get("ceiling_model")
    under = np.zeros(len(points), bool)
    if ceiling_model is not None and cover is not None:
        if len(cover) != len(points):
            raise ValueError(f"cover has {len(cover)} values for {len(points)} points")
        under = np.asarray(cover) >= min_ceiling_cover
    for model, rows in ((model_bundle["model"], defined & ~under), (ceiling_model, defined & under)):
        if rows.any():  # scikit-learn refuses an empty array
            codes[rows] = model.predict(X[rows]).astype(np.int8)
    return points.assign(**{"class": codes})


def classify_points(points: pd.DataFrame, model_bundle: Mapping, *, settings: ClassifyPoints) -> tuple[pd.DataFrame, np.ndarray | None]:
    """The ``classify_points`` stage's work: :func:`classify` with each point's tree chosen by its
    :func:`ceiling_cover` (measured only when the model file has a ceiling tree).

    Returns
    -------
    classified : DataFrame
        ``points`` with a ``class`` column.
    cover : ndarray or None
        Each point's ceiling cover, or None for a model file of one tree.
    """
    cover = ceiling_cover(points, settings=settings) if model_bundle.get("ceiling_model") is not None else None
    return classify(points, model_bundle, cover=cover, min_ceiling_cover=settings.min_ceiling_cover), cover


def tree_choices(cover: np.ndarray | None, storey, min_ceiling_cover: float, n: int) -> dict:
    """Which tree :func:`classify` gave how many of ``n`` points, in all and per storey (JSON-ready).

    ``cover`` is None when the model file has one tree (every point took it); ``storey`` is the
    points' storey ids, or None.
    """
    under = np.zeros(n, bool) if cover is None else np.asarray(cover) >= min_ceiling_cover
    storey = np.zeros(n, np.int64) if storey is None else np.asarray(storey)
    per_storey = {}
    for s in np.unique(storey):
        m = storey == s
        per_storey[str(int(s))] = {
            "points": int(m.sum()),
            "ceiling": int(under[m].sum()),
            "mean_cover": None if cover is None else float(np.asarray(cover)[m].mean()),
        }
    return {"ceiling": int(under.sum()), "every_dataset": int(n - under.sum()), "storeys": per_storey}
