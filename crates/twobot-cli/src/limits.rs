//! Resource limits of the CLI: requests a machine cannot serve are refused up front with the
//! limit and the reason (exit 2), never attempted. The libraries own the limits of what they
//! allocate (`twobot_plan::MAX_INTERVALS`, `twobot_plan::MAX_GRID_CELLS`,
//! `twobot_mc::PathSpec::MAX_STEPS`, `twobot_follow::MAX_TICKS`, …); this module holds the
//! CLI's own: worker threads and Monte Carlo work. docs/conventions.md lists them all.

use anyhow::Result;

use crate::io::input_err;

/// Worker threads per core at most: more only adds switching.
pub const THREADS_PER_CORE: usize = 4;

/// Most Monte Carlo samples per run.
pub const MAX_SAMPLES: usize = 100_000_000;

/// Most Monte Carlo work per run, samples × steps (about an hour on two cores).
pub const MAX_SAMPLE_STEPS: u128 = 100_000_000_000;

/// Most samples per step kept for the plot's clouds.
pub const MAX_CLOUD: usize = 10_000;

/// Sample-steps per second and thread, measured (`twobot simulate --json`'s
/// `sample_steps_per_s` over the threads) for the time estimate printed before a long run.
pub const SAMPLE_STEPS_PER_S_PER_THREAD: f64 = 2.5e7;

/// Most fused Monte Carlo work per run, samples × measurements.
pub const MAX_FUSED_SAMPLE_MEASUREMENTS: u128 = 10_000_000_000;

/// Sample-measurements per second and thread of the fused Monte Carlo (each sample a full
/// smoothing), measured for the time estimate.
pub const FUSED_SAMPLE_MEASUREMENTS_PER_S_PER_THREAD: f64 = 2e5;

/// Checks a fused Monte Carlo request and estimates its time, s.
pub fn monte_carlo_fused(samples: usize, measurements: usize, threads: usize) -> Result<f64> {
    if samples > MAX_SAMPLES {
        return Err(input_err(format!(
            "--samples {samples}: at most {MAX_SAMPLES}"
        )));
    }
    let work = samples as u128 * measurements as u128;
    let estimate =
        work as f64 / (FUSED_SAMPLE_MEASUREMENTS_PER_S_PER_THREAD * threads.min(cores()) as f64);
    if work > MAX_FUSED_SAMPLE_MEASUREMENTS {
        return Err(input_err(format!(
            "--samples {samples} of {measurements} measurements: at most {MAX_FUSED_SAMPLE_MEASUREMENTS:.0e} sample-measurements (this request would take about {})",
            duration(estimate)
        )));
    }
    Ok(estimate)
}

/// The cores this process may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// Worker threads for `--threads`: `None` is every core; 0 and more than
/// [`THREADS_PER_CORE`] × cores are refused.
pub fn threads(requested: Option<usize>) -> Result<usize> {
    let cores = cores();
    let limit = THREADS_PER_CORE * cores;
    match requested {
        None => Ok(cores),
        Some(0) => Err(input_err("--threads must be at least 1")),
        Some(n) if n > limit => Err(input_err(format!(
            "--threads {n}: at most {limit} ({THREADS_PER_CORE} per core on this machine's {cores}); more threads only add switching"
        ))),
        Some(n) => Ok(n),
    }
}

/// Checks a Monte Carlo request of `samples` over `steps` steps and estimates its time on
/// `threads` threads, s.
pub fn monte_carlo(samples: usize, steps: usize, threads: usize) -> Result<f64> {
    if samples > MAX_SAMPLES {
        return Err(input_err(format!(
            "--samples {samples}: at most {MAX_SAMPLES} (σ's relative error is already 1/√(2N) ≈ 7e-5 there)"
        )));
    }
    let work = samples as u128 * steps as u128;
    let estimate = work as f64 / (SAMPLE_STEPS_PER_S_PER_THREAD * threads.min(cores()) as f64);
    if work > MAX_SAMPLE_STEPS {
        return Err(input_err(format!(
            "--samples {samples} over {steps} steps is {work:.3e} sample-steps: at most {MAX_SAMPLE_STEPS:.0e} (this request would take about {})",
            duration(estimate)
        )));
    }
    Ok(estimate)
}

/// A duration in words: seconds, minutes, hours or days.
pub fn duration(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_bounded_by_the_cores() {
        let limit = THREADS_PER_CORE * cores();
        assert_eq!(threads(Some(limit)).ok(), Some(limit));
        assert!(threads(Some(limit + 1)).is_err());
        assert!(threads(Some(0)).is_err());
        assert_eq!(threads(None).ok(), Some(cores()));
    }

    #[test]
    fn monte_carlo_work_is_bounded() {
        assert!(monte_carlo(10_000, 25, 1).is_ok());
        assert!(monte_carlo(MAX_SAMPLES + 1, 1, 1).is_err());
        assert!(monte_carlo(MAX_SAMPLES, 10_000, 1).is_err());
        assert_eq!(duration(30.0), "30 s");
        assert_eq!(duration(3.0 * 86_400.0), "3.0 days");
    }
}
