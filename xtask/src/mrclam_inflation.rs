//! The σ inflation of `docs/mrclam.md`, calibrated on one half of the log and checked on the
//! other: the first half asks for the factor (`twobot_mrclam::fit_inflation`: the landmark
//! smoother's position NEES at its ideal 2), which must be `twobot_mrclam::SIGMA_INFLATION`;
//! the second half runs with and without it.

use std::fmt::Write as _;

use anyhow::{Result, bail};
use twobot_mrclam::{
    ConfigResult, Dataset, InflationFit, Mode, RunOptions, SIGMA_INFLATION, Sources,
};

use crate::mrclam::{smoother_nees_parts, smoother_rmse, variant_header};

/// The length of the calibrating half, s.
pub(crate) const HALF_S: f64 = 450.0;

/// A table cell: team position RMSE, mean NEES and its position and heading parts.
fn cell(c: &ConfigResult) -> String {
    let t = &c.evaluation.team;
    let mean = |n: Option<twobot_eval::NeesStats>| n.map_or(f64::NAN, |n| n.mean);
    format!(
        "{:.3} / {:.2} ({:.2}, {:.2})",
        t.position_m.rmse,
        mean(t.nees),
        mean(t.nees_position),
        mean(t.nees_heading)
    )
}

/// The runs on the log's halves.
pub struct Halves {
    /// The first half, σ's as measured.
    pub first: Vec<ConfigResult>,
    /// The factor the first half asks for.
    pub fit: InflationFit,
    /// The second half, σ's as measured.
    pub plain: Vec<ConfigResult>,
    /// The second half, the lasting σ's × `SIGMA_INFLATION`.
    pub inflated: Vec<ConfigResult>,
}

/// Runs the halves; fails when the first half asks for another factor than
/// `SIGMA_INFLATION`.
pub fn halves(ds: &Dataset, o: &RunOptions) -> Result<Halves> {
    let mut first_o = *o;
    first_o.build.duration_s = Some(HALF_S);
    let first = twobot_mrclam::run(ds, &first_o, |_| {})?;
    let fit = twobot_mrclam::fit_inflation(ds, &first_o, &first)?;
    if (fit.factor - SIGMA_INFLATION).abs() > 0.005 {
        bail!(
            "the first {HALF_S} s ask for σ inflation {:.3}; SIGMA_INFLATION (crates/twobot-mrclam/src/graph.rs) is {SIGMA_INFLATION}",
            fit.factor
        );
    }
    let mut rest = *o;
    rest.build.start_s = HALF_S;
    let plain = twobot_mrclam::run(ds, &rest, |_| {})?;
    rest.build.sigma_inflation = SIGMA_INFLATION;
    let inflated = twobot_mrclam::run(ds, &rest, |_| {})?;
    Ok(Halves {
        first,
        fit,
        plain,
        inflated,
    })
}

/// The section's Markdown.
pub fn section(h: &Halves) -> String {
    let Halves {
        first,
        fit,
        plain,
        inflated,
    } = h;
    let first_pos = smoother_nees_parts(first, Sources::Landmarks).0;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n### Inflating the lasting σ's, calibrated on one half and checked on the other\n\nEvery σ measured above is the spread of single readings (or of 1 s of commands), and single readings used once are honest: the thesis' single steps' NEES is right with them. The fusion combines thousands, and some of their errors last: the range residuals stay correlated for seconds (the correlation table), and the commands' speed error and the slip grow faster than white noise with the window (the calibration's odometry paragraph); a model of independent errors counts their information too often. The bearing residuals do not last (their correlation is under 0.1 after half a second), and the turn-rate σ is already above the turn error's long-run figure. `--sigma-inflation K` multiplies the σ's of the errors that last, range (and its floor), speed and slip, by `K`; the bearing and turn-rate σ's and the single steps' stay as measured. Its value comes from the truth like every σ here, but from half of the log: over the first {HALF_S:.0} s the landmark smoother's position NEES is {:.2} with the σ's as measured and {:.3} with `K` = {:.3} (`twobot_mrclam::fit_inflation`: the secant method on ln NEES against ln `K`, {} runs; `twobot_mrclam::SIGMA_INFLATION` = {SIGMA_INFLATION}; `twobot mrclam --fit-inflation` finds it on any log with truth); the last {HALF_S:.0} s, which the factor has not seen, check it. Each cell: team position RMSE (m) / mean NEES (ideal 3) (its position part, ideal 2; its heading part, ideal 1).\n",
        first_pos, fit.position_nees, fit.factor, fit.runs,
    );
    md.push_str(&variant_header(plain).replacen("| variant |", "| run |", 1));
    for (name, r) in [
        (format!("first {HALF_S:.0} s, σ's as measured"), first),
        (format!("last {HALF_S:.0} s, σ's as measured"), plain),
        (
            format!(
                "last {HALF_S:.0} s, the lasting σ's × {SIGMA_INFLATION} (`--start {HALF_S:.0} --sigma-inflation {SIGMA_INFLATION}`)"
            ),
            inflated,
        ),
    ] {
        let _ = writeln!(
            md,
            "| {name} | {} |",
            r.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
    }
    let (pos, head) = smoother_nees_parts(inflated, Sources::Landmarks);
    let (pos0, _) = smoother_nees_parts(plain, Sources::Landmarks);
    let (rmse, rmse0) = (
        smoother_rmse(inflated, Sources::Landmarks),
        smoother_rmse(plain, Sources::Landmarks),
    );
    // The mean NEES of every configuration but the landmark smoother: (lowest, highest).
    let spread = |r: &[ConfigResult]| {
        r.iter()
            .filter(|c| !(c.sources == Sources::Landmarks && c.mode == Mode::Smoother))
            .filter_map(|c| c.evaluation.team.nees.map(|n| n.mean))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), n| {
                (lo.min(n), hi.max(n))
            })
    };
    let ((lo, hi), (lo0, hi0)) = (spread(inflated), spread(plain));
    let _ = writeln!(
        md,
        "\nOn the held-out half the landmark smoother's position NEES falls from {pos0:.2} to {pos:.2} (ideal 2) at {rmse:.3} m team error against {rmse0:.3} m, its heading part is {head:.2} (ideal 1), and the other configurations' mean NEES lie between {lo:.2} and {hi:.2}, where with the σ's as measured they lay between {lo0:.2} and {hi0:.2} (the model worlds below say which of them are consistent). One factor on the lasting σ's is a simple model of correlated errors, not the errors' own model; it trades the white-noise model's overconfidence for a covariance that fits position on data it was not fitted to, and it moves the estimate too (the knob table's rows of the inflation)."
    );
    md
}
