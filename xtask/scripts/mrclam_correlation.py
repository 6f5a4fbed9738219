#!/usr/bin/env python3
"""Independent check of twobot-mrclam's `residual_correlation` and `lag_from_residuals`:
landmark readings' residuals against a poses CSV (interpolated between its samples, heading
unwrapped), correlated between two readings of the same landmark by the same robot by the
time between them, residuals clipped at 4 robust sigma; and the least-squares slope of the
(clipped) bearing residuals on the observer's commanded turn rate, the time-stamp lag.

    pip install numpy
    twobot mrclam shared/data/mrclam/MRCLAM_Dataset6 --out DIR
    python3 xtask/scripts/mrclam_correlation.py shared/data/mrclam/MRCLAM_Dataset6 \
        DIR/poses_robots_smoother.csv

The figures it prints for the robot-to-robot smoother are the expected values of
crates/twobot-mrclam/tests/mrclam.rs.
"""
import collections
import csv
import sys

import numpy as np

BINS = [0, 0.5, 1, 2, 4, 8, 16]


def table(path):
    out = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        out[line.split()[0]] = line.split()[1:]
    return out


def main(dataset, poses):
    barcode = {int(float(v[0])): int(float(s)) for s, v in table(f"{dataset}/Barcodes.dat").items()}
    landmark = {int(float(s)): (float(v[0]), float(v[1])) for s, v in table(f"{dataset}/Landmark_Groundtruth.dat").items()}
    est = collections.defaultdict(list)
    for r in csv.DictReader(open(poses)):
        est[int(r["robot"])].append(
            (float(r["t_s"]), float(r["x_m"]), float(r["y_m"]), np.radians(float(r["theta_deg"])))
        )
    series = collections.defaultdict(list)
    turn = []
    for robot, e in est.items():
        odo = np.loadtxt(f"{dataset}/Robot{robot}_Odometry.dat", comments="#")
        e = np.array(e)
        heading = np.unwrap(e[:, 3])
        for t, b, rng, bearing in np.loadtxt(f"{dataset}/Robot{robot}_Measurement.dat", comments="#"):
            s = barcode.get(int(b))
            if s not in landmark or t < e[0, 0] or t > e[-1, 0]:
                continue
            x, y = np.interp(t, e[:, 0], e[:, 1]), np.interp(t, e[:, 0], e[:, 2])
            h = np.interp(t, e[:, 0], heading)
            dx, dy = landmark[s][0] - x, landmark[s][1] - y
            eb = (bearing - (np.arctan2(dy, dx) - h) + np.pi) % (2 * np.pi) - np.pi
            series[(robot, s)].append((t, rng / np.hypot(dx, dy) - 1, eb))
            k = np.searchsorted(odo[:, 0], t, side="right") - 1
            if k >= 0:
                turn.append((odo[k, 2], eb))
    for k, name in [(1, "range"), (2, "bearing")]:
        v = np.concatenate([np.array(s)[:, k] for s in series.values()])
        m = np.median(v)
        sd = 1.4826 * np.median(abs(v - m))
        cells = []
        for lo, hi in zip(BINS, BINS[1:]):
            a, b = [], []
            for s in series.values():
                s = np.array(s)
                t, z = s[:, 0], np.clip((s[:, k] - m) / sd, -4, 4)
                for i in range(len(t)):
                    j0 = np.searchsorted(t, t[i] + lo, side="right")
                    j1 = np.searchsorted(t, t[i] + hi, side="right")
                    a.extend([z[i]] * (j1 - j0))
                    b.extend(z[j0:j1])
            cells.append(f"{lo}-{hi} s: {np.corrcoef(a, b)[0, 1]:.3f} ({len(a)} pairs)")
        print(name, "; ".join(cells))
    w, eb = np.array(turn).T
    m = np.median(eb)
    sd = 1.4826 * np.median(abs(eb - m))
    y = m + np.clip(eb - m, -4 * sd, 4 * sd)
    slope = np.sum((w - w.mean()) * (y - y.mean())) / np.sum((w - w.mean()) ** 2)
    print(f"lag {1e3 * slope:.3f} ms from {len(w)} readings")


if __name__ == "__main__":
    main(*sys.argv[1:3])
