"""A terrestrial laser scanner: stations, ray casting, and what a real instrument gets wrong.

A station shoots rays on an azimuth/elevation grid (``angular_step`` apart, elevations from
``min_elevation`` up to the zenith), so density falls with range and with incidence, walls
shadow what is behind furniture, and open doors show the next room. Windows and entrance
doors are empty holes (glass returns little a scanner can use): a ray through one meets
nothing and is lost. Ray casting is open3d's
:class:`open3d.t.geometry.RaycastingScene` (Embree): it returns, per ray, the distance to the
first triangle hit (``t_hit``, ``inf`` for a miss, in units of the direction's length) and
that triangle's index (``primitive_ids``); triangles are hit from either side.

The instrument's errors, all drawn from the one generator:

* returns beyond ``max_range`` are lost;
* a return at grazing incidence is lost with probability ``1 - |cos i| / grazing_cutoff``
  (0 at ``|cos i| >= grazing_cutoff``, 1 at 90 degrees);
* the range has Gaussian noise along the ray (``range_noise``, metres);
* ``outlier_fraction`` of the returns are mixed pixels: moved along their ray to between
  half and one and a half times their range (labelled OUTLIER);
* ``blobs`` far clusters (trees, cars) of ``blob_points`` points lie ``blob_distance`` metres
  outside the building (OUTLIER, space -1, storey -1).

Each return's truth comes from the triangle it hit (class, storey) and from the position:
the space is the one whose interior holds the hit point moved 3 cm along the face's normal
towards the scanner, so the two faces of a shared wall get the two spaces they face.

With ``trajectory: mobile`` the scanner is walked instead along a path through the corridor
and every room of each storey (:func:`make_trajectory`), and at every ``mobile_spacing``
metres of it shoots one line of rays: a circle in a vertical plane, ``mobile_line_step``
apart, that turns ``mobile_turn`` degrees about the vertical from one position to the next
(a rotating lidar head). The returns then lie at about uniform density along the path.

The export may drop returns (:func:`crop_spaces`, ``ceiling``, ``floor``, ``crop_top``): all
ceiling (floor) returns, those of some spaces, or everything above a height over its storey's
floor. A crop removes returns from the scan as made, so a cropped scan is the uncropped one
less some points.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
import open3d as o3d
import shapely
import shapely.ops
from scipy.cluster.vq import kmeans2
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from orthobim.schema import PointClass
from orthobim.synth.layout import Layout, SpaceLocator
from orthobim.synth.mesh import TriangleMesh
from orthobim.synth.params import ScannerParams

log = logging.getLogger("orthobim.synth")

#: How far a hit is moved towards the scanner before looking up its space (metres).
NUDGE = 0.03
#: A hit whose nudged position lies in no interior (a doorway's floor, a jamb, a window's
#: sill or head) takes the nearest space within this distance (metres): more than the
#: thickest wall, since a reveal's outer edge is a wall's thickness from the room.
NEAREST_SPACE = 1.0
#: Stations keep this far from walls (metres).
STATION_WALL_CLEARANCE = 0.5
#: Spacing of the candidate positions stations are picked from (metres).
STATION_GRID = 0.2
#: A station is picked at random among candidates this close to its cluster centre (metres).
STATION_SPREAD = 0.4
#: Lloyd iterations spreading a space's stations over its floor.
KMEANS_ITERATIONS = 12
#: Mixed pixels land between these multiples of their true range.
MIXED_PIXEL_RANGE = (0.5, 1.5)
#: Intensity model: reflectivity x (BASE + (1 - BASE) |cos i|) x exp(-range / FALLOFF) + noise.
INTENSITY_BASE, INTENSITY_FALLOFF, INTENSITY_NOISE = 0.2, 60.0, 0.01
#: Mixed pixels return this fraction of the intensity (a part of the beam).
MIXED_PIXEL_INTENSITY = (0.2, 0.7)
#: Spread of a far blob's points (metres, standard deviation per axis).
BLOB_SPREAD = (0.5, 2.5)
#: Rays cast per call, to bound memory.
RAY_CHUNK = 1_000_000
#: A mobile scanner's path keeps this far from wall faces and columns (metres).
PATH_WALL_CLEARANCE = 0.4
#: Cell of the grid a mobile path is routed on (metres).
PATH_GRID = 0.1


@dataclass(frozen=True)
class Station:
    """A scanner position: ``xyz`` in metres (local frame) in ``space`` of ``storey``."""

    xyz: tuple[float, float, float]
    space: int
    storey: int


def _kmeans(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` cluster centres of ``points`` (shape (m, 2)), started from a random draw of them.

    A cluster left empty keeps its centre (scipy warns; that is expected here, so it is quiet).
    """
    start = points[rng.choice(len(points), size=n, replace=False)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        centres, _ = kmeans2(points, start, iter=KMEANS_ITERATIONS, minit="matrix", missing="warn")
    return centres[np.lexsort((centres[:, 1], centres[:, 0]))]


def place_stations(plan: Layout, sp: ScannerParams, rng: np.random.Generator) -> list[Station]:
    """About one station per ``area_per_station`` m² of each space's floor, at least one each.

    Corridors get one every ``sqrt(area_per_station)`` metres of their length if that is more.

    A space's stations are spread like a surveyor would spread them: cluster centres of its
    free floor (k-means), each nudged to a random free spot nearby, and kept
    :data:`STATION_WALL_CLEARANCE` from the walls. Heights are ``station_height`` above the
    floor plus a uniform jitter of up to ``station_height_jitter``.
    """
    stations = []
    elevation = {s.index: s.elevation for s in plan.storeys}
    columns = {}
    for c in plan.columns:
        columns.setdefault(c.space, []).append(c.footprint().buffer(STATION_WALL_CLEARANCE, join_style="mitre"))
    for space in plan.spaces:
        region = space.interior.buffer(-STATION_WALL_CLEARANCE, join_style="mitre")
        if region.is_empty:
            region = space.interior.buffer(-0.25 * STATION_WALL_CLEARANCE, join_style="mitre")
        if space.id in columns:  # a surveyor does not set up inside a column
            region = region.difference(shapely.union_all(columns[space.id]))
        x0, y0, x1, y1 = region.bounds if not region.is_empty else space.interior.bounds
        gx, gy = np.meshgrid(np.arange(x0, x1 + 1e-9, STATION_GRID), np.arange(y0, y1 + 1e-9, STATION_GRID))
        inside = shapely.contains_xy(region, gx, gy)
        free = np.c_[gx[inside], gy[inside]]
        if len(free) == 0:
            p = space.interior.representative_point()
            free = np.array([[p.x, p.y]])
        n = round(space.interior.area / sp.area_per_station)
        if space.kind == "corridor":
            # a corridor seen from one end is all grazing incidence: set up every
            # sqrt(area_per_station) metres along it, as a surveyor would
            width = min(min(r[2] - r[0], r[3] - r[1]) for r in space.rects)
            n = max(n, round(space.interior.area / width / np.sqrt(sp.area_per_station)))
        n = int(min(len(free), max(1, n)))
        for centre in _kmeans(free, n, rng):
            near = np.flatnonzero(np.hypot(*(free - centre).T) <= STATION_SPREAD)
            pick = free[rng.choice(near)] if len(near) else free[np.argmin(np.hypot(*(free - centre).T))]
            z = elevation[space.storey] + sp.station_height + rng.uniform(-1, 1) * sp.station_height_jitter
            stations.append(Station(xyz=(round(float(pick[0]), 3), round(float(pick[1]), 3), round(float(z), 3)),
                                    space=space.id, storey=space.storey))
    log.info("stations: %d in %d spaces", len(stations), len(plan.spaces))
    return stations


def ray_directions(sp: ScannerParams, azimuth0: float) -> np.ndarray:
    """Unit ray directions on the scanner's grid, shape (n_elevation * n_azimuth, 3).

    Azimuths run from ``azimuth0`` (degrees) round the full circle, elevations from
    ``min_elevation`` to +90 degrees, both ``angular_step`` apart. Like a real scanner the grid
    is regular in angle, so the zenith is oversampled.
    """
    step = sp.angular_step
    n_az = int(round(360.0 / step))
    n_el = int(np.floor((90.0 - sp.min_elevation) / step + 1e-9)) + 1
    az = np.radians(azimuth0 + step * np.arange(n_az))
    el = np.radians(sp.min_elevation + step * np.arange(n_el))
    ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
    return np.stack([ce * np.cos(az), ce * np.sin(az), np.broadcast_to(se, (n_el, n_az))], axis=-1).reshape(-1, 3)


def _cast(scene, origin: np.ndarray, directions: np.ndarray):
    """First hits of rays from ``origin`` (shape (3,), or (n, 3) one per ray) along ``directions``."""
    t = np.empty(len(directions), dtype=np.float32)
    prim = np.empty(len(directions), dtype=np.uint32)
    for a in range(0, len(directions), RAY_CHUNK):
        d = directions[a:a + RAY_CHUNK]
        o = origin if origin.ndim == 1 else origin[a:a + RAY_CHUNK]
        rays = np.concatenate([np.broadcast_to(o, d.shape), d], axis=1).astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(rays))
        t[a:a + RAY_CHUNK] = ans["t_hit"].numpy()
        prim[a:a + RAY_CHUNK] = ans["primitive_ids"].numpy()
    return t, prim


def _plane_distance(mesh: TriangleMesh, tri: np.ndarray, normal: np.ndarray, along: np.ndarray,
                    origin: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Each ray's distance to the plane of the triangle it hit, in float64 (units of its direction).

    Embree's float32 ``t_hit`` differs in its last bits from one CPU to another (its reciprocal
    approximations depend on the instruction set), and a micrometre moves a point across a
    subsampling cell now and then, so the same seed gave another scan elsewhere. Taken again
    from the hit triangle's plane, the distance depends on Embree only through which triangle
    was hit. Rays almost parallel to their triangle keep Embree's distance. ``origin`` is one
    position, shape (3,), or one per ray.
    """
    exact = np.abs(along) > 1e-9
    v0 = mesh.vertices[mesh.triangles[tri[exact], 0]].astype(np.float64) - (origin if origin.ndim == 1
                                                                             else origin[exact])
    n = normal[exact]
    out = t.copy()
    # written out rather than einsum, whose summation may take another path on another CPU
    out[exact] = (n[:, 0] * v0[:, 0] + n[:, 1] * v0[:, 1] + n[:, 2] * v0[:, 2]) / along[exact]
    return out


@dataclass(frozen=True)
class Crop:
    """What the scan's export leaves out.

    ``spaces`` maps a class (``PointClass.CEILING``, ``PointClass.FLOOR``) to the ids of the
    spaces whose returns of it are dropped, None for every space; ``top`` (metres, or None)
    drops every return more than that above its storey's floor, ``floors`` (storey index to
    floor-top height, metres).
    """

    spaces: dict
    top: float | None
    floors: dict

    @property
    def active(self) -> bool:
        return bool(self.spaces) or self.top is not None


def crop_spaces(plan: Layout, sp: ScannerParams, rng: np.random.Generator) -> Crop:
    """The export's crop from ``ceiling``, ``floor``, ``crop_fraction`` and ``crop_top``.

    A ``partial`` crop draws ``round(crop_fraction * spaces)`` spaces of the whole building;
    drawn after the scan, it leaves every other point as it was.
    """
    drop = {}
    ids = [s.id for s in plan.spaces]
    for cls, mode in ((int(PointClass.CEILING), sp.ceiling), (int(PointClass.FLOOR), sp.floor)):
        if mode == "none":
            drop[cls] = None
        elif mode == "partial":
            n = int(round(sp.crop_fraction * len(ids)))
            drop[cls] = frozenset(int(ids[i]) for i in rng.choice(len(ids), size=n, replace=False))
    return Crop(spaces=drop, top=sp.crop_top, floors={s.index: s.elevation for s in plan.storeys})


def scan(mesh: TriangleMesh, stations: list[Station], sp: ScannerParams, locator: SpaceLocator,
         rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Scan the mesh from every station, or along the trajectory for ``trajectory: mobile``.

    ``stations`` are the tripod's stations, or the mobile scanner's positions in path order
    (:func:`make_trajectory`).

    Returns
    -------
    dict of ndarray
        ``xyz`` (n, 3) float64 metres in the local frame, ``intensity`` (n,) float32 in 0..1,
        ``gt_class`` int8, ``gt_space`` int32, ``gt_storey`` int16; stations one after another;
        and for :func:`apply_crop`, the class and space of the surface each ray hit
        (``surface``, ``surface_space``, mixed pixels' too) and the storey it was shot on
        (``origin_storey``).
    """
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices), o3d.core.Tensor(mesh.triangles))
    parts = []
    if sp.trajectory == "mobile":
        for storey in sorted({s.storey for s in stations}):
            mine = [s for s in stations if s.storey == storey]
            own = _scan_mobile(scene, mesh, mine, sp, locator, rng)
            parts += own
            log.info("storey %d: %d points from %d positions along %.1f m of path", storey,
                     sum(len(p["xyz"]) for p in own), len(mine), len(mine) * sp.mobile_spacing)
    else:
        for k, station in enumerate(stations):
            part = _scan_station(scene, mesh, station, sp, locator, rng)
            parts.append(part)
            log.info("station %d/%d (space %d, storey %d): %d points", k + 1, len(stations), station.space,
                     station.storey, len(part["xyz"]))
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def _scan_station(scene, mesh: TriangleMesh, station: Station, sp: ScannerParams, locator: SpaceLocator,
                  rng: np.random.Generator) -> dict[str, np.ndarray]:
    origin = np.asarray(station.xyz, dtype=np.float32).astype(np.float64)
    # the instrument's zero azimuth is wherever it was set up
    directions = ray_directions(sp, rng.uniform(0.0, sp.angular_step)).astype(np.float32).astype(np.float64)
    return _returns(scene, mesh, origin, directions, sp, locator, rng, station.storey)


def line_directions(sp: ScannerParams, azimuth: np.ndarray) -> np.ndarray:
    """A mobile scanner's lines: unit directions, shape (len(azimuth), k, 3).

    Each line is a circle of rays ``mobile_line_step`` degrees apart in the vertical plane at
    that azimuth (degrees), less those below ``min_elevation`` (the operator and the floor
    right under the scanner).
    """
    step = sp.mobile_line_step
    theta = np.radians(step * np.arange(int(round(360.0 / step))))
    theta = theta[np.arcsin(np.sin(theta)) >= np.radians(sp.min_elevation) - 1e-12]
    phi = np.radians(np.asarray(azimuth, dtype=np.float64))[:, None]
    ct, st = np.cos(theta)[None, :], np.sin(theta)[None, :]
    return np.stack([ct * np.cos(phi), ct * np.sin(phi), np.broadcast_to(st, (len(phi), len(theta)))], axis=-1)


def _scan_mobile(scene, mesh: TriangleMesh, positions: list[Station], sp: ScannerParams, locator: SpaceLocator,
                 rng: np.random.Generator) -> list[dict[str, np.ndarray]]:
    """One storey's returns along its path: a line per position, the line turning as it goes."""
    xyz = np.array([p.xyz for p in positions], dtype=np.float32).astype(np.float64)
    azimuth = rng.uniform(0.0, 360.0) + sp.mobile_turn * np.arange(len(positions))
    per_line = line_directions(sp, azimuth[:1]).shape[1]
    block = max(1, RAY_CHUNK // per_line)
    parts = []
    for a in range(0, len(positions), block):
        d = line_directions(sp, azimuth[a:a + block]).reshape(-1, 3).astype(np.float32).astype(np.float64)
        origin = np.repeat(xyz[a:a + block], per_line, axis=0)
        parts.append(_returns(scene, mesh, origin, d, sp, locator, rng, positions[0].storey))
    return parts


def _returns(scene, mesh: TriangleMesh, origin: np.ndarray, directions: np.ndarray, sp: ScannerParams,
             locator: SpaceLocator, rng: np.random.Generator, storey_of_origin: int) -> dict[str, np.ndarray]:
    """Cast rays from ``origin`` (shape (3,), or (n, 3) one per ray) and make their returns."""
    per_ray = origin.ndim == 2
    t, prim = _cast(scene, origin, directions)
    hit = np.isfinite(t) & (t <= sp.max_range)
    t, tri, d = t[hit].astype(np.float64), prim[hit].astype(np.int64), directions[hit]
    if per_ray:
        origin = origin[hit]
    normal = mesh.normals[tri]
    along = np.einsum("ij,ij->i", normal, d)
    t = _plane_distance(mesh, tri, normal, along, origin, t)
    cos_i = np.abs(along) / np.linalg.norm(d, axis=1)
    if sp.grazing_cutoff > 0:
        lost = rng.random(len(t)) < np.clip(1.0 - cos_i / sp.grazing_cutoff, 0.0, 1.0)
        keep = ~lost
        t, tri, d, normal, along, cos_i = t[keep], tri[keep], d[keep], normal[keep], along[keep], cos_i[keep]
        if per_ray:
            origin = origin[keep]
    n = len(t)
    true_xyz = origin + t[:, None] * d
    measured = t + rng.normal(0.0, sp.range_noise, n) if sp.range_noise > 0 else t.copy()
    mixed = rng.random(n) < sp.outlier_fraction
    measured[mixed] = t[mixed] * rng.uniform(*MIXED_PIXEL_RANGE, int(mixed.sum()))
    xyz = origin + measured[:, None] * d

    cls = mesh.cls[tri].copy()
    storey = mesh.storey[tri].copy()
    # the face's normal turned towards the scanner: the side of the surface the scanner saw
    facing = normal * np.where(along > 0, -1.0, 1.0)[:, None]
    probe = true_xyz[:, :2] + NUDGE * facing[:, :2]
    space = np.full(n, -1, dtype=np.int32)
    for k in np.unique(storey):
        mine = storey == k
        space[mine] = locator.locate(probe[mine], int(k))
        unplaced = mine & (space < 0)
        if unplaced.any():
            space[unplaced] = locator.nearest(probe[unplaced], int(k), NEAREST_SPACE)

    intensity = (mesh.reflectivity[tri] * (INTENSITY_BASE + (1 - INTENSITY_BASE) * cos_i)
                 * np.exp(-t / INTENSITY_FALLOFF))
    intensity[mixed] *= rng.uniform(*MIXED_PIXEL_INTENSITY, int(mixed.sum()))
    intensity = np.clip(intensity + rng.normal(0.0, INTENSITY_NOISE, n), 0.0, 1.0)

    # what each ray hit and where, before mixed pixels are relabelled: a crop takes them too
    surface, surface_space = cls.copy(), space.copy()
    cls[mixed] = int(PointClass.OUTLIER)
    storey[mixed] = -1
    space[mixed] = -1
    return {"xyz": xyz, "intensity": intensity.astype(np.float32), "gt_class": cls.astype(np.int8),
            "gt_space": space, "gt_storey": storey.astype(np.int16), "surface": surface.astype(np.int8),
            "surface_space": surface_space,
            "origin_storey": np.full(n, storey_of_origin, dtype=np.int16)}


def apply_crop(cloud: dict[str, np.ndarray], crop: Crop) -> dict[str, np.ndarray]:
    """The returns of :func:`scan` that ``crop`` keeps, without the keys only a crop reads."""
    helpers = ("surface", "surface_space", "origin_storey")
    out = {k: v for k, v in cloud.items() if k not in helpers}
    if not crop.active:
        return out
    keep = np.ones(len(cloud["xyz"]), dtype=bool)
    for c, ids in crop.spaces.items():
        dropped = cloud["surface"] == c
        if ids is not None:
            dropped &= np.isin(cloud["surface_space"], np.fromiter(sorted(ids), dtype=np.int32, count=len(ids)))
        keep &= ~dropped
    if crop.top is not None:
        floor = np.array([crop.floors[k] for k in range(len(crop.floors))])[cloud["origin_storey"]]
        keep &= cloud["xyz"][:, 2] - floor <= crop.top
    return {k: v[keep] for k, v in out.items()}


# --------------------------------------------------------------------------------------------
# a mobile scanner's path


def _free_floor(plan: Layout, storey: int, clear: float):
    """Where a mobile scanner's path may run on ``storey``: interiors ``clear`` of walls and
    columns, joined through the interior doors."""
    spaces = [s for s in plan.spaces if s.storey == storey]
    parts = [s.interior.buffer(-clear, join_style="mitre") for s in spaces]
    walls = {w.id: w for w in plan.walls if w.storey == storey}
    for o in plan.openings:
        w = walls.get(o.wall)
        if o.storey != storey or o.kind != "door" or w is None or w.exterior:
            continue
        along = max(0.5 * o.width - 0.2, PATH_GRID)
        across = 0.5 * w.thickness + clear + 2 * PATH_GRID
        c, d, n = np.asarray(o.centre), w.direction, w.left
        parts.append(shapely.Polygon([c + sa * along * d + sb * across * n
                                      for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]))
    free = shapely.union_all(parts)
    columns = [c.footprint().buffer(clear, join_style="mitre") for c in plan.columns if c.storey == storey]
    if columns:
        free = free.difference(shapely.union_all(columns))
    return free, spaces


def _route(free, targets: list[np.ndarray]) -> np.ndarray:
    """A polyline through ``targets`` in order, inside ``free``: shortest paths on a grid of
    :data:`PATH_GRID`, then straightened where a straight line stays inside."""
    x0, y0, x1, y1 = free.bounds
    xs, ys = np.arange(x0, x1, PATH_GRID) + PATH_GRID / 2, np.arange(y0, y1, PATH_GRID) + PATH_GRID / 2
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    ok = shapely.contains_xy(free, gx, gy)
    index = np.full(ok.shape, -1)
    index[ok] = np.arange(ok.sum())
    cells = np.c_[gx[ok], gy[ok]]
    rows, cols, weights = [], [], []
    h, w = index.shape
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):  # each neighbour pair once
        a = index[:h - di, max(0, -dj):w - max(0, dj)]
        b = index[di:, max(0, dj):w - max(0, -dj)]
        both = (a >= 0) & (b >= 0)
        rows.append(a[both])
        cols.append(b[both])
        weights.append(np.full(int(both.sum()), PATH_GRID * np.hypot(di, dj)))
    n = len(cells)
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    nodes = [int(np.argmin(np.hypot(*(cells - t).T))) for t in targets]
    room = free.buffer(0.5 * PATH_GRID)
    shapely.prepare(room)
    line = [cells[nodes[0]]]
    a = nodes[0]
    for b in nodes[1:]:
        if a == b:
            continue
        dist, pred = dijkstra(graph, directed=False, indices=a, return_predecessors=True)
        if not np.isfinite(dist[b]):  # walled off (a door narrower than the path's clearance)
            log.warning("mobile path: no way from (%.2f, %.2f) to (%.2f, %.2f) m; that target is left out",
                        *cells[a], *cells[b])
            continue
        leg, k = [], b
        while k != a and k >= 0:
            leg.append(k)
            k = pred[k]
        points = cells[[a] + leg[::-1]]
        # straighten each leg on its own (a whole tour would cut off the visits): from each
        # kept point on to the last point still in sight
        i = 0
        while i < len(points) - 1:
            j = i + 1
            while j + 1 < len(points) and shapely.covers(room, shapely.LineString([points[i], points[j + 1]])):
                j += 1
            line.append(points[j])
            i = j
        a = b
    return np.array(line)


def make_trajectory(plan: Layout, sp: ScannerParams) -> list[Station]:
    """A mobile scanner's positions, ``mobile_spacing`` apart along a path through each storey.

    The path starts at one end of the storey's corridor, visits every room in the order a
    walk along the door tree from the corridor takes them (nearer doors first; each of a
    room's rectangles at its centre), then the corridor's other ends. It keeps
    :data:`PATH_WALL_CLEARANCE` from walls and columns and passes rooms' doors in their
    middle. Positions are ``mobile_height`` above the floor; deterministic, no random draw.
    """
    clear = PATH_WALL_CLEARANCE
    out: list[Station] = []
    for st in plan.storeys:
        free, spaces = _free_floor(plan, st.index, clear)
        by_id = {s.id: s for s in spaces}
        corridor = next(s for s in spaces if s.kind == "corridor")
        ends = []
        for x0, y0, x1, y1 in corridor.rects:
            if x1 - x0 >= y1 - y0:
                ends += [np.array([x0, (y0 + y1) / 2]), np.array([x1, (y0 + y1) / 2])]
            else:
                ends += [np.array([(x0 + x1) / 2, y0]), np.array([(x0 + x1) / 2, y1])]
        start = ends[0]
        walls = {w.id: w for w in plan.walls if w.storey == st.index}
        links: dict[int, list[tuple[float, int]]] = {s.id: [] for s in spaces}
        for o in plan.openings:
            w = walls.get(o.wall)
            if o.storey == st.index and o.kind == "door" and w is not None and not w.exterior:
                a, b = w.spaces
                far = float(np.hypot(*(np.asarray(o.centre) - start)))
                links[a].append((far, b))
                links[b].append((far, a))
        targets, seen = [start], {corridor.id}

        def visit(sid):
            for _, nb in sorted(links[sid]):
                if nb in seen:
                    continue
                seen.add(nb)
                room = by_id[nb]
                inside = room.interior.buffer(-clear, join_style="mitre")
                for x0, y0, x1, y1 in room.rects:
                    c = shapely.Point((x0 + x1) / 2, (y0 + y1) / 2)
                    if not inside.covers(c) and not inside.is_empty:
                        c = shapely.ops.nearest_points(inside, c)[0]
                    targets.append(np.array([c.x, c.y]))
                visit(nb)

        visit(corridor.id)
        targets += sorted(ends[1:], key=lambda e: float(np.hypot(*(e - start))))
        line = _route(free, targets)
        seg = np.hypot(*np.diff(line, axis=0).T)
        arc = np.r_[0.0, np.cumsum(seg)]
        at = np.arange(0.0, arc[-1] + 1e-9, sp.mobile_spacing)
        xy = np.c_[np.interp(at, arc, line[:, 0]), np.interp(at, arc, line[:, 1])]
        space = np.full(len(xy), -1)
        for s in spaces:
            space[(space < 0) & shapely.contains_xy(s.interior, xy[:, 0], xy[:, 1])] = s.id
        for k in range(len(space)):  # in a doorway: the space it came from
            if space[k] < 0:
                space[k] = space[k - 1] if k else corridor.id
        z = st.elevation + sp.mobile_height
        out += [Station(xyz=(round(float(x), 3), round(float(y), 3), round(float(z), 3)), space=int(sid),
                        storey=st.index) for (x, y), sid in zip(xy, space)]
        log.info("storey %d: mobile path of %.1f m through %d spaces, %d positions", st.index, arc[-1], len(seen),
                 len(xy))
    return out


def scatter_blobs(plan: Layout, sp: ScannerParams, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Far clusters outside the building (trees, cars, a neighbour's facade), all OUTLIER.

    Each blob's centre lies ``blob_distance`` metres (drawn from the range) beyond the
    building's outline in a random plan direction, at a random height of the building.
    """
    x0, y0, x1, y1 = plan.outline().bounds
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
    top = plan.storeys[-1].elevation + plan.storeys[-1].height
    xyz, intensity = [], []
    for _ in range(sp.blobs):
        angle = rng.uniform(0.0, 2 * np.pi)
        u = np.array([np.cos(angle), np.sin(angle)])
        # distance from the centre to the outline along u, then out by the blob's distance
        to_edge = np.min(half / np.maximum(np.abs(u), 1e-12))
        distance = rng.uniform(*sp.blob_distance)
        c = np.r_[centre + (to_edge + distance) * u, rng.uniform(0.0, top)]
        spread = rng.uniform(*BLOB_SPREAD, 3)
        xyz.append(c + rng.normal(size=(sp.blob_points, 3)) * spread)
        intensity.append(np.clip(rng.uniform(0.05, 0.4) * np.exp(-distance / INTENSITY_FALLOFF)
                                 + rng.normal(0.0, INTENSITY_NOISE, sp.blob_points), 0.0, 1.0))
    m = sp.blobs * sp.blob_points
    return {
        "xyz": np.concatenate(xyz) if xyz else np.empty((0, 3)),
        "intensity": (np.concatenate(intensity) if intensity else np.empty(0)).astype(np.float32),
        "gt_class": np.full(m, int(PointClass.OUTLIER), dtype=np.int8),
        "gt_space": np.full(m, -1, dtype=np.int32),
        "gt_storey": np.full(m, -1, dtype=np.int16),
    }
