#!/usr/bin/env python3
"""Independent check of twobot-mrclam's slip measurement (`OdometryStats::slip`): for each
robot, consecutive windows of 0.5, 1 and 2 s from its first Vicon sample, the truth at both
ends (interpolated linearly, heading unwrapped, neighbours at most 0.1 s apart), the
increment (x, y, theta) in the frame of the window's start, and its sideways motion beyond a
unicycle's, y - x tan(theta / 2); the standard deviation over all robots' windows divided by
the window's root.

    pip install numpy
    python3 xtask/scripts/mrclam_slip.py shared/data/mrclam/MRCLAM_Dataset6

The figures it prints are the expected values of crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np


def rows(path):
    out = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        out.append([float(x) for x in line.split()])
    return np.array(out)


def at(truth, tq):
    t = truth[:, 0]
    i = np.searchsorted(t, tq)
    if i < len(t) and t[i] == tq:
        return truth[i]
    if i == 0 or i >= len(t) or t[i] - t[i - 1] > 0.1:
        return None
    w = (tq - t[i - 1]) / (t[i] - t[i - 1])
    return truth[i - 1] + w * (truth[i] - truth[i - 1])


def main(dataset):
    truth = []
    for robot in range(1, 6):
        g = rows(f"{dataset}/Robot{robot}_Groundtruth.dat")
        g = g[np.argsort(g[:, 0], kind="stable")]
        g[:, 3] = np.unwrap(g[:, 3])
        truth.append(g)
    for window in (0.5, 1.0, 2.0):
        lateral = []
        for g in truth:
            t = g[0, 0]
            while t + window <= g[-1, 0]:
                a, b = at(g, t), at(g, t + window)
                if a is not None and b is not None:
                    dx, dy = b[1] - a[1], b[2] - a[2]
                    c, s = np.cos(a[3]), np.sin(a[3])
                    x, y = c * dx + s * dy, -s * dx + c * dy
                    lateral.append(y - x * np.tan(0.5 * (b[3] - a[3])))
                t += window
        sd = np.std(lateral, ddof=1)
        print(f"window {window} s: {len(lateral)} windows, slip {1e3 * sd / np.sqrt(window):.4f} mm/sqrt(s)")


if __name__ == "__main__":
    main(sys.argv[1])
