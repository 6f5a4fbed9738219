#!/usr/bin/env python3
"""A one-minute excerpt of MRCLAM dataset 6 for the tests that must always run.

Reads ../shared/data/mrclam/MRCLAM_Dataset6 (the raw download) and writes
fixtures/mrclam/excerpt/ with the same file names and layout: every reading and velocity
command from START to START + LENGTH seconds after the first ground-truth time, the
odometry rows that repeat the previous command dropped (a command is held until the next,
so integration is unchanged), and the ground truth thinned to
about 20 Hz (no gap over 50 ms).

    python3 xtask/scripts/mrclam_excerpt.py
"""
import os
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "..", "..", "shared", "data", "mrclam", "MRCLAM_Dataset6")
OUT = os.path.join(HERE, "..", "..", "fixtures", "mrclam", "excerpt")
START, LENGTH = 620.0, 60.0


def rows(name):
    head, data = [], []
    for line in open(os.path.join(SRC, name)):
        (head if line.startswith("#") else data).append(line)
    return head, data


def main():
    os.makedirs(OUT, exist_ok=True)
    for name in ("Barcodes.dat", "Landmark_Groundtruth.dat"):
        shutil.copy(os.path.join(SRC, name), os.path.join(OUT, name))
    t_first = max(float(rows(f"Robot{r}_Groundtruth.dat")[1][0].split()[0]) for r in range(1, 6))
    t0, t1 = t_first + START, t_first + START + LENGTH
    for r in range(1, 6):
        head, data = rows(f"Robot{r}_Groundtruth.dat")
        # A second before the window too (the start pose is interpolated there); a sample is
        # kept when leaving it out would open a gap over 50 ms (what the evaluation bridges).
        inside = [l for l in data if t0 - 1.0 <= float(l.split()[0]) <= t1]
        kept, last = [], None
        for i, line in enumerate(inside):
            t = float(line.split()[0])
            nxt = float(inside[i + 1].split()[0]) if i + 1 < len(inside) else None
            if last is None or nxt is None or nxt - last > 0.05:
                kept.append(line)
                last = t
        open(os.path.join(OUT, f"Robot{r}_Groundtruth.dat"), "w").writelines(head + kept)
        head, data = rows(f"Robot{r}_Odometry.dat")
        kept, prev = [], None
        for line in data:
            v = line.split()
            t = float(v[0])
            if t <= t0:
                prev_line = line
                continue
            if t > t1:
                break
            if not kept:
                kept.append(prev_line)
                prev = prev_line.split()[1:]
            if v[1:] != prev:
                kept.append(line)
                prev = v[1:]
        open(os.path.join(OUT, f"Robot{r}_Odometry.dat"), "w").writelines(head + kept)
        head, data = rows(f"Robot{r}_Measurement.dat")
        kept = [l for l in data if t0 <= float(l.split()[0]) <= t1]
        open(os.path.join(OUT, f"Robot{r}_Measurement.dat"), "w").writelines(head + kept)


if __name__ == "__main__":
    main()
