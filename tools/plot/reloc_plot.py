#!/usr/bin/python3
"""reloc-plot: every picture the project draws, from the data files its C++ tools write.

  traj       trajectory coloured by position error   (reloc_eval: queries.csv + ground_truth.csv)
  cdf        error CDFs, one curve per method         (reloc_eval: queries.csv)
  per-class  median error and inlier ratio per class  (reloc_eval: per_class.csv)
  eval       all of the above for a reloc_eval --out directory
  training   loss and learning rate per epoch         (reloc_trainer: stageN_log.csv)
  world      top view of a simulated world            (reloc_sim preview --out world.json)
  series     one line per column against an x column  (any CSV: bench/ros2's round trips)
  track      tracked vs single-scan error per scan    (reloc_localize --track-out track.csv)
  frame      a picture drawn elsewhere, framed with a title, axis labels and a legend (the
             committed pictures of the hand-written renderer this module replaced: their data is gone)

Every figure has a title, axis labels with units and a legend or colorbar. Output format from the
file name (.png, .svg, .pdf). Exit codes: 0 ok, 2 bad input (with a message), 3 no matplotlib.
Runs on Debian's python3 with python3-matplotlib; the C++ services never need it.
"""
import argparse
import csv
import json
import math
import os
import re
import sys

try:
    import matplotlib
    matplotlib.use("Agg")  # files only, never a display
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch
    HAVE_MATPLOTLIB = True
except ImportError:
    HAVE_MATPLOTLIB = False

EXIT_BAD_INPUT, EXIT_NO_MATPLOTLIB = 2, 3
OUTPUT_SUFFIXES = (".png", ".svg", ".pdf")
VMAX_DEFAULT_M = 5.0  # the paper's Fig. 6/7 cap for the position-error colours


class PlotInputError(Exception):
    """A missing or malformed input file, or arguments that name nothing in it."""


# ---------------------------------------------------------------- reading the data files

def read_table(path, required):
    """CSV rows as dicts with line numbers; every column of `required` must be in the header."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            missing = [c for c in required if c not in header]
            if missing:
                raise PlotInputError(f"{path}: missing column(s) {', '.join(missing)} "
                                     f"(header: {','.join(header) or 'empty file'})")
            rows = []
            for row in reader:
                if None in row or any(row[c] is None for c in header):
                    raise PlotInputError(f"{path}:{reader.line_num}: expected {len(header)} fields")
                row["_line"] = reader.line_num
                rows.append(row)
    except OSError as e:
        raise PlotInputError(f"{path}: {e.strerror or e}") from None
    except (csv.Error, UnicodeDecodeError) as e:
        raise PlotInputError(f"{path}: not a readable CSV ({e})") from None
    if not rows:
        raise PlotInputError(f"{path}: no data rows")
    return rows


def number(row, column, path):
    """A float cell ("nan" allowed: a failed query has no error)."""
    try:
        return float(row[column])
    except ValueError:
        raise PlotInputError(f"{path}:{row['_line']}: {column} is not a number: '{row[column]}'") from None


def read_queries(path):
    cols = ["method", "sequence", "index", "failed", "t_err_m", "r_err_deg", "gt_x_m", "gt_y_m",
            "est_x_m", "est_y_m"]
    out = []
    for r in read_table(path, cols):
        if r["failed"] not in ("0", "1"):
            raise PlotInputError(f"{path}:{r['_line']}: failed must be 0 or 1, got '{r['failed']}'")
        q = {c: number(r, c, path) for c in cols[4:]}
        q.update(method=r["method"], sequence=r["sequence"], failed=r["failed"] == "1")
        out.append(q)
    return out


def read_ground_truth(path):
    """sequence -> ([x], [y]) in scan order."""
    gt = {}
    for r in read_table(path, ["sequence", "index", "x_m", "y_m"]):
        xs, ys = gt.setdefault(r["sequence"], ([], []))
        xs.append(number(r, "x_m", path))
        ys.append(number(r, "y_m", path))
    return gt


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise PlotInputError(f"{path}: {e.strerror or e}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise PlotInputError(f"{path}: not valid JSON ({e})") from None


def slug(name):
    """File-name form of a method or sequence name, as reloc_eval's pictures were always named."""
    out = ""
    for c in name:
        if c.isascii() and c.isalnum():
            out += c.lower()
        elif c in "-_":
            out += c
        elif out and out[-1] != "_":
            out += "_"
    return out.rstrip("_") or "unnamed"


def unique(values):
    return list(dict.fromkeys(values))


# ---------------------------------------------------------------- the figures

def traj_figure(queries, ground_truth, method, sequence, vmax=VMAX_DEFAULT_M):
    """Top view: GT trajectory in grey, estimates coloured by position error (capped), failures."""
    qs = [q for q in queries if q["method"] == method and q["sequence"] == sequence]
    if not qs:
        pairs = unique(f"{q['method']} / {q['sequence']}" for q in queries)
        raise PlotInputError(f"no queries of method '{method}' on sequence '{sequence}' "
                             f"(the file has: {'; '.join(pairs)})")
    if sequence not in ground_truth:
        raise PlotInputError(f"no ground truth for sequence '{sequence}'")
    ok = [q for q in qs if not q["failed"]]
    failed = [q for q in qs if q["failed"]]
    fig, ax = plt.subplots(figsize=(8, 6.5), layout="constrained")
    gx, gy = ground_truth[sequence]
    ax.plot(gx, gy, color="0.6", linewidth=2, label="ground truth", zorder=1)
    sc = ax.scatter([q["est_x_m"] for q in ok], [q["est_y_m"] for q in ok], c=[q["t_err_m"] for q in ok],
                    cmap="turbo", norm=Normalize(0, vmax), s=14, label=f"estimate ({len(ok)})", zorder=3)
    if failed:
        ax.scatter([q["gt_x_m"] for q in failed], [q["gt_y_m"] for q in failed], marker="x", color="black",
                   s=22, label=f"failure at GT position ({len(failed)})", zorder=4)
    worst = max((q["t_err_m"] for q in ok), default=0.0)
    fig.colorbar(sc, ax=ax, extend="max" if worst > vmax else "neither",
                 label=f"position error (m), capped at {vmax:g} m")
    ax.set(title=f"{method} — {sequence}: position error along the trajectory", xlabel="x (m)", ylabel="y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")
    return fig


def cdf_figure(queries, sequence=None, t_max=VMAX_DEFAULT_M, r_max=10.0):
    """Share of queries within an error, per method; failures count as never within (the curve
    tops out at the success rate)."""
    qs = [q for q in queries if sequence is None or q["sequence"] == sequence]
    if not qs:
        raise PlotInputError(f"no queries on sequence '{sequence}' "
                             f"(the file has: {', '.join(unique(q['sequence'] for q in queries))})")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), layout="constrained")
    where = f"sequence {sequence}" if sequence else "all sequences"
    for ax, key, xmax, what, unit in ((axes[0], "t_err_m", t_max, "translation", "m"),
                                      (axes[1], "r_err_deg", r_max, "rotation", "deg")):
        for method in unique(q["method"] for q in qs):
            mq = [q for q in qs if q["method"] == method]
            errors = sorted(q[key] for q in mq if not q["failed"] and math.isfinite(q[key]))
            share = [100.0 * (i + 1) / len(mq) for i in range(len(errors))]
            ax.step([0.0] + errors + [max(xmax, errors[-1] if errors else 0.0)],
                    [0.0] + share + [share[-1] if share else 0.0], where="post",
                    label=f"{method} ({len(mq) - len(errors)}/{len(mq)} failed)")
        ax.set(title=f"{what} error CDF — {where}", xlabel=f"{what} error ({unit})",
               ylabel="queries within the error (%)", xlim=(0, xmax), ylim=(0, 100))
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize="small")
    return fig


def per_class_figure(rows, path="per_class.csv"):
    """Median regression error and inlier ratio per point class, one bar per method."""
    methods = unique(r["method"] for r in rows)
    classes = unique(r["class"] for r in rows if r["class"] != "all")
    if not classes:
        raise PlotInputError(f"{path}: no class rows (only 'all')")
    value = {}
    for r in rows:
        count = number(r, "count", path)
        value[(r["method"], r["class"])] = (number(r, "median_error_m", path) if count > 0 else math.nan,
                                            100.0 * number(r, "inlier_ratio", path) if count > 0 else math.nan)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    width = 0.8 / len(methods)
    for ax, k, title, ylabel in ((axes[0], 0, "median regression error by class", "median error (m)"),
                                 (axes[1], 1, "inlier ratio by class", "inlier ratio (%)")):
        for i, m in enumerate(methods):
            ys = [value.get((m, c), (math.nan, math.nan))[k] for c in classes]
            ax.bar([j - 0.4 + width * (i + 0.5) for j in range(len(classes))], ys, width, label=m)
        ax.set_xticks(range(len(classes)), labels=classes, rotation=30, ha="right")
        ax.set(title=title, xlabel="point class", ylabel=ylabel)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize="small")
    axes[1].set_ylim(0, 100)
    return fig


STAGES = {"stage0": ("stage 0 (backbone)", "L1 coordinate loss (m)"),
          "stage1": ("stage 1 (global head)", "loss (a.u.)"),
          "stage2": ("stage 2 (LFE + regressor)", "L1 coordinate loss (m)")}


def training_figure(rows, path, title=None, loss_label=None):
    """Loss per step and per-epoch means (top), learning rate (bottom), against training epochs."""
    header = [c for c in rows[0] if c != "_line"]
    if len(header) < 5 or header[:2] != ["epoch", "step"] or header[-2:] != ["lr", "time_s"]:
        raise PlotInputError(f"{path}: expected columns epoch,step,<losses...>,lr,time_s (reloc_trainer's "
                             f"stageN_log.csv), got {','.join(header)}")
    losses = header[2:-2]
    epoch = [number(r, "epoch", path) for r in rows]
    step = [number(r, "step", path) for r in rows]
    steps_per_epoch = max(step) + 1
    # Epochs completed after each step, so the last step of epoch e and the epoch's mean share x = e.
    x = [(e - 1) + (s + 1) / steps_per_epoch for e, s in zip(epoch, step)]
    stage, default_loss = STAGES.get(os.path.basename(path).split("_")[0], ("training", "loss (a.u.)"))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, layout="constrained")
    top.plot(x, [number(r, losses[0], path) for r in rows], linewidth=0.8, alpha=0.6,
             label=f"{losses[0]} per step")
    for i, name in enumerate(losses):
        means = {}
        for e, r in zip(epoch, rows):
            means.setdefault(e, []).append(number(r, name, path))
        top.plot(list(means), [sum(v) / len(v) for v in means.values()], marker="o",
                 linestyle="-" if i == 0 else "--", label=f"{name}, epoch mean")
    top.set(title=f"{title or stage}: loss", xlabel="training progress (epochs)",
            ylabel=loss_label or default_loss)
    top.grid(alpha=0.3)
    top.legend(fontsize="small")
    bottom.plot(x, [number(r, "lr", path) for r in rows], color="tab:green", label="learning rate per step")
    bottom.set(title=f"{title or stage}: learning rate", xlabel="training progress (epochs)",
               ylabel="learning rate (unitless)")
    bottom.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize="small")
    return fig


CLASS_COLOURS = {"ground": "#969696", "building": "#c87828", "vegetation": "#2f7d32", "pole": "#141414",
                 "parked_car": "#3c78dc", "moving_car": "#e61414", "pedestrian": "#e600c8", "wall": "#5a3c28",
                 "unknown": "#000000"}


def outline(f):
    """A footprint as a polygon (circles as 16-gons)."""
    if "polygon" in f:
        return [(float(x), float(y)) for x, y in f["polygon"]]
    cx, cy, r = (float(v) for v in f["circle"])
    return [(cx + r * math.cos(a * math.pi / 8), cy + r * math.sin(a * math.pi / 8)) for a in range(16)]


def world_figure(doc):
    """Top view: roads, footprints (buildings shaded by height), traversals, optionally one scan."""
    if doc.get("format") != "reloc_sim preview" or doc.get("version") != 1:
        raise PlotInputError("not a reloc_sim preview (version 1) file")
    b = doc["bounds_m"]
    fig, ax = plt.subplots(figsize=(11, 8.5), layout="constrained")
    ax.add_patch(plt.Rectangle((b["x_min"], b["y_min"]), b["x_max"] - b["x_min"], b["y_max"] - b["y_min"],
                               color="#e6e2d8", zorder=0))
    for r in doc["roads"]:
        lo, hi = r["centre_m"] - r["half_width_m"], r["centre_m"] + r["half_width_m"]
        rect = ((b["x_min"], lo), b["x_max"] - b["x_min"], hi - lo) if r["along_x"] else \
            ((lo, b["y_min"]), hi - lo, b["y_max"] - b["y_min"])
        ax.add_patch(plt.Rectangle(*rect, color="#8a8a8a", zorder=1))
    handles = [Patch(color="#8a8a8a", label="road")]
    buildings = [f for f in doc["footprints"] if f["class"] == "building"]
    if buildings:  # a walled site has none
        heights = PolyCollection([outline(f) for f in buildings], array=[f["height_m"] for f in buildings],
                                 cmap="YlOrBr", edgecolors="none", zorder=2)
        heights.set_clim(0, max(f["height_m"] for f in buildings))
        ax.add_collection(heights)
        fig.colorbar(heights, ax=ax, location="bottom", shrink=0.6, aspect=40,
                     label="building height above ground (m)")
    for cls in unique(f["class"] for f in doc["footprints"] if f["class"] != "building"):
        polys = [outline(f) for f in doc["footprints"] if f["class"] == cls]
        ax.add_collection(PolyCollection(polys, facecolors=CLASS_COLOURS.get(cls, "black"), alpha=0.7,
                                         edgecolors="none", zorder=3))
        handles.append(Patch(color=CLASS_COLOURS.get(cls, "black"), alpha=0.7, label=cls.replace("_", " ")))
    blues, reds = plt.get_cmap("Blues"), plt.get_cmap("Reds")
    train = [t for t in doc["traversals"] if t["role"] == "train"]
    for t in doc["traversals"]:
        is_train = t["role"] == "train"
        group = train if is_train else [u for u in doc["traversals"] if u["role"] != "train"]
        colour = (blues if is_train else reds)(0.5 + 0.45 * group.index(t) / max(1, len(group) - 1))
        xs, ys = zip(*t["xy_m"]) if t["xy_m"] else ((), ())
        line, = ax.plot(xs, ys, color=colour, linewidth=2, linestyle="-" if is_train else "--", zorder=5,
                        label=f"{t['name']} ({t['role']}, {t['route']}, {t['length_m']:.0f} m)")
        if xs:
            ax.plot(xs[:1], ys[:1], "o", color=colour, zorder=6)
        handles.append(line)
    title = f"world preview: {doc.get('title', '')}"
    scan = doc.get("scan")
    if scan:
        for cls in unique(scan["class"]):
            idx = [i for i, c in enumerate(scan["class"]) if c == cls]
            handles.append(ax.scatter([scan["x_m"][i] for i in idx], [scan["y_m"][i] for i in idx], s=1.5,
                                      color=CLASS_COLOURS.get(cls, "black"), zorder=7,
                                      label=f"scan points: {cls.replace('_', ' ')}"))
        ox, oy = scan["origin_m"]
        ax.set(xlim=(max(b["x_min"], ox - 60), min(b["x_max"], ox + 60)),
               ylim=(max(b["y_min"], oy - 60), min(b["y_max"], oy + 60)))
        title += f", scan {scan['name']}"
    else:
        ax.set(xlim=(b["x_min"], b["x_max"]), ylim=(b["y_min"], b["y_max"]))
    ax.set_aspect("equal")
    ax.set(title=title, xlabel="x (m)", ylabel="y (m)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1), fontsize="small", markerscale=4)
    return fig


def series_figure(rows, path, x, title, xlabel, ylabel):
    """Every column but x as a line labelled by its header; x and y labels must carry a unit."""
    for name, label in (("--xlabel", xlabel), ("--ylabel", ylabel)):
        if not re.search(r"\([^)]+\)|\[[^\]]+\]", label):
            raise PlotInputError(f"{name} '{label}' needs its unit in () or []")
    columns = [c for c in rows[0] if c not in (x, "_line")]
    if not columns:
        raise PlotInputError(f"{path}: no column to draw besides {x}")
    fig, ax = plt.subplots(figsize=(8, 4))
    xs = [number(r, x, path) for r in rows]
    for c in columns:
        ax.plot(xs, [number(r, c, path) for r in rows], marker=".", linewidth=1, label=c)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


TRACK_COLUMNS = ["sequence", "step", "state", "kidnap", "t_err", "scan_t_err"]


def track_figure(rows, path, title=None):
    """Per drive: position error of the tracked pose and of the scan alone against the scan, the
    kidnaps as vertical lines and the re-localizations (state global) and losses as markers."""
    sequences = unique(r["sequence"] for r in rows)
    if not sequences:
        raise PlotInputError(f"{path}: no scans")
    fig, axes = plt.subplots(len(sequences), 1, figsize=(9, 2.4 * len(sequences) + 0.8), squeeze=False,
                             sharex=False)
    for ax, seq in zip(axes[:, 0], sequences):
        mine = [r for r in rows if r["sequence"] == seq]
        steps = [number(r, "step", path) for r in mine]
        floor = 1e-2  # log axis: errors below 1 cm drawn at 1 cm
        ax.semilogy(steps, [max(floor, number(r, "scan_t_err", path)) for r in mine], ".", color="0.6",
                    markersize=3, label="single scan")
        ax.semilogy(steps, [max(floor, number(r, "t_err", path)) for r in mine], "-", color="tab:blue",
                    linewidth=1.2, label="tracked")
        for state, marker, colour in (("global", "^", "tab:green"), ("lost", "x", "tab:red")):
            pts = [(number(r, "step", path), max(floor, number(r, "t_err", path))) for r in mine
                   if r["state"] == state]
            if pts:
                ax.semilogy(*zip(*pts), marker, color=colour, markersize=7, label=f"state {state}")
        kidnaps = [number(r, "step", path) for r in mine if r["kidnap"] == "1"]
        for i, k in enumerate(kidnaps):
            ax.axvline(k, color="tab:orange", linewidth=0.8, label="kidnap" if i == 0 else None)
        ax.axhline(2.0, color="k", linestyle=":", linewidth=0.8, label="2 m")
        ax.set_ylabel("position error (m)")
        ax.set_title(seq, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper left", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("scan along the drive (index)")
    for ax in axes[:-1, 0]:
        ax.set_xlabel("scan (index)")
    fig.suptitle(title or "Tracked vs single-scan position error", x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def frame_figure(image_path, title, xlabel, ylabel, legend, colorbar_label=None):
    """The picture as it is (its own ticks and marks), inside axes that say what they are."""
    try:
        img = plt.imread(image_path)
    except (OSError, ValueError, SyntaxError) as e:
        raise PlotInputError(f"{image_path}: not a readable PNG ({e})") from None
    if img.ndim < 2 or img.shape[0] < 8 or img.shape[1] < 8:
        raise PlotInputError(f"{image_path}: not a picture ({img.shape})")
    entries = []
    for item in legend:
        label, sep, colour = item.rpartition("=")
        if not sep or not label or not matplotlib.colors.is_color_like(colour):
            raise PlotInputError(f"--legend '{item}': expected LABEL=COLOUR (e.g. 'epoch mean=tab:orange')")
        entries.append(Patch(color=colour, label=label))
    if not entries:
        raise PlotInputError("--legend: at least one LABEL=COLOUR")
    h, w = img.shape[:2]
    fig, ax = plt.subplots(figsize=(w / 100 + 1.4, h / 100 + 1.3))
    ax.imshow(img, interpolation="none")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(handles=entries, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=min(4, len(entries)),
              frameon=False)
    if colorbar_label:
        ax.text(1.035, 0.5, colorbar_label, transform=ax.transAxes, rotation=90, va="center", ha="left")
    fig.tight_layout(pad=1.5)
    return fig


# ---------------------------------------------------------------- the command line

def save(fig, path):
    if not path.endswith(OUTPUT_SUFFIXES):
        raise PlotInputError(f"{path}: output must end in {', '.join(OUTPUT_SUFFIXES)}")
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        raise PlotInputError(f"{path}: cannot write ({e.strerror or e})") from None
    finally:
        plt.close(fig)
    print(path)


def cmd_traj(a):
    save(traj_figure(read_queries(a.queries), read_ground_truth(a.ground_truth), a.method, a.sequence, a.vmax),
         a.out)


def cmd_cdf(a):
    save(cdf_figure(read_queries(a.queries), a.sequence, a.t_max, a.r_max), a.out)


def cmd_per_class(a):
    rows = read_table(a.per_class, ["method", "class", "count", "median_error_m", "inlier_ratio"])
    save(per_class_figure(rows, a.per_class), a.out)


def cmd_eval(a):
    """traj_<method>_<sequence>.png for every answered pair, cdf.png, per_class.png (if present)."""
    d, out = a.dir, a.out_dir or a.dir
    queries = read_queries(os.path.join(d, "queries.csv"))
    gt = read_ground_truth(os.path.join(d, "ground_truth.csv"))
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise PlotInputError(f"{out}: cannot create ({e.strerror or e})") from None
    for m in unique(q["method"] for q in queries):
        for s in unique(q["sequence"] for q in queries if q["method"] == m):
            save(traj_figure(queries, gt, m, s, a.vmax), os.path.join(out, f"traj_{slug(m)}_{slug(s)}.png"))
    save(cdf_figure(queries, None, a.vmax), os.path.join(out, "cdf.png"))
    for s in unique(q["sequence"] for q in queries):
        save(cdf_figure(queries, s, a.vmax), os.path.join(out, f"cdf_{slug(s)}.png"))
    pc = os.path.join(d, "per_class.csv")
    if os.path.exists(pc):
        cmd_per_class(argparse.Namespace(per_class=pc, out=os.path.join(out, "per_class.png")))


def cmd_training(a):
    save(training_figure(read_table(a.log, ["epoch", "step", "lr", "time_s"]), a.log, a.title, a.loss_label),
         a.out)


def cmd_world(a):
    doc = read_json(a.preview)
    try:
        fig = world_figure(doc)
    except PlotInputError as e:
        raise PlotInputError(f"{a.preview}: {e}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
        raise PlotInputError(f"{a.preview}: malformed preview ({type(e).__name__}: {e})") from None
    save(fig, a.out)


def cmd_series(a):
    rows = read_table(a.csv, [a.x])
    save(series_figure(rows, a.csv, a.x, a.title, a.xlabel, a.ylabel), a.out)


def cmd_track(a):
    rows = read_table(a.track_csv, TRACK_COLUMNS)
    save(track_figure(rows, a.track_csv, a.title), a.out)


def cmd_frame(a):
    if os.path.abspath(a.image) == os.path.abspath(a.out):
        raise PlotInputError(f"{a.out}: write the framed picture to another file than its source")
    save(frame_figure(a.image, a.title, a.xlabel, a.ylabel, a.legend or [], a.colorbar_label), a.out)


def arg(*names, **options):
    return names, options


OUT = arg("--out", required=True, help="picture file (.png, .svg, .pdf)")
# Each command: name, help, handler, its arguments.
COMMANDS = [
    ("traj", "trajectory coloured by position error", cmd_traj, [
        arg("--queries", required=True, help="reloc_eval's queries.csv"),
        arg("--ground-truth", required=True, help="reloc_eval's ground_truth.csv"),
        arg("--method", required=True), arg("--sequence", required=True),
        arg("--vmax", type=float, default=VMAX_DEFAULT_M, help="colour cap (m), default %(default)s"), OUT]),
    ("cdf", "translation and rotation error CDFs, one curve per method", cmd_cdf, [
        arg("--queries", required=True, help="reloc_eval's queries.csv"),
        arg("--sequence", help="only this sequence (default: all)"),
        arg("--t-max", type=float, default=VMAX_DEFAULT_M, help="x range of translation (m)"),
        arg("--r-max", type=float, default=10.0, help="x range of rotation (deg)"), OUT]),
    ("per-class", "median error and inlier ratio per point class", cmd_per_class, [
        arg("per_class", metavar="PER_CLASS_CSV", help="reloc_eval's per_class.csv"), OUT]),
    ("eval", "every picture of a reloc_eval --out directory", cmd_eval, [
        arg("dir", metavar="EVAL_DIR"), arg("--out-dir", help="where the pictures go (default: EVAL_DIR)"),
        arg("--vmax", type=float, default=VMAX_DEFAULT_M, help="position-error cap (m)")]),
    ("training", "loss and learning rate per epoch", cmd_training, [
        arg("log", metavar="STAGE_LOG_CSV", help="reloc_trainer's stageN_log.csv"),
        arg("--title", help="default: the stage, from the file name"),
        arg("--loss-label", help="y label of the loss, with its unit (default: by stage)"), OUT]),
    ("world", "top view of a simulated world and its traversals", cmd_world, [
        arg("preview", metavar="PREVIEW_JSON", help="reloc_sim preview --out FILE.json"), OUT]),
    ("series", "one line per column of a CSV against its x column", cmd_series, [
        arg("csv", metavar="CSV"), arg("--x", required=True, help="the x column"), arg("--title", required=True),
        arg("--xlabel", required=True, help="with its unit, e.g. 'scan (index)'"),
        arg("--ylabel", required=True, help="with its unit, e.g. 'round trip (ms)'"), OUT]),
    ("track", "tracked vs single-scan position error per scan, kidnaps marked", cmd_track, [
        arg("track_csv", metavar="TRACK_CSV", help="reloc_localize --track-out"),
        arg("--title", help="default: 'Tracked vs single-scan position error'"), OUT]),
    ("frame", "a picture drawn elsewhere, with a title, axis labels and a legend", cmd_frame, [
        arg("image", metavar="PNG"), arg("--title", required=True),
        arg("--xlabel", required=True, help="what the picture's x axis is, with its unit"),
        arg("--ylabel", required=True, help="what the picture's y axis is, with its unit"),
        arg("--legend", action="append", metavar="LABEL=COLOUR", help="one per mark in the picture (repeat)"),
        arg("--colorbar-label", help="what the picture's colour scale is, with its unit"), OUT]),
]


def parser():
    p = argparse.ArgumentParser(prog="reloc-plot", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, help_text, func, args in COMMANDS:
        c = sub.add_parser(name, help=help_text)
        for names, options in args:
            c.add_argument(*names, **options)
        c.set_defaults(func=func)
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    if not HAVE_MATPLOTLIB:
        print("reloc-plot: error: matplotlib is missing (Debian: apt-get install python3-matplotlib)",
              file=sys.stderr)
        return EXIT_NO_MATPLOTLIB
    for name in ("vmax", "t_max", "r_max"):
        if not getattr(args, name, 1.0) > 0:
            print(f"reloc-plot: error: --{name.replace('_', '-')} must be > 0", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        args.func(args)
    except PlotInputError as e:
        print(f"reloc-plot: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
