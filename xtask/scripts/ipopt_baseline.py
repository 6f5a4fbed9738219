#!/usr/bin/env python3
"""Same-machine IPOPT baseline for the planner's speed (docs/performance.md).

The bar quotes IPOPT's 33-61 ms per N = 200 solve "given a good initial guess", measured on
another machine. This script times CasADi + IPOPT on *this* machine on the same problems and
from the same start the SQP's fine phase gets (the converged N = 24 solution, resampled), next
to `twobot plan` itself, so the two are compared in one run. Not part of CI (needs CasADi):

    python3 -m venv /tmp/cas && /tmp/cas/bin/pip install casadi numpy
    cargo build --release -p twobot-cli
    /tmp/cas/bin/python xtask/scripts/ipopt_baseline.py --intervals 200 --runs 7

The problems: (a)-(d) and the random-scenario set fixtures/plan/random/ (steps of seeded
`twobot explore` runs, 1-20 obstacles). The last line (stderr) is the median over all problems
of twobot's median time over IPOPT's: the bar is <= 1.0.

The NLP (eq. 50, 53-61): states x, y, θ (heading clockwise from +y) and controls v, ω on N + 1
nodes, free t_f, trapezoidal defects (an independent transcription), every position
constraint at the nodes, ω-smoothness 1e-4 Σ (Δω)² as in the SQP. Eq. 61 (max of two absolute
values) is not smooth: each node keeps the face its initial guess is nearest to leaving
through, a half-plane — an easier problem than the SQP's, so the baseline favours IPOPT.
"""

import argparse
import csv
import json
import math
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib

import casadi as ca
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMOOTH = 1e-4


def scenario(path):
    d = tomllib.loads(path.read_text())
    r, st, vis, b, tg = d["robot"], d["stationary"], d["visibility"], d["bounds"], d["target"]
    return {
        # Files are REP-103 (counter-clockwise from +x); the NLP uses eq. 50's heading,
        # clockwise from +y: θ_p = 90° − θ, and bounds [lo, hi] → [90° − hi, 90° − lo].
        "start": (r["position"][0], r["position"][1], math.radians(90.0 - r["theta_deg"])),
        "v_max": r["v_max"],
        "w_max": math.radians(r["w_max_deg_s"]),
        "stationary": st["position"],
        "r_max": vis["r_max"],
        "eps": vis["eps"],
        "x": b["x"],
        "y": b["y"],
        "heading": [math.radians(90.0 - v) for v in reversed(b["theta_deg"])] if "theta_deg" in b else None,
        "target": tg["position"],
        "ellipses": d.get("ellipse", []),
        "rectangles": d.get("rectangle", []),
    }


def read_traj(path):
    with open(path, newline="") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    cols = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    # TRAJ.csv is REP-103: θ_p = 90° − θ (unwrapped along the path), ω_p = −ω.
    cols["heading"] = np.unwrap(np.radians(90.0 - cols.pop("theta_deg")))
    cols["w"] = -np.radians(cols.pop("w_deg_s"))
    return cols


def resample(tr, n):
    t_f = tr["t_s"][-1]
    t = np.linspace(0.0, t_f, n + 1)
    out = {k: np.interp(t, tr["t_s"], tr[c]) for k, c in
           [("x", "x_m"), ("y", "y_m"), ("th", "heading"), ("v", "v_m_s"), ("w", "w")]}
    out["t_f"] = t_f
    return out


def build(s, n, g):
    """The NLP, its bounds and the initial guess `g` (resampled trajectory)."""
    x, y, th, v, w = (ca.SX.sym(k, n + 1) for k in ("x", "y", "th", "v", "w"))
    tf = ca.SX.sym("tf")
    h = tf / n
    fx, fy = v * ca.sin(th), v * ca.cos(th)
    g_eq = [
        x[1:] - x[:-1] - h / 2 * (fx[1:] + fx[:-1]),
        y[1:] - y[:-1] - h / 2 * (fy[1:] + fy[:-1]),
        th[1:] - th[:-1] - h / 2 * (w[1:] + w[:-1]),
    ]
    cons, lbg, ubg = list(g_eq), [0.0] * (3 * n), [0.0] * (3 * n)
    sx, sy = s["stationary"]
    d2 = (x - sx) ** 2 + (y - sy) ** 2
    cons.append(d2)
    lbg += [s["eps"] ** 2] * (n + 1)
    ubg += [s["r_max"] ** 2] * (n + 1)
    eps = s["eps"]
    for e in s["ellipses"]:
        (cx, cy), (a, b), rho = e["center"], e["semi_axes"], math.radians(e["angle_deg"])
        u = (x - cx) * math.cos(rho) + (y - cy) * math.sin(rho)
        q = (x - cx) * math.sin(rho) - (y - cy) * math.cos(rho)
        cons.append(u ** 2 / (a + eps) ** 2 + q ** 2 / (b + eps) ** 2)
        lbg += [1.0] * (n + 1)
        ubg += [math.inf] * (n + 1)
    for r in s["rectangles"]:
        (cx, cy), (p, q) = r["center"], r["half_sizes"]
        for k in range(n + 1):
            u = (g["x"][k] - cx) / (p + eps)
            wq = (g["y"][k] - cy) / (q + eps)
            if abs(u) >= abs(wq):
                cons.append(math.copysign(1.0, u) * (x[k] - cx) / (p + eps))
            else:
                cons.append(math.copysign(1.0, wq) * (y[k] - cy) / (q + eps))
            lbg.append(1.0)
            ubg.append(math.inf)
    z = ca.vertcat(x, y, th, v, w, tf)
    f = tf + SMOOTH * ca.sumsqr(w[1:] - w[:-1])
    nlp = {"x": z, "f": f, "g": ca.vertcat(*cons)}
    inf = math.inf
    xl = [s["x"][0] + eps] * (n + 1)
    xu = [s["x"][1] - eps] * (n + 1)
    yl, yu = [s["y"][0]] * (n + 1), [s["y"][1]] * (n + 1)
    hb = s["heading"] or [-inf, inf]
    thl, thu = [hb[0]] * (n + 1), [hb[1]] * (n + 1)
    vl, vu = [0.0] * (n + 1), [s["v_max"]] * (n + 1)
    wl, wu = [-s["w_max"]] * (n + 1), [s["w_max"]] * (n + 1)
    # Fixed start pose and final position.
    xl[0] = xu[0] = s["start"][0]
    yl[0] = yu[0] = s["start"][1]
    thl[0] = thu[0] = s["start"][2]
    xl[n] = xu[n] = s["target"][0]
    yl[n] = yu[n] = s["target"][1]
    lbx = xl + yl + thl + vl + wl + [1e-3]
    ubx = xu + yu + thu + vu + wu + [inf]
    x0 = np.concatenate([g["x"], g["y"], g["th"], g["v"], g["w"], [g["t_f"]]])
    return nlp, lbx, ubx, lbg, ubg, x0


def ipopt(s, n, g, runs):
    nlp, lbx, ubx, lbg, ubg, x0 = build(s, n, g)
    solver = ca.nlpsol("s", "ipopt", nlp, {
        "print_time": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8},
    })
    walls, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        walls.append((time.perf_counter() - t0) * 1e3)
        st = solver.stats()
        out = {
            "status": st["return_status"],
            "iterations": st["iter_count"],
            "t_f": float(sol["x"][-1]),
        }
    out["median_ms"] = statistics.median(walls)
    out["min_ms"] = min(walls)
    return out


def twobot(binary, path, n, runs, tmp):
    ms, summary = [], None
    for i in range(runs):
        js = tmp / f"s{i}.json"
        subprocess.run([binary, "plan", str(path), "--intervals", str(n), "--out",
                        str(tmp / "traj.csv"), "--json", str(js)], check=True)
        summary = json.loads(js.read_text())
        ms.append(summary["solve_ms"])
    return {"t_f": summary["t_f_s"], "iterations": summary["iterations"],
            "median_ms": statistics.median(ms), "min_ms": min(ms)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[200])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--scenarios", nargs="+",
                    default=["a", "b", "c", "d"] + sorted(
                        f"random/{p.stem}" for p in (ROOT / "fixtures/plan/random").glob("*.toml")))
    ap.add_argument("--twobot", default=str(ROOT / "target/release/twobot"))
    a = ap.parse_args()
    print("scenario,N,ipopt_status,ipopt_iterations,ipopt_t_f_s,ipopt_median_ms,ipopt_min_ms,"
          "twobot_t_f_s,twobot_iterations,twobot_median_ms,twobot_min_ms")
    ratios = []
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        for name in a.scenarios:
            path = ROOT / "fixtures/plan" / f"{name}.toml"
            s = scenario(path)
            # The start the SQP's fine phase gets: the converged N = 24 solution.
            subprocess.run([a.twobot, "plan", str(path), "--intervals", "24", "--out",
                            str(tmp / "coarse.csv")], check=True)
            coarse = read_traj(tmp / "coarse.csv")
            for n in a.intervals:
                ip = ipopt(s, n, resample(coarse, n), a.runs)
                tb = twobot(a.twobot, path, n, a.runs, tmp)
                print(f"{name},{n},{ip['status']},{ip['iterations']},{ip['t_f']:.5f},"
                      f"{ip['median_ms']:.1f},{ip['min_ms']:.1f},{tb['t_f']:.5f},"
                      f"{tb['iterations']},{tb['median_ms']:.1f},{tb['min_ms']:.1f}",
                      flush=True)
                ratios.append(tb["median_ms"] / ip["median_ms"])
    print(f"# twobot / IPOPT median time, median over {len(ratios)} problems: "
          f"{statistics.median(ratios):.2f}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
