"""A trained scene localizes from Python: reloc_trainer trains the tiny profile (stages 0, 1, 2) on
a reloc_sim tiny town with test_trainer_learns' settings, and reloc.Localizer must place at least a
fifth of the training scans within 2 m of ground truth, the bar that C++ test holds (an untrained
model places none)."""
import pytest

import reloc
from helpers import run_tool


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("trained")
    run_tool("tools/sim/reloc_sim", "generate", "--preset", "tiny", "--seed", "11", "--out", d / "scene",
             log=d / "sim_scene.log")
    run_tool("tools/sim/reloc_sim", "generate", "--preset", "tiny", "--seed", "12", "--out", d / "pretrain",
             log=d / "sim_pretrain.log")
    run_tool("trainer/reloc_trainer", "run", "--stage", "all", "--profile", "tiny", "--dataset", d / "scene",
             "--backbone-dataset", d / "pretrain", "--scene", "town", "--out", d / "models", "--seed", "3",
             "--threads", "2", "--max-scans", "72", "--set", "stage0.epochs=2", "--no-progress",
             log=d / "train.log", timeout=900)
    return d


def test_trained_scene_localizes_training_scans(trained):
    loc = reloc.Localizer(str(trained / "models/backbone.safetensors"),
                          scenes=[str(trained / "models/town.safetensors")], threads=2)
    ds = reloc.load_dataset(str(trained / "scene"))
    errors = []
    for seq in ds.with_role("train"):
        for i in range(0, len(seq), 4):
            r = loc.localize(seq.scan(i))
            errors.append(reloc.translation_error(seq.pose(i), r.T_world_lidar) if r.status == "ok" else float("inf"))
    good = sum(e < 2.0 for e in errors)
    print(f"localized {good}/{len(errors)} training scans within 2 m; errors (m): "
          + ", ".join(f"{e:.2f}" for e in sorted(errors)))
    assert good >= len(errors) // 5


def test_tracked_summary_agrees_with_its_track_csv(trained, tmp_path):
    """reloc_localize --track on the trained scene with the simulator's odometry: the summary's
    confirmed poses (state tracking, scan fused) are those of the per-scan track CSV, and a
    --track-bias-sweep tracker with the main tracker's settings reports the main tracker's NEES,
    while one with a shared bias reports more covariance, so a smaller NEES."""
    import csv
    import json
    track_csv, summary = tmp_path / "track.csv", tmp_path / "track.json"
    run_tool("tools/localize/reloc_localize", "--backbone", trained / "models/backbone.safetensors",
             "--scene-bundle", trained / "models/town.safetensors", "--dataset", trained / "scene", "--track",
             "--track-out", track_csv, "--track-summary", summary, "--track-bias-scale", "0",
             "--track-bias-sweep", "0:3", "2:3", "--threads", "2", log=tmp_path / "localize.log")
    rows = list(csv.DictReader(open(track_csv)))
    s = json.load(open(summary))
    assert len(rows) == s["scans"] > 0
    confirmed = [r for r in rows if r["state"] == "tracking" and r["scan_used"] == "1"]
    assert confirmed, "the trained model's scans were never fused"
    within = sum(float(r["t_err"]) <= 2.0 and float(r["r_err"]) <= 5.0 for r in confirmed)
    assert s["confirmed"]["coverage"] == pytest.approx(len(confirmed) / len(rows))
    assert s["confirmed"]["within_2m_5deg"] == pytest.approx(within / len(confirmed))
    same, biased = s["bias_sweep"]
    assert (same["bias_scale"], biased["bias_scale"]) == (0.0, 2.0)
    assert same["nees_mean"] == pytest.approx(s["nees"]["mean"], rel=1e-9)
    assert biased["nees_mean"] < same["nees_mean"]
