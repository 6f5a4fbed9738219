#!/usr/bin/env python3
"""Independent check of twobot-mrclam's speed drift (`OdometryStats::speed_drift`): for each
robot, consecutive windows of 1, 4, 16 and 64 s from 1 s after both its first command and its
first Vicon sample up to its last command or Vicon sample, whichever is first; in each, the
truth's path length on a 0.1 s grid (interpolated linearly, neighbours at most 0.1 s apart)
less SCALE times the commanded distance (the integral of |v|, each command held to the next);
the standard deviation over all robots' windows divided by the window's root.

    pip install numpy
    python3 xtask/scripts/mrclam_speed_drift.py shared/data/mrclam/MRCLAM_Dataset6 SCALE

SCALE is the calibration's least-squares speed scale (the report's odometry paragraph). The
figures it prints are the expected values of crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np

from mrclam_dat import at, rows, truth


def commanded(od, a, b):
    times = np.append(od[:, 0], np.inf)
    d = 0.0
    for i in range(len(od)):
        lo, hi = max(times[i], a), min(times[i + 1], b)
        if hi > lo:
            d += abs(od[i, 1]) * (hi - lo)
    return d


def main(dataset, scale):
    robots = []
    for robot in range(1, 6):
        od = rows(f"{dataset}/Robot{robot}_Odometry.dat")
        robots.append((truth(f"{dataset}/Robot{robot}_Groundtruth.dat"), od[np.argsort(od[:, 0], kind="stable")]))
    for window in (1.0, 4.0, 16.0, 64.0):
        err = []
        for g, od in robots:
            end = min(g[-1, 0], od[-1, 0])
            t = max(od[0, 0], g[0, 0]) + 1.0
            while t + window <= end:
                steps = int(round(window / 0.1))
                grid = [at(g, t + 0.1 * k) for k in range(steps + 1)]
                grid = [None if p is None else p[1:3] for p in grid]
                if all(p is not None for p in grid):
                    path = sum(np.hypot(*(grid[k + 1] - grid[k])) for k in range(steps))
                    j = np.searchsorted(od[:, 0], t, side="right") - 1
                    span = od[max(j, 0) : np.searchsorted(od[:, 0], t + window) + 1]
                    err.append(path - scale * commanded(span, t, t + window))
                t += window
        sd = np.std(err, ddof=1)
        print(f"window {window} s: {len(err)} windows, speed drift {sd / np.sqrt(window):.5f} m/sqrt(s)")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
