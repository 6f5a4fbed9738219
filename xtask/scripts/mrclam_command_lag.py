#!/usr/bin/env python3
"""Independent check of twobot-mrclam's command lag (`OdometryStats::command_lag_s`,
`command_lags`): for each robot, every 20 ms from 1 s after both its first Vicon sample and
its first command to 1 s before its last Vicon sample, the truth's turn rate (its heading
change from t - 0.1 s to t + 0.1 s, interpolated linearly with the heading unwrapped, each end
between samples at most 0.1 s apart, wrapped, over 0.2 s) against the commanded turn rate in
force at t - lag (0 before the first command); the squared differences summed per lag from 0
to 0.5 s in 10 ms steps, and the lag of least sum, per robot and for the team.

    pip install numpy
    python3 xtask/scripts/mrclam_command_lag.py shared/data/mrclam/MRCLAM_Dataset6

The figures it prints are the expected values of crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np

from mrclam_dat import at, rows, truth, wrap


def main(dataset):
    lags = 0.01 * np.arange(51)
    team = np.zeros(len(lags))
    for robot in range(1, 6):
        g = truth(f"{dataset}/Robot{robot}_Groundtruth.dat")
        od = rows(f"{dataset}/Robot{robot}_Odometry.dat")
        od = od[np.argsort(od[:, 0], kind="stable")]
        sums = np.zeros(len(lags))
        start = max(g[0, 0], od[0, 0]) + 1.0
        k = 0
        while True:
            t = start + 0.02 * k
            k += 1
            if t + 1.0 > g[-1, 0]:
                break
            a, b = at(g, t - 0.1), at(g, t + 0.1)
            if a is None or b is None:
                continue
            w_true = wrap(b[3] - a[3]) / 0.2
            j = np.searchsorted(od[:, 0], t - lags, side="right") - 1
            w = np.where(j >= 0, od[np.maximum(j, 0), 2], 0.0)
            sums += (w_true - w) ** 2
        team += sums
        print(f"robot {robot}: command lag {lags[np.argmin(sums)]:.2f} s")
    print(f"team: command lag {lags[np.argmin(team)]:.2f} s")


if __name__ == "__main__":
    main(sys.argv[1])
