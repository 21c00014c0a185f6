"""The in-process Localizer from Python gives what reloc_localize (the C++ program) gives on the same
bundles and scans, whatever the input form (PointCloud, buffer, list of tuples); bad input raises a
clear exception instead of crashing."""
import array
import csv
import math

import pytest

import reloc
from helpers import run_tool


@pytest.fixture(scope="module")
def localizer(town):
    return reloc.Localizer(str(town["backbone"]), scenes=[str(town["scene"])], threads=2)


@pytest.fixture(scope="module")
def sequence(town):
    return reloc.load_dataset(str(town["data"])).with_role("test")[0]


def as_float_buffer(values, shape):
    """A numpy-free 2-D float32 buffer: array.array viewed through a cast memoryview."""
    return memoryview(array.array("f", values)).cast("B").cast("f", shape)


def test_matches_reloc_localize(town, localizer, sequence, tmp_path):
    out = tmp_path / "results.csv"
    run_tool("tools/localize/reloc_localize", "--backbone", town["backbone"], "--scene-bundle", town["scene"],
             "--dataset", town["data"], "--out", out, "--threads", "2", log=tmp_path / "localize.log")
    expected = list(csv.DictReader(open(out)))
    assert len(expected) == len(sequence)
    for row in expected:
        r = localizer.localize(sequence.scan(int(row["index"])))
        assert r.ok, r.error
        assert r.status == row["status"]
        assert r.num_inliers == int(row["inliers"])
        assert r.num_correspondences == int(row["correspondences"]) > 0
        assert r.inlier_ratio == pytest.approx(float(row["inlier_ratio"]), rel=1e-6)
        if r.status == "ok":
            assert r.translation == pytest.approx([float(row[k]) for k in "xyz"], abs=1e-6)
            assert r.quaternion_xyzw == pytest.approx([float(row[k]) for k in ("qx", "qy", "qz", "qw")], abs=1e-6)


def test_result_fields(localizer, sequence):
    cloud = sequence.scan(0)
    r = localizer.localize(cloud, scene="town", keep_correspondences=True)
    T = memoryview(r.T_world_lidar).tolist()
    assert T[3] == [0, 0, 0, 1] and [row[3] for row in T[:3]] == pytest.approx(list(r.translation))
    assert math.fsum(q * q for q in r.quaternion_xyzw) == pytest.approx(1.0)
    assert r.covariance.shape == (6, 6) and r.covariance.format == "d"
    assert len(r.inliers) == r.num_inliers and r.inliers.format == "i"
    assert r.num_points == len(cloud) and r.num_voxels > 0 and r.voxel_size > 0
    assert r.scene == "town" and r.model_version == localizer.scene_info("town").version
    assert r.corr_lidar.shape == r.corr_world.shape == (r.num_correspondences, 3)
    assert set(r.timings) >= {"backbone_ms", "solver_ms", "total_ms"} and r.timings["total_ms"] > 0
    assert [s.scene for s in localizer.scenes] == ["town"] and localizer.has_scene("town")


def test_input_forms_agree(localizer, sequence):
    cloud = sequence.scan(1)
    xyzi = cloud.xyzi()
    by_cloud = localizer.localize(cloud)
    by_buffer = localizer.localize(xyzi)  # reloc.Array, (N, 4)
    by_memoryview = localizer.localize(memoryview(cloud))  # (N, 3) float32, no intensity
    for r in (by_buffer, by_memoryview):
        assert memoryview(r.T_world_lidar).tolist() == memoryview(by_cloud.T_world_lidar).tolist()
        assert r.num_inliers == by_cloud.num_inliers
    # A list of tuples and float64 (the default of most producers) work too.
    few = memoryview(xyzi).tolist()[::4]
    by_list = localizer.localize([tuple(p) for p in few])
    by_f64 = localizer.localize(memoryview(array.array("d", sum(few, []))).cast("B").cast("d", (len(few), 4)))
    assert memoryview(by_list.T_world_lidar).tolist() == memoryview(by_f64.T_world_lidar).tolist()
    # One backbone pass over two scans: the same pose up to float rounding.
    batch = localizer.localize_batch([cloud, sequence.scan(2)])
    assert len(batch) == 2 and batch[0].num_correspondences == by_cloud.num_correspondences
    assert batch[0].translation == pytest.approx(by_cloud.translation, abs=1e-3)


def test_bad_input_raises(town, localizer, tmp_path):
    with pytest.raises(TypeError, match="float32 or float64"):
        localizer.localize(memoryview(array.array("i", [1] * 12)).cast("B").cast("i", (4, 3)))
    with pytest.raises(ValueError, match=r"shape \(N, 3\) or \(N, 4\), got \(3, 2\)"):
        localizer.localize(as_float_buffer([0.0] * 6, (3, 2)))
    with pytest.raises(ValueError, match="shape"):
        localizer.localize(array.array("f", [0.0] * 12))  # 1-D
    (tmp_path / "empty.bin").write_bytes(b"")
    empty = reloc.read_cloud(str(tmp_path / "empty.bin"))
    assert memoryview(empty).shape == (0, 3)
    for points in (empty, memoryview(empty), empty.xyzi()):
        with pytest.raises(ValueError, match="no points"):
            localizer.localize(points)
    with pytest.raises(ValueError, match="no points"):
        localizer.localize([])
    with pytest.raises(ValueError, match="row 1 has 2 values"):
        localizer.localize([(0, 0, 0), (1, 2)])
    with pytest.raises(TypeError, match="not a number"):
        localizer.localize([(0, 0, "a")])
    with pytest.raises(TypeError, match="expected a buffer"):
        localizer.localize(42)
    with pytest.raises(ValueError, match="scene 'atlantis' is not loaded"):
        localizer.localize([(0, 0, 0)], scene="atlantis")
    # Too few points for the pipeline: a result that says why, not an exception.
    r = localizer.localize([(0.0, 0.0, 0.0)] * 10)
    assert not r.ok and "too few voxels" in r.error and r.status == "failed"


def test_bad_bundles_raise(town, tmp_path):
    with pytest.raises(reloc.BundleError, match="missing.safetensors"):
        reloc.Localizer(str(tmp_path / "missing.safetensors"))
    with pytest.raises(ValueError, match="solver"):
        reloc.Localizer(str(town["backbone"]), solver="icp")
    with pytest.raises(ValueError, match="device"):
        reloc.Localizer(str(town["backbone"]), device="tpu")
    loc = reloc.Localizer(str(town["backbone"]))
    with pytest.raises(ValueError, match="0 scenes are loaded"):
        loc.localize([(0, 0, 0)])
    with pytest.raises(reloc.BundleError, match="backbone"):
        loc.load_scene(str(town["backbone"]))  # a backbone is not a scene bundle
