//! The σ inflation of `docs/mrclam.md`, calibrated on one half of the log and checked on the
//! other: the first half's landmark smoother asks for the factor (the root of its position
//! NEES over its ideal 2), which must be `twobot_mrclam::SIGMA_INFLATION`; the second half
//! runs with and without it.

use std::fmt::Write as _;

use anyhow::{Result, bail};
use twobot_mrclam::{ConfigResult, Dataset, Mode, RunOptions, SIGMA_INFLATION, Sources};

use crate::mrclam::{smoother_nees_parts, variant_header};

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
    /// The second half, σ's as measured.
    pub plain: Vec<ConfigResult>,
    /// The second half, every σ × `SIGMA_INFLATION`.
    pub inflated: Vec<ConfigResult>,
}

/// Runs the halves; fails when the first half asks for another factor than
/// `SIGMA_INFLATION`.
pub fn halves(ds: &Dataset, o: &RunOptions) -> Result<Halves> {
    let mut first = *o;
    first.build.duration_s = Some(HALF_S);
    let first = twobot_mrclam::run(ds, &first, |_| {})?;
    let Some(k) = twobot_mrclam::inflation_asked(&first, 1.0) else {
        bail!("the first {HALF_S} s have no landmark smoother with covariances");
    };
    if (k - SIGMA_INFLATION).abs() > 0.005 {
        bail!(
            "the first {HALF_S} s ask for σ inflation {k:.3}; SIGMA_INFLATION (crates/twobot-mrclam/src/graph.rs) is {SIGMA_INFLATION}"
        );
    }
    let mut rest = *o;
    rest.build.start_s = HALF_S;
    let plain = twobot_mrclam::run(ds, &rest, |_| {})?;
    rest.build.sigma_inflation = SIGMA_INFLATION;
    let inflated = twobot_mrclam::run(ds, &rest, |_| {})?;
    Ok(Halves {
        first,
        plain,
        inflated,
    })
}

/// The section's Markdown.
pub fn section(h: &Halves) -> String {
    let Halves {
        first,
        plain,
        inflated,
    } = h;
    let first_pos = smoother_nees_parts(first, Sources::Landmarks).0;
    let k = twobot_mrclam::inflation_asked(first, 1.0).unwrap_or(f64::NAN);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n### Inflating the σ's, calibrated on one half and checked on the other\n\nEvery σ measured above is the spread of single readings (or of 1 s of commands), and single readings used once are honest: the thesis' single steps' NEES is right with them. The fusion combines thousands, whose errors are not independent, and so counts their information too often. `--sigma-inflation K` multiplies every σ of the fusion (range, its floor, bearing, speed, turn rate, slip; not the single steps') by `K`. Its value comes from the truth like every σ here, but from half of the log: the landmark smoother's position NEES over the first {HALF_S:.0} s is {:.2}, which asks for `K` = √({:.2} / 2) = {k:.2} (`twobot_mrclam::SIGMA_INFLATION`); the last {HALF_S:.0} s, which the factor has not seen, check it. Each cell: team position RMSE (m) / mean NEES (ideal 3) (its position part, ideal 2; its heading part, ideal 1).\n",
        first_pos, first_pos,
    );
    md.push_str(&variant_header(plain).replacen("| variant |", "| run |", 1));
    for (name, r) in [
        (format!("first {HALF_S:.0} s, σ's as measured"), first),
        (format!("last {HALF_S:.0} s, σ's as measured"), plain),
        (
            format!(
                "last {HALF_S:.0} s, every σ × {SIGMA_INFLATION} (`--start {HALF_S:.0} --sigma-inflation {SIGMA_INFLATION}`)"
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
        "\nOn the held-out half the landmark smoother's position NEES falls from {pos0:.2} to {pos:.2} (ideal 2) at the same error; the other configurations' mean NEES lie between {lo:.2} and {hi:.2}, where with the σ's as measured they lay between {lo0:.2} and {hi0:.2}, and the heading parts turn conservative (heading {head:.2} for the landmark smoother: heading needed less inflation than position, the first table's heading parts being near their ideal already). One factor for every σ is the simplest model of correlated errors, not the errors' own model; it trades the white-noise model's overconfidence for a covariance that fits position on data it was not fitted to."
    );
    md
}
