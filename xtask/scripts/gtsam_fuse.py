#!/usr/bin/env python3
"""Independent oracle for twobot-fuse: the same redundant graphs solved by GTSAM.

Writes fixtures/fuse/<case>_meas.csv (step form), <case>_odo.csv (step form with per-row
sigmas), and <case>_gtsam.csv (every robot's pose at every step with GTSAM's marginal
covariance, rotated into world axes), for cases of 3 and 4 robots with the mover's range and
odometry, measurements drawn with noise (seeded) so that residuals are not zero.

    pip install gtsam==4.3.0 numpy
    python3 xtask/scripts/gtsam_fuse.py            # rewrites fixtures/fuse/
    python3 xtask/scripts/gtsam_fuse.py --time 1000 3 --write DIR   # times a 1000-step,
        # 3-robot smoother and writes the same graph to DIR for `twobot fuse` (see
        # docs/performance.md, "Fusion")

GTSAM is an oracle for the committed fixtures, never a build dependency.
"""
import argparse
import math
import os
import sys
import time

import numpy as np
import gtsam

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def leapfrog(n, steps, advance, spacing=6.0):
    """Robots on n lanes along +y; the rearmost moves ahead of all each step."""
    init = [(spacing * k, -k * advance / n, math.pi / 2) for k in range(n)]
    cur = list(init)
    moves = []
    for s in range(steps):
        m = n - 1 - s % n
        x, y, t = cur[m]
        # A little lateral wander and heading change so the graph is not degenerate.
        cur[m] = (x + 0.3 * math.sin(1.7 * s), y + advance, math.pi / 2 + 0.05 * math.cos(0.9 * s))
        moves.append((m, cur[m]))
    return init, moves


def observe(p, q):
    dx, dy = q[0] - p[0], q[1] - p[1]
    return math.hypot(dx, dy), wrap(math.atan2(dy, dx) - p[2])


def between(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap(b[2] - a[2]))


def build(n, steps, seed, sigma_d=0.02, sigma_a=math.radians(0.5), odo=(0.05, 0.05, math.radians(1.0))):
    rng = np.random.default_rng(seed)
    init, moves = leapfrog(n, steps, 6.0)
    cur = list(init)
    rows, odo_rows = [], []
    for k, (m, pose) in enumerate(moves, start=1):
        before = cur[m]
        cur[m] = pose
        for s in range(n):
            if s == m:
                continue
            r, b = observe(cur[s], pose)
            rr, bb = observe(pose, cur[s])
            sr = sigma_d * r
            rows.append((k, m + 1, s + 1, m + 1, r + sr * rng.standard_normal(), wrap(b + sigma_a * rng.standard_normal()), sr, sigma_a))
            rows.append((k, m + 1, m + 1, s + 1, rr + sr * rng.standard_normal(), wrap(bb + sigma_a * rng.standard_normal()), sr, sigma_a))
        d = between(before, pose)
        e = [odo[i] * rng.standard_normal() for i in range(3)]
        # The measured increment: truth composed with a small error (exp ~ identity at this size).
        c, s_ = math.cos(d[2]), math.sin(d[2])
        z = (d[0] + c * e[0] - s_ * e[1], d[1] + s_ * e[0] + c * e[1], wrap(d[2] + e[2]))
        odo_rows.append((k, m + 1, z, odo))
    return init, moves, rows, odo_rows


def solve(n, init, rows, odo_rows, marginals=True, tight=True, truth=None):
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    key = {}
    cur = {}
    for r in range(n):
        key[(r + 1, 0)] = gtsam.symbol("a", (r + 1) * 100000)
        cur[r + 1] = (r + 1, 0)
    # Robot 1's initial pose is the reference: a prior of 1e-9 m / rad (twobot holds it fixed).
    x, y, t = init[0]
    g.add(gtsam.PriorFactorPose2(key[(1, 0)], gtsam.Pose2(x, y, t), gtsam.noiseModel.Isotropic.Sigma(3, 1e-9)))
    # Initial values: the truth (the optimum is the same from any nearby start).
    for r in range(n):
        v.insert(key[(r + 1, 0)], gtsam.Pose2(*init[r]))
    by_step = {}
    for row in rows:
        by_step.setdefault(row[0], []).append(row)
    odo_by_step = {o[0]: o for o in odo_rows}
    steps = sorted(by_step)
    pos = {r + 1: init[r] for r in range(n)}
    for k in steps:
        m = by_step[k][0][1]
        prev = key[cur[m]]
        key[(m, k)] = gtsam.symbol("a", m * 100000 + k)
        cur[m] = (m, k)
        o = odo_by_step[k]
        z, sig = o[2], o[3]
        pz = pos[m]
        c, s = math.cos(pz[2]), math.sin(pz[2])
        pos[m] = (pz[0] + c * z[0] - s * z[1], pz[1] + s * z[0] + c * z[1], pz[2] + z[2])
        v.insert(key[(m, k)], gtsam.Pose2(*(truth[k - 1][1] if truth else pos[m])))
        g.add(gtsam.BetweenFactorPose2(prev, key[(m, k)], gtsam.Pose2(*z), gtsam.noiseModel.Diagonal.Sigmas(np.array(sig))))
        for (_, _, obs, tgt, r, b, sr, sa) in by_step[k]:
            model = gtsam.noiseModel.Diagonal.Sigmas(np.array([sa, sr]))
            g.add(gtsam.BearingRangeFactorPose2(key[cur[obs]], key[cur[tgt]], gtsam.Rot2(b), r, model))
    params = gtsam.LevenbergMarquardtParams()
    if tight:
        params.setRelativeErrorTol(1e-15)
        params.setAbsoluteErrorTol(1e-15)
        params.setMaxIterations(200)
    t0 = time.perf_counter()
    opt = gtsam.LevenbergMarquardtOptimizer(g, v, params)
    result = opt.optimize()
    t1 = time.perf_counter()
    marg = gtsam.Marginals(g, result) if marginals else None
    covs = {}
    if marginals:
        for k, kk in key.items():
            covs[k] = marg.marginalCovariance(kk)
    elapsed = time.perf_counter() - t0
    solve.last = (t1 - t0, elapsed - (t1 - t0), opt.iterations())
    return key, result, covs, steps, elapsed


def world_cov(p, c):
    """GTSAM's Pose2 marginal is in the body frame (v_x, v_y, ω); rotate to world axes."""
    t = p.theta()
    m = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
    return m @ c @ m.T


def write_graph(d, name, n, steps, rows, odo_rows, seed):
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, f"{name}_meas.csv"), "w") as f:
        f.write(f"# {n} robots, {steps} steps, seed {seed}: written by xtask/scripts/gtsam_fuse.py\n")
        f.write("step,movers,observer,target,range_m,bearing_deg,sigma_range_m,sigma_bearing_deg\n")
        for (k, m, o, t, r, b, sr, sa) in rows:
            f.write(f"{k},{m},{o},{t},{r!r},{math.degrees(b)!r},{sr!r},{math.degrees(sa)!r}\n")
    with open(os.path.join(d, f"{name}_odo.csv"), "w") as f:
        f.write("step,robot,dx_m,dy_m,dtheta_deg,sigma_dx_m,sigma_dy_m,sigma_dtheta_deg\n")
        for (k, m, z, sig) in odo_rows:
            f.write(f"{k},{m},{z[0]!r},{z[1]!r},{math.degrees(z[2])!r},{sig[0]!r},{sig[1]!r},{math.degrees(sig[2])!r}\n")


def write_case(name, n, steps, seed):
    init, moves, rows, odo_rows = build(n, steps, seed)
    key, result, covs, step_list, _ = solve(n, init, rows, odo_rows)
    d = os.path.join(ROOT, "fixtures", "fuse")
    write_graph(d, name, n, steps, rows, odo_rows, seed)
    with open(os.path.join(d, f"{name}_gtsam.csv"), "w") as f:
        f.write(f"# GTSAM {gtsam.__version__ if hasattr(gtsam, '__version__') else '4.3'} LevenbergMarquardt (tolerances 1e-15) and Marginals; covariance rotated to world axes\n")
        f.write("robot,index,x_m,y_m,theta_rad,cov_xx,cov_xy,cov_xtheta,cov_yy,cov_ytheta,cov_thetatheta\n")
        for (r, k), kk in sorted(key.items()):
            p = result.atPose2(kk)
            c = world_cov(p, covs[(r, k)])
            vals = [p.x(), p.y(), p.theta(), c[0, 0], c[0, 1], c[0, 2], c[1, 1], c[1, 2], c[2, 2]]
            f.write(f"{r},{k}," + ",".join(repr(float(x)) for x in vals) + "\n")
    init_line = " ".join(f"--initial {r + 1}:{init[r][0]!r},{init[r][1]!r},{math.degrees(init[r][2])!r}" for r in range(1))
    print(f"{name}: {n} robots, {steps} steps; twobot fuse {name}_meas.csv --odometry {name}_odo.csv {init_line}")
    return init


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time", nargs=2, type=int, metavar=("STEPS", "ROBOTS"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--write", metavar="DIR", help="with --time: write the graph for twobot fuse")
    a = ap.parse_args()
    if a.time:
        steps, n = a.time
        init, moves, rows, odo_rows = build(n, steps, 1)
        if a.write:
            write_graph(a.write, "bench", n, steps, rows, odo_rows, 1)
        runs = []
        for _ in range(a.runs):
            # GTSAM starts from the true poses (the best start it can have); twobot from its
            # incremental initialisation.
            t = solve(n, init, rows, odo_rows, tight=False, truth=moves)[4]
            runs.append((t, solve.last))
        best = min(runs)
        print(f"gtsam: {steps} steps x {n} robots, {len(rows)} range-bearing + {len(odo_rows)} odometry factors, "
              f"smoother with all marginals: {best[0] * 1e3:.1f} ms (best of {a.runs}, the first {runs[0][0] * 1e3:.1f} ms; optimize {best[1][0] * 1e3:.1f} ms "
              f"in {best[1][2]} iterations, marginals {best[1][1] * 1e3:.1f} ms)")
        return
    write_case("three_robots", 3, 24, 7)
    write_case("four_robots", 4, 32, 11)


if __name__ == "__main__":
    sys.exit(main())
