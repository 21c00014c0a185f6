"""reloc.Client against a real reloc_server process (private DDS domain): a raw scan sent over DDS
comes back with the pose the in-process Localizer computes from the same bundles; a voxelized one is
answered too; a scene no server declares is an exception, not a hang."""
import pytest

import reloc
from helpers import Server, dds_domain

pytestmark = pytest.mark.skipif(not reloc.has_client, reason="built without RELOC_WITH_DDS")


@pytest.fixture(scope="module")
def served(town, tmp_path_factory):
    domain = dds_domain()
    log = tmp_path_factory.mktemp("server") / "server.log"
    server = Server(["--backbone", town["backbone"], "--scene-bundle", town["scene"], "--domain", domain,
                     "--server-id", "py_server", "--heartbeat", "0.2", "--max-batch", "1", "--max-points", "300000"],
                    log)
    try:
        server.wait_ready()
        client = reloc.Client(domain, robot_id="py_robot", timeout_s=60, retry_interval_s=0)
        yield client
        del client
    finally:
        server.stop()


def test_raw_scan_matches_in_process(town, served):
    decl = served.wait_for_scene("town", 30)
    assert decl is not None and decl.server_id == "py_server" and decl.voxel_size > 0
    seq = reloc.load_dataset(str(town["data"])).with_role("test")[0]
    local = reloc.Localizer(str(town["backbone"]), scenes=[str(town["scene"])], threads=2)
    for i in range(len(seq)):
        cloud = seq.scan(i)
        expect = local.localize(cloud)
        got = served.localize(cloud, scene="town", raw=True, with_intensity=True)
        assert got.replied and got.server_id == "py_server", (got.status, got.message)
        assert got.status in ("ok", "low_confidence"), (got.status, got.message)
        assert got.scene == "town" and got.num_correspondences == expect.num_correspondences
        assert got.num_inliers == expect.num_inliers
        assert got.translation == pytest.approx(expect.translation, abs=1e-3)
        assert got.covariance.shape == (6, 6)


def test_voxelized_scan_and_errors(town, served):
    assert served.wait_for_scene("town", 30) is not None
    cloud = reloc.load_dataset(str(town["data"])).with_role("test")[0].scan(0)
    r = served.localize(cloud, scene="town")  # voxelized here at the declared voxel size
    assert r.replied and r.status in ("ok", "low_confidence"), (r.status, r.message)
    assert r.num_correspondences > 0 and r.attempts >= 1 and r.latency_ms > 0
    with pytest.raises(RuntimeError, match="atlantis"):
        served.localize(cloud, scene="atlantis")  # no server declared it: nothing to voxelize at
    with pytest.raises(ValueError, match="no points"):
        served.localize([], scene="town")
    with pytest.raises(ValueError, match="robot id"):
        reloc.Client(dds_domain(), robot_id="not a valid id!")
    with pytest.raises(reloc.DdsError, match="domain"):
        reloc.Client(500)


def test_tracked_requests_carry_the_servers_track(town, served):
    """A stationary robot (identity motion) tracked from its operator's initial pose: every reply
    carries the server's track; an untracked request carries none; a bad covariance is refused."""
    assert served.wait_for_scene("town", 30) is not None
    seq = reloc.load_dataset(str(town["data"])).with_role("test")[0]
    cloud = seq.scan(0)
    eye = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    small = [[1e-4 if i == j else 0.0 for j in range(6)] for i in range(6)]
    first = served.localize(cloud, scene="town", initial_pose=seq.pose(0), initial_covariance=small)
    assert first.track_state == "tracking", (first.status, first.message, first.track_state)
    for _ in range(2):
        r = served.localize(cloud, scene="town", motion=eye, motion_covariance=small)
        assert r.track_state in ("tracking", "global"), (r.status, r.message, r.track_state)
        assert r.track_covariance.shape == (6, 6)
        fused = memoryview(r.track_T_world_lidar).tolist()
        # Coasting from the initial pose (a re-localization, 'global', moves it to the scans' pose).
        if r.track_state == "tracking" and not r.track_scan_used:
            truth = memoryview(seq.pose(0)).tolist()
            assert [fused[i][3] for i in range(3)] == pytest.approx([truth[i][3] for i in range(3)], abs=1e-6)
    assert served.localize(cloud, scene="town").track_state is None
    with pytest.raises(ValueError, match="motion_covariance"):
        served.localize(cloud, scene="town", motion=eye)
    bad = served.localize(cloud, scene="town", motion=eye, motion_covariance=[[-1.0 if i == j else 0.0 for j in range(6)]
                                                                            for i in range(6)])
    assert bad.status == "bad_input" and "motion hint refused" in bad.message
    assert bad.track_state == "bad_hint"
