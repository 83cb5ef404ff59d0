"""The building model: its types, and its files (JSON and GeoJSON), read and written in one place.

Every stage from ``extract_footprints`` on hands the next one a file of this module, and the IFC
writer (:mod:`orthobim.ifc`) and the evaluation (:mod:`orthobim.evaluate.model`) take its
types, so a file is checked once, on reading, and a missing key, a value of the wrong type or
shape raises :class:`~orthobim.errors.ModelError` with one line naming the file and the field.

Geometry is built in the local Manhattan frame (:class:`orthobim.frame.Frame`) and written in
the scan's own coordinates, so a plan or model opens in QGIS or a BIM tool where the scan is.

The files
---------
``footprints.geojson`` (extract_footprints)
    Space polygons (world) with ``kind`` "space", ``space``, ``storey``, ``area`` (m²),
    ``n_points``; and, as the foreign member ``orthobim``, the ``frame`` and each
    :class:`Footprint` in the local frame, which the next stage reads back exactly.
``floorplan.geojson`` (place_floorplan)
    Features by ``kind``: ``space`` (``space``, ``storey``, ``floor``, ``ceiling`` (z,
    metres), ``area`` (m²)); ``wall`` (``wall``, ``storey``, ``spaces`` [negative side,
    positive side; -1 outside], ``exterior``, ``thickness``); ``junction`` (``storey``,
    ``walls``, ``degree``); and ``orthobim``: the ``frame`` and every storey's :class:`Plan`
    (lines, walls referring to lines, centre-line polygons; local frame).
``model.json`` (fit_model)
    A :class:`BuildingModel`: ``name``, ``frame``, ``storeys``, ``walls``, ``spaces``,
    ``slabs``, ``openings`` and the fit's report ``fit``; world coordinates, absolute z.
``model.geojson`` (fit_model)
    The model's spaces (interior polygons) and walls (centre-lines) with their properties.

The simulator's reference model (``reference.json``) reads as a :class:`BuildingModel` too:
its storeys give ``elevation`` where separate_levels gives ``floor``, its slabs have no ids,
and its openings give their ``centre`` and ``height`` instead of ``position`` and ``head``.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from orthobim.errors import ModelError
from orthobim.frame import Frame
from orthobim.io import read_json, write_json

Point = tuple[float, float]
Ring = tuple[Point, ...]

# --------------------------------------------------------------------------------------------
# Checking what is read: one line naming the file and the field
# --------------------------------------------------------------------------------------------


class _Check:
    """Reads typed values out of JSON data, raising ModelError as ``"{source}: {where} ..."``."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, what: str):
        raise ModelError(f"{self.source}: {where} {what}")

    def mapping(self, value, where: str, what: str = "an object") -> Mapping:
        if not isinstance(value, Mapping):
            self.fail(where, f"is a {type(value).__name__}, not {what}")
        return value

    def items(self, data: Mapping, key: str, where: str, required: bool = False) -> list:
        if key not in data or data[key] is None:
            if required:
                self.fail(where, f"has no {key!r}")
            return []
        value = data[key]
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
            self.fail(where, f"has {key} of type {type(value).__name__}: it must be a list")
        return list(value)

    def need(self, data: Mapping, key: str, where: str):
        if key not in data:
            self.fail(where, f"has no {key!r}")
        return data[key]

    def number(self, data: Mapping, key: str, where: str, optional: bool = False, minimum: float | None = None):
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None:
            if optional:
                return None
            self.fail(where, f"has {key}=null: it must be a number (metres)")
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            self.fail(where, f"has {key}={value!r}, which is not a number")
        value = float(value)
        if not math.isfinite(value):
            self.fail(where, f"has {key}={value}: it must be finite (did a fit diverge?)")
        if minimum is not None and value < minimum:
            self.fail(where, f"has {key}={value}: it must be at least {minimum}")
        return value

    def integer(self, data: Mapping, key: str, where: str, optional: bool = False):
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            self.fail(where, f"has {key}={value!r}: it must be a whole number")
        return int(value)

    def boolean(self, data: Mapping, key: str, where: str, optional: bool = False):
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        if not isinstance(value, (bool, np.bool_)):
            self.fail(where, f"has {key}={value!r}: it must be true or false")
        return bool(value)

    def text(self, data: Mapping, key: str, where: str, optional: bool = False, choices: Sequence[str] | None = None):
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        if not isinstance(value, str):
            self.fail(where, f"has {key}={value!r}: it must be a string")
        if choices is not None and value not in choices:
            self.fail(where, f"has {key}={value!r}; expected one of {', '.join(map(repr, choices))}")
        return value

    def key(self, data: Mapping, key: str, where: str, optional: bool = False):
        """An id or a storey: an int or a str."""
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, (str, numbers.Integral)):
            self.fail(where, f"has {key}={value!r}: it must be an id (an int or a str)")
        return int(value) if isinstance(value, numbers.Integral) else value

    def point(self, data: Mapping, key: str, where: str) -> Point:
        value = self.need(data, key, where)
        try:
            xy = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            xy = np.empty(0)
        if xy.shape != (2,) or not np.isfinite(xy).all():
            self.fail(where, f"has {key}={value!r}: it must be [x, y], two finite numbers in metres")
        return (float(xy[0]), float(xy[1]))

    def ring(self, data: Mapping, key: str, where: str, optional: bool = False) -> Ring | None:
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        try:
            ring = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            ring = np.empty(0)
        if ring.ndim != 2 or ring.shape[1] != 2 or not np.isfinite(ring).all():
            self.fail(where, f"has {key} of shape {np.shape(ring)}: it must be the outline [[x, y], ...] in metres")
        return tuple((float(x), float(y)) for x, y in ring)

    def pair(self, data: Mapping, key: str, where: str, kind, optional: bool = False, length: int | None = 2):
        """A short list of ``kind`` values (ints, or floats and nulls), as a tuple."""
        value = data.get(key) if optional else self.need(data, key, where)
        if value is None and optional:
            return None
        ok = isinstance(value, (list, tuple)) and (length is None or len(value) <= length)
        if ok and kind is int:
            ok = all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in value)
        elif ok:
            ok = all(v is None or (isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)) for v in value)
        if not ok:
            what = "space ids (-1 outside)" if kind is int else "numbers (metres) or nulls"
            self.fail(where, f"has {key}={value!r}: it must be a list of up to {length} {what}")
        return tuple(int(v) if kind is int else (None if v is None else float(v)) for v in value)


def _extra(data: Mapping, known: Sequence[str]) -> dict:
    """The keys this module does not model, kept as they are and written back after the others."""
    return {k: v for k, v in data.items() if k not in known}


def _xy(p) -> list[float]:
    return [float(p[0]), float(p[1])]


def _ring_list(ring) -> list[list[float]]:
    return [_xy(p) for p in ring]


def _label(kind: str, key, index: int) -> str:
    return f"{kind} {key!r}" if key is not None else f"{kind} #{index}"


def _unique(items, kind: str, check: _Check) -> None:
    seen = set()
    for item in items:
        if item.id is None:
            continue
        if item.id in seen:
            check.fail(f"{kind} {item.id!r}", f"is there twice: two {kind}s have id {item.id!r} (ids must be unique)")
        seen.add(item.id)


# --------------------------------------------------------------------------------------------
# Footprints and plans (local frame)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Footprint:
    """A space's footprint in the local frame (from :func:`orthobim.footprints.extract_footprints`).

    Attributes
    ----------
    storey : int
    polygon : shapely Polygon
        Local frame, metres.
    n_points : int
        Structural points of the space it was made from.
    pinned : (bool, bool)
        Whether its x and y are fixed by a wall face it lies on, so placing leaves them.
    """

    storey: int
    polygon: Polygon
    n_points: int
    pinned: tuple[bool, bool] = (False, False)


@dataclass
class Plan:
    """A storey's parametric floor plan in the local frame (see :mod:`orthobim.floorplan`).

    Mutable: :func:`orthobim.floorplan.build_plan` grows it line by line and wall by wall.

    Attributes
    ----------
    storey : int
    lines : list of dict
        ``id`` (str), ``axis`` (0: along x, at constant y; 1: along y), ``coord`` (metres).
    walls : list of dict
        ``id``, ``line`` (index), ``start_line``, ``end_line`` (indices of the perpendicular
        lines at its ends), ``spaces`` [negative side, positive side], ``exterior``,
        ``thickness`` (as seen in the plan; refined by the fit).
    polygons : dict
        Space id to centre-line polygon.
    """

    storey: int
    lines: list[dict] = field(default_factory=list)
    walls: list[dict] = field(default_factory=list)
    polygons: dict[int, Polygon] = field(default_factory=dict)

    def wall_segment(self, wall: dict) -> tuple[np.ndarray, np.ndarray]:
        """The wall's centre-line end points (local frame) from its three lines."""
        line = self.lines[wall["line"]]
        a, b = self.lines[wall["start_line"]]["coord"], self.lines[wall["end_line"]]["coord"]
        c = line["coord"]
        if line["axis"] == 0:
            return np.array([a, c]), np.array([b, c])
        return np.array([c, a]), np.array([c, b])

    def junctions(self) -> list[dict]:
        """Points where walls meet, with the walls at each."""
        at: dict[tuple[float, float], list[str]] = {}
        for w in self.walls:
            for end in self.wall_segment(w):
                at.setdefault((round(float(end[0]), 6), round(float(end[1]), 6)), []).append(w["id"])
        return [{"xy": list(k), "walls": sorted(v), "degree": len(v)} for k, v in sorted(at.items())]


# --------------------------------------------------------------------------------------------
# The fitted model (world coordinates, absolute z)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Storey:
    """A storey: ``elevation`` is its floor-top z (metres), written as ``floor`` as separate_levels names it.

    ``height`` (floor to floor) and ``ceiling`` (z) may be unknown; ``extra`` holds what
    separate_levels adds (viewpoint, counts, segments), kept as it is.
    """

    id: Hashable
    elevation: float
    ceiling: float | None = None
    height: float | None = None
    extra: Mapping = field(default_factory=dict, compare=False)

    @classmethod
    def from_dict(cls, data, check: _Check, index: int) -> "Storey":
        where = _label("storey", data.get("id") if isinstance(data, Mapping) else None, index)
        check.mapping(data, where)
        key = "elevation" if data.get("elevation") is not None else "floor"
        return cls(
            id=check.key(data, "id", where),
            elevation=check.number(data, key, where),
            ceiling=check.number(data, "ceiling", where, optional=True),
            height=check.number(data, "height", where, optional=True),
            extra=_extra(data, ("id", "elevation", "floor", "ceiling", "height")),
        )

    def to_dict(self) -> dict:
        out = {"id": self.id, "floor": self.elevation, "ceiling": self.ceiling}
        if self.height is not None:
            out["height"] = self.height
        return {**out, **self.extra}


#: How a wall's thickness was found (``Wall.thickness_source``, written by
#: :func:`orthobim.fitting.fit_plan`) and whether that measured the wall itself: both its
#: faces seen (``shared``), or its outer face found behind its own openings' reveals
#: (``reveals``) or seen through another opening (``facade``). The others are taken from
#: elsewhere: one face seen on a line a shared wall fixed (``collinear``, the centre-line
#: assumed shared), the median of the building's measured walls, the stated assumption, the
#: smallest shared wall (the paper's rule), a value given in params, or the plan's.
THICKNESS_SOURCES = {
    "shared": True, "reveals": True, "facade": True, "collinear": False, "building_median": False,
    "assumed": False, "smallest_shared": False, "params": False, "plan": False,
}


@dataclass(frozen=True)
class Wall:
    """A wall: a box of ``thickness`` around its centre-line ``start`` to ``end``, ``height`` up from ``base``.

    ``spaces`` are the spaces on its two sides (-1 outside); ``face_heights`` the heights of
    its two faces above ``base``; the rest is the fit's record (how the thickness was found,
    the points that support it and their RMS residual, the plan lines it lies on).
    """

    id: Hashable
    storey: Hashable
    start: Point
    end: Point
    thickness: float
    height: float
    base: float | None = None
    spaces: tuple[int, ...] = ()
    exterior: bool | None = None
    thickness_source: str | None = None
    length: float | None = None
    face_heights: tuple[float | None, ...] | None = None
    n_points: int | None = None
    residual: float | None = None
    line: str | None = None
    start_line: str | None = None
    end_line: str | None = None
    extra: Mapping = field(default_factory=dict, compare=False)

    KEYS = ("id", "spaces", "exterior", "thickness", "thickness_source", "storey", "start", "end", "length",
            "height", "base", "face_heights", "n_points", "residual", "line", "start_line", "end_line")

    @property
    def reach(self) -> float:
        """How high the wall reaches above its base: its height, or a face's where one was seen higher.

        >>> Wall(id="w", storey=0, start=(0, 0), end=(1, 0), thickness=0.2, height=2.6, face_heights=(2.6, 3.1)).reach
        3.1
        """
        return max([self.height] + [f for f in (self.face_heights or ()) if f is not None])

    @classmethod
    def from_dict(cls, data, check: _Check, index: int) -> "Wall":
        where = _label("wall", data.get("id") if isinstance(data, Mapping) else None, index)
        check.mapping(data, where, "an object with storey, start, end, thickness, height")
        return cls(
            id=check.key(data, "id", where),
            storey=check.key(data, "storey", where),
            start=check.point(data, "start", where),
            end=check.point(data, "end", where),
            thickness=check.number(data, "thickness", where, minimum=0.0),
            height=check.number(data, "height", where),
            base=check.number(data, "base", where, optional=True),
            spaces=check.pair(data, "spaces", where, int, optional=True) or (),
            exterior=check.boolean(data, "exterior", where, optional=True),
            thickness_source=check.text(data, "thickness_source", where, optional=True),
            length=check.number(data, "length", where, optional=True),
            face_heights=check.pair(data, "face_heights", where, float, optional=True),
            n_points=check.integer(data, "n_points", where, optional=True),
            residual=check.number(data, "residual", where, optional=True),
            line=check.text(data, "line", where, optional=True),
            start_line=check.text(data, "start_line", where, optional=True),
            end_line=check.text(data, "end_line", where, optional=True),
            extra=_extra(data, cls.KEYS),
        )

    def to_dict(self) -> dict:
        out = {
            "id": self.id, "spaces": list(self.spaces), "exterior": self.exterior, "thickness": self.thickness,
            "thickness_source": self.thickness_source, "storey": self.storey, "start": _xy(self.start),
            "end": _xy(self.end), "length": self.length, "height": self.height, "base": self.base,
            "face_heights": None if self.face_heights is None else list(self.face_heights),
            "n_points": self.n_points, "residual": self.residual, "line": self.line,
            "start_line": self.start_line, "end_line": self.end_line,
        }
        return {**out, **self.extra}

    @property
    def thickness_measured(self) -> bool | None:
        """Whether the wall's own points measured its thickness (None: its source is not recorded)."""
        return None if self.thickness_source is None else THICKNESS_SOURCES.get(self.thickness_source, False)


def wall_axes(wall: Wall) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The wall's start, unit direction, left normal (world xy) and length (metres)."""
    start, end = np.asarray(wall.start, dtype=np.float64), np.asarray(wall.end, dtype=np.float64)
    length = float(np.hypot(*(end - start)))
    d = (end - start) / length if length > 0 else np.array([1.0, 0.0])
    return start, d, np.array([-d[1], d[0]]), length


@dataclass(frozen=True)
class Space:
    """A space: its interior ``polygon`` (between wall faces), from ``floor`` to ``ceiling`` (z, metres).

    ``centreline_polygon`` is the outline along the centre-lines of its walls; ``area`` (m²)
    the interior's; ``kind`` "room" or "corridor" where known (the simulator knows it).
    """

    id: Hashable
    storey: Hashable
    polygon: Ring
    floor: float
    ceiling: float
    centreline_polygon: Ring | None = None
    area: float | None = None
    kind: str | None = None
    extra: Mapping = field(default_factory=dict, compare=False)

    KEYS = ("id", "storey", "polygon", "centreline_polygon", "floor", "ceiling", "area", "kind")

    @classmethod
    def from_dict(cls, data, check: _Check, index: int) -> "Space":
        where = _label("space", data.get("id") if isinstance(data, Mapping) else None, index)
        check.mapping(data, where, "an object with storey, polygon, floor, ceiling")
        return cls(
            id=check.key(data, "id", where),
            storey=check.key(data, "storey", where),
            polygon=check.ring(data, "polygon", where),
            floor=check.number(data, "floor", where),
            ceiling=check.number(data, "ceiling", where),
            centreline_polygon=check.ring(data, "centreline_polygon", where, optional=True),
            area=check.number(data, "area", where, optional=True),
            kind=check.text(data, "kind", where, optional=True),
            extra=_extra(data, cls.KEYS),
        )

    def to_dict(self) -> dict:
        out = {"id": self.id, "storey": self.storey, "polygon": _ring_list(self.polygon),
               "centreline_polygon": None if self.centreline_polygon is None else _ring_list(self.centreline_polygon),
               "floor": self.floor, "ceiling": self.ceiling, "area": self.area}
        if self.kind is not None:
            out["kind"] = self.kind
        return {**out, **self.extra}


@dataclass(frozen=True)
class Slab:
    """A floor slab (``kind`` "floor") or a ceiling (``kind`` "ceiling") from ``bottom`` to ``top`` (z, metres).

    ``space`` is the space it closes, None for one over or under the whole storey (the roof,
    a storey's floor). ``id`` may be None (the simulator gives none; see :func:`orthobim.ifc.slab_ids`).
    """

    storey: Hashable
    kind: str
    polygon: Ring
    top: float
    bottom: float
    space: int | None = None
    id: Hashable | None = None
    extra: Mapping = field(default_factory=dict, compare=False)

    KINDS = ("floor", "ceiling")
    KEYS = ("id", "storey", "kind", "space", "polygon", "top", "bottom")

    @classmethod
    def from_dict(cls, data, check: _Check, index: int) -> "Slab":
        where = _label("slab", data.get("id") if isinstance(data, Mapping) else None, index)
        check.mapping(data, where, "an object with storey, kind, polygon, top, bottom")
        return cls(
            id=check.key(data, "id", where, optional=True),
            storey=check.key(data, "storey", where),
            kind=check.text(data, "kind", where, choices=cls.KINDS),
            space=check.integer(data, "space", where, optional=True),
            polygon=check.ring(data, "polygon", where),
            top=check.number(data, "top", where),
            bottom=check.number(data, "bottom", where),
            extra=_extra(data, cls.KEYS),
        )

    def to_dict(self) -> dict:
        out = {} if self.id is None else {"id": self.id}
        out.update(storey=self.storey, kind=self.kind, space=self.space, polygon=_ring_list(self.polygon),
                   top=self.top, bottom=self.bottom)
        return {**out, **self.extra}


@dataclass(frozen=True)
class Opening:
    """A door or window: a hole through wall ``wall``, centred ``position`` metres along it from its start.

    ``width`` along the wall; ``sill`` and ``head`` are its bottom and top above the wall's
    base (metres; a door's sill is 0). ``fit_model`` writes none; ``detect_openings`` finds
    them in the points (:mod:`orthobim.openings`), the simulator's reference carries its true ones.
    """

    wall: Hashable
    kind: str
    position: float
    width: float
    sill: float
    head: float
    extra: Mapping = field(default_factory=dict, compare=False)

    KINDS = ("door", "window")
    KEYS = ("wall", "kind", "position", "width", "sill", "head")

    @property
    def height(self) -> float:
        return self.head - self.sill

    @classmethod
    def from_dict(cls, data, check: _Check, index: int, walls: Mapping[Hashable, Wall]) -> "Opening":
        where = f"opening #{index}"
        check.mapping(data, where, "an object with wall, kind, position, width, sill, head")
        wall_id = check.key(data, "wall", where)
        if wall_id not in walls:
            check.fail(where, f"is in wall {wall_id!r}, which the model does not list")
        wall = walls[wall_id]
        sill = check.number(data, "sill", where)
        if "position" in data or "centre" not in data:
            position = check.number(data, "position", where)
        else:  # the simulator's form: the centre on the centre-line, in the model's coordinates
            centre = np.asarray(check.point(data, "centre", where))
            start, end = np.asarray(wall.start), np.asarray(wall.end)
            length = float(np.hypot(*(end - start)))
            direction = (end - start) / length if length > 0 else np.array([1.0, 0.0])
            position = float((centre - start) @ direction)
            off = abs(float((centre - start) @ np.array([-direction[1], direction[0]])))
            if off > max(wall.thickness, 0.1) or position < 0 or position > length:
                check.fail(where, f"at {list(data['centre'])} lies {off:.2f} m off wall {wall_id!r}'s centre-line "
                                  "or beyond its ends: is it assigned to the right wall?")
        if "head" in data or "height" not in data:
            head = check.number(data, "head", where)
        else:
            head = sill + check.number(data, "height", where)
        kind = check.text(data, "kind", where, optional=True, choices=cls.KINDS)
        if kind is None:
            kind = "door" if sill <= 0.0 else "window"
        return cls(wall=wall_id, kind=kind, position=position, width=check.number(data, "width", where),
                   sill=sill, head=head, extra=_extra(data, cls.KEYS + ("centre", "height")))

    def to_dict(self) -> dict:
        return {"wall": self.wall, "kind": self.kind, "position": self.position, "width": self.width,
                "sill": self.sill, "head": self.head, **self.extra}


@dataclass(frozen=True)
class BuildingModel:
    """The fitted building: storeys, walls, spaces, slabs and openings, in world coordinates.

    ``frame`` is the local Manhattan frame the model was fitted in (None for a model that
    has none, as the simulator's reference): the IFC export places the building in it.
    ``fit`` is the fit's report, kept as it is; ``crs`` the scan's CRS (e.g. "EPSG:25832")
    where known.
    """

    storeys: tuple[Storey, ...]
    walls: tuple[Wall, ...]
    spaces: tuple[Space, ...] = ()
    slabs: tuple[Slab, ...] = ()
    openings: tuple[Opening, ...] = ()
    name: str | None = None
    crs: str | None = None
    frame: Frame | None = None
    fit: Mapping | None = field(default=None, compare=False)
    extra: Mapping = field(default_factory=dict, compare=False)

    KEYS = ("name", "crs", "frame", "storeys", "walls", "spaces", "slabs", "openings", "fit")

    @classmethod
    def from_dict(cls, data, source: str = "model") -> "BuildingModel":
        """Read and check the JSON form; ``source`` (the file) starts every error message.

        Raises
        ------
        ModelError
            If a key is missing or a value of the wrong type or shape, an id repeats, or an
            opening names a wall the model does not have.
        """
        check = _Check(source)
        check.mapping(data, "the model", "a building model (an object with storeys, walls, spaces, slabs)")
        walls = tuple(Wall.from_dict(w, check, k) for k, w in enumerate(check.items(data, "walls", "the model")))
        model = cls(
            name=check.text(data, "name", "the model", optional=True),
            crs=check.text(data, "crs", "the model", optional=True),
            frame=None if data.get("frame") is None else _frame(data["frame"], check),
            storeys=tuple(Storey.from_dict(s, check, k) for k, s in enumerate(check.items(data, "storeys", "the model"))),
            walls=walls,
            spaces=tuple(Space.from_dict(s, check, k) for k, s in enumerate(check.items(data, "spaces", "the model"))),
            slabs=tuple(Slab.from_dict(s, check, k) for k, s in enumerate(check.items(data, "slabs", "the model"))),
            openings=tuple(Opening.from_dict(o, check, k, {w.id: w for w in walls})
                           for k, o in enumerate(check.items(data, "openings", "the model"))),
            fit=None if data.get("fit") is None else check.mapping(data["fit"], "the model's fit"),
            extra=_extra(data, cls.KEYS),
        )
        for items, kind in ((model.storeys, "storey"), (model.walls, "wall"), (model.spaces, "space"), (model.slabs, "slab")):
            _unique(items, kind, check)
        return model

    def to_dict(self) -> dict:
        """The JSON form (see the module docstring); ``crs``, ``frame`` and ``fit`` only when known."""
        out: dict[str, Any] = {"name": self.name}
        if self.crs is not None:
            out["crs"] = self.crs
        if self.frame is not None:
            out["frame"] = self.frame.to_dict()
        out.update(
            storeys=[s.to_dict() for s in self.storeys],
            walls=[w.to_dict() for w in self.walls],
            spaces=[s.to_dict() for s in self.spaces],
            slabs=[s.to_dict() for s in self.slabs],
            openings=[o.to_dict() for o in self.openings],
        )
        if self.fit is not None:
            out["fit"] = self.fit
        return {**out, **self.extra}

    def check_references(self, source: str = "model") -> None:
        """Refuse a model whose walls, spaces or slabs name a storey, space or wall it does not list.

        Reading does not ask this (the evaluation scores a model against a reference whose
        storeys differ); what is exported as one building must hold together.
        """
        check = _Check(source)
        storeys = {s.id for s in self.storeys}
        spaces = {s.id for s in self.spaces}
        for kind, items in (("space", self.spaces), ("wall", self.walls), ("slab", self.slabs)):
            for k, item in enumerate(items):
                if item.storey not in storeys:
                    check.fail(_label(kind, item.id, k), f"is on storey {item.storey!r}, which the model does not list")
        for k, w in enumerate(self.walls):
            for sid in w.spaces:
                if sid != -1 and sid not in spaces:
                    check.fail(_label("wall", w.id, k), f"bounds space {sid}, which the model does not list (use -1 for outside)")
        for k, s in enumerate(self.slabs):
            if s.space is not None and s.space not in spaces:
                check.fail(_label("slab", s.id, k), f"belongs to space {s.space}, which the model does not list")


def _frame(data, check: _Check) -> Frame:
    try:
        return Frame.from_dict(data)
    except ModelError as exc:
        raise ModelError(f"{check.source}: {exc}") from None


def as_model(model, source: str = "model") -> BuildingModel:
    """``model`` if it is a :class:`BuildingModel`, else its JSON form read and checked."""
    return model if isinstance(model, BuildingModel) else BuildingModel.from_dict(model, source)


# --------------------------------------------------------------------------------------------
# The files
# --------------------------------------------------------------------------------------------


def _ring_world(frame: Frame, ring) -> list[list[float]]:
    pts = frame.to_world(np.asarray(ring, dtype=np.float64)[:, :2])
    out = [list(map(float, p)) for p in pts]
    return out + [out[0]] if out and out[0] != out[-1] else out


def _meta(data, check: _Check, key: str) -> tuple[Frame, Any]:
    check.mapping(data, "the file", "a GeoJSON FeatureCollection")
    meta = check.mapping(check.need(data, "orthobim", "the file"), "its 'orthobim' member")
    return _frame(check.need(meta, "frame", "its 'orthobim' member"), check), check.need(meta, key, "its 'orthobim' member")


def _local_polygon(data: Mapping, key: str, where: str, check: _Check) -> Polygon:
    ring = check.ring(data, key, where)
    if len(ring) < 3:
        check.fail(where, f"has a {key} of {len(ring)} vertices: a polygon needs 3 at least")
    return Polygon(ring)


def footprints_to_geojson(footprints: Mapping[int, Footprint], frame: Frame) -> dict:
    """Space footprints as GeoJSON (world), with their local form attached for the next stage."""
    features = [
        {
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [_ring_world(frame, f.polygon.exterior.coords[:-1])]},
            "properties": {"kind": "space", "space": int(s), "storey": f.storey, "area": float(f.polygon.area),
                           "n_points": f.n_points},
        }
        for s, f in sorted(footprints.items())
    ]
    local = {
        str(s): {"storey": f.storey, "n_points": f.n_points, "pinned": [bool(v) for v in f.pinned],
                 "polygon": [list(map(float, c)) for c in f.polygon.exterior.coords[:-1]]}
        for s, f in sorted(footprints.items())
    }
    return {"type": "FeatureCollection", "features": features, "orthobim": {"frame": frame.to_dict(), "footprints": local}}


def footprints_from_geojson(data, source: str = "footprints") -> tuple[Frame, dict[int, Footprint]]:
    """Read back :func:`footprints_to_geojson`'s local form, checked."""
    check = _Check(source)
    frame, items = _meta(data, check, "footprints")
    check.mapping(items, "its footprints", "an object of space id to footprint")
    out = {}
    for s, f in items.items():
        where = f"footprint {s!r}"
        try:
            space = int(s)
        except ValueError:
            check.fail(where, "is not named by a space id (a whole number)")
        check.mapping(f, where)
        pinned = f.get("pinned", [False, False])
        if not (isinstance(pinned, (list, tuple)) and len(pinned) == 2 and all(isinstance(v, bool) for v in pinned)):
            check.fail(where, f"has pinned={pinned!r}: it must be [bool, bool]")
        out[space] = Footprint(storey=check.integer(f, "storey", where), polygon=_local_polygon(f, "polygon", where, check),
                               n_points=check.integer(f, "n_points", where), pinned=(bool(pinned[0]), bool(pinned[1])))
    return frame, out


def write_footprints(path: str | os.PathLike, footprints: Mapping[int, Footprint], frame: Frame) -> None:
    """Write footprints.geojson (see the module docstring)."""
    write_json(path, footprints_to_geojson(footprints, frame))


def read_footprints(path: str | os.PathLike) -> tuple[Frame, dict[int, Footprint]]:
    """Read footprints.geojson: the frame and every space's footprint (local frame)."""
    return footprints_from_geojson(read_json(path), str(path))


def plan_to_dict(plan: Plan) -> dict:
    """A plan's parametric form (local frame) as JSON-able data."""
    return {
        "storey": plan.storey,
        "lines": plan.lines,
        "walls": plan.walls,
        "polygons": {str(s): [list(map(float, c)) for c in p.exterior.coords[:-1]] for s, p in plan.polygons.items()},
    }


def plan_from_dict(data, check: _Check | None = None, index: int = 0) -> Plan:
    """Read back :func:`plan_to_dict`, checking every line, wall and polygon."""
    check = check or _Check("plan")
    where = f"plan #{index}"
    check.mapping(data, where)
    storey = check.integer(data, "storey", where)
    lines = check.items(data, "lines", where, required=True)
    for k, line in enumerate(lines):
        at = f"plan of storey {storey}, line #{k}"
        check.mapping(line, at)
        check.text(line, "id", at)
        if check.integer(line, "axis", at) not in (0, 1):
            check.fail(at, f"has axis={line['axis']!r}; expected 0 (along x) or 1 (along y)")
        check.number(line, "coord", at)
    walls = check.items(data, "walls", where, required=True)
    for k, wall in enumerate(walls):
        at = f"plan of storey {storey}, wall {wall.get('id', k) if isinstance(wall, Mapping) else k!r}"
        check.mapping(wall, at)
        check.text(wall, "id", at)
        for key in ("line", "start_line", "end_line"):
            if not 0 <= check.integer(wall, key, at) < len(lines):
                check.fail(at, f"has {key}={wall[key]}, which is not one of the plan's {len(lines)} lines")
        if len(check.pair(wall, "spaces", at, int)) != 2:
            check.fail(at, f"has spaces={wall['spaces']!r}: it must be [negative side, positive side]")
        check.boolean(wall, "exterior", at)
        check.number(wall, "thickness", at, minimum=0.0)
    polygons = check.mapping(check.need(data, "polygons", where), f"{where}'s polygons")
    out = {}
    for s, ring in polygons.items():
        try:
            space = int(s)
        except ValueError:
            check.fail(f"plan of storey {storey}", f"has a polygon named {s!r}, not by a space id")
        out[space] = _local_polygon({"polygon": ring}, "polygon", f"plan of storey {storey}, space {s}", check)
    return Plan(storey=storey, lines=[dict(x) for x in lines], walls=[dict(w) for w in walls], polygons=out)


def plans_to_geojson(plans: Sequence[Plan], frame: Frame, spaces_info: Mapping[int, Mapping]) -> dict:
    """The parametric floor plan as GeoJSON in world coordinates, with its local form attached."""
    features = []
    for plan in plans:
        for s, poly in sorted(plan.polygons.items()):
            info = spaces_info.get(s, {})
            features.append({
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [_ring_world(frame, poly.exterior.coords[:-1])]},
                "properties": {"kind": "space", "space": int(s), "storey": plan.storey, "area": float(poly.area),
                               "floor": info.get("floor"), "ceiling": info.get("ceiling")},
            })
        for w in plan.walls:
            a, b = plan.wall_segment(w)
            ends = frame.to_world(np.vstack([a, b]))
            features.append({
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [list(map(float, p)) for p in ends]},
                "properties": {"kind": "wall", "wall": w["id"], "storey": plan.storey, "spaces": w["spaces"],
                               "exterior": w["exterior"], "thickness": w["thickness"]},
            })
        for j in plan.junctions():
            xy = frame.to_world(np.asarray([j["xy"]]))[0]
            features.append({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [float(xy[0]), float(xy[1])]},
                "properties": {"kind": "junction", "storey": plan.storey, "walls": j["walls"], "degree": j["degree"]},
            })
    return {
        "type": "FeatureCollection",
        "features": features,
        "orthobim": {"frame": frame.to_dict(), "plans": [plan_to_dict(p) for p in plans]},
    }


def plans_from_geojson(data, source: str = "floorplan") -> tuple[Frame, list[Plan]]:
    """Read back :func:`plans_to_geojson`'s parametric form, checked."""
    check = _Check(source)
    frame, plans = _meta(data, check, "plans")
    if not isinstance(plans, list):
        check.fail("its 'orthobim' member", f"has plans of type {type(plans).__name__}: it must be a list")
    return frame, [plan_from_dict(p, check, k) for k, p in enumerate(plans)]


def write_floorplan(path: str | os.PathLike, plans: Sequence[Plan], frame: Frame, spaces_info: Mapping[int, Mapping]) -> None:
    """Write floorplan.geojson (see the module docstring)."""
    write_json(path, plans_to_geojson(plans, frame, spaces_info))


def read_floorplan(path: str | os.PathLike) -> tuple[Frame, list[Plan]]:
    """Read floorplan.geojson: the frame and every storey's plan (local frame)."""
    return plans_from_geojson(read_json(path), str(path))


def model_to_world(walls, spaces, slabs, frame: Frame) -> tuple[list, list, list]:
    """Local-frame walls, spaces and slabs (from :func:`orthobim.fitting.assemble_storey`) in world coordinates."""
    z0 = frame.origin[2]
    out_walls = []
    for w in walls:
        ends = frame.to_world(np.asarray([w["start"], w["end"]]))
        out_walls.append({**w, "start": ends[0].tolist(), "end": ends[1].tolist(), "base": w["base"] + z0})
    out_spaces = []
    for s in spaces:
        out_spaces.append({
            **s,
            "polygon": _ring_world(frame, s["polygon"])[:-1],
            "centreline_polygon": _ring_world(frame, s["centreline_polygon"])[:-1],
            "floor": s["floor"] + z0,
            "ceiling": s["ceiling"] + z0,
        })
    out_slabs = []
    for sl in slabs:
        out_slabs.append({
            **sl,
            "polygon": _ring_world(frame, sl["polygon"])[:-1],
            "top": None if sl["top"] is None else sl["top"] + z0,
            "bottom": None if sl["bottom"] is None else sl["bottom"] + z0,
        })
    return out_walls, out_spaces, out_slabs


def assemble_model(name: str, frame: Frame, storeys, walls, spaces, slabs, fit: Mapping) -> BuildingModel:
    """The :class:`BuildingModel` of :func:`orthobim.fitting.fit_model`'s local walls, spaces and slabs.

    ``storeys`` is separate_levels' storey table. What the fit made is checked like a file,
    so a fitting bug shows here, naming the element, rather than in a later stage.
    """
    walls, spaces, slabs = model_to_world(walls, spaces, slabs, frame)
    data = {"name": name, "frame": frame.to_dict(), "storeys": storeys, "walls": walls, "spaces": spaces,
            "slabs": slabs, "fit": fit}
    return BuildingModel.from_dict(data, source="fit_model")


def model_to_geojson(model: BuildingModel) -> dict:
    """A model's walls (centre-lines) and spaces (interior polygons) as GeoJSON features."""
    features = []
    for s in model.spaces:
        ring = _ring_list(s.polygon) + [_xy(s.polygon[0])]
        features.append({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"kind": "space", "space": s.id, "storey": s.storey, "floor": s.floor,
                           "ceiling": s.ceiling, "area": s.area},
        })
    for w in model.walls:
        features.append({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [_xy(w.start), _xy(w.end)]},
            "properties": {"kind": "wall", "wall": w.id, "storey": w.storey, "spaces": list(w.spaces),
                           "exterior": w.exterior, "thickness": w.thickness, "height": w.height, "base": w.base},
        })
    return {"type": "FeatureCollection", "features": features}


def model_from_geojson(data, source: str = "model.geojson") -> dict[str, list[dict]]:
    """:func:`model_to_geojson`'s features back as ``{"spaces": [...], "walls": [...]}`` property rows.

    The GeoJSON is for people and GIS tools; the model itself is read from model.json. This
    reader checks it and is what the round-trip tests use.
    """
    check = _Check(source)
    check.mapping(data, "the file", "a GeoJSON FeatureCollection")
    out: dict[str, list[dict]] = {"spaces": [], "walls": []}
    for k, feature in enumerate(check.items(data, "features", "the file", required=True)):
        where = f"feature #{k}"
        check.mapping(feature, where)
        props = check.mapping(check.need(feature, "properties", where), f"{where}'s properties")
        geometry = check.mapping(check.need(feature, "geometry", where), f"{where}'s geometry")
        kind = check.text(props, "kind", where, choices=("space", "wall"))
        coords = check.need(geometry, "coordinates", where)
        if kind == "space":
            ring = check.ring({"polygon": coords[0] if isinstance(coords, list) and coords else None}, "polygon", where)
            out["spaces"].append({**props, "polygon": list(ring[:-1])})
        else:
            line = {"start": coords[0] if isinstance(coords, list) and len(coords) == 2 else None,
                    "end": coords[1] if isinstance(coords, list) and len(coords) == 2 else None}
            out["walls"].append({**props, "start": check.point(line, "start", where), "end": check.point(line, "end", where)})
    return out


def write_model(path: str | os.PathLike, model: BuildingModel) -> None:
    """Write model.json (see the module docstring)."""
    write_json(path, model.to_dict())


def write_model_geojson(path: str | os.PathLike, model: BuildingModel) -> None:
    """Write model.geojson: the model's spaces and walls for QGIS."""
    write_json(path, model_to_geojson(model))


def read_model(path: str | os.PathLike) -> BuildingModel:
    """Read and check model.json (or the simulator's reference.json).

    Raises
    ------
    ScanReadError
        If the file is missing or not JSON.
    ModelError
        If a key is missing or a value is of the wrong type or shape; the message names the
        file and the field.
    """
    return BuildingModel.from_dict(read_json(path), source=str(Path(path)))
