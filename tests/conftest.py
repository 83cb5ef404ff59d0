"""Shared fixtures: tiny hand-built scenes with exactly known answers.

Each scene is a point table sampled on the surfaces of axis-aligned rooms (floor z=0,
ceiling, walls on the room's edges) with ground-truth class and space, seeded so a test
sees the same points every run.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orthobim.schema import PointClass

REAL_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
PARAMS_FILE = Path(__file__).resolve().parents[1] / "params.yaml"


def settings(cls, name=None, **overrides):
    """A stage's settings as the pipeline builds them, from the project's params.yaml.

    ``overrides`` change single values (checked like the file's), so a test says which of the
    pipeline's values it departs from: ``settings(FitModel, search=0.3)``. ``name`` picks the
    dataset or building of a per-item stage (``settings(Ingest, "demo")``).
    """
    return cls.from_dict(_project_params(), name=name, **overrides)


@functools.lru_cache(maxsize=1)
def _project_params():
    from orthobim.pipeline import load_params

    return load_params(PARAMS_FILE)  # read once; from_dict never changes it


def wall_points(rng, x0, y0, x1, y1, z0, z1, space, spacing=0.05):
    """Wall points of ``space`` on the vertical strip from (x0, y0) to (x1, y1), z0..z1, about ``spacing`` apart."""
    n_along = max(int(np.hypot(x1 - x0, y1 - y0) / spacing), 1)
    n_up = max(int((z1 - z0) / spacing), 1)
    t = rng.uniform(0, 1, n_along * n_up)
    z = rng.uniform(z0, z1, n_along * n_up)
    return pd.DataFrame({"x": x0 + t * (x1 - x0), "y": y0 + t * (y1 - y0), "z": z,
                         "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(space)})


def sample_room(rng, x0, y0, x1, y1, height, space, spacing=0.05, walls=True, ceiling=True, floor=True):
    """Points on the floor, ceiling and four walls of the box [x0,x1] x [y0,y1] x [0,height].

    Returns a DataFrame with x, y, z, gt_class, gt_space; roughly one point per
    ``spacing`` squared of surface, jittered uniformly within its cell.
    """
    parts = []

    def plane(u0, u1, v0, v1, make_xyz, cls):
        nu = max(int(round((u1 - u0) / spacing)), 1)
        nv = max(int(round((v1 - v0) / spacing)), 1)
        u, v = np.meshgrid((np.arange(nu) + 0.5) / nu, (np.arange(nv) + 0.5) / nv, indexing="ij")
        u = u0 + (u1 - u0) * (u.ravel() + rng.uniform(-0.3, 0.3, u.size) / nu)
        v = v0 + (v1 - v0) * (v.ravel() + rng.uniform(-0.3, 0.3, v.size) / nv)
        xyz = make_xyz(u, v)
        parts.append(pd.DataFrame({"x": xyz[0], "y": xyz[1], "z": xyz[2], "gt_class": int(cls), "gt_space": space}))

    if floor:
        plane(x0, x1, y0, y1, lambda u, v: (u, v, np.zeros_like(u)), PointClass.FLOOR)
    if ceiling:
        plane(x0, x1, y0, y1, lambda u, v: (u, v, np.full_like(u, height)), PointClass.CEILING)
    if walls:
        plane(x0, x1, 0, height, lambda u, v: (u, np.full_like(u, y0), v), PointClass.WALL)
        plane(x0, x1, 0, height, lambda u, v: (u, np.full_like(u, y1), v), PointClass.WALL)
        plane(y0, y1, 0, height, lambda u, v: (np.full_like(u, x0), u, v), PointClass.WALL)
        plane(y0, y1, 0, height, lambda u, v: (np.full_like(u, x1), u, v), PointClass.WALL)
    out = pd.concat(parts, ignore_index=True)
    out["gt_class"] = out["gt_class"].astype(np.int8)
    out["gt_space"] = out["gt_space"].astype(np.int32)
    return out


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def box_room(rng):
    """One 4 x 3 x 2.8 m room, space 0."""
    return sample_room(rng, 0.0, 0.0, 4.0, 3.0, 2.8, space=0)


@pytest.fixture
def two_rooms(rng):
    """Two rooms side by side sharing a 0.2 m wall at x = 4.0 (faces at 3.9 and 4.1)."""
    a = sample_room(rng, 0.0, 0.0, 3.9, 3.0, 2.8, space=0)
    b = sample_room(rng, 4.1, 0.0, 8.0, 3.0, 3.0, space=1)
    return pd.concat([a, b], ignore_index=True)


@pytest.fixture
def empty_cloud():
    return pd.DataFrame({"x": np.empty(0), "y": np.empty(0), "z": np.empty(0)})


@pytest.fixture
def real_data():
    """The folder of real scans beside the checkout; skips the test where it is absent."""
    if not REAL_DATA.is_dir():
        pytest.skip(f"real scans not found at {REAL_DATA}")
    return REAL_DATA


#: Test files that run the whole pipeline; they start first, so that on two workers
#: (`make test` runs pytest-xdist) the rest of the suite runs beside them instead of after.
LONG_FIRST = ("test_reproduce.py",)
#: Then two files of a few seconds: xdist's --dist loadfile hands each worker a second file
#: up front (its #277), and the one queued behind the pipeline-long file runs after it, at
#: the end of the suite, while the other worker has nothing left to do.
SHORT_NEXT = ("test_model.py", "test_readers_coordinates.py")


def pytest_collection_modifyitems(config, items):
    def rank(item):
        name = item.path.name
        return 0 if name in LONG_FIRST else (1 + SHORT_NEXT.index(name) if name in SHORT_NEXT else 9)

    items.sort(key=rank)  # stable: the rest keep their order

