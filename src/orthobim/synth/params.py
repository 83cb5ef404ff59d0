"""The simulator's settings: the ``synthesize`` stage's params groups, checked once, here.

:class:`orthobim.synth.Synthesize` (the stage's settings) holds one of each:
:class:`LayoutParams` (``synthesize.layout``), :class:`ScannerParams` (``synthesize.scanner``)
and :class:`BuildingParams` (``synthesize.buildings.NAME``). Each value is checked with a
message that names the key and says what a valid value looks like; the rest of the package
can then trust its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

from orthobim.settings import Settings, choice, integer, number, numbers

#: Least wall kept between a window's head and the ceiling (metres); a window drawn taller is
#: made shorter. Here, not in layout.py, because the params check needs it too.
WINDOW_LINTEL = 0.2


@dataclass(frozen=True)
class LayoutParams(Settings):
    """The ``synthesize.layout`` group: how the simulator draws a building.

    Parameters
    ----------
    interior_wall_thickness, exterior_wall_thickness : (float, float), metres
        Range ``[low, high]`` each wall's thickness is drawn from.
    ceiling_height : (float, float), metres
        Range of a storey's ceiling height (floor to ceiling).
    slab_thickness : float, metres
        Thickness of the slabs between storeys.
    plenum : float, metres
        Gap between the highest ceiling and the slab above.
    corridor_width : (float, float), metres
        Range of the corridor's width.
    min_room_width : float, metres
        Narrowest room drawn; leaves room for a door between walls.
    l_shape_probability : float, in [0, 1]
        Chance that two neighbouring rooms become one L-shaped room.
    corridor_bend_probability : float, in [0, 1]
        Chance that a storey's corridor bends into an L at one end.
    door_width, door_height : float, metres
        Size of every door (below the lowest ceiling).
    window_width, window_height : (float, float), metres
        Ranges of a window's size (one size per wall); a window is cut shorter where its head
        would come within :data:`WINDOW_LINTEL` of the ceiling.
    window_sill : (float, float), metres
        Range of the sill's height above the floor.
    windows_per_metre : float, per metre
        Windows per metre of exterior wall, and one at least in each room's (0: no windows).
    entrance_doors : int
        Doors of ``door_width`` x ``door_height`` in the ground floor corridor's exterior walls.
    clutter_per_m2 : float, per square metre
        Desks, chairs, cabinets and bookshelves per square metre of floor.
    wall_clutter_per_m : float, per metre
        Extra cabinets and bookshelves flush against the walls, per metre of a room's wall
        faces (0: none beyond ``clutter_per_m2``'s).
    open_plan : float, in [0, 1]
        Share of each storey's room-to-room walls left out; the rooms either side become one
        open-plan space (in the reference too).
    columns : int
        Free-standing box columns per storey, floor to ceiling, in rooms.
    column_size : (float, float), metres
        Range of a column's side (square columns).
    glass_walls : int
        Interior walls per storey that are glass partitions: only their frames (rails and
        mullions) return points; the reference keeps them as walls (``glass: true``).
    """

    GROUP = "synthesize.layout"

    interior_wall_thickness: tuple[float, float] = numbers(size=2, low=0.01, ordered=True, unit="m")
    exterior_wall_thickness: tuple[float, float] = numbers(size=2, low=0.01, ordered=True, unit="m")
    ceiling_height: tuple[float, float] = numbers(size=2, low=0.5, ordered=True, unit="m")
    slab_thickness: float = number(low=0, low_open=True, unit="m")
    plenum: float = number(low=0, unit="m")
    corridor_width: tuple[float, float] = numbers(size=2, low=0.5, ordered=True, unit="m")
    min_room_width: float = number(low=0.5, unit="m")
    l_shape_probability: float = number(low=0, high=1)
    corridor_bend_probability: float = number(low=0, high=1)
    door_width: float = number(low=0, low_open=True, unit="m")
    door_height: float = number(low=0, low_open=True, unit="m")
    window_width: tuple[float, float] = numbers(size=2, low=0.1, ordered=True, unit="m")
    window_height: tuple[float, float] = numbers(size=2, low=0.1, ordered=True, unit="m")
    window_sill: tuple[float, float] = numbers(size=2, low=0, ordered=True, unit="m")
    windows_per_metre: float = number(low=0, unit="per m")
    entrance_doors: int = integer(low=0)
    clutter_per_m2: float = number(low=0, unit="per m2")
    wall_clutter_per_m: float = number(low=0, unit="per m")
    open_plan: float = number(low=0, high=1)
    columns: int = integer(low=0)
    column_size: tuple[float, float] = numbers(size=2, low=0.05, ordered=True, unit="m")
    glass_walls: int = integer(low=0)

    def validate(self, fail):
        if self.door_height >= self.ceiling_height[0]:
            raise fail("door_height", f"must be below the lowest ceiling ({self.ceiling_height[0]} m, "
                                      f"{self.GROUP}.ceiling_height[0])")
        if self.door_width + 2 * self.interior_wall_thickness[1] > self.min_room_width:
            raise fail("min_room_width", f"leaves no room for a door of {self.door_width} m between walls of up "
                                         f"to {self.interior_wall_thickness[1]} m")
        if self.window_sill[1] + self.window_height[0] + WINDOW_LINTEL > self.ceiling_height[0] + 1e-9:
            raise fail("window_sill", f"at most {self.window_sill[1]} m, plus the shortest window "
                                      f"({self.window_height[0]} m, {self.GROUP}.window_height[0]) and a lintel of "
                                      f"{WINDOW_LINTEL} m must fit under the lowest ceiling ({self.ceiling_height[0]} m):"
                                      " lower the sill or the window height")


@dataclass(frozen=True)
class ScannerParams(Settings):
    """The ``synthesize.scanner`` group: the simulated terrestrial laser scanner.

    Parameters
    ----------
    angular_step : float, degrees
        Between rays, in azimuth and elevation.
    min_elevation : float, degrees
        The tripod's blind cone below.
    station_height, station_height_jitter : float, metres
        The scanner's height above the floor, and the spread of it between stations.
    area_per_station : float, square metres
        Floor area per scanner station.
    max_range : float, metres
        Farthest return.
    range_noise : float, metres
        Standard deviation of a return along its ray.
    grazing_cutoff : float, in [0, 1]
        Returns with ``|cos(incidence)|`` below this are mostly lost.
    outlier_fraction : float, in [0, 0.5]
        Mixed-pixel returns scattered along their rays.
    blobs : int
        Far-away clusters (trees, cars seen through openings).
    blob_points : int, points
        Points per blob.
    blob_distance : (float, float), metres
        Range of a blob's distance.
    trajectory : {"tripod", "mobile"}
        Tripod stations (``area_per_station``, ``angular_step``), or a mobile scanner walked
        along a path through every corridor and room of each storey.
    mobile_spacing : float, metres
        Between a mobile scanner's positions along its path (one scan line each).
    mobile_height : float, metres
        A mobile scanner's height above the floor.
    mobile_line_step : float, degrees
        Between the rays of a mobile scanner's line (a full circle in a vertical plane, less
        the blind cone below ``min_elevation``).
    mobile_turn : float, degrees
        How far the line's plane turns about the vertical from one position to the next.
    ceiling, floor : {"full", "partial", "none"}
        Which ceiling (floor) returns the exported scan keeps: all, those of all but a
        ``crop_fraction`` share of the spaces, or none.
    crop_fraction : float, in [0, 1]
        Share of the spaces whose ceiling (floor) returns a ``partial`` crop drops.
    crop_top : float or null, metres
        Height above its storey's floor above which every return is cropped, as a mobile
        scanner's export is (null: no height crop).
    """

    GROUP = "synthesize.scanner"

    angular_step: float = number(low=0.01, high=30.0, unit="deg")
    min_elevation: float = number(low=-90.0, high=89.0, unit="deg")
    station_height: float = number(low=0.1, unit="m")
    station_height_jitter: float = number(low=0, unit="m")
    area_per_station: float = number(low=0, low_open=True, unit="m2")
    max_range: float = number(low=0, low_open=True, unit="m")
    range_noise: float = number(low=0, unit="m")
    grazing_cutoff: float = number(low=0, high=1)
    outlier_fraction: float = number(low=0, high=0.5)
    blobs: int = integer(low=0)
    blob_points: int = integer(low=0, unit="points")
    blob_distance: tuple[float, float] = numbers(size=2, low=0, ordered=True, unit="m")
    trajectory: str = choice("tripod", "mobile")
    mobile_spacing: float = number(low=0.005, unit="m")
    mobile_height: float = number(low=0.1, unit="m")
    mobile_line_step: float = number(low=0.05, high=30.0, unit="deg")
    mobile_turn: float = number(low=0, high=180.0, unit="deg")
    ceiling: str = choice("full", "partial", "none")
    floor: str = choice("full", "partial", "none")
    crop_fraction: float = number(low=0, high=1)
    crop_top: float = number(low=0, low_open=True, unit="m", nullable=True)


@dataclass(frozen=True)
class BuildingParams(Settings):
    """One ``synthesize.buildings.NAME`` entry: a building to simulate.

    Parameters
    ----------
    seed : int
        Seeds every random choice of the building and its scan.
    storeys : int
        Number of storeys.
    rooms : int
        Rooms per storey (a target).
    size : (float, float), metres
        Footprint ``[W, D]``.
    rotation : float, degrees
        About z, applied to the finished scene.
    offset : (float, float, float), metres
        ``[x, y, z]`` added after the rotation (a georeferencing offset).

    The entry may also hold ``layout`` and ``scanner``: some keys of those groups, for this
    building alone; :class:`orthobim.synth.Synthesize` reads and checks them.
    """

    GROUP = "synthesize.buildings.{name}"

    seed: int = integer(low=0)
    storeys: int = integer(low=1)
    rooms: int = integer(low=1)
    size: tuple[float, float] = numbers(size=2, low=1.0, unit="m")
    rotation: float = number(unit="deg")
    offset: tuple[float, float, float] = numbers(size=3, unit="m")
