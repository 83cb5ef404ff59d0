"""Reading and checking the simulator's params groups (``synthesize.*`` in params.yaml).

The simulator's functions take plain mappings (a :class:`orthobim.pipeline.Params` is one), so
a test can pass a dict. Each value is checked once, here, with a message that names the key
and says what a valid value looks like; the rest of the package can then trust its inputs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from orthobim.errors import ParamsError

#: Least wall kept between a window's head and the ceiling (metres); a window drawn taller is
#: made shorter. Here, not in layout.py, because the params check needs it too.
WINDOW_LINTEL = 0.2


def _get(group: Mapping, key: str, where: str):
    try:
        return group[key]
    except KeyError:
        raise ParamsError(f"params.yaml has no {where}.{key}: add it (see the README)") from None


def _number(group: Mapping, key: str, where: str, low: float | None = None, high: float | None = None,
            low_open: bool = False) -> float:
    value = _get(group, key, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParamsError(f"{where}.{key} must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value < low or (low_open and value == low)):
        raise ParamsError(f"{where}.{key} must be {'>' if low_open else '>='} {low}, got {value}")
    if high is not None and value > high:
        raise ParamsError(f"{where}.{key} must be <= {high}, got {value}")
    return value


def _integer(group: Mapping, key: str, where: str, low: int) -> int:
    value = _get(group, key, where)
    if isinstance(value, bool) or not isinstance(value, int) and not (isinstance(value, float) and value.is_integer()):
        raise ParamsError(f"{where}.{key} must be a whole number, got {value!r}")
    value = int(value)
    if value < low:
        raise ParamsError(f"{where}.{key} must be >= {low}, got {value}")
    return value


def _pair(group: Mapping, key: str, where: str, low: float = 0.0, ordered: bool = True) -> tuple[float, float]:
    value = _get(group, key, where)
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ParamsError(f"{where}.{key} must be a pair [low, high] of numbers, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a < low or b < low:
        raise ParamsError(f"{where}.{key} must hold finite numbers >= {low}, got {value!r}")
    if ordered and a > b:
        raise ParamsError(f"{where}.{key} must be [low, high] with low <= high, got {value!r}")
    return a, b


@dataclass(frozen=True)
class LayoutParams:
    """The checked ``synthesize.layout`` group; lengths in metres."""

    interior_wall_thickness: tuple[float, float]
    exterior_wall_thickness: tuple[float, float]
    ceiling_height: tuple[float, float]
    slab_thickness: float
    plenum: float
    corridor_width: tuple[float, float]
    min_room_width: float
    l_shape_probability: float
    corridor_bend_probability: float
    door_width: float
    door_height: float
    window_width: tuple[float, float]
    window_height: tuple[float, float]
    window_sill: tuple[float, float]
    windows_per_metre: float
    entrance_doors: int
    clutter_per_m2: float

    @classmethod
    def from_mapping(cls, group: Mapping, where: str = "synthesize.layout") -> "LayoutParams":
        """Check every key of the group; raise :class:`ParamsError` naming the first bad one."""
        p = cls(
            interior_wall_thickness=_pair(group, "interior_wall_thickness", where, low=0.01),
            exterior_wall_thickness=_pair(group, "exterior_wall_thickness", where, low=0.01),
            ceiling_height=_pair(group, "ceiling_height", where, low=0.5),
            slab_thickness=_number(group, "slab_thickness", where, low=0.0, low_open=True),
            plenum=_number(group, "plenum", where, low=0.0),
            corridor_width=_pair(group, "corridor_width", where, low=0.5),
            min_room_width=_number(group, "min_room_width", where, low=0.5),
            l_shape_probability=_number(group, "l_shape_probability", where, low=0.0, high=1.0),
            corridor_bend_probability=_number(group, "corridor_bend_probability", where, low=0.0, high=1.0),
            door_width=_number(group, "door_width", where, low=0.0, low_open=True),
            door_height=_number(group, "door_height", where, low=0.0, low_open=True),
            window_width=_pair(group, "window_width", where, low=0.1),
            window_height=_pair(group, "window_height", where, low=0.1),
            window_sill=_pair(group, "window_sill", where, low=0.0),
            windows_per_metre=_number(group, "windows_per_metre", where, low=0.0),
            entrance_doors=_integer(group, "entrance_doors", where, low=0),
            clutter_per_m2=_number(group, "clutter_per_m2", where, low=0.0),
        )
        if p.door_height >= p.ceiling_height[0]:
            raise ParamsError(
                f"{where}.door_height ({p.door_height} m) must be below the lowest ceiling "
                f"({p.ceiling_height[0]} m, {where}.ceiling_height[0])"
            )
        if p.door_width + 2 * p.interior_wall_thickness[1] > p.min_room_width:
            raise ParamsError(
                f"{where}.min_room_width ({p.min_room_width} m) leaves no room for a door of "
                f"{p.door_width} m between walls of up to {p.interior_wall_thickness[1]} m"
            )
        if p.window_sill[1] + p.window_height[0] + WINDOW_LINTEL > p.ceiling_height[0] + 1e-9:
            raise ParamsError(
                f"{where}.window_sill ({p.window_sill[1]} m at most) plus the shortest window "
                f"({p.window_height[0]} m, {where}.window_height[0]) and a lintel of {WINDOW_LINTEL} m must fit "
                f"under the lowest ceiling ({p.ceiling_height[0]} m): lower the sill or the window height"
            )
        return p


@dataclass(frozen=True)
class ScannerParams:
    """The checked ``synthesize.scanner`` group; angles in degrees, lengths in metres."""

    angular_step: float
    min_elevation: float
    station_height: float
    station_height_jitter: float
    area_per_station: float
    max_range: float
    range_noise: float
    grazing_cutoff: float
    outlier_fraction: float
    blobs: int
    blob_points: int
    blob_distance: tuple[float, float]

    @classmethod
    def from_mapping(cls, group: Mapping, where: str = "synthesize.scanner") -> "ScannerParams":
        """Check every key of the group; raise :class:`ParamsError` naming the first bad one."""
        return cls(
            angular_step=_number(group, "angular_step", where, low=0.01, high=30.0),
            min_elevation=_number(group, "min_elevation", where, low=-90.0, high=89.0),
            station_height=_number(group, "station_height", where, low=0.1),
            station_height_jitter=_number(group, "station_height_jitter", where, low=0.0),
            area_per_station=_number(group, "area_per_station", where, low=0.0, low_open=True),
            max_range=_number(group, "max_range", where, low=0.0, low_open=True),
            range_noise=_number(group, "range_noise", where, low=0.0),
            grazing_cutoff=_number(group, "grazing_cutoff", where, low=0.0, high=1.0),
            outlier_fraction=_number(group, "outlier_fraction", where, low=0.0, high=0.5),
            blobs=_integer(group, "blobs", where, low=0),
            blob_points=_integer(group, "blob_points", where, low=0),
            blob_distance=_pair(group, "blob_distance", where, low=0.0),
        )


@dataclass(frozen=True)
class BuildingParams:
    """The checked ``synthesize.buildings.NAME`` entry."""

    seed: int
    storeys: int
    rooms: int
    size: tuple[float, float]
    rotation: float
    offset: tuple[float, float, float]

    @classmethod
    def from_mapping(cls, group: Mapping, where: str = "synthesize.buildings.NAME") -> "BuildingParams":
        """Check every key of the entry; raise :class:`ParamsError` naming the first bad one."""
        size = _pair(group, "size", where, low=1.0, ordered=False)
        offset = _get(group, "offset", where)
        try:
            ox, oy, oz = (float(v) for v in offset)
        except (TypeError, ValueError):
            raise ParamsError(f"{where}.offset must be [x, y, z] in metres, got {offset!r}") from None
        if not all(math.isfinite(v) for v in (ox, oy, oz)):
            raise ParamsError(f"{where}.offset must be finite, got {offset!r}")
        return cls(
            seed=_integer(group, "seed", where, low=0),
            storeys=_integer(group, "storeys", where, low=1),
            rooms=_integer(group, "rooms", where, low=1),
            size=size,
            rotation=_number(group, "rotation", where),
            offset=(ox, oy, oz),
        )
