#!/usr/bin/env python3
"""bench/ros2's report: the native path and the ROS 2 front on the same scans, as markdown on stdout,
and a picture of the round trips (bench/results/img/ros2-rtt.png, drawn by tools/plot/reloc-plot)."""
import argparse
import datetime
import math
import os
import platform
import statistics
import subprocess


def quat_to_matrix(qx, qy, qz, qw):
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def angle_deg(ra, rb):
    """Angle of ra^T rb."""
    tr = sum(ra[k][i] * rb[k][i] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))


def read_kitti_poses(path):
    poses = []
    for line in open(path):
        v = [float(t) for t in line.split()]
        if len(v) != 12:
            raise SystemExit(f"{path}: a line without 12 numbers")
        poses.append(([v[0:3], v[4:7], v[8:11]], (v[3], v[7], v[11])))
    return poses


def read_native(path):
    """index -> (status, t, R, latency_ms) from the native client's results CSV."""
    rows = {}
    lines = open(path).read().splitlines()
    head = lines[0].split(",")
    col = {name: k for k, name in enumerate(head)}
    for line in lines[1:]:
        f = line.split(",")
        t = tuple(float(f[col[c]]) for c in ("x", "y", "z"))
        q = [float(f[col[c]]) for c in ("qx", "qy", "qz", "qw")]
        ok = f[col["status"]] == "ok" and all(math.isfinite(v) for v in (*t, *q)) and any(q)
        rows[int(f[col["index"]])] = (f[col["status"]], t if ok else None, quat_to_matrix(*q) if ok else None,
                                      float(f[col["latency_ms"]]))
    return rows


def read_ros2(path):
    """index -> (status, t, R, rtt_ms) from cyclone_ros2_client's answer file (scan lines)."""
    rows = {}
    for line in open(path):
        f = line.split()
        if not f or f[0] != "scan":
            continue
        i, status, poses = int(f[1]), f[2], int(f[4])
        t = tuple(float(v) for v in f[5:8])
        q = [float(v) for v in f[8:12]]
        has = poses == 1 and status == "ok"
        phases = [float(v) for v in f[18:23]] + [float("nan")] * (23 - len(f))  # total queue voxelize network solver
        rows[i] = (status, t if has else None, quat_to_matrix(*q) if has else None, float(f[17]), *phases)
    return rows


def errors(rows, gt):
    out = []
    for i, (_, t, r, *_) in rows.items():
        if t is None:
            out.append(None)
            continue
        rg, tg = gt[i]
        out.append((math.dist(t, tg), angle_deg(rg, r)))
    return out


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, int(round(p / 100 * (len(xs) - 1)))))] if xs else float("nan")


def main():
    ap = argparse.ArgumentParser()
    for a in ("native", "ros2", "poses", "command", "model", "backbone", "sequence"):
        ap.add_argument("--" + a, required=True)
    ap.add_argument("--native-voxelized", help="the native client's default run (voxelized before sending)")
    ap.add_argument("--ros2-packed", help="the Cyclone client with 16-byte packed points")
    ap.add_argument("--picture", default="bench/results/img/ros2-rtt.png")
    ap.add_argument("--data", help="the picture's CSV (default: next to the picture, .csv)")
    a = ap.parse_args()
    gt = read_kitti_poses(a.poses)
    paths = {"native, raw points (Fast DDS, ScanRequest)": read_native(a.native),
             "ROS 2 front, driver layout (32-byte points, 2 rows)": read_ros2(a.ros2)}
    if a.ros2_packed:
        paths["ROS 2 front, packed (16-byte x y z intensity)"] = read_ros2(a.ros2_packed)
    if a.native_voxelized:
        paths["native, voxelized by the client (its default)"] = read_native(a.native_voxelized)
    print("## ROS 2 front against the native path\n")
    print(f"- command: `{a.command}`; model `{a.model}` (ReLoc full of `bench/accuracy --quick`), "
          f"backbone `{a.backbone}`, drive `{a.sequence}`, one scan in flight, UDP on loopback, one worker")
    print(f"- machine: {os.cpu_count()}-core {platform.system()} {platform.machine()}, no GPU; "
          f"date: {datetime.datetime.utcnow().strftime('%Y-%m-%dT%H:%MZ')}\n")
    print("| path | scans | ok with pose | round trip median / p90 (ms) | mean / median error (m / °) | "
          "recall (2 m, 5°) |")
    print("|---|---|---|---|---|---|")
    med = {}
    for name, rows in paths.items():
        rtt = [r[3] for r in rows.values()]
        med[name] = statistics.median(rtt) if rtt else float("nan")
        e = errors(rows, gt)
        got = [x for x in e if x is not None]
        rec = sum(1 for x in got if x[0] <= 2 and x[1] <= 5) / max(1, len(e))
        mean_t = statistics.mean(x[0] for x in got) if got else float("nan")
        mean_r = statistics.mean(x[1] for x in got) if got else float("nan")
        med_t = statistics.median(x[0] for x in got) if got else float("nan")
        med_r = statistics.median(x[1] for x in got) if got else float("nan")
        print(f"| {name} | {len(rows)} | {len(got)} | {med[name]:.2f} / {pct(rtt, 90):.2f} | "
              f"{mean_t:.2f} / {mean_r:.2f} · {med_t:.2f} / {med_r:.2f} | {100 * rec:.0f} % |")
    names = list(paths)
    nat = paths[names[0]]
    for name in names[1:]:
        if not name.startswith("ROS 2"):
            continue
        ros = paths[name]
        both = [i for i in nat if i in ros and nat[i][1] is not None and ros[i][1] is not None]
        dt = max((math.dist(nat[i][1], ros[i][1]) for i in both), default=float("nan"))
        dr = max((angle_deg(nat[i][2], ros[i][2]) for i in both), default=float("nan"))
        differ = sum(1 for i in nat if i in ros and (nat[i][1] is None) != (ros[i][1] is None))
        def phase(k):
            v = [r[k] for r in ros.values() if math.isfinite(r[k])]
            return statistics.median(v) if v else float("nan")
        print(f"\n{name}: {len(both)} scans solved on both paths, largest pose difference to the native one "
              f"{1000 * dt:.4f} mm / {dr:.5f}°; {differ} scan(s) with a pose on one path only; "
              f"{sum(1 for i in nat if i not in ros)} native scan(s) without a ROS 2 answer. It adds "
              f"{med[name] - med[names[0]]:+.2f} ms to the native median round trip on the same raw points "
              f"(goal <= 2 ms). The server's own medians (its diagnostics): total {phase(4):.2f} ms from taking "
              f"the cloud to the answer, of which queue {phase(5):.2f}, voxelize {phase(6):.2f}, network "
              f"{phase(7):.2f}, solver {phase(8):.2f} ms.")
    vox = [n for n in names if n.startswith("native, voxelized")]
    if vox:
        print(f"\nThe native client's default voxelizes before sending (less to send and to voxelize on the server): "
              f"{med[vox[0]]:.2f} ms median.")
    # The data as CSV, the picture from the project's one plotting module (tools/plot/reloc-plot).
    data = os.path.splitext(a.picture)[0] + ".csv" if a.data is None else a.data
    os.makedirs(os.path.dirname(data) or ".", exist_ok=True)
    with open(data, "w") as f:
        f.write("scan," + ",".join(f"{n} (ms)".replace(",", ";") for n in names) + "\n")
        for i in sorted(nat):
            f.write(f"{i}," + ",".join(f"{paths[n][i][3]:.3f}" if i in paths[n] else "nan" for n in names) + "\n")
    r = subprocess.run(["tools/plot/reloc-plot", "series", data, "--x", "scan", "--out", a.picture,
                        "--title", f"Round trip per scan, {a.sequence}: native path vs ROS 2 front",
                        "--xlabel", "scan (index)", "--ylabel", "round trip (ms)"],
                       capture_output=True, text=True)
    print(f"\nPicture: `{a.picture}` (data `{data}`)." if r.returncode == 0 else
          f"\n(no picture: {r.stderr.strip()})")

if __name__ == "__main__":
    main()
