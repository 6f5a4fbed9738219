#!/usr/bin/env python3
"""Independent check of twobot-mrclam's turn drift (`OdometryStats::turn_drift`): for each
robot, consecutive windows of 1, 4, 16 and 64 s from 1 s after both its first command and its
first Vicon sample up to its last command or Vicon sample, whichever is first; in each, the
truth's heading change summed over a 0.1 s grid (interpolated linearly, neighbours at most
0.1 s apart) less the commanded turn over the window shifted LAG s back (the integral of the
turn rate, each command held to the next); the standard deviation over all robots' windows
divided by the window's root.

    pip install numpy
    python3 xtask/scripts/mrclam_turn_drift.py shared/data/mrclam/MRCLAM_Dataset6 LAG

LAG is the calibration's command lag (the report's odometry paragraph). The figures it prints
are the expected values of crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np

from mrclam_dat import commanded, drift, wrap


def main(dataset, lag):
    def error(grid, od, t):
        turned = np.sum(wrap(np.diff(grid[:, 3])))
        return turned - commanded(od, t - lag, t + window - lag, lambda c: c[2])

    for window in (1.0, 4.0, 16.0, 64.0):
        n, sd = drift(dataset, window, error)
        print(f"window {window} s: {n} windows, turn drift {np.degrees(sd):.4f} deg/sqrt(s)")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
