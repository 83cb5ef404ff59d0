"""Grid subsampling and connected-component noise removal."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from orthobim.errors import EmptyInputError, ParamsError, SchemaError
from conftest import settings as stage_settings
from orthobim.preprocess import RemoveNoise, Subsample, connected_components, remove_noise, subsample


def table(xyz, **extra):
    return pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], **extra})


def cells(xyz, cell):
    return {tuple(k) for k in np.floor((xyz - xyz.min(axis=0)) / cell).astype(np.int64)}


def dense_room(seed=0, n=60_000):
    """A noisy 4 x 3 x 2.5 m box of random returns, several per 5 cm cell."""
    rng = np.random.default_rng(seed)
    face = rng.integers(0, 6, n)
    xyz = rng.uniform([0, 0, 0], [4, 3, 2.5], (n, 3))
    for axis, hi in enumerate([4, 3, 2.5]):
        xyz[face == 2 * axis, axis] = 0.0
        xyz[face == 2 * axis + 1, axis] = hi
    return xyz + rng.normal(0, 0.003, xyz.shape)


class TestSubsample:
    def test_one_point_per_occupied_cell(self):
        xyz = dense_room()
        out = subsample(table(xyz), settings=stage_settings(Subsample))
        kept = out[["x", "y", "z"]].to_numpy()
        assert len(out) == len(cells(xyz, 0.05)) < len(xyz)
        # every kept point sits in a different cell of the input's grid (same origin)
        keys = np.floor((kept - xyz.min(axis=0)) / 0.05).astype(np.int64)
        assert len({tuple(k) for k in keys}) == len(out)

    def test_keeps_real_points_and_their_columns(self):
        xyz = dense_room(n=20_000)
        ids = np.arange(len(xyz), dtype=np.int32)
        points = table(xyz, gt_space=ids, gt_class=(ids % 4).astype(np.int8), intensity=ids.astype(np.float32))
        out = subsample(points, settings=stage_settings(Subsample))
        assert list(out.columns) == list(points.columns)
        assert all(out[c].dtype == points[c].dtype for c in points.columns)
        src = out["gt_space"].to_numpy()
        # coordinates and every other column are those of one real input row
        assert np.array_equal(out[["x", "y", "z"]].to_numpy(), xyz[src])
        assert np.array_equal(out["gt_class"].to_numpy(), (src % 4).astype(np.int8))
        assert np.array_equal(out.index, np.arange(len(out)))

    def test_keeps_the_point_nearest_the_cell_barycentre(self):
        xyz = np.array([[0.001, 0.001, 0.001], [0.020, 0.020, 0.020], [0.040, 0.040, 0.040], [0.049, 0.0, 0.0]])
        out = subsample(table(xyz), settings=stage_settings(Subsample))
        # barycentre (0.0275, 0.015, 0.015): the second point is nearest
        assert out[["x", "y", "z"]].to_numpy().tolist() == [xyz[1].tolist()]

    def test_huge_offsets(self):
        # several points per cell, all well inside their cell, so that the rounding of the
        # offset coordinates (1e-9 m) cannot move one across a cell boundary
        rng = np.random.default_rng(6)
        centres = (rng.integers(0, 80, (3000, 3)) + 0.5) * 0.05
        xyz = np.repeat(centres, 4, axis=0) + rng.uniform(-0.015, 0.015, (12000, 3))
        offset = np.array([690000.0, 5_300_000.0, 500.0])
        near = subsample(table(xyz), settings=stage_settings(Subsample))
        far = subsample(table(xyz + offset), settings=stage_settings(Subsample))
        assert len(near) == len(far)
        assert np.allclose(far[["x", "y", "z"]].to_numpy() - offset, near[["x", "y", "z"]].to_numpy(), atol=1e-6)

    def test_deterministic_and_order_independent_counts(self):
        xyz = dense_room(n=20_000)
        a = subsample(table(xyz), settings=stage_settings(Subsample))
        b = subsample(table(xyz), settings=stage_settings(Subsample))
        pd.testing.assert_frame_equal(a, b)
        shuffled = subsample(table(xyz[np.random.default_rng(5).permutation(len(xyz))]), settings=stage_settings(Subsample))
        assert len(shuffled) == len(a)

    def test_empty_and_bad_cell_are_refused(self):
        with pytest.raises(EmptyInputError):
            subsample(table(np.zeros((0, 3))), settings=stage_settings(Subsample))
        with pytest.raises(ParamsError):
            subsample(table(np.zeros((3, 3))), settings=stage_settings(Subsample, cell=0))
        with pytest.raises(SchemaError, match="NaN"):
            subsample(table(np.array([[0.0, 0, 0], [np.nan, 0, 0]])), settings=stage_settings(Subsample))

    @settings(max_examples=40, deadline=None)
    @given(
        xyz=arrays(np.float64, st.tuples(st.integers(1, 300), st.just(3)), elements=st.floats(-5, 5)),
        cell=st.sampled_from([0.05, 0.1, 0.5]),
    )
    def test_never_adds_points_and_is_idempotent_in_count(self, xyz, cell):
        once = subsample(table(xyz), settings=stage_settings(Subsample, cell=cell))
        assert 1 <= len(once) <= len(xyz)
        assert len(once) == len(cells(xyz, cell))
        # a second pass (the grid now starts at the kept points' minimum) cannot add points
        assert len(subsample(once, settings=stage_settings(Subsample, cell=cell))) <= len(once)


class TestConnectedComponents:
    def test_chain_links_and_gap_splits(self):
        xyz = np.c_[np.r_[np.arange(10) * 0.2, 10 + np.arange(5) * 0.2], np.zeros(15), np.zeros(15)]
        labels = connected_components(xyz, 0.25)
        assert labels.tolist() == [0] * 10 + [1] * 5

    def test_matches_brute_force_single_linkage(self):
        from scipy.sparse.csgraph import connected_components as cc
        from scipy.spatial.distance import cdist

        rng = np.random.default_rng(7)
        for scale in (1.0, 2.0, 4.0):
            xyz = rng.uniform(0, scale, (400, 3))
            n_ref, ref = cc(cdist(xyz, xyz) <= 0.25, directed=False)
            labels = connected_components(xyz, 0.25)
            assert labels.max() + 1 == n_ref
            # same partition: each label maps to exactly one reference label and back
            pairs = set(zip(labels.tolist(), ref.tolist()))
            assert len(pairs) == n_ref

    def test_labels_ordered_by_size(self):
        xyz = np.r_[np.zeros((3, 3)), np.ones((5, 3)) * 10, np.ones((1, 3)) * 20]
        assert connected_components(xyz, 0.25).tolist() == [1, 1, 1, 0, 0, 0, 0, 0, 2]


class TestRemoveNoise:
    def test_far_blob_is_removed_and_building_kept(self):
        rng = np.random.default_rng(4)
        building = dense_room(n=40_000)
        blob = rng.normal(0, 0.3, (500, 3)) + [54.0, 0.0, 1.0]
        outliers = rng.uniform(-20, 20, (50, 3)) + [0, 0, 40]
        xyz = np.r_[building, blob, outliers]
        truth = np.r_[np.ones(len(building), bool), np.zeros(len(blob) + len(outliers), bool)]
        kept, report = remove_noise(table(xyz, gt_class=truth.astype(np.int8)), settings=stage_settings(RemoveNoise))
        assert len(kept) == len(building)
        assert (kept["gt_class"] == 1).all()
        assert report["n_in"] == len(xyz) and report["n_out"] == len(building)
        assert report["n_dropped"] == len(blob) + len(outliers)
        assert report["kept_sizes"] == [len(building)]
        assert report["n_components"] == 1 + report["n_dropped_components"]
        assert 0 < report["largest_dropped"] <= len(blob)

    def test_large_second_component_is_kept(self):
        a, b = dense_room(seed=1, n=30_000), dense_room(seed=2, n=25_000) + [20, 0, 0]
        kept, report = remove_noise(table(np.r_[a, b]), settings=stage_settings(RemoveNoise))
        assert len(kept) == len(a) + len(b)
        assert report["kept_sizes"] == [30_000, 25_000]

    def test_walls_of_a_room_without_floor_and_ceiling_are_kept(self):
        # a mobile scan cropped to 1.5-3.4 m: four walls and a desk, nothing links them
        rng = np.random.default_rng(7)

        def slab(lo, hi, n):
            return rng.uniform(lo, hi, (n, 3))

        walls = [
            slab([0.0, 0.3, 1.5], [0.02, 3.5, 3.4], 3000),
            slab([6.0, 0.3, 1.5], [6.02, 3.5, 3.4], 2500),
            slab([0.3, 0.0, 1.5], [5.7, 0.02, 3.4], 4000),
            slab([0.3, 3.8, 1.5], [5.7, 3.82, 3.4], 3500),
        ]
        desk = slab([2.0, 1.5, 1.5], [4.0, 2.5, 1.55], 5000)
        stray = slab([3.0, 2.0, 3.0], [3.05, 2.05, 3.05], 40)
        xyz = np.vstack([desk, *walls, stray])
        kept, report = remove_noise(table(xyz), settings=stage_settings(RemoveNoise))
        assert sorted(report["kept_sizes"]) == [2500, 3000, 3500, 4000, 5000]
        assert report["n_dropped"] == 40
        only_largest, _ = remove_noise(table(xyz), settings=stage_settings(RemoveNoise, min_fraction=1.0))
        assert len(only_largest) == 5000

    def test_georeferenced_input(self):
        xyz = np.r_[dense_room(n=30_000), [[60.0, 0, 0]]] + [690000.0, 5_300_000.0, 500.0]
        kept, report = remove_noise(table(xyz), settings=stage_settings(RemoveNoise))
        assert report["n_dropped"] == 1 and len(kept) == 30_000

    def test_empty_and_bad_params_are_refused(self):
        with pytest.raises(EmptyInputError):
            remove_noise(table(np.zeros((0, 3))), settings=stage_settings(RemoveNoise, min_points=10))
        with pytest.raises(ParamsError):
            remove_noise(table(np.zeros((3, 3))), settings=stage_settings(RemoveNoise, min_points=0))
        with pytest.raises(ParamsError):
            remove_noise(table(np.zeros((3, 3))), settings=stage_settings(RemoveNoise, distance=-1, min_points=10))
