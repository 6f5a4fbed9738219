"""Reading MRCLAM's `.dat` files and interpolating a ground truth, for the NumPy oracles beside
this file (written independently of twobot-mrclam; imported by them, not run).

`rows` reads a file's numeric rows (comment lines start with `#`). `truth` loads a robot's
ground truth sorted by time with its heading unwrapped. `at` interpolates it linearly at a time:
a sample's own row at its time, else `None` unless the samples on both sides lie within
`max_gap` of it (the rule of twobot-eval's `Trajectory::at`).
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
