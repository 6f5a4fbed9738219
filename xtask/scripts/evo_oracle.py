#!/usr/bin/env python3
"""Oracle for twobot-eval: evo's APE and RPE on a planar truth/estimate pair.

Writes fixtures/eval/{truth,estimate}.tum (in the exact text layout twobot's TUM writer uses:
header comment, shortest round-trip positional numbers) and fixtures/eval/evo_expected.json
with evo's statistics, for crates/twobot-eval/tests/eval.rs.

    pip install evo numpy
    python3 xtask/scripts/evo_oracle.py
"""
import json
import os

import numpy as np
from evo.core import metrics, sync
from evo.core.metrics import PoseRelation, Unit
from evo.tools import file_interface

OUT = os.path.join(os.path.dirname(__file__), "..", "..", "fixtures", "eval")


def num(v):
    return np.format_float_positional(float(v), unique=True, trim="0")


def write(path, t, x, y, th):
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for k in range(len(t)):
            h = 0.5 * th[k]
            vals = [t[k], x[k], y[k], 0.0, 0.0, 0.0, np.sin(h), np.cos(h)]
            f.write(" ".join(num(v) for v in vals) + "\n")


def main():
    rng = np.random.default_rng(20111)
    n = 240
    t = 1248444000.0 + 0.1 * np.arange(n)
    # A robot driving a lazy S at 0.3 m/s, turning up to ±0.6 rad/s, crossing heading ±π.
    w = 0.6 * np.sin(np.arange(n) / 25.0)
    th = np.pi - 0.2 + np.cumsum(w) * 0.1
    x = np.cumsum(0.03 * np.cos(th))
    y = np.cumsum(0.03 * np.sin(th))
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi
    th = wrap(th)
    # Estimate: a slow heading drift and a position random walk plus white noise.
    dth = np.cumsum(rng.normal(0, 0.002, n)) + rng.normal(0, 0.01, n)
    ex = x + np.cumsum(rng.normal(0, 0.004, n)) + rng.normal(0, 0.01, n)
    ey = y + np.cumsum(rng.normal(0, 0.004, n)) + rng.normal(0, 0.01, n)
    eth = wrap(th + dth)
    os.makedirs(OUT, exist_ok=True)
    write(os.path.join(OUT, "truth.tum"), t, x, y, th)
    write(os.path.join(OUT, "estimate.tum"), t, ex, ey, eth)

    ref = file_interface.read_tum_trajectory_file(os.path.join(OUT, "truth.tum"))
    est = file_interface.read_tum_trajectory_file(os.path.join(OUT, "estimate.tum"))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    out = {"n": int(ref.num_poses)}

    def stats(metric):
        s = metric.get_all_statistics()
        return {k: float(s[k]) for k in ("rmse", "mean", "median", "max")} | {
            "n": int(len(metric.error))
        }

    for name, rel in [("ape_translation_m", PoseRelation.translation_part),
                      ("ape_rotation_rad", PoseRelation.rotation_angle_rad)]:
        m = metrics.APE(rel)
        m.process_data((ref, est))
        out[name] = stats(m)
    for name, rel in [("rpe_translation_m", PoseRelation.translation_part),
                      ("rpe_rotation_rad", PoseRelation.rotation_angle_rad)]:
        m = metrics.RPE(rel, delta=1.0, delta_unit=Unit.meters, all_pairs=False,
                        pairs_from_reference=True)
        m.process_data((ref, est))
        out[name] = stats(m)
    out["rpe_window_m"] = 1.0
    out["path_length_m"] = float(ref.path_length)
    # evo's SE(2)-like alignment: Umeyama without scale on the positions (z is 0 throughout).
    est_aligned = est
    est_aligned.align(ref, correct_scale=False)
    m = metrics.APE(PoseRelation.translation_part)
    m.process_data((ref, est_aligned))
    out["ape_translation_aligned_m"] = stats(m)
    with open(os.path.join(OUT, "evo_expected.json"), "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
