"""Per-point classification into ceiling, floor, wall and clutter (section 3.3.1).

The paper classifies every point with a decision tree (entropy criterion, maximum depth 10)
on a few local geometric features (planarity, verticality, n_z, normal change rate), trained
on an 80/20 split of labelled scans, and compares it with Gaussian naive Bayes and an SVM with
a sigmoid kernel (Table 6). Here the steps are:

1. :func:`sample_training` draws a capped, seeded sample of labelled points from one dataset;
2. :func:`combine_training_tables` joins the samples of all training datasets;
3. :func:`train_classifiers` splits, fits the three models and scores them on the held-out
   part; the tree is the pipeline's model, the other two are the comparison;
4. :func:`save_classifier` / :func:`load_classifier` write and read the tree's model file;
5. :func:`classify` gives every point of a feature table a class.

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
from orthobim.io import atomic_path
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
    svm_max_train : int, rows
        The Table 6 SVM trains on a stratified sample of at most this many rows.
    """

    GROUP = "train_classifier"

    seed: int = integer(low=0, param="seed")
    datasets: tuple = names(param="sample_training.datasets")
    criterion: str = choice(*_CRITERIA)
    max_depth: int | None = integer(low=1, nullable=True)
    min_samples_leaf: int = integer(low=1, unit="rows")
    test_size: float = number(low=0, high=1, low_open=True, high_open=True)
    svm_max_train: int = integer(low=1, unit="rows")


@dataclass(frozen=True)
class ClassifyPoints(Settings):
    """Settings of the ``classify_points`` stage: none (params group ``classify_points: {}``).

    The classifier and its feature list come from ``train_classifier``'s model file.
    """

    GROUP = "classify_points"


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


# ---------------------------------------------------------------------------------------------
# Training
# ---------------------------------------------------------------------------------------------


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def _candidates(key: str, criterion: str, max_depth: int | None, seed: int | None, min_samples_leaf: int) -> dict:
    """Factories of each model without and with class balancing, "none" first (it wins ties)."""
    if key == "decision_tree":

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
) -> tuple[dict, dict]:
    """Fit the decision tree and the two comparison models of Table 6; score them on held-out data.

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
    settings : TrainClassifier
        ``criterion`` and ``max_depth`` of the tree, ``min_samples_leaf`` (fewest training
        rows in a leaf: one or two rows are a guess about a corner of feature space the
        training scans barely reach, and a real scan can land there in thousands),
        ``test_size`` (the fraction held out for testing, also that of the inner validation
        split that chooses the class weighting) and ``svm_max_train`` (cap on the SVM's
        training rows).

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
    criterion, max_depth, test_size = settings.criterion, settings.max_depth, settings.test_size
    svm_max_train, min_samples_leaf = settings.svm_max_train, settings.min_samples_leaf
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

    # Every seed is drawn up front, in a fixed order, so one model's settings never shift another's.
    split_seed, tree_seed, svm_seed, subsample_seed, inner_seed = (_seed(rng) for _ in range(5))
    X_train, X_test, y_train, y_test = _stratified_split(X, y, split_seed, "the test split", test_size=test_size)
    log.info("split %d rows into %d training and %d test rows (stratified)", y.size, y_train.size, y_test.size)

    svm_rows = y_train.size
    X_svm, y_svm = X_train, y_train
    if y_train.size > svm_max_train:
        X_svm, _, y_svm, _ = _stratified_split(
            X_train, y_train, subsample_seed, "the SVM's subsample", train_size=svm_max_train
        )
        svm_rows = y_svm.size

    seeds = {"decision_tree": tree_seed, "gaussian_nb": None, "svm": svm_seed}  # naive Bayes draws nothing
    fit_data = {"decision_tree": (X_train, y_train), "gaussian_nb": (X_train, y_train), "svm": (X_svm, y_svm)}
    models, model_reports = {}, {}
    for key, label in MODELS.items():
        Xk, yk = fit_data[key]
        candidates = _candidates(key, criterion, max_depth, seeds[key], min_samples_leaf)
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

    tree = models["decision_tree"]
    model_reports["decision_tree"].update(
        criterion=criterion,
        max_depth=max_depth,
        min_samples_leaf=int(min_samples_leaf),
        depth=int(tree.get_depth()),
        n_leaves=int(tree.get_n_leaves()),
        feature_importances={f: float(v) for f, v in zip(feature_names, tree.feature_importances_)},
    )
    model_reports["svm"].update(
        kernel="sigmoid",
        standardized=True,
        subsampled=bool(svm_rows < y_train.size),
        svm_max_train=int(svm_max_train),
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
        },
        "class_balance": (
            "sample_training caps every class at sample_training.per_class rows per dataset; each model "
            "then chose plain or balanced class weights by macro F1 on an inner split of its training rows "
            "(never the test part). The test part has the capped pool's class mix, not a scan's."
        ),
        "overall_accuracy": {key: model_reports[key]["test"]["overall_accuracy"] for key in MODELS},
        "macro_f1": {key: model_reports[key]["test"]["macro_f1"] for key in MODELS},
        "models": model_reports,
    }
    if "dataset" in table.columns:
        used = table.loc[keep, ["dataset", "gt_class"]]
        report["datasets"] = {
            str(name): class_counts(group["gt_class"].to_numpy()) for name, group in used.groupby("dataset", sort=True)
        }
    return models, report


# ---------------------------------------------------------------------------------------------
# The model file
# ---------------------------------------------------------------------------------------------


def save_classifier(path: str | os.PathLike, model, feature_names: Sequence[str]) -> None:
    """Write the pipeline's classifier and what it needs to be applied, atomically.

    The file is a joblib dump of ``{"model", "features", "classes", "sklearn_version"}``:
    the fitted estimator, its feature columns in order, the class names of codes 0..3, and the
    scikit-learn version that made it (a different version may unpickle it differently).
    """
    bundle = {
        "model": model,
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
    features, model = bundle["features"], bundle["model"]
    if not isinstance(features, list) or not features or not all(isinstance(f, str) for f in features):
        raise ScanReadError(f"{path}: its feature list {features!r} is not a list of column names; {fix}")
    if list(bundle["classes"]) != list(CLASSES):
        raise ScanReadError(f"{path}: its classes {bundle['classes']!r} are not {list(CLASSES)!r}; {fix}")
    if not hasattr(model, "predict") or getattr(model, "n_features_in_", None) != len(features):
        raise ScanReadError(f"{path}: its model is not a fitted classifier of {len(features)} features; {fix}")
    codes = np.asarray(getattr(model, "classes_", []))
    if codes.size == 0 or not np.isin(codes, _CODES).all():
        raise ScanReadError(f"{path}: its model predicts codes {codes.tolist()}, not the class codes 0..3; {fix}")


def load_classifier(path: str | os.PathLike) -> dict:
    """Read and check a model file written by :func:`save_classifier`.

    Only load model files you made: a joblib file is a pickle and can run code when loaded.

    Returns
    -------
    dict
        ``model``, ``features``, ``classes``, ``sklearn_version``.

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
    if bundle["sklearn_version"] != sklearn.__version__:
        log.warning(
            "%s was made with scikit-learn %s, this is %s: retrain it if its predictions look wrong",
            path, bundle["sklearn_version"], sklearn.__version__,
        )
    return bundle


# ---------------------------------------------------------------------------------------------
# Classification
# ---------------------------------------------------------------------------------------------


def classify(points: pd.DataFrame, model_bundle: Mapping) -> pd.DataFrame:
    """Give every point a class: ceiling, floor, wall or clutter (codes 0..3).

    Points with an undefined feature (NaN or infinite: too few neighbours for a covariance)
    get :data:`UNDEFINED_FEATURES_CLASS`, clutter, without being shown to the model.

    Parameters
    ----------
    points : DataFrame
        A feature table with every column in ``model_bundle["features"]``.
    model_bundle : mapping
        As returned by :func:`load_classifier`.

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
    undefined = undefined_features(X)
    codes = np.full(len(points), int(UNDEFINED_FEATURES_CLASS), dtype=np.int8)
    if (~undefined).any():  # scikit-learn refuses an empty array
        codes[~undefined] = model_bundle["model"].predict(X[~undefined]).astype(np.int8)
    return points.assign(**{"class": codes})
