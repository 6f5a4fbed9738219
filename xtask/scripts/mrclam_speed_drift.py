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

from mrclam_dat import commanded, drift


def main(dataset, scale):
    def error(grid, od, t):
        path = np.sum(np.hypot(*np.diff(grid[:, 1:3], axis=0).T))
        return path - scale * commanded(od, t, t + window, lambda c: abs(c[1]))

    for window in (1.0, 4.0, 16.0, 64.0):
        n, sd = drift(dataset, window, error)
        print(f"window {window} s: {n} windows, speed drift {sd:.5f} m/sqrt(s)")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
