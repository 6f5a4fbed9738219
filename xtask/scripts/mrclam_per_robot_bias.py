#!/usr/bin/env python3
"""Independent check of twobot-mrclam's per-robot landmark calibration
(`Calibration::landmarks_per_robot`): each robot's landmark readings against the Vicon truth
interpolated (linearly, heading unwrapped, neighbours at most 0.1 s apart) at the reading's
time minus the lag, and per robot the median of `measured / true range - 1` and of the
wrapped bearing error.

    pip install numpy
    python3 xtask/scripts/mrclam_per_robot_bias.py shared/data/mrclam/MRCLAM_Dataset6 0.030

The lag is the one the report's calibration finds (its "The sensors measured against the
truth" section). The figures it prints are the expected values of
crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np

from mrclam_dat import at, rows, truth, wrap


def main(dataset, lag):
    barcode = {int(b): int(s) for s, b in rows(f"{dataset}/Barcodes.dat")}
    landmark = {int(s): (x, y) for s, x, y, *_ in rows(f"{dataset}/Landmark_Groundtruth.dat")}
    for robot in range(1, 6):
        g = truth(f"{dataset}/Robot{robot}_Groundtruth.dat")
        er, eb = [], []
        for ts, code, rng, brg in rows(f"{dataset}/Robot{robot}_Measurement.dat"):
            subject = barcode.get(int(code))
            if subject not in landmark:
                continue
            p = at(g, ts - lag)
            if p is None:
                continue
            _, px, py, pth = p
            lx, ly = landmark[subject]
            true_range = np.hypot(lx - px, ly - py)
            true_bearing = np.arctan2(ly - py, lx - px) - pth
            er.append(rng / true_range - 1.0)
            eb.append(wrap(brg - true_bearing))
        print(
            f"robot {robot}: {len(er)} readings, range bias {100 * np.median(er):+.3f} %, "
            f"bearing bias {np.degrees(np.median(eb)):+.4f} deg"
        )


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
