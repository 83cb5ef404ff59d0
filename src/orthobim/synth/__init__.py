"""The scanner simulator: a Manhattan-world building from a seed, scanned like a TLS would.

It is the project's built-in default building and the source of classifier training data,
so every point is exactly labelled: its class, storey and space come from the triangle a
ray hit, not from a guess afterwards.

>>> from orthobim.synth import Synthesize, synthesize                  # doctest: +SKIP
>>> scene = synthesize(settings=Synthesize.from_params(name="demo"))  # doctest: +SKIP
>>> scene.points.columns.tolist()                                     # doctest: +SKIP
['x', 'y', 'z', 'intensity', 'gt_class', 'gt_space', 'gt_storey']

The steps, each in its own module and all drawing from one ``numpy.random.default_rng(seed)``:
:mod:`~orthobim.synth.layout` (storeys, spaces, walls, doors, slabs),
:mod:`~orthobim.synth.scanner` (stations, ray casting, the instrument's errors),
:mod:`~orthobim.synth.clutter` (furniture), :mod:`~orthobim.synth.mesh` (one labelled
triangle mesh), and :mod:`~orthobim.synth.reference` (ground truth and the final transform).
"""

from __future__ import annotations

import difflib
import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace

import numpy as np
import pandas as pd

from orthobim.schema import CLASS_NAMES, numpy_dtype
from orthobim.synth.clutter import place_clutter
from orthobim.synth.layout import Layout, SpaceLocator, make_layout
from orthobim.synth.mesh import build_mesh
from orthobim.synth.params import BuildingParams, LayoutParams, ScannerParams
from orthobim.synth.reference import build_reference, reference_geojson, transform_points
from orthobim.synth.scanner import apply_crop, crop_spaces, make_trajectory, place_stations, scan, scatter_blobs
from orthobim.errors import ParamsError
from orthobim.settings import Settings, group

__all__ = ["Scene", "Synthesize", "synthesize", "write_scene", "reference_geojson", "transform_points"]

log = logging.getLogger("orthobim.synth")

COLUMNS = ("x", "y", "z", "intensity", "gt_class", "gt_space", "gt_storey")

#: Keys of a ``synthesize.buildings.NAME`` entry that override a shared group for that building
#: alone, with some of the group's keys: ``scanner: {range_noise: 0.012, ceiling: none}``.
OVERRIDES = {"layout": LayoutParams, "scanner": ScannerParams}


@dataclass(frozen=True)
class Synthesize(Settings):
    """Settings of the ``synthesize`` stage for one building.

    Parameters
    ----------
    layout : LayoutParams
        How buildings are drawn (``synthesize.layout``).
    scanner : ScannerParams
        The simulated scanner (``synthesize.scanner``).
    building : BuildingParams
        The building itself (``synthesize.buildings.NAME``).

    A building's entry may also hold ``layout`` and ``scanner``: mappings of some keys of those
    groups that hold for this building alone (the shared groups give the rest), so a benchmark
    can vary one condition at a time from a base building. :attr:`layout` and :attr:`scanner`
    are then the building's own, checked as the shared ones are; a bad or unknown key is
    named as ``synthesize.buildings.NAME.scanner.KEY``.
    """

    layout: LayoutParams = group(LayoutParams, param="synthesize.layout")
    scanner: ScannerParams = group(ScannerParams, param="synthesize.scanner")
    building: BuildingParams = group(BuildingParams, param="synthesize.buildings.{name}")

    @classmethod
    def _build(cls, data, group, label, name, overrides):
        where = BuildingParams.GROUP.format(name=name)
        node = data.get("synthesize", {}).get("buildings", {}).get(name) if isinstance(data, Mapping) else None
        given = overrides.get("building")
        entry = {**(node if isinstance(node, Mapping) else {}), **(given if isinstance(given, Mapping) else {})}
        own = {k: entry.pop(k) for k in OVERRIDES if k in entry}
        if isinstance(node, Mapping):
            _check_keys(entry, [f.name for f in fields(BuildingParams)] + list(OVERRIDES), where, label)
        if not own or not isinstance(node, Mapping):
            return super()._build(data, group, label, name, overrides)
        # the shared groups and the building's plain keys as usual, then this building's overrides
        stripped = {**data, "synthesize": {**data["synthesize"],
                                           "buildings": {**data["synthesize"]["buildings"], name: entry}}}
        rest = {k: v for k, v in overrides.items() if k != "building"}
        base = super()._build(stripped, group, label, name, rest)
        changed = {}
        for key, params in OVERRIDES.items():
            if key not in own:
                continue
            value = own[key]
            if not isinstance(value, Mapping):
                raise ParamsError(f"{label}: {where}.{key} = {value!r}: must be a group of some "
                                  f"{params.GROUP} keys, e.g. {{{fields(params)[0].name}: ...}}")
            _check_keys(value, [f.name for f in fields(params)], f"{where}.{key}", label)
            shared = getattr(base, key)
            merged = {**{f.name: getattr(shared, f.name) for f in fields(params)}, **value}
            changed[key] = params._from_group(merged, f"{where}.{key}", label, None, {})
        return replace(base, **changed)


def _check_keys(node: Mapping, allowed: list[str], where: str, label: str) -> None:
    """Raise ParamsError naming the first key of ``node`` not in ``allowed``."""
    for key in node:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            shown = "{...}" if isinstance(node[key], Mapping) else repr(node[key])
            raise ParamsError(f"{label}: {where}.{key} = {shown}: unknown key: {hint}{where} takes {', '.join(allowed)}")


@dataclass(frozen=True)
class Scene:
    """A simulated scan and its ground truth.

    Attributes
    ----------
    points : DataFrame
        One row per return: ``x, y, z`` (float64, metres, final frame), ``intensity``
        (float32, 0..1), ``gt_class`` (int8, :class:`orthobim.schema.PointClass`),
        ``gt_space`` (int32, -1 for outliers), ``gt_storey`` (int16, -1 for outliers).
    reference : dict
        The reference model, JSON-able, in the final frame (see :mod:`orthobim.synth.reference`).
    layout : Layout
        The building in its local frame (unrotated, no offset), for tests and debugging.
    """

    points: pd.DataFrame
    reference: dict
    layout: Layout = field(repr=False)


def synthesize(*, settings: Synthesize) -> Scene:
    """Make a building from its seed and scan it.

    Parameters
    ----------
    settings : Synthesize
        The building (``synthesize.buildings.NAME``: ``seed``, ``storeys``, ``rooms`` per
        storey, a target, ``size`` ``[W, D]`` metres, ``rotation`` degrees about z, ``offset``
        ``[x, y, z]`` metres), how buildings are drawn (``synthesize.layout``) and the scanner
        (``synthesize.scanner``).

    Returns
    -------
    Scene
        The same inputs give the same bytes: one generator seeded with ``seed`` is passed
        down, and the rotation and offset are applied to the finished scene in float64.

    Raises
    ------
    orthobim.errors.ParamsError
        If the building is too small for its rooms.
    """
    started = time.perf_counter()
    b, lp, sp = settings.building, settings.layout, settings.scanner
    rng = np.random.default_rng(b.seed)
    plan = make_layout(b, lp, rng)
    mobile = sp.trajectory == "mobile"
    stations = make_trajectory(plan, sp) if mobile else place_stations(plan, sp, rng)
    furniture = place_clutter(plan, stations, lp, rng, path=mobile)
    mesh = build_mesh(plan, furniture, rng)
    log.info("mesh: %d triangles; casting %d %s", len(mesh.triangles), len(stations),
             "positions along the path" if mobile else "stations")
    cloud = scan(mesh, stations, sp, SpaceLocator(plan.spaces), rng)
    far = scatter_blobs(plan, sp, rng)
    # the export's crop is drawn last, so a cropped scan is the uncropped one less some points
    cloud = apply_crop(cloud, crop_spaces(plan, sp, rng))
    merged = {k: np.concatenate([cloud[k], far[k]]) for k in cloud}
    xyz = transform_points(merged.pop("xyz"), b.rotation, b.offset)
    points = pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    for column in COLUMNS[3:]:
        points[column] = merged[column].astype(numpy_dtype(column))
    counts = points["gt_class"].value_counts().sort_index()
    log.info("%d points (%s) in %.1f s", len(points),
             ", ".join(f"{CLASS_NAMES[int(c)]} {n}" for c, n in counts.items()), time.perf_counter() - started)
    return Scene(points=points, reference=build_reference(plan, stations, b), layout=plan)


def write_scene(scene: "Scene", out_dir, preview=None) -> None:
    """Write a scene as a dataset's raw folder: ``scan.parquet``, ``reference.json``, ``reference.geojson``.

    The folder is replaced as a whole (see :func:`orthobim.io.atomic_dir`); ``preview``, if
    given, is the path of the ground-truth picture.
    """
    from orthobim.io import atomic_dir, write_json, write_points

    with atomic_dir(out_dir) as fresh:
        write_points(fresh / "scan.parquet", scene.points)
        write_json(fresh / "reference.json", scene.reference)
        write_json(fresh / "reference.geojson", reference_geojson(scene.reference))
    if preview is not None:
        from orthobim.plots import plot_scan_truth

        plot_scan_truth(scene.points, scene.reference, preview)
