"""Reading MRCLAM's `.dat` files and interpolating a ground truth, for the NumPy oracles beside
this file (written independently of twobot-mrclam; imported by them, not run).

`rows` reads a file's numeric rows (comment lines start with `#`). `truth` loads a robot's
ground truth sorted by time with its heading unwrapped. `at` interpolates it linearly at a time:
a sample's own row at its time, else `None` unless the samples on both sides lie within
`max_gap` of it (the rule of twobot-eval's `Trajectory::at`). `commanded` integrates the
velocity commands over an interval; `drift` is the window loop of the drift oracles.
"""
import numpy as np


def rows(path):
    out = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        out.append([float(x) for x in line.split()])
    return np.array(out)


def truth(path):
    g = rows(path)
    g = g[np.argsort(g[:, 0], kind="stable")]
    g[:, 3] = np.unwrap(g[:, 3])
    return g


def at(g, tq, max_gap=0.1):
    t = g[:, 0]
    i = np.searchsorted(t, tq)
    if i < len(t) and t[i] == tq:
        return g[i]
    if i == 0 or i >= len(t) or tq - t[i - 1] > max_gap or t[i] - tq > max_gap:
        return None
    w = (tq - t[i - 1]) / (t[i] - t[i - 1])
    return g[i - 1] + w * (g[i] - g[i - 1])


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def commanded(od, a, b, value):
    """The integral of value(row) from a to b under the commands `od` (time-sorted rows), each
    held to the next."""
    times = np.append(od[:, 0], np.inf)
    d = 0.0
    for i in range(len(od)):
        lo, hi = max(times[i], a), min(times[i + 1], b)
        if hi > lo:
            d += value(od[i]) * (hi - lo)
    return d


def drift(dataset, window, error):
    """For robots 1-5 of `dataset`, consecutive windows of `window` s from 1 s after both a
    robot's first command and its first Vicon sample up to its last command or Vicon sample,
    whichever is first; for each window whose 0.1 s grid of the truth is complete,
    error(grid, commands, t). Returns the number of windows and the errors' standard
    deviation divided by the window's root."""
    err = []
    for robot in range(1, 6):
        od = rows(f"{dataset}/Robot{robot}_Odometry.dat")
        od = od[np.argsort(od[:, 0], kind="stable")]
        g = truth(f"{dataset}/Robot{robot}_Groundtruth.dat")
        end = min(g[-1, 0], od[-1, 0])
        t = max(od[0, 0], g[0, 0]) + 1.0
        steps = int(round(window / 0.1))
        while t + window <= end:
            grid = [at(g, t + 0.1 * k) for k in range(steps + 1)]
            if all(p is not None for p in grid):
                err.append(error(np.array(grid), od, t))
            t += window
    return len(err), np.std(err, ddof=1) / np.sqrt(window)
