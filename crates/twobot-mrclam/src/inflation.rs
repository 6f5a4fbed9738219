//! The σ inflation a log asks for: the factor on the σ's of the errors that last
//! ([`crate::Sensors::inflated`]: range, speed, slip) at which the landmark smoother's
//! position errors fit their covariance, its position NEES against the truth being χ²(2)'s
//! mean. Measured on a log with ground truth, it is what `sigma_inflation`
//! (`twobot mrclam --sigma-inflation`) then takes on logs of the same robots without it.

use crate::experiment::run_sources;
use crate::{ConfigResult, Dataset, Mode, MrclamError, RunOptions, Sources};

/// The position NEES the fit aims at: χ²(2)'s mean.
const TARGET_NEES: f64 = 2.0;

/// The fit stops when the landmark smoother's position NEES is within this fraction of 2
/// (the factor is then within about two thirds of it of the root).
pub const FIT_TOLERANCE: f64 = 1e-3;

/// The most runs of the landmark configuration the fit makes.
pub const MAX_FIT_RUNS: usize = 8;

/// The position NEES's slope against the factor, `−d ln NEES / d ln K`, the fit starts from:
/// 2 if every σ were scaled (the covariance goes as `K²`, the estimate stays); with the lasting
/// σ's alone the estimate moves too, and dataset 6 shows 1.4-1.6.
const START_SLOPE: f64 = 1.5;

/// The factor a log asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InflationFit {
    /// The factor on the lasting σ's.
    pub factor: f64,
    /// The landmark smoother's mean position NEES with it (ideal 2).
    pub position_nees: f64,
    /// The runs of the landmark configuration the fit made.
    pub runs: usize,
}

/// The landmark smoother's mean position NEES in `results`.
fn position_nees(results: &[ConfigResult]) -> Option<f64> {
    let c = ConfigResult::find(results, Sources::Landmarks, Mode::Smoother)?;
    let nees = c.evaluation.team.nees_position?.mean;
    (nees.is_finite() && nees > 0.0).then_some(nees)
}

/// The factor on the lasting σ's at which the landmark smoother of `ds` (with `o`'s other
/// settings) has a mean position NEES of 2, by the secant method on `ln NEES` against `ln K`
/// from `o`'s own inflation; `results` are `o`'s runs (their landmark smoother is the first
/// point; without one the landmark configuration is run). Each further point runs the
/// landmark configuration (filter and smoother) again.
///
/// # Errors
/// Without landmark readings or truth to set the NEES against, when the factor leaves
/// (0, 100], or when it has not settled within [`MAX_FIT_RUNS`] runs.
pub fn fit_inflation(
    ds: &Dataset,
    o: &RunOptions,
    results: &[ConfigResult],
) -> Result<InflationFit, MrclamError> {
    let fail = |why: String| MrclamError::invalid("σ inflation fit", why);
    let nees_at = |k: f64| -> Result<f64, MrclamError> {
        let mut run_o = *o;
        run_o.landmarks = true;
        run_o.build.sigma_inflation = k;
        let r = run_sources(ds, &run_o, &[Sources::Landmarks], |_| {})?;
        position_nees(&r).ok_or_else(|| fail("the landmark smoother has no NEES".into()))
    };
    let mut k = o.build.sigma_inflation;
    let (mut nees, mut runs) = match position_nees(results) {
        Some(n) => (n, 0),
        None => (nees_at(k)?, 1),
    };
    let mut slope = START_SLOPE;
    loop {
        if (nees / TARGET_NEES - 1.0).abs() <= FIT_TOLERANCE {
            return Ok(InflationFit {
                factor: k,
                position_nees: nees,
                runs,
            });
        }
        if runs >= MAX_FIT_RUNS {
            return Err(fail(format!(
                "not settled within {MAX_FIT_RUNS} runs: factor {k:.4}, position NEES {nees:.4}"
            )));
        }
        let next = k * (nees / TARGET_NEES).powf(1.0 / slope);
        if !(next.is_finite() && next > 0.0 && next <= 100.0) {
            return Err(fail(format!(
                "the factor would leave (0, 100]: {next} (position NEES {nees:.3} at {k:.4})"
            )));
        }
        let n = nees_at(next)?;
        runs += 1;
        let s = (nees / n).ln() / (next / k).ln();
        if s.is_finite() && s > 0.25 {
            slope = s.min(8.0);
        }
        (k, nees) = (next, n);
    }
}
