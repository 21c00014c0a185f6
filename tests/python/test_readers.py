"""The dataset and cloud readers from Python: what reloc_sim wrote comes back through the buffer
protocol (no numpy), file formats round-trip, bad files raise reloc.IoError naming the file."""
import math
import struct

import pytest

import reloc


def rows(buf):
    return memoryview(buf).tolist()


def test_dataset_and_sequence(town):
    ds = reloc.load_dataset(str(town["data"]))
    assert ds.manifest["name"] == ds.name
    (seq,) = ds.with_role("test")
    assert ds.sequence(seq.name).name == seq.name and len(seq) == 3
    poses = seq.T_world_lidar
    assert poses.shape == (3, 4, 4) and poses.format == "d"
    assert rows(poses) == rows(reloc.read_kitti_poses(str(town["data"] / seq.name / "poses.txt")))
    assert rows(seq.pose(2)) == rows(poses)[2]
    for T in rows(poses):
        assert T[3] == [0.0, 0.0, 0.0, 1.0]
    assert len(seq.times) == 3 and seq.times == sorted(seq.times)
    with pytest.raises(IndexError):
        ds.sequence("no_such_sequence")
    with pytest.raises(IndexError):
        seq.scan(3)


def test_scan_buffer_matches_the_file(town):
    seq = reloc.load_dataset(str(town["data"])).with_role("test")[0]
    cloud = seq.scan(0)
    view = memoryview(cloud)
    assert view.format == "f" and view.shape == (len(cloud), 3) and len(cloud) > 1000
    # The .bin is float32 x, y, z, intensity per point.
    raw = open(seq.scan_paths[0], "rb").read()
    first = struct.unpack_from("<4f", raw, 0)
    assert view.tolist()[0] == list(first[:3])
    assert cloud.has_intensity and rows(cloud.intensity)[0] == first[3]
    assert rows(cloud.xyzi())[-1] == list(struct.unpack_from("<4f", raw, len(raw) - 16))
    assert rows(reloc.read_cloud(seq.scan_paths[0])) == view.tolist()
    labels = seq.labels(0)
    assert labels.shape == (len(cloud), 2) and labels.format == "H"


def test_formats_round_trip(town, tmp_path):
    cloud = reloc.load_dataset(str(town["data"])).with_role("test")[0].scan(1)
    expect = rows(cloud.xyzi())
    for name, write in (("c.bin", reloc.write_kitti_bin), ("c.pcd", reloc.write_pcd), ("c.ply", reloc.write_ply)):
        write(str(tmp_path / name), cloud)
        assert rows(reloc.read_cloud(str(tmp_path / name)).xyzi()) == expect, name
    # Explicit formats: the KITTI layout through "kitti", and a list of tuples as input.
    reloc.write_kitti_bin(str(tmp_path / "few.bin"), [(1.0, 2.0, 3.0, 0.5), (4.0, 5.0, 6.0, 0.25)])
    assert rows(reloc.read_cloud(str(tmp_path / "few.bin"), "kitti").xyzi()) == [[1, 2, 3, 0.5], [4, 5, 6, 0.25]]


def test_bad_files_raise_with_the_file_name(tmp_path):
    bad = tmp_path / "truncated.bin"
    bad.write_bytes(b"\0" * 10)  # not a multiple of 16 bytes
    with pytest.raises(reloc.IoError, match="truncated.bin"):
        reloc.read_cloud(str(bad))
    with pytest.raises(OSError):  # IoError is an OSError
        reloc.read_cloud(str(tmp_path / "missing.pcd"))
    poses = tmp_path / "poses.txt"
    poses.write_text("1 0 0 0 0 1 0 0 0 0 1 x\n")
    with pytest.raises(reloc.IoError, match="poses.txt:1"):
        reloc.read_kitti_poses(str(poses))
    with pytest.raises(ValueError, match="nope"):
        reloc.read_cloud(str(bad), "nope")
    with pytest.raises(reloc.IoError):
        reloc.load_dataset(str(tmp_path))


def test_pose_errors():
    T_gt = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    c, s = math.cos(0.1), math.sin(0.1)
    T_est = [[c, -s, 0, 3], [s, c, 0, 4], [0, 0, 1, 0], [0, 0, 0, 1]]
    assert reloc.translation_error(T_gt, T_est) == pytest.approx(5.0)
    assert reloc.rotation_error_deg(T_gt, T_est) == pytest.approx(math.degrees(0.1))
    with pytest.raises(ValueError, match="4x4"):
        reloc.translation_error(T_gt, [[1, 0], [0, 1]])
    with pytest.raises(ValueError, match="0 0 0 1"):
        reloc.translation_error(T_gt, [[1, 0, 0, 0]] * 4)
