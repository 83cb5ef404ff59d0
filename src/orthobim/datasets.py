"""The project's datasets: the scans listed in params.yaml, and adding a user's own scan.

A dataset NAME is an entry under ``datasets:`` in params.yaml plus a folder of raw scan files
that the ``ingest`` stage reads, plus its pipeline: ``pipelines/NAME/dvc.yaml``, written from
the template ``pipelines/dataset.yaml`` with NAME for ``${key}``, and its own dvc.lock beside it.
For a user's scan that folder is tracked with ``dvc add``; for a synthetic building it is the
output of the ``synthesize`` stage. The folder's path is read from the template's ``ingest``
stage, so that paths are written in one place only.
"""

from __future__ import annotations

import logging
import re
import shutil
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import yaml
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap

from orthobim.errors import DatasetError, ParamsError
from orthobim.io import atomic_path
from orthobim.pipeline import PARAMS_FILE, load_params
from orthobim.readers.labels import LABEL_SCHEMES
from orthobim.settings import Settings, choice, number

log = logging.getLogger("orthobim.datasets")

NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")
DVC_FILE = "dvc.yaml"
#: The stages of one dataset, with ``${key}`` for its name (never run as it is).
PIPELINE_TEMPLATE = "pipelines/dataset.yaml"
#: Where the template is written out for dataset ``{name}``.
PIPELINE_FILE = "pipelines/{name}/dvc.yaml"


@dataclass(frozen=True)
class Ingest(Settings):
    """Settings of the ``ingest`` stage for one dataset (params ``datasets.NAME``).

    Parameters
    ----------
    unit_scale : float
        Multiplies coordinates to give metres (0.001 for mm, 0.3048 for ft).
    labels : {"none", "s3dis", "navvis"}
        ``"s3dis"``: read S3DIS class ids from a ``class``/label field into ``gt_class``;
        ``"navvis"``: object instances from it (0 structure, above 0 clutter).
    """

    GROUP = "datasets.{name}"

    unit_scale: float = number(low=0, low_open=True)
    labels: str = choice(*LABEL_SCHEMES)


@dataclass(frozen=True)
class RemovedDataset:
    """What :func:`remove_dataset` did: the paths it removed and the files to commit."""

    name: str
    removed: tuple[str, ...]
    to_commit: tuple[str, ...]


@dataclass(frozen=True)
class AddedDataset:
    """What :func:`add_dataset` did: where the scan went and which files to commit."""

    name: str
    raw_dir: Path
    n_points: int
    to_commit: tuple[str, ...]


def check_name(name: str) -> str:
    """Return ``name`` if it can name a dataset (lower case, digits, ``_`` and ``-``)."""
    if not NAME_PATTERN.match(name):
        raise DatasetError(
            f"{name!r} cannot name a dataset: use lower-case letters, digits, '_' and '-', "
            "starting with a letter or digit (for example 'floor_2')"
        )
    return name


def _template(root: str | Path) -> str:
    path = Path(root) / PIPELINE_TEMPLATE
    if not path.is_file():
        raise DatasetError(f"no {PIPELINE_TEMPLATE} in {Path(root).resolve()}: run orthobim from the project folder")
    return path.read_text(encoding="utf-8")


def dataset_stages(root: str | Path = ".") -> list[str]:
    """The stages every dataset runs in its own pipeline, in the template's order."""
    return list((yaml.safe_load(_template(root)) or {}).get("stages", {}))


def stage_definitions(root: str | Path = ".") -> dict[str, dict]:
    """Every stage the project defines, by name: those of dvc.yaml as written, then the template's,
    each as one stage run for every dataset (``{"foreach": "${datasets}", "do": STAGE}``)."""
    dvc_file = Path(root) / DVC_FILE
    if not dvc_file.is_file():
        raise DatasetError(f"no {DVC_FILE} in {Path(root).resolve()}: run orthobim from the project folder")
    stages = dict((yaml.safe_load(dvc_file.read_text(encoding="utf-8")) or {}).get("stages", {}))
    for name, body in ((yaml.safe_load(_template(root)) or {}).get("stages", {})).items():
        stages[name] = {"foreach": "${datasets}", "do": body}
    return stages


def stage_address(stage: str, name: str, root: str | Path = ".") -> str:
    """How dvc names stage ``stage`` of dataset ``name``: ``pipelines/NAME/dvc.yaml:STAGE`` for a
    stage of the dataset's pipeline, ``STAGE@NAME`` for one of the project's dvc.yaml (its report)."""
    if stage in dataset_stages(root):
        return f"{PIPELINE_FILE.format(name=name)}:{stage}"
    return f"{stage}@{name}"


def pipeline_text(name: str, root: str | Path = ".") -> str:
    """Dataset ``name``'s dvc.yaml: the template's stages with ``name`` for ``${key}``."""
    check_name(name)
    template = _template(root)
    _, sep, stages = template.partition("\nstages:\n")
    if not sep:
        raise DatasetError(f"{PIPELINE_TEMPLATE} has no 'stages:' section")
    return (
        f"# The stages of dataset {name}, written from {PIPELINE_TEMPLATE} by `orthobim add` or\n"
        "# `python scripts/stage_deps.py`: edit the template and rerun that, not this file.\n"
        "\nstages:\n" + stages.replace("${key}", name)
    )


def write_pipeline(name: str, root: str | Path = ".") -> Path:
    """Write (or rewrite) ``pipelines/NAME/dvc.yaml``; returns its path. Its dvc.lock is DVC's."""
    path = Path(root) / PIPELINE_FILE.format(name=name)
    text = pipeline_text(name, root)
    if path.is_file() and path.read_text(encoding="utf-8") == text:
        return path
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path


def raw_dir_template(root: str | Path = ".") -> str:
    """The raw-scan folder of the template's ingest stage, with ``${key}`` for the name."""
    stages = (yaml.safe_load(_template(root)) or {}).get("stages", {})
    deps = stages.get("ingest", {}).get("deps", [])
    for dep in deps:
        if "${key}" in dep and not dep.startswith(("stages/", "src/")):
            return dep
    raise DatasetError(f"{PIPELINE_TEMPLATE} has no ingest stage with a per-dataset raw folder among its deps")


def raw_dir(name: str, root: str | Path = ".") -> Path:
    """Where the raw scan files of dataset ``name`` live, e.g. ``data/raw/NAME``."""
    return Path(root) / raw_dir_template(root).replace("${key}", name)


def list_datasets(params: Mapping) -> dict[str, dict]:
    """The datasets in params, each with its settings and whether it is synthetic."""
    synthetic = set((params.get("synthesize") or {}).get("buildings") or {})
    return {
        name: {**dict(settings or {}), "synthetic": name in synthetic}
        for name, settings in (params.get("datasets") or {}).items()
    }


def _round_trip_yaml() -> YAML:
    rt = YAML()
    rt.preserve_quotes = True
    rt.width = 100
    return rt


@contextmanager
def _editing_params(params_path: Path) -> Iterator[CommentedMap]:
    """params.yaml as a round-trip mapping to change in place; written back (comments kept,
    atomically) when the block ends without an exception, left as it was otherwise."""
    rt = _round_trip_yaml()
    data = rt.load(params_path.read_text(encoding="utf-8"))
    yield data
    with atomic_path(params_path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        rt.dump(data, fh)


def register_dataset(
    name: str, unit_scale: float, labels: str, params_path: str | Path = PARAMS_FILE, force: bool = False
) -> None:
    """Add (or with ``force`` replace) ``datasets.NAME`` in params.yaml, keeping its comments."""
    params_path = Path(params_path)
    with _editing_params(params_path) as data:
        if data is None or "datasets" not in data:
            raise ParamsError(f"{params_path} has no 'datasets:' section to register {name!r} in")
        if name in data["datasets"] and not force:
            raise DatasetError(f"dataset {name!r} already exists in {params_path}: pick another --name or pass --force")
        entry = CommentedMap(unit_scale=float(unit_scale), labels=labels)
        entry.fa.set_flow_style()
        data["datasets"][name] = entry


def register_building(
    name: str, building: Mapping, params_path: str | Path = PARAMS_FILE, force: bool = False
) -> None:
    """Add a synthetic building NAME to params.yaml: ``synthesize.buildings.NAME`` and ``datasets.NAME``.

    ``building`` holds the simulator's settings of one building (seed, storeys, rooms, size in
    metres, rotation in degrees, offset in metres), as the entries of ``synthesize.buildings``
    do. ``dvc repro`` then synthesizes and builds it like any other dataset. Comments survive.
    Its pipeline is written beside params.yaml (``pipelines/NAME/dvc.yaml``).
    """
    check_name(name)
    params_path = Path(params_path)
    pipeline_text(name, params_path.parent)  # the template is there, before params.yaml changes
    with _editing_params(params_path) as data:
        if data is None or "datasets" not in data or "buildings" not in (data.get("synthesize") or {}):
            raise ParamsError(f"{params_path} has no 'datasets:' or 'synthesize: buildings:' to add {name!r} to")
        buildings = data["synthesize"]["buildings"]
        if (name in buildings or name in data["datasets"]) and not force:
            raise DatasetError(f"dataset {name!r} already exists in {params_path}: pick another name or pass force")
        entry = CommentedMap(building)
        entry.fa.set_flow_style()
        buildings[name] = entry
        dataset = CommentedMap(unit_scale=1.0, labels="none")  # the simulator writes metres, with its own truth
        dataset.fa.set_flow_style()
        data["datasets"][name] = dataset
    write_pipeline(name, params_path.parent)


def _copy_scan(source: Path, target: Path) -> None:
    """Copy a scan file, or a folder of them, to the folder ``target`` (made afresh)."""
    staging = target.with_name(f".{target.name}.adding")
    shutil.rmtree(staging, ignore_errors=True)
    try:
        if source.is_dir():
            shutil.copytree(source, staging)
        else:
            staging.mkdir(parents=True)
            shutil.copy2(source, staging / source.name)
        shutil.rmtree(target, ignore_errors=True)
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _dvc_add(root: Path, path: Path) -> None:
    from dvc.exceptions import DvcException
    from dvc.repo import Repo

    try:
        with Repo(str(root)) as repo:
            repo.add(str(path))
    except DvcException as exc:
        raise DatasetError(f"dvc add {path} failed: {exc}") from exc


def add_dataset(
    source: str | Path,
    name: str,
    root: str | Path = ".",
    labels: str = "none",
    unit_scale: float = 1.0,
    force: bool = False,
) -> AddedDataset:
    """Put a user's scan under the project's raw data, track it with DVC, register it.

    Parameters
    ----------
    source : path-like
        A scan file (PLY, PCD, LAS, LAZ, E57, XYZ/TXT/CSV/PTS, Parquet) or a folder of them.
    name : str
        The dataset name; its products land in ``data/NAME/`` after ``dvc repro``.
    root : path-like
        The project folder (holding dvc.yaml and params.yaml).
    labels : {"none", "s3dis", "navvis"}
        Read S3DIS class ids into ``gt_class`` when ingesting.
    unit_scale : float
        Multiply coordinates by this to get metres.
    force : bool
        Replace an existing dataset of the same name.

    The scan is read once first, so a corrupt file is refused before anything is copied.
    """
    from orthobim.readers import read_scan, read_scan_dir

    root = Path(root).resolve()
    source = Path(source).expanduser().resolve()
    check_name(name)
    if labels not in LABEL_SCHEMES:
        raise DatasetError(f"--labels must be one of {', '.join(LABEL_SCHEMES)}, not {labels!r}")
    if not (unit_scale > 0 and unit_scale < float("inf")):
        raise DatasetError(f"--unit-scale must be a positive number, not {unit_scale!r}")
    params_path = root / PARAMS_FILE
    params = load_params(params_path)
    if name in ((params.get("synthesize") or {}).get("buildings") or {}):
        raise DatasetError(f"{name!r} is a synthetic building in params.yaml: pick another --name")
    if name in (params.get("datasets") or {}) and not force:
        raise DatasetError(f"dataset {name!r} already exists in params.yaml: pick another --name or pass --force")
    if not source.exists():
        raise DatasetError(f"{source} does not exist: give the path of a scan file or folder")

    reader = read_scan_dir if source.is_dir() else read_scan
    points = reader(source, unit_scale=unit_scale, labels=labels)
    log.info("%s: %d points read from %s", name, len(points), source.name)

    target = raw_dir(name, root)
    _copy_scan(source, target)
    try:
        _dvc_add(root, target)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    register_dataset(name, unit_scale, labels, params_path, force=force)
    pipeline = write_pipeline(name, root)
    rel = target.relative_to(root)
    return AddedDataset(
        name=name,
        raw_dir=rel,
        n_points=len(points),
        to_commit=(f"{rel}.dvc", str(rel.parent / ".gitignore"), PARAMS_FILE, str(pipeline.relative_to(root))),
    )


def product_dirs(name: str, root: str | Path = ".") -> list[Path]:
    """The folders named after dataset ``name`` that its pipeline's outputs land in (from the
    template: ``data/NAME`` and ``metrics/NAME``), in the order the stages first write them."""
    dirs: list[Path] = []
    for body in (yaml.safe_load(pipeline_text(name, root)) or {}).get("stages", {}).values():
        for out in [*body.get("outs", []), *body.get("plots", []), *body.get("metrics", [])]:
            parts = Path(out if isinstance(out, str) else next(iter(out))).parts
            if name in parts:
                folder = Path(root) / Path(*parts[: parts.index(name) + 1])
                if folder not in dirs:
                    dirs.append(folder)
    return dirs


def remove_dataset(name: str, root: str | Path = ".") -> RemovedDataset:
    """Take dataset ``name`` out of the project, as :func:`add_dataset` (or a synthetic building's
    entry) put it in.

    Its entries in params.yaml go (``datasets.NAME``, and ``synthesize.buildings.NAME`` for a
    synthetic building), and with them its pipeline and lock (``pipelines/NAME/``), its lock
    entries in the project's dvc.lock, its products (``data/NAME/``, ``metrics/NAME/``) and the
    copy of its scan under the raw data with the ``.dvc`` file tracking it. The scan it was
    copied from and everything in the DVC cache stay. A dataset the classifier trains on is
    refused: take it out of ``sample_training.datasets`` first (and retrain).
    """
    from dvc.utils.serialize import modify_yaml

    root = Path(root).resolve()
    check_name(name)
    params_path = root / PARAMS_FILE
    params = load_params(params_path)
    if name not in (params.get("datasets") or {}):
        raise DatasetError(f"no dataset {name!r} in {params_path}: `orthobim datasets` lists them")
    trains = set((params.get("sample_training") or {}).get("datasets") or ())
    trains |= set((params.get("train_classifier") or {}).get("ceiling_datasets") or ())
    if name in trains:
        raise DatasetError(
            f"the classifier trains on {name!r}: take it out of sample_training.datasets (and "
            "train_classifier.ceiling_datasets) in params.yaml and retrain first"
        )
    raw = raw_dir(name, root)
    with _editing_params(params_path) as data:
        del data["datasets"][name]
        buildings = (data.get("synthesize") or {}).get("buildings") or {}
        if name in buildings:
            del buildings[name]
    removed = []
    lock = root / "dvc.lock"
    if lock.is_file():
        with modify_yaml(lock) as entries:  # dvc's own reading and writing of its lock
            for stage in [s for s in (entries.get("stages") or {}) if s.endswith(f"@{name}")]:
                del entries["stages"][stage]
    tracked = raw.with_name(raw.name + ".dvc")
    if tracked.is_file():
        tracked.unlink()
        removed.append(tracked)
    ignore = raw.parent / ".gitignore"
    if ignore.is_file():  # dvc's entry for the scan (or the building's synthesized scan)
        lines = ignore.read_text(encoding="utf-8").splitlines()
        kept = [line for line in lines if line.strip() != f"/{raw.name}"]
        if kept != lines:
            with atomic_path(ignore) as tmp:
                Path(tmp).write_text("".join(f"{line}\n" for line in kept), encoding="utf-8")
    for path in (raw, (root / PIPELINE_FILE.format(name=name)).parent, *product_dirs(name, root)):
        if path.exists():
            shutil.rmtree(path)
            removed.append(path)
    rel = [str(p.relative_to(root)) for p in removed]
    log.info("%s: removed %s", name, ", ".join(rel) or "its params entries only")
    return RemovedDataset(name=name, removed=tuple(rel),
                          to_commit=(PARAMS_FILE, "dvc.lock", *rel, str(ignore.relative_to(root))))
