//! The covariances where the model holds: the model worlds of
//! `xtask/scripts/mrclam_nees_spread.py` (`fixtures/mrclam/model-world-nees.csv`, one row per
//! world, window and configuration), their fit and mean NEES, and the spread of one log's mean
//! NEES they show, set against dataset 6's runs.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use twobot_eval::Verdict;
use twobot_mrclam::{ConfigResult, SIGMA_INFLATION};

use crate::mrclam_inflation::{HALF_S, Halves};

/// Where the worlds' figures are, under the workspace root.
pub const FIXTURE: &str = "fixtures/mrclam/model-world-nees.csv";

/// One world's run of one configuration over one window.
#[derive(Debug, Deserialize)]
struct Row {
    seed: u32,
    window: String,
    sources: String,
    mode: String,
    position_rmse_m: f64,
    nees: f64,
    nees_position: f64,
    nees_heading: f64,
    fit_chi2_per_dof: Option<f64>,
    fit_median_robots: Option<f64>,
    fit_median_landmarks: Option<f64>,
    single_steps_nees: f64,
}

/// The median and the 2.5 % and 97.5 % quantiles of `values`.
fn spread(values: &[f64]) -> (f64, f64, f64) {
    let (median, (lo, hi)) = twobot_mrclam::spread(values);
    (median, lo, hi)
}

/// `x` against the worlds' range, in words.
fn place(x: f64, (_, lo, hi): (f64, f64, f64)) -> &'static str {
    match Verdict::of(x, (lo, hi)) {
        Verdict::Overconfident => "above",
        Verdict::Conservative => "below",
        Verdict::Consistent => "inside",
    }
}

/// The team mean NEES of `c`.
fn mean_nees(c: &ConfigResult) -> f64 {
    c.evaluation.team.nees.map_or(f64::NAN, |n| n.mean)
}

/// The same configuration's run in `runs`.
fn same<'a>(runs: &'a [ConfigResult], c: &ConfigResult) -> Option<&'a ConfigResult> {
    ConfigResult::find(runs, c.sources, c.mode)
}

/// The section's Markdown: `results` are dataset 6's runs with the defaults, `inflated` the same
/// with the lasting σ's × `SIGMA_INFLATION`, `halves` the runs on its halves.
pub fn section(
    root: &Path,
    sigma_slip_m: f64,
    results: &[ConfigResult],
    inflated: &[ConfigResult],
    halves: &Halves,
) -> Result<String> {
    let path = root.join(FIXTURE);
    let mut reader =
        csv::Reader::from_path(&path).with_context(|| format!("reading {}", path.display()))?;
    let rows: Vec<Row> = reader
        .deserialize()
        .collect::<Result<_, _>>()
        .with_context(|| format!("reading {}", path.display()))?;
    let held_out = format!("last {HALF_S:.0} s");
    let mut by: BTreeMap<(&str, &str, &str), Vec<&Row>> = BTreeMap::new();
    for r in &rows {
        if r.window != "whole" && r.window != held_out {
            bail!(
                "{}: window {:?} is neither \"whole\" nor {held_out:?}",
                path.display(),
                r.window
            );
        }
        by.entry((r.window.as_str(), r.sources.as_str(), r.mode.as_str()))
            .or_default()
            .push(r);
    }
    let seeds = rows.iter().map(|r| r.seed).max().unwrap_or(0);
    let runs = |window: &str, c: &ConfigResult| -> Result<Vec<&Row>> {
        by.get(&(window, c.sources.name(), c.mode.name()))
            .filter(|v| v.len() == seeds as usize)
            .cloned()
            .with_context(|| {
                format!(
                    "{}: not {seeds} worlds of {} {} over the {window} window",
                    path.display(),
                    c.sources.name(),
                    c.mode.name()
                )
            })
    };
    let field = |v: &[&Row], f: fn(&Row) -> Option<f64>| -> Vec<f64> {
        v.iter().filter_map(|r| f(r)).collect()
    };
    let bounds = results
        .first()
        .and_then(|c| c.evaluation.team.nees)
        .map_or((f64::NAN, f64::NAN), |n| n.mean_bounds);
    let mut table = String::new();
    let _ = writeln!(
        table,
        "| configuration | mode | worlds, whole log: median (95 % range) | worlds inside {:.2}-{:.2} | dataset 6, σ's as measured | dataset 6, the lasting σ's × {SIGMA_INFLATION} | worlds, {held_out}: median (95 % range) | dataset 6, {held_out}, the lasting σ's × {SIGMA_INFLATION} |\n|---|---|---|---|---|---|---|---|",
        bounds.0, bounds.1
    );
    // Per configuration: its name, where the held-out inflated run and the whole log's run as
    // measured fall against the worlds' range.
    let mut verdicts: Vec<(String, &str, &str)> = Vec::new();
    let mut landmark_smoother = None;
    for c in results {
        let whole = runs("whole", c)?;
        let half = runs(&held_out, c)?;
        let nees_whole = field(&whole, |r| Some(r.nees));
        let nees_half = field(&half, |r| Some(r.nees));
        let (sw, sh) = (spread(&nees_whole), spread(&nees_half));
        let inside = nees_whole
            .iter()
            .filter(|n| (bounds.0..=bounds.1).contains(*n))
            .count();
        let cell = |x: f64, s| format!("{x:.2} ({})", place(x, s));
        let infl = same(inflated, c).map_or(f64::NAN, mean_nees);
        let held = same(&halves.inflated, c).map_or(f64::NAN, mean_nees);
        let _ = writeln!(
            table,
            "| {} | {} | {:.2} ({:.2}-{:.2}) | {inside} of {seeds} | {} | {} | {:.2} ({:.2}-{:.2}) | {} |",
            c.sources.describe(),
            c.mode.name(),
            sw.0,
            sw.1,
            sw.2,
            cell(mean_nees(c), sw),
            cell(infl, sw),
            sh.0,
            sh.1,
            sh.2,
            cell(held, sh),
        );
        verdicts.push((
            format!("{} ({})", c.sources.describe(), c.mode.name()),
            place(held, sh),
            place(mean_nees(c), sw),
        ));
        if c.sources == twobot_mrclam::Sources::Landmarks && c.mode == twobot_mrclam::Mode::Smoother
        {
            landmark_smoother = Some(whole);
        }
    }
    let lm = landmark_smoother.context("no landmark smoother among the runs")?;
    let median = |v: Vec<f64>| spread(&v).0;
    let (lo_hi, fit) = {
        let m: Vec<f64> = field(&lm, |r| r.fit_median_robots)
            .into_iter()
            .chain(field(&lm, |r| r.fit_median_landmarks))
            .collect();
        let fit = spread(&field(&lm, |r| r.fit_chi2_per_dof));
        (
            (
                m.iter().copied().fold(f64::INFINITY, f64::min),
                m.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            fit,
        )
    };
    let single: Vec<f64> = lm.iter().map(|r| r.single_steps_nees).collect();
    let list = |word: &str, held_out: bool| {
        verdicts
            .iter()
            .filter(|(_, h, m)| word == if held_out { *h } else { *m })
            .map(|(n, _, _)| n.as_str())
            .collect::<Vec<_>>()
    };
    let words = |v: Vec<&str>| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n### The covariances where the model holds\n\n`xtask/scripts/mrclam_model_world.py` writes dataset 6 again as a world in which the sensor model holds exactly: each robot's Vicon path turned into the velocity commands that reproduce it, integrated as a unicycle into a new truth that also slips in every horizontal direction by the model's {sigma_slip_m:.4} m/√s; odometry those commands plus white noise of the model's densities; every camera reading (its time and barcode kept) the new truth's range and bearing plus independent Gaussian noise of 4.3 % and 0.79°. `xtask/scripts/mrclam_nees_spread.py` writes it with seeds 1-{seeds} and runs each world through `twobot mrclam OUT --landmarks --burst 0 --command-lag 0` (its readings are independent, its robots follow their commands at once) over the whole log and over its {held_out}; `{FIXTURE}` holds every run's figures. Over the {seeds} worlds the landmark smoother errs {:.3} m (median team position RMSE), its fit to its readings is χ²'s (χ²/dof {:.2}, 95 % of the worlds within {:.2}-{:.2}; the readings' medians {:.2}-{:.2} of χ²(2)'s, a little under 1: the estimate takes a share) and its mean NEES is {:.2} (position {:.2}, heading {:.2}; ideal 3, 2, 1): the fusion's covariances are right when its model is. The single steps' NEES is {:.2} (ideal 2): B's reading of A is up to 50 ms from A's reading of B, while both move.\n",
        median(field(&lm, |r| Some(r.position_rmse_m))),
        fit.0,
        fit.1,
        fit.2,
        lo_hi.0,
        lo_hi.1,
        median(field(&lm, |r| Some(r.nees))),
        median(field(&lm, |r| Some(r.nees_position))),
        median(field(&lm, |r| Some(r.nees_heading))),
        median(single),
    );
    let _ = writeln!(
        md,
        "One log's mean NEES is a single draw, and the worlds show how far it strays when the model is right: the table gives each configuration's median and 95 % range over the worlds, how many of them fall inside the bounds of the first table (which assume independent errors), and where dataset 6's runs fall against that range. Runs with less information stray most (the whole team's drift is one draw of a random walk shared by every pose), and few worlds fall inside the bounds for independent errors even where the model is exact: for one log, the worlds' range is the test of the covariance, the first table's bounds are not.\n"
    );
    md.push_str(&table);
    let _ = writeln!(
        md,
        "\nOn the held-out {held_out} with the lasting σ's × {SIGMA_INFLATION}, against the range of these worlds (made with the σ's as measured) for that window: inside for {}; above it (overconfident) for {}; below it (conservative) for {}. Over the whole log with the σ's as measured: inside for {}; above for {}; below for {}.",
        words(list("inside", true)),
        words(list("above", true)),
        words(list("below", true)),
        words(list("inside", false)),
        words(list("above", false)),
        words(list("below", false)),
    );
    // Figures of `twobot mrclam shared/data/mrclam/MRCLAM_Dataset6 --landmarks --worlds 100` (and
    // with `--sigma-inflation 1.87`, and `--start 450 --sigma-inflation 1.87 --worlds 40`).
    let _ = writeln!(
        md,
        "\n`twobot mrclam DATASET_DIR --landmarks --worlds N` makes such worlds in Rust from any log's truth (`twobot_mrclam::model_world`: the same world, with the σ model's range floor and bearing offset, and the 10 ms path itself as the truth), runs them with the log's options less its bursts and lags (`twobot_mrclam::world_options`), and prints and reports each configuration's mean NEES against their range. On dataset 6 with 100 worlds (seeds 1-100; `--worlds 100`) the ranges are 2.31-8.95 (dead reckoning), 1.86-15.20 and 1.30-8.28 (robot-to-robot filter and smoother), 2.75-3.32 and 2.73-3.23 (landmark filter and smoother), the medians 4.39, 3.71, 2.84, 3.02 and 2.95, near the script's forty: with the σ's as measured the robot-to-robot runs are consistent, the landmark runs overconfident and dead reckoning just above its range (9.05; the script's forty worlds reach 9.83, the ends of a 95 % range from a hundred draws are still rough). With `--sigma-inflation K` the worlds are made with the inflated σ's, the test an inflated run calls for. With the lasting σ's × 1.87 every configuration is consistent, on the held-out last 450 s (`--start 450 --sigma-inflation 1.87 --worlds 40`: dead reckoning 9.18 against 2.13-11.34, the robot-to-robot filter and smoother 3.10 against 1.71-10.22 and 2.06 against 1.22-7.63, the landmark filter and smoother 3.50 against 2.80-3.69 and 3.07 against 2.74-3.84) and over the whole log, whose second half the factor was not fitted on (`--sigma-inflation 1.87 --worlds 100`: 7.98 against 2.19-8.08, 3.72 against 1.71-14.27, 2.00 against 1.24-6.93, 3.09 against 2.84-3.38 and 3.01 against 2.85-3.35). The worlds' medians for the landmark runs are 3.06 and 3.04 there, as with the σ's as measured: the fusion's covariance stays right when the range σ is doubled, because that σ grows with the predicted range; with it of the measured range instead (`--range-sigma-of-measured --sigma-inflation 1.97 --worlds 12`) the landmark smoother's worlds' median is 3.40, overconfident by a tenth where its model holds.\n\nPer configuration, then: with the lasting σ's × 1.87 every configuration's mean NEES is inside the range of the worlds made with its σ's, on the held-out half and over the whole log, and the landmark runs err less than with the σ's as measured (0.103 m and 0.053 m team position RMSE over the whole log, against 0.105 m and 0.056 m). The robot-to-robot runs pay for it in accuracy (the smoother errs 0.381 m instead of 0.169 m: its speed σ nearly doubled, the readings between robots bend the paths more); they are consistent with the σ's as measured too, and best run so. Dead reckoning cannot see that its commands' speed is 7 % high; its mean NEES is just above the worlds' range with the σ's as measured and inside it with the inflation."
    );
    Ok(md)
}
