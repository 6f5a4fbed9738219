//! How far one log's mean NEES strays when the model is right: the same configurations run on
//! model worlds made from the log ([`model_world`]), each configuration's mean NEES over the
//! worlds (median and 95 % range), and where the log's own mean NEES falls against it. The
//! χ² bounds of a mean assume independent errors; along one log's trajectories they are not,
//! and this range is the test of the covariance that allows for it.

use statrs::statistics::{Data, OrderStatistics};
use twobot_eval::Verdict;

use crate::{
    BuildOptions, ConfigResult, Dataset, Mode, MrclamError, RunOptions, Sources, model_world, run,
};

/// The most worlds one request may ask for.
pub const MAX_WORLDS: usize = 1000;

/// One configuration over the worlds.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSpread {
    /// What it fuses.
    pub sources: Sources,
    /// Filter or smoother.
    pub mode: Mode,
    /// Its team mean NEES in each world, in world order.
    pub nees: Vec<f64>,
    /// Their median.
    pub median: f64,
    /// Their 2.5 % and 97.5 % quantiles (R type 8).
    pub range: (f64, f64),
    /// The log's own team mean NEES.
    pub log_nees: f64,
    /// The log's against the range: above it, overconfident; below, conservative.
    pub verdict: Verdict,
}

/// Every configuration over the worlds.
#[derive(Debug, Clone, PartialEq)]
pub struct Worlds {
    /// How many worlds.
    pub n: usize,
    /// World `k` (from 0) is made with seed `seed + k`.
    pub seed: u64,
    /// Per configuration, in the log's order.
    pub configurations: Vec<WorldSpread>,
}

/// The options the worlds run with: the log's, but with what its model has that the worlds
/// do not undone — no range bursts (their readings are independent), no command or
/// time-stamp lag, no turn offset, a speed scale of 1. The σ's, their inflation, the
/// kernel, the gate, the window and the nodes stay.
pub fn world_options(o: &RunOptions) -> RunOptions {
    RunOptions {
        build: BuildOptions {
            burst_s: 0.0,
            command_lag_s: 0.0,
            reading_lag_s: 0.0,
            turn_offset_rad_s: 0.0,
            speed_scale: 1.0,
            ..o.build
        },
        ..*o
    }
}

/// The median and the 2.5 % and 97.5 % quantiles (R type 8) of the finite `values`.
pub fn spread(values: &[f64]) -> (f64, (f64, f64)) {
    let mut d = Data::new(
        values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect::<Vec<_>>(),
    );
    (d.quantile(0.5), (d.quantile(0.025), d.quantile(0.975)))
}

/// Refuses a number of worlds outside 2 ..= [`MAX_WORLDS`] (a range needs two), naming the
/// limit.
pub fn check_worlds(n: usize) -> Result<(), MrclamError> {
    if (2..=MAX_WORLDS).contains(&n) {
        Ok(())
    } else {
        Err(MrclamError::invalid(
            "model worlds",
            format!("asked for {n}; between 2 and {MAX_WORLDS}"),
        ))
    }
}

/// Runs `n` model worlds of `ds` (seeds `seed`, `seed + 1`, …), each made with the σ's of
/// `o` times its inflation and run with [`world_options`], and sets the log's `results`
/// (run with `o`) against them; `progress` hears each finished world's number (from 1).
pub fn worlds(
    ds: &Dataset,
    o: &RunOptions,
    results: &[ConfigResult],
    n: usize,
    seed: u64,
    mut progress: impl FnMut(usize),
) -> Result<Worlds, MrclamError> {
    check_worlds(n)?;
    let sensors = o.build.sensors.inflated(o.build.sigma_inflation);
    let wo = world_options(o);
    let mut nees: Vec<Vec<f64>> = vec![Vec::with_capacity(n); results.len()];
    for k in 0..n {
        let world = model_world(ds, &sensors, seed.wrapping_add(k as u64))?;
        let runs = run(&world, &wo, |_| {})?;
        for (c, values) in results.iter().zip(nees.iter_mut()) {
            let mean = ConfigResult::find(&runs, c.sources, c.mode)
                .and_then(|r| r.evaluation.team.nees)
                .map_or(f64::NAN, |s| s.mean);
            values.push(mean);
        }
        progress(k + 1);
    }
    let configurations = results
        .iter()
        .zip(nees)
        .map(|(c, values)| {
            let (median, range) = spread(&values);
            let log_nees = c.evaluation.team.nees.map_or(f64::NAN, |s| s.mean);
            let verdict = Verdict::of(log_nees, range);
            WorldSpread {
                sources: c.sources,
                mode: c.mode,
                nees: values,
                median,
                range,
                log_nees,
                verdict,
            }
        })
        .collect();
    Ok(Worlds {
        n,
        seed,
        configurations,
    })
}

/// The worlds as a report section (Markdown).
pub fn worlds_markdown(w: &Worlds) -> String {
    let mut md = format!(
        "\n### One log's mean NEES when the model is right: {n} model worlds\n\nThe same configurations on {n} worlds made from this log's truth in which the sensor model holds exactly (`--worlds {n} --world-seed {seed}`: each robot's true path turned into the commands that reproduce it, integrated with the model's slip into a new truth, its odometry those commands with the model's white noise, every camera reading the new truth's plus the model's independent noise; run without bursts and lags). The χ² bounds of a mean NEES above assume independent errors; one log's mean NEES strays further, and the worlds' 95 % range is how far when the model is right. Above it: overconfident; below it: conservative.\n\n| configuration | mode | this log's mean NEES | worlds: median | 95 % range | verdict |\n|---|---|---|---|---|---|\n",
        n = w.n,
        seed = w.seed
    );
    for c in &w.configurations {
        md.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {:.2}-{:.2} | {} |\n",
            c.sources.describe(),
            c.mode.name(),
            c.log_nees,
            c.median,
            c.range.0,
            c.range.1,
            c.verdict
        ));
    }
    md
}
