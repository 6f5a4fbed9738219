#!/usr/bin/env python3
"""Independent check of twobot-mrclam's depth model of the range readings
(`Calibration::robots_depth`, `Calibration::landmarks_depth`): every reading of a robot or a
landmark against the Vicon truth interpolated (linearly, heading unwrapped, neighbours at most
0.1 s apart) at the reading's time minus the lag; the relative range error
`e = measured / true range - 1` fitted by least squares as `e0 + e2 * beta**2` (beta the
bearing as read) over the readings within 5 robust sigma (1.4826 MAD) of the median, and the
median of `measured / (true range * cos beta)`.

    pip install numpy
    python3 xtask/scripts/mrclam_range_depth.py shared/data/mrclam/MRCLAM_Dataset6 0.030

The lag is the one the report's calibration finds. The figures it prints are the expected
values of crates/twobot-mrclam/tests/mrclam.rs.
"""
import sys

import numpy as np

from mrclam_dat import at, rows, truth


def main(dataset, lag):
    barcode = {int(b): int(s) for s, b in rows(f"{dataset}/Barcodes.dat")}
    landmark = {int(s): (x, y) for s, x, y, *_ in rows(f"{dataset}/Landmark_Groundtruth.dat")}
    paths = {robot: truth(f"{dataset}/Robot{robot}_Groundtruth.dat") for robot in range(1, 6)}
    kinds = {"robots": ([], []), "landmarks": ([], [])}
    for robot in range(1, 6):
        for ts, code, rng, brg in rows(f"{dataset}/Robot{robot}_Measurement.dat"):
            subject = barcode.get(int(code))
            tq = ts - lag
            if subject in landmark:
                kind, target = "landmarks", landmark[subject]
            elif subject in paths and subject != robot:
                q = at(paths[subject], tq)
                if q is None:
                    continue
                kind, target = "robots", (q[1], q[2])
            else:
                continue
            p = at(paths[robot], tq)
            if p is None:
                continue
            true_range = np.hypot(target[0] - p[1], target[1] - p[2])
            kinds[kind][0].append(rng / true_range - 1.0)
            kinds[kind][1].append(brg)
    for kind, (e, b) in kinds.items():
        e, b = np.array(e), np.array(b)
        med = np.median(e)
        keep = np.abs(e - med) <= 5 * 1.4826 * np.median(np.abs(e - med))
        design = np.vstack([np.ones(keep.sum()), b[keep] ** 2]).T
        e0, e2 = np.linalg.lstsq(design, e[keep], rcond=None)[0]
        scale = np.median((1 + e) / np.cos(b))
        print(f"{kind}: {len(e)} readings, e0 {100 * e0:+.3f} %, e2 {e2:+.4f} /rad^2, scale {scale:.5f}")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
