#!/usr/bin/env python3
"""How far one log's mean NEES strays when the fusion's model holds exactly: the model world of
mrclam_model_world.py written again with seeds 1..N, each run through `twobot mrclam` over the
whole log and over its last 450 s, and every configuration's team mean NEES (and its position
and heading parts) written as one CSV row.

    pip install numpy
    cargo build --release -p twobot-cli
    python3 xtask/scripts/mrclam_nees_spread.py shared/data/mrclam/MRCLAM_Dataset6 \
        target/release/twobot 40 fixtures/mrclam/model-world-nees.csv

The rows are the spread of the statistic a consistency verdict rests on, for these robots'
paths and this reading schedule: `cargo xtask mrclam` sets dataset 6's mean NEES against their
2.5-97.5 % range (docs/mrclam.md, "One log's mean NEES when the model holds").
"""
import csv
import json
import os
import subprocess
import sys
import tempfile

from mrclam_model_world import main as write_world

WINDOWS = (("whole", []), ("last 450 s", ["--start", "450"]))
FIELDS = [
    "seed", "window", "sources", "mode", "position_rmse_m", "nees", "nees_position", "nees_heading",
    "fit_chi2_per_dof", "fit_median_robots", "fit_median_landmarks", "single_steps_nees",
]


def run(twobot, world, out, extra):
    subprocess.run(
        [twobot, "mrclam", world, "--landmarks", "--burst", "0", "--command-lag", "0",
         "--out", out, "--force", *extra],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    with open(os.path.join(out, "report.json")) as f:
        report = json.load(f)
    single = next(r for r in report["single_steps"]["rows"] if r["model"].startswith("given"))
    return report["configurations"], single["nees_position"]


def fmt(x):
    return "" if x is None else f"{x:.6f}"


def main(dataset, twobot, seeds, path):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        world, out = os.path.join(tmp, "world"), os.path.join(tmp, "report")
        for seed in range(1, seeds + 1):
            write_world(dataset, world, seed)
            for window, extra in WINDOWS:
                configurations, single = run(twobot, world, out, extra)
                for c in configurations:
                    team, fit = c["team"], c.get("fit") or {}
                    rows.append({
                        "seed": seed,
                        "window": window,
                        "sources": c["sources"],
                        "mode": c["mode"],
                        "position_rmse_m": f"{team['position_error_m']['rmse']:.6f}",
                        "nees": f"{team['nees']['mean']:.6f}",
                        "nees_position": f"{team['nees_position']['mean']:.6f}",
                        "nees_heading": f"{team['nees_heading']['mean']:.6f}",
                        "fit_chi2_per_dof": fmt(fit.get("chi2_per_dof")),
                        "fit_median_robots": fmt((fit.get("robot_to_robot") or [None] * 3)[2]),
                        "fit_median_landmarks": fmt((fit.get("landmarks") or [None] * 3)[2]),
                        "single_steps_nees": fmt(single),
                    })
            print(f"seed {seed} of {seeds}", file=sys.stderr)
    tmp_path = path + ".partial"
    with open(tmp_path, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp_path, path)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4])
