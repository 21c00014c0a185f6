"""tools/plot/reloc_plot.py: each picture kind from the fixtures (files in the formats reloc_eval,
reloc_trainer and reloc_sim write), checked through matplotlib's objects: a title on every axes,
x/y labels with a unit in () or [] (category axes: a name), a legend or a colorbar, and the data
drawn; and the CLI: pictures written, bad input a one-line error with exit 2, never a traceback."""
import csv
import importlib.util
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools/plot/reloc_plot.py"
FIXTURES = Path(__file__).resolve().parent / "fixtures"
UNIT = re.compile(r"\([^)]+\)|\[[^\]]+\]")

spec = importlib.util.spec_from_file_location("reloc_plot", SCRIPT)
rp = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rp)


def fixture(name):
    return str(FIXTURES / name)


def plot_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def colorbar_of(ax):
    return next((c.colorbar for c in ax.collections if getattr(c, "colorbar", None) is not None), None)


def is_number(text):
    try:
        float(text.replace("\u2212", "-"))  # matplotlib's minus sign
        return True
    except ValueError:
        return False


def is_category_axis(axis):
    """Tick labels that are names (point classes), not numbers."""
    texts = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
    return bool(texts) and not any(is_number(t) for t in texts)


def check_labelled(fig):
    """Every plotting axes: title, labelled axes (units on numeric ones), legend or colorbar."""
    fig.canvas.draw()  # tick labels exist once drawn
    axes = plot_axes(fig)
    assert axes
    for ax in axes:
        assert ax.get_title(), ax
        for axis, label in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
            assert label, f"unlabelled axis in '{ax.get_title()}'"
            if not is_category_axis(axis):  # numeric: needs a unit
                assert UNIT.search(label), f"no unit in '{label}' ('{ax.get_title()}')"
        cb = colorbar_of(ax)
        assert ax.get_legend() is not None or cb is not None, f"no legend or colorbar in '{ax.get_title()}'"
        if cb is not None:
            assert UNIT.search(cb.ax.get_ylabel() or cb.ax.get_xlabel())


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.fixture
def queries():
    return rp.read_queries(fixture("queries.csv"))


@pytest.fixture
def ground_truth():
    return rp.read_ground_truth(fixture("ground_truth.csv"))


def test_trajectory_colours_estimates_by_error_capped_at_5_m(queries, ground_truth):
    fig = rp.traj_figure(queries, ground_truth, "LightLoc-style", "test_00")
    check_labelled(fig)
    (ax,) = plot_axes(fig)
    assert "LightLoc-style" in ax.get_title() and "test_00" in ax.get_title()
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    gt_line = ax.get_lines()[0]
    assert gt_line.get_label() == "ground truth"
    assert list(gt_line.get_xdata()) == ground_truth["test_00"][0]
    estimates, failures = ax.collections
    assert len(estimates.get_offsets()) == 5 and len(failures.get_offsets()) == 1
    assert list(estimates.get_array()) == [1.5, 2.5, 6.0, 3.5, 2.0]
    cb = colorbar_of(ax)
    assert (cb.norm.vmin, cb.norm.vmax) == (0, 5.0)
    assert cb.extend == "max"  # one estimate is 6 m off: beyond the cap
    assert "(m)" in cb.ax.get_ylabel()


def test_trajectory_cap_follows_vmax(queries, ground_truth):
    fig = rp.traj_figure(queries, ground_truth, "ReLoc full", "test_01", vmax=10)
    check_labelled(fig)
    cb = colorbar_of(plot_axes(fig)[0])
    assert cb.norm.vmax == 10 and cb.extend == "neither"


def test_error_cdfs_have_one_curve_per_method_and_count_failures(queries):
    fig = rp.cdf_figure(queries)
    check_labelled(fig)
    t_ax, r_ax = plot_axes(fig)
    assert "(m)" in t_ax.get_xlabel() and "(deg)" in r_ax.get_xlabel()
    for ax in (t_ax, r_ax):
        texts = legend_texts(ax)
        assert len(ax.get_lines()) == 2 and len(texts) == 2
        assert texts[0].startswith("ReLoc full") and texts[1].startswith("LightLoc-style")
    # ReLoc full: 9 of 10 queries answered, so its curve tops out at 90 %; LightLoc-style 8 of 10,
    # of which two are beyond 5 m.
    assert t_ax.get_lines()[0].get_ydata()[-1] == pytest.approx(90.0)
    assert t_ax.get_lines()[1].get_ydata()[-1] == pytest.approx(80.0)
    one = rp.cdf_figure(queries, sequence="test_01")
    assert "test_01" in plot_axes(one)[0].get_title()
    assert plot_axes(one)[0].get_lines()[0].get_ydata()[-1] == pytest.approx(75.0)


def test_per_class_bars_show_median_error_and_inlier_ratio():
    rows = rp.read_table(fixture("per_class.csv"), ["method", "class", "count", "median_error_m", "inlier_ratio"])
    fig = rp.per_class_figure(rows)
    check_labelled(fig)
    err_ax, inl_ax = plot_axes(fig)
    assert "(m)" in err_ax.get_ylabel() and "(%)" in inl_ax.get_ylabel()
    classes = [t.get_text() for t in err_ax.get_xticklabels()]
    assert classes == ["building", "vegetation", "moving_car", "static", "dynamic"]  # "all" left out
    assert legend_texts(err_ax) == ["ReLoc full", "LightLoc-style"]
    reloc_err, light_err = err_ax.containers
    assert [b.get_height() for b in reloc_err] == [0.8, 1.9, 6.5, 1.1, 6.5]
    assert math.isnan(light_err[2].get_height())  # no moving-car cells: no bar
    assert [round(b.get_height(), 6) for b in inl_ax.containers[0]] == [62, 31, 5, 55, 5]


@pytest.mark.parametrize("log, stage, unit, components", [
    ("stage1_log.csv", "stage 1", "(a.u.)", ["loss", "pose", "barlow"]),
    ("stage2_log.csv", "stage 2", "(m)", ["loss"])])
def test_training_curves_show_loss_per_epoch_and_learning_rate(log, stage, unit, components):
    path = fixture(log)
    rows = rp.read_table(path, ["epoch", "step", "lr", "time_s"])
    fig = rp.training_figure(rows, path)
    check_labelled(fig)
    loss_ax, lr_ax = plot_axes(fig)
    assert stage in loss_ax.get_title() and "loss" in loss_ax.get_title()
    assert "learning rate" in lr_ax.get_title()
    assert unit in loss_ax.get_ylabel() and "epoch" in lr_ax.get_xlabel()
    assert legend_texts(loss_ax) == ["loss per step"] + [f"{c}, epoch mean" for c in components]
    per_step, epoch_mean = loss_ax.get_lines()[:2]
    assert len(per_step.get_xdata()) == 12 and list(epoch_mean.get_xdata()) == [1, 2, 3]
    with open(path) as f:
        table = list(csv.DictReader(f))
    assert list(epoch_mean.get_ydata()) == pytest.approx(
        [sum(float(r["loss"]) for r in table if r["epoch"] == str(e)) / 4 for e in (1, 2, 3)])
    assert list(lr_ax.get_lines()[0].get_ydata()) == pytest.approx([float(r["lr"]) for r in table])
    custom = rp.training_figure(rows, path, title="my run", loss_label="L1 (m)")
    assert plot_axes(custom)[0].get_title() == "my run: loss" and plot_axes(custom)[0].get_ylabel() == "L1 (m)"


def test_world_preview_draws_traversals_footprints_and_the_scan():
    fig = rp.world_figure(rp.read_json(fixture("world.json")))
    check_labelled(fig)
    (ax,) = plot_axes(fig)
    assert "preset tiny, seed 1" in ax.get_title() and "train_00:1" in ax.get_title()
    texts = legend_texts(ax)
    assert "train_00 (train, forward, 70 m)" in texts and "test_00 (test, reverse, 60 m)" in texts
    assert "scan points: building" in texts and "road" in texts and "vegetation" in texts
    assert "building height" in colorbar_of(ax).ax.get_xlabel()
    # Zoomed to 60 m around the scan's origin (-10, -2), within the world's bounds.
    assert ax.get_xlim() == (-40, 40) and ax.get_ylim() == (-40, 40)
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert lines["test_00 (test, reverse, 60 m)"].get_linestyle() == "--"


def test_slug_names_files_like_reloc_eval_did():
    assert rp.slug("ReLoc full (LFE)") == "reloc_full_lfe"
    assert rp.slug("3 ReLoc full") == "3_reloc_full"
    assert rp.slug("///") == "unnamed"
    assert rp.slug("LightLoc-style") == "lightloc-style"


# ---------------------------------------------------------------- the command line

def run(*args):
    p = subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                       timeout=120)
    return p.returncode, p.stdout, p.stderr


def run_here(capsys, *args):
    """The CLI in this process (fast): main()'s exit code and what it printed."""
    rc = rp.main([str(a) for a in args])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_eval_draws_every_picture_of_an_eval_directory(tmp_path):
    for name in ("queries.csv", "ground_truth.csv", "per_class.csv"):
        shutil.copy(fixture(name), tmp_path)
    rc, out, err = run("eval", tmp_path)
    assert rc == 0, err
    expected = ["traj_reloc_full_test_00.png", "traj_reloc_full_test_01.png", "traj_lightloc-style_test_00.png",
                "traj_lightloc-style_test_01.png", "cdf.png", "cdf_test_00.png", "cdf_test_01.png",
                "per_class.png"]
    for name in expected:
        assert is_png(tmp_path / name), name
    assert out.split() == [str(tmp_path / n) for n in expected]


def test_each_command_writes_its_picture(tmp_path, capsys):
    cases = [["traj", "--queries", fixture("queries.csv"), "--ground-truth", fixture("ground_truth.csv"),
              "--method", "ReLoc full", "--sequence", "test_00", "--out", tmp_path / "t.png"],
             ["cdf", "--queries", fixture("queries.csv"), "--out", tmp_path / "c.png"],
             ["per-class", fixture("per_class.csv"), "--out", tmp_path / "p.png"],
             ["training", fixture("stage1_log.csv"), "--out", tmp_path / "s.png"],
             ["world", fixture("world.json"), "--out", tmp_path / "w.png"]]
    for args in cases:
        rc, out, err = run_here(capsys, *args)
        assert rc == 0, (args, err)
        assert out.strip() == str(args[-1]) and is_png(args[-1])
    rc, _, err = run_here(capsys, "training", fixture("stage2_log.csv"), "--out", tmp_path / "s.svg")
    assert rc == 0, err
    assert (tmp_path / "s.svg").read_text().lstrip().startswith("<?xml")


def write(path, text):
    path.write_text(text)
    return path


def broken_inputs(d):
    """(args, text the message must contain) for every kind of bad input."""
    q = (FIXTURES / "queries.csv").read_text().splitlines()
    no_column = write(d / "no_column.csv", (FIXTURES / "queries.csv").read_text().replace("t_err_m", "t_err"))
    bad_number = write(d / "bad_number.csv", "\n".join(q[:3] + [q[3].replace(",0.1,", ",zero point one,")]) + "\n")
    ragged = write(d / "ragged.csv", "\n".join(q[:2] + [q[2].rsplit(",", 3)[0]]) + "\n")
    empty = write(d / "empty.csv", "")
    header_only = write(d / "header_only.csv", q[0] + "\n")
    bad_failed = write(d / "bad_failed.csv", "\n".join(q[:2] + [q[2].replace(",ok,0,", ",ok,yes,")]) + "\n")
    no_lr = write(d / "stage2_log.csv", "epoch,step,loss,time_s\n1,0,2.5,0.1\n")
    wrong_log = write(d / "other_log.csv", "epoch,step,lr,time_s\n1,0,0.001,0.1\n")
    not_json = write(d / "not.json", "{ not json")
    wrong_format = write(d / "wrong.json", '{"format": "something else"}')
    no_class = write(d / "no_class.json", (FIXTURES / "world.json").read_text().replace('"class": "pole", ', ""))
    out = d / "out.png"
    gt = fixture("ground_truth.csv")
    return [
        (["cdf", "--queries", no_column, "--out", out], "missing column(s) t_err_m"),
        (["cdf", "--queries", bad_number, "--out", out], "bad_number.csv:4: t_err_m is not a number"),
        (["cdf", "--queries", ragged, "--out", out], "ragged.csv:3: expected 14 fields"),
        (["cdf", "--queries", empty, "--out", out], "empty.csv: missing column(s)"),
        (["cdf", "--queries", header_only, "--out", out], "header_only.csv: no data rows"),
        (["cdf", "--queries", bad_failed, "--out", out], "failed must be 0 or 1"),
        (["cdf", "--queries", d / "missing.csv", "--out", out], "missing.csv: No such file"),
        (["cdf", "--queries", fixture("queries.csv"), "--sequence", "test_09", "--out", out], "test_09"),
        (["traj", "--queries", fixture("queries.csv"), "--ground-truth", gt, "--method", "nope",
          "--sequence", "test_00", "--out", out], "no queries of method 'nope'"),
        (["traj", "--queries", fixture("queries.csv"), "--ground-truth", gt, "--method", "ReLoc full",
          "--sequence", "test_00", "--vmax", "0", "--out", out], "--vmax must be > 0"),
        (["cdf", "--queries", fixture("queries.csv"), "--out", d / "out.jpg"], "output must end in"),
        (["cdf", "--queries", fixture("queries.csv"), "--out", d / "no/such/dir/x.png"], "cannot write"),
        (["per-class", fixture("queries.csv"), "--out", out], "missing column(s) class"),
        (["training", no_lr, "--out", out], "missing column(s) lr"),
        (["training", wrong_log, "--out", out], "expected columns epoch,step,<losses...>,lr,time_s"),
        (["world", not_json, "--out", out], "not.json: not valid JSON"),
        (["world", wrong_format, "--out", out], "not a reloc_sim preview"),
        (["world", no_class, "--out", out], "no_class.json: malformed preview (KeyError: 'class')"),
        (["eval", d / "nowhere"], "queries.csv: No such file"),
    ]


def test_bad_input_gives_a_clear_message_and_exit_2(tmp_path, capsys):
    cases = broken_inputs(tmp_path)
    for args, message in cases:
        rc, out, err = run_here(capsys, *args)  # an exception escaping main() fails the test
        assert rc == 2, (args, err)
        assert err.startswith("reloc-plot: error: ") and err.count("\n") == 1, err
        assert message in err, (message, err)
    assert not (tmp_path / "out.png").exists()
    # The same as processes: the exit code and one line on stderr, never a traceback.
    for args, message in (cases[1], cases[-3]):
        rc, out, err = run(*args)
        assert rc == 2 and message in err and "Traceback" not in err, err


def test_usage_errors_exit_2():
    rc, _, err = run("traj", "--queries", fixture("queries.csv"))
    assert rc == 2 and "required" in err and "Traceback" not in err
    rc, _, err = run("nope")
    assert rc == 2 and "invalid choice" in err


def test_wrapper_runs_the_module():
    p = subprocess.run([str(ROOT / "tools/plot/reloc-plot"), "--help"], capture_output=True, text=True,
                       env={**os.environ, "RELOC_PLOT_PYTHON": sys.executable}, timeout=60)
    assert p.returncode == 0 and "world" in p.stdout and "training" in p.stdout


def test_preview_written_by_reloc_sim_is_drawn(tmp_path):
    sim = Path(os.environ.get("RELOC_BUILD_DIR", ROOT / "build")) / "tools/sim/reloc_sim"
    if not sim.exists():
        pytest.skip(f"{sim} not built")
    for args in (["--preset", "tiny"], ["--preset", "site", "--scan", "test_01:2"]):
        preview = tmp_path / "world.json"
        subprocess.run([sim, "preview", *args, "--scans", "4", "--out", preview], check=True, capture_output=True,
                       timeout=120)
        fig = rp.world_figure(rp.read_json(str(preview)))
        check_labelled(fig)
        matplotlib.pyplot.close(fig)


def quaternion_xyzw(r):
    """Rotation matrix -> quaternion, from its largest diagonal term (stable at any angle)."""
    t = r[0][0] + r[1][1] + r[2][2]
    if t > max(r[0][0], r[1][1], r[2][2]):
        w = math.sqrt(1 + t) / 2
        return ((r[2][1] - r[1][2]) / (4 * w), (r[0][2] - r[2][0]) / (4 * w), (r[1][0] - r[0][1]) / (4 * w), w)
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    v = [0.0, 0.0, 0.0]
    v[i] = math.sqrt(1 + r[i][i] - r[j][j] - r[k][k]) / 2
    v[j] = (r[j][i] + r[i][j]) / (4 * v[i])
    v[k] = (r[k][i] + r[i][k]) / (4 * v[i])
    return (v[0], v[1], v[2], (r[k][j] - r[j][k]) / (4 * v[i]))


def test_reloc_eval_output_is_drawn(tmp_path, capsys):
    """The files reloc_eval writes are the files reloc-plot reads (no format drift)."""
    build = Path(os.environ.get("RELOC_BUILD_DIR", ROOT / "build"))
    sim, ev = build / "tools/sim/reloc_sim", build / "tools/eval/reloc_eval"
    if not (sim.exists() and ev.exists()):
        pytest.skip(f"reloc_sim / reloc_eval not built under {build}")
    data = tmp_path / "data"
    subprocess.run([sim, "generate", "--preset", "tiny", "--scans", "6", "--train", "0", "--test", "1",
                    "--no-progress", "--out", data], check=True, capture_output=True, timeout=120)
    poses = [[float(v) for v in line.split()] for line in (data / "test_00/poses.txt").read_text().splitlines()]
    rows = ["sequence,index,timestamp,status,x,y,z,qx,qy,qz,qw,inliers,correspondences,inlier_ratio,latency_ms"]
    for i, p in enumerate(poses):  # 0.5 m * i off along x with the GT rotation; scan 2 timed out
        if i == 2:
            rows.append(f"test_00,{i},0,timeout,nan,nan,nan,nan,nan,nan,nan,0,0,0,100")
            continue
        q = quaternion_xyzw([[p[0], p[1], p[2]], [p[4], p[5], p[6]], [p[8], p[9], p[10]]])
        rows.append(f"test_00,{i},0,ok,{p[3] + 0.5 * i},{p[7]},{p[11]},{q[0]},{q[1]},{q[2]},{q[3]},50,100,0.5,20")
    (tmp_path / "full.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "eval"
    subprocess.run([ev, "--dataset", data, "--method", f"ReLoc full={tmp_path / 'full.csv'}", "--out", out],
                   check=True, capture_output=True, timeout=120)
    rc, printed, err = run_here(capsys, "eval", out)
    assert rc == 0, err
    assert is_png(out / "traj_reloc_full_test_00.png") and is_png(out / "cdf_test_00.png")
    queries = rp.read_queries(str(out / "queries.csv"))
    assert [q["failed"] for q in queries] == [False, False, True, False, False, False]
    assert [round(q["t_err_m"], 3) for q in queries if not q["failed"]] == [0.0, 0.5, 1.5, 2.0, 2.5]
    gt_x = rp.read_ground_truth(str(out / "ground_truth.csv"))["test_00"][0]
    assert gt_x == pytest.approx([p[3] for p in poses], abs=1e-3)


def test_series_draws_one_labelled_line_per_column(tmp_path):
    csv_path = tmp_path / "rtt.csv"
    csv_path.write_text("scan,native (ms),ros2 (ms)\n0,40.5,48.1\n1,41.0,47.9\n2,39.8,nan\n")
    rows = rp.read_table(str(csv_path), ["scan"])
    fig = rp.series_figure(rows, str(csv_path), "scan", "Round trip per scan", "scan (index)", "round trip (ms)")
    check_labelled(fig)
    ax = plot_axes(fig)[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["native (ms)", "ros2 (ms)"]
    assert len(ax.get_lines()) == 2
    with pytest.raises(rp.PlotInputError, match="needs its unit"):
        rp.series_figure(rows, str(csv_path), "scan", "t", "scan", "round trip (ms)")
    with pytest.raises(rp.PlotInputError, match="missing column"):
        rp.read_table(str(csv_path), ["index"])


def test_track_draws_tracked_and_single_scan_error_with_kidnaps(tmp_path):
    csv_path = tmp_path / "track.csv"
    header = "sequence,step,index,state,scan_pose,scan_used,scan_rejected,mahalanobis2,prior_kept,kidnap,"\
             "t_err,r_err,scan_t_err,scan_r_err,nees,scan_nees_raw,track_us\n"
    rows = ["test_00,0,0,global,1,1,0,0,-1,0,0.5,0.2,0.5,0.2,3,40,2",
            "test_00,1,1,tracking,1,1,0,2,300,0,0.3,0.2,0.6,0.3,4,50,20",
            "test_00,2,30,tracking,1,0,1,900,-1,1,20,40,0.4,0.3,900,30,20",
            "test_00,3,31,global,1,0,1,800,-1,0,0.4,0.3,0.4,0.3,5,30,20",
            "test_01,0,0,global,0,0,0,0,-1,0,nan,nan,nan,nan,nan,nan,1",
            "test_01,1,1,lost,1,0,1,50,-1,0,3,2,3,2,60,70,20"]
    csv_path.write_text(header + "\n".join(rows) + "\n")
    fig = rp.track_figure(rp.read_table(str(csv_path), rp.TRACK_COLUMNS), str(csv_path), "Kidnaps")
    check_labelled(fig)
    first, second = plot_axes(fig)
    assert "kidnap" in legend_texts(first) and "state global" in legend_texts(first)
    assert "state lost" in legend_texts(second)
    assert legend_texts(first)[:2] == ["single scan", "tracked"]
    rc = rp.main(["track", str(csv_path), "--out", str(tmp_path / "t.png")])
    assert rc == 0 and is_png(tmp_path / "t.png")
    with pytest.raises(rp.PlotInputError, match="missing column"):
        rp.read_table(str(csv_path), rp.TRACK_COLUMNS + ["nope"])


def test_frame_gives_a_picture_drawn_elsewhere_a_title_labels_and_a_legend(tmp_path, capsys):
    src = tmp_path / "bare.png"
    fig, ax = rp.plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [3, 1, 2], color="tab:blue")
    ax.axis("off")
    fig.savefig(src)
    rp.plt.close(fig)
    fig = rp.frame_figure(str(src), "Stage 2 loss", "epoch", "L1 loss (m)",
                          ["per step=tab:blue", "epoch mean=tab:orange"], "position error (m)")
    (ax,) = fig.axes
    assert ax.get_title() == "Stage 2 loss" and ax.get_xlabel() == "epoch" and UNIT.search(ax.get_ylabel())
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["per step", "epoch mean"]
    assert len(ax.images) == 1 and ax.images[0].get_array().shape[:2] == rp.plt.imread(src).shape[:2]
    assert any(t.get_text() == "position error (m)" for t in ax.texts)
    rp.plt.close(fig)
    out = tmp_path / "framed.png"
    rc, printed, err = run_here(capsys, "frame", src, "--title", "t", "--xlabel", "x (m)", "--ylabel", "y (m)",
                                "--legend", "estimate=tab:green", "--out", out)
    assert rc == 0, err
    assert printed.strip() == str(out) and is_png(out)
    for args, message in [
            (["frame", tmp_path / "none.png"], "not a readable PNG"),
            (["frame", src, "--legend", "no colour"], "expected LABEL=COLOUR"),
            (["frame", src, "--legend", "a=notacolour"], "expected LABEL=COLOUR"),
            (["frame", src], "at least one LABEL=COLOUR")]:
        rc, _, err = run_here(capsys, *args, "--title", "t", "--xlabel", "x", "--ylabel", "y", "--out",
                              tmp_path / "o.png")
        assert rc == 2 and message in err, (args, err)
    rc, _, err = run_here(capsys, "frame", src, "--title", "t", "--xlabel", "x", "--ylabel", "y",
                          "--legend", "a=red", "--out", src)
    assert rc == 2 and "another file" in err
