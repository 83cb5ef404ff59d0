"""Coordinates no building scan has are refused, in every format, with the likely cause.

The limits are :data:`orthobim.readers.MAX_COORDINATE` (10^8 m from the origin) and
:data:`orthobim.readers.MAX_EXTENT` (100 km across), after ``unit_scale``. Georeferenced scans
(UTM, zone-prefixed UTM, geocentric) are well inside them.
"""

from __future__ import annotations

import laspy
import numpy as np
import pandas as pd
import pytest
from pypcd4 import PointCloud
from scan_writers import GEO, write_e57, write_ply, write_text, xyz

from orthobim.cli import main
from orthobim.errors import ScanReadError
from orthobim.readers import MAX_COORDINATE, MAX_EXTENT, ingest, read_scan

GEO_MM = GEO * 1000  # the reference cloud in millimetres: y up to 5.335e9


def _las(path, points):
    header = laspy.LasHeader(point_format=0, version="1.2")
    header.scales = np.array([0.001] * 3)
    header.offsets = points.min(axis=0)
    las = laspy.LasData(header)
    las.x, las.y, las.z = points[:, 0], points[:, 1], points[:, 2]
    las.write(str(path))
    return path


def _pcd(path, points):
    PointCloud.from_points(list(points.T), ("x", "y", "z"), (np.float64,) * 3).save(path)
    return path


def _parquet(path, points):
    pd.DataFrame({"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]}).to_parquet(path)
    return path


WRITERS = {
    "xyz": lambda d, p: write_text(d / "scan.xyz", [list(r) for r in p]),
    "ply": lambda d, p: write_ply(d / "scan.ply", {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}),
    "ascii ply": lambda d, p: write_ply(d / "scan.ply", {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}, text=True),
    "pcd": lambda d, p: _pcd(d / "scan.pcd", p),
    "las": lambda d, p: _las(d / "scan.las", p),
    "e57": lambda d, p: write_e57(d / "scan.e57", [{"xyz": p}]),
    "parquet": lambda d, p: _parquet(d / "scan.parquet", p),
}

MM_HINT = r"is the scan in millimetres\? then read it with unit_scale 0.001 \(--unit-scale 0.001"


def test_a_coordinate_of_1e308_in_an_xyz_file_is_refused(tmp_path):
    points = GEO.copy()
    points[4, 0] = 1e308
    path = write_text(tmp_path / "a.xyz", [list(r) for r in points])
    with pytest.raises(ScanReadError) as info:
        read_scan(path)
    assert str(info.value) == (
        "a.xyz: x reaches 1e+308 m, beyond 1e+08 m (farther than any place on Earth) at 1 of 13 points: "
        "the file is corrupt or holds stray points far off: re-export it, or crop them away"
    )


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_a_georeferenced_scan_in_millimetres_read_as_metres_is_refused(tmp_path, fmt):
    path = WRITERS[fmt](tmp_path, GEO_MM)
    with pytest.raises(ScanReadError, match=rf"^{path.name}: y reaches 5.335e\+09 m, beyond 1e\+08 m .*at 13 of 13 points: {MM_HINT}"):
        read_scan(path)
    # the fix the message suggests works
    np.testing.assert_allclose(xyz(read_scan(path, unit_scale=0.001)), GEO, rtol=0, atol=1e-6)


def test_a_ply_with_a_huge_value_is_refused(tmp_path):
    fields = {"x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2].copy()}
    fields["z"][7] = -3.5e300
    path = write_ply(tmp_path / "room.ply", fields)
    with pytest.raises(ScanReadError, match=r"^room.ply: z reaches -3.5e\+300 m, beyond 1e\+08 m .*at 1 of 13 points: the file is corrupt"):
        read_scan(path)


@pytest.mark.parametrize(
    "origin",
    [
        (690000.0, 5335000.0, 10.0),  # UTM 32N
        (500000.0, 9999000.0, 10.0),  # UTM, southern hemisphere near the equator
        (32690000.0, 5335000.0, 10.0),  # UTM easting with its zone number in front
        (4_100_000.0, 700_000.0, 4_850_000.0),  # geocentric (ECEF)
        (-20_037_000.0, 19_900_000.0, 0.0),  # Web Mercator near its corner
    ],
    ids=["utm", "utm-south", "zone-prefixed", "ecef", "web-mercator"],
)
def test_georeferenced_scans_are_accepted_exactly(tmp_path, origin):
    points = np.asarray(origin) + (GEO - GEO[0])
    path = write_text(tmp_path / "geo.xyz", [list(r) for r in points])
    np.testing.assert_array_equal(xyz(read_scan(path)), points)


def test_the_limits_themselves_are_accepted(tmp_path):
    edge = write_text(tmp_path / "edge.xyz", [[MAX_COORDINATE, 0.0, 0.0], [MAX_COORDINATE - MAX_EXTENT, 0.0, 0.0]])
    np.testing.assert_array_equal(xyz(read_scan(edge))[:, 0], [MAX_COORDINATE, MAX_COORDINATE - MAX_EXTENT])
    beyond = write_text(tmp_path / "beyond.xyz", [[np.nextafter(MAX_COORDINATE, np.inf), 0.0, 0.0]])
    with pytest.raises(ScanReadError, match="beyond 1e"):
        read_scan(beyond)
    wide = write_text(tmp_path / "wide.xyz", [[0.0, 0.0, 0.0], [0.0, np.nextafter(MAX_EXTENT, np.inf), 0.0]])
    with pytest.raises(ScanReadError, match="wide.xyz spans 100 km in y"):
        read_scan(wide)


def test_limits_apply_after_unit_scale(tmp_path):
    path = write_text(tmp_path / "a.xyz", [list(r) for r in GEO_MM])
    with pytest.raises(ScanReadError, match=r"\(read with unit_scale 0.5\): check that unit_scale 0.5 is the scan's unit"):
        read_scan(path, unit_scale=0.5)
    # a value that unit_scale takes past float64 is refused, not dropped as infinite
    huge = write_text(tmp_path / "b.xyz", [[1e308, 1.0, 2.0], [1.0, 2.0, 3.0]])
    with pytest.raises(ScanReadError, match=r"b.xyz: x reaches inf m, beyond 1e\+08 m .*\(read with unit_scale 10\)"):
        read_scan(huge, unit_scale=10)


def test_infinite_coordinates_in_the_file_are_dropped_like_nan(tmp_path):
    """Exports mark points without a return with NaN or infinity: those are dropped and counted."""
    path = write_text(tmp_path / "a.xyz", [list(r) for r in GEO[:3]] + [[np.inf, 1.0, 2.0], [1.0, -np.inf, 2.0]])
    points, report = ingest(tmp_path)
    np.testing.assert_array_equal(xyz(points), GEO[:3])
    assert report["n_dropped_nonfinite"] == 2 and path.name in report["files"]


def test_a_stray_point_thousands_of_km_away_is_refused(tmp_path):
    points = np.vstack([GEO, [[690000.0, 5335000.0, 2.0e6]]])
    path = write_text(tmp_path / "a.xyz", [list(r) for r in points])
    with pytest.raises(ScanReadError) as info:
        read_scan(path)
    assert str(info.value) == (
        "a.xyz spans 2,000 km in z (from 10 to 2e+06 m), more than any building scan (100 km): "
        "the file is corrupt or holds stray points far off: re-export it, or crop them away"
    )


def test_a_local_scan_in_millimetres_of_a_long_building_is_refused(tmp_path):
    rng = np.random.default_rng(5)
    metres = rng.random((200, 3)) * [150.0, 20.0, 3.0]
    path = write_text(tmp_path / "hall.xyz", [list(r) for r in metres * 1000])
    with pytest.raises(ScanReadError, match=rf"^hall.xyz spans 1\d\d km in x .*more than any building scan \(100 km\): {MM_HINT}"):
        read_scan(path)


def test_a_dataset_mixing_georeferenced_and_local_scans_is_refused(tmp_path):
    write_text(tmp_path / "a_geo.xyz", [list(r) for r in GEO])
    write_text(tmp_path / "b_local.xyz", [list(r) for r in GEO - GEO.min(axis=0)])
    with pytest.raises(ScanReadError) as info:
        ingest(tmp_path)
    message = str(info.value)
    assert message.startswith(
        f"the scans of {tmp_path.name} span 5,335 km in y (b_local.xyz from 0 m, a_geo.xyz to 5.335e+06 m)"
    )
    assert message.endswith("they are in different coordinate systems or units; re-export them in one, or make each its own dataset")


@pytest.mark.parametrize("command", ["ingest", "info", "add"])
def test_commands_refuse_with_one_line_and_write_nothing(tmp_path, capsys, command):
    scan = write_text(tmp_path / "mm.xyz", [list(r) for r in GEO_MM])
    project = tmp_path / "project"
    project.mkdir()
    (project / "params.yaml").write_text("datasets: {}\n")
    argv = {
        "ingest": ["ingest", str(scan), str(project / "out.parquet")],
        "info": ["info", str(scan)],
        "add": ["add", str(scan), "--name", "mm", "--project", str(project)],
    }[command]
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("orthobim: error: mm.xyz: y reaches 5.335e+09 m")
    assert "--unit-scale 0.001" in lines[0] and "Traceback" not in captured.err
    assert sorted(p.name for p in project.rglob("*")) == ["params.yaml"]
    assert (project / "params.yaml").read_text() == "datasets: {}\n"
