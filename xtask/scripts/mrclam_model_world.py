#!/usr/bin/env python3
"""A world in which twobot mrclam's sensor model holds exactly, in the dataset's own files: a
check of the fusion's covariances apart from the real sensors' faults.

From an MRCLAM dataset folder, for every robot: the velocity commands that reproduce its Vicon
path (forward speed and turn rate over each command interval), integrated as a unicycle
holding each command (10 ms pieces) into a new ground truth; odometry = those commands plus
white noise of the model's densities (0.011 m/sqrt(s), 2.4 deg/sqrt(s)), the truth slipping in
every horizontal direction by the model's slip (0.003 m/sqrt(s)); every camera reading
(its time and barcode kept) replaced by the new truth's range and bearing plus independent
Gaussian noise (4.3 % of the range, 0.79 deg). Barcodes and landmarks are copied.

    pip install numpy
    python3 xtask/scripts/mrclam_model_world.py shared/data/mrclam/MRCLAM_Dataset6 OUT_DIR SEED
    twobot mrclam OUT_DIR --landmarks --burst 0 --command-lag 0 --out REPORT_DIR

(`--burst 0`: this world's readings are independent; `--command-lag 0`: its robots follow
their commands at once.) mrclam_nees_spread.py writes it with many seeds for the figures
docs/mrclam.md quotes; fixtures/mrclam/model-world is the excerpt (fixtures/mrclam/excerpt) so
written with seed 1, for crates/twobot-mrclam/tests/mrclam.rs.
"""
import os
import shutil
import sys

import numpy as np

from mrclam_dat import rows, truth, wrap

SIGMA_V, SIGMA_W = 0.011, np.radians(2.4)
SIGMA_SLIP = 0.003
SIGMA_RANGE, SIGMA_BEARING = 0.043, np.radians(0.79)
TRUTH_PERIOD_S = 0.04


def main(dataset, out, seed):
    rng = np.random.default_rng(seed)
    os.makedirs(out, exist_ok=True)
    for name in ("Barcodes.dat", "Landmark_Groundtruth.dat"):
        shutil.copy(os.path.join(dataset, name), os.path.join(out, name))
    barcode = {int(b): int(s) for s, b in rows(f"{dataset}/Barcodes.dat")}
    landmark = {int(s): np.array([x, y]) for s, x, y, *_ in rows(f"{dataset}/Landmark_Groundtruth.dat")}
    paths = {}
    for robot in range(1, 6):
        g = truth(f"{dataset}/Robot{robot}_Groundtruth.dat")
        t = rows(f"{dataset}/Robot{robot}_Odometry.dat")[:, 0]
        t = t[(t >= g[0, 0]) & (t <= g[-1, 0])]
        x, y, h = (np.interp(t, g[:, 0], g[:, k]) for k in (1, 2, 3))
        dt = np.maximum(np.diff(t), 1e-9)
        mid = h[:-1] + 0.5 * np.diff(h)
        v = (np.diff(x) * np.cos(mid) + np.diff(y) * np.sin(mid)) / dt
        w = np.diff(h) / dt
        px, py, ph = x[0], y[0], h[0]
        path = [(t[0], px, py, ph)]
        with open(f"{out}/Robot{robot}_Odometry.dat", "w") as f:
            for i in range(len(dt)):
                n = max(1, int(np.ceil(dt[i] / 0.01)))
                s = dt[i] / n
                for k in range(n):
                    px += v[i] * s * np.cos(ph + 0.5 * w[i] * s)
                    py += v[i] * s * np.sin(ph + 0.5 * w[i] * s)
                    ph += w[i] * s
                    px, py = (px, py) + rng.normal(0, SIGMA_SLIP * np.sqrt(s), 2)
                    path.append((t[i] + (k + 1) * s, px, py, ph))
                noisy_v = v[i] + rng.normal(0, SIGMA_V / np.sqrt(dt[i]))
                noisy_w = w[i] + rng.normal(0, SIGMA_W / np.sqrt(dt[i]))
                f.write(f"{t[i]:.3f} {noisy_v:.6f} {noisy_w:.6f}\n")
            f.write(f"{t[-1]:.3f} 0 0\n")
        paths[robot] = np.array(path)
        # The file holds the path every TRUTH_PERIOD_S (linear interpolation between its
        # samples errs by under 0.1 mm); the readings come from the 10 ms path.
        with open(f"{out}/Robot{robot}_Groundtruth.dat", "w") as f:
            last = -np.inf
            for ts, a, b, c in paths[robot]:
                if ts - last >= TRUTH_PERIOD_S - 1e-9:
                    f.write(f"{ts:.3f} {a:.6f} {b:.6f} {wrap(c):.6f}\n")
                    last = ts

    def at(robot, ts):
        p = paths[robot]
        if ts < p[0, 0] or ts > p[-1, 0]:
            return None
        return np.array([np.interp(ts, p[:, 0], p[:, k]) for k in (1, 2, 3)])

    for robot in range(1, 6):
        with open(f"{out}/Robot{robot}_Measurement.dat", "w") as f:
            for ts, code, _, _ in rows(f"{dataset}/Robot{robot}_Measurement.dat"):
                subject, pose = barcode.get(int(code)), at(robot, ts)
                if subject is None or pose is None:
                    continue
                if subject in landmark:
                    target = landmark[subject]
                elif subject in paths and subject != robot:
                    q = at(subject, ts)
                    if q is None:
                        continue
                    target = q[:2]
                else:
                    continue
                d = target - pose[:2]
                r = np.hypot(*d)
                bearing = wrap(np.arctan2(d[1], d[0]) - pose[2])
                f.write(
                    f"{ts:.3f} {int(code)} {r * (1 + rng.normal(0, SIGMA_RANGE)):.6f} "
                    f"{wrap(bearing + rng.normal(0, SIGMA_BEARING)):.6f}\n"
                )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]))
