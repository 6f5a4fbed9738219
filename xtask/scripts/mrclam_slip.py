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

from mrclam_dat import at, truth


def main(dataset):
    paths = [truth(f"{dataset}/Robot{robot}_Groundtruth.dat") for robot in range(1, 6)]
    for window in (0.5, 1.0, 2.0):
        lateral = []
        for g in paths:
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
