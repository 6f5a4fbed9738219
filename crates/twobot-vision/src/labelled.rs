//! Detection quality on a labelled folder of real or independently rendered frames: a
//! `truth.csv` beside a `frames/` folder, one row per frame, scored per class the way
//! [`crate::quality`] scores the synthetic sets.
//!
//! `truth.csv` columns read (others are ignored): `file` (name in `frames/`), `has_target`
//! (1/0), `difficulty` (the class: easy, medium, hard, …), `range_m` (horizontal range to the
//! target's axis), `alpha_image_deg` (bearing of the target axis from the optical axis,
//! counter-clockwise), `ball_center_x_px`, `ball_center_y_px`, `ball_radius_px` (0-based pixel
//! centres). The numbers may be empty on a frame without the target; such frames are scored
//! in the class `no target` whatever their `difficulty`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::quality::{QualityReport, Truth};
use crate::{Detector, RangeModel, VisionConfig, VisionError, decode, measure};

/// The class of frames without a target.
pub const NO_TARGET: &str = "no target";

/// One labelled frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledFrame {
    /// File name inside `frames/`.
    pub file: String,
    /// Class (`difficulty`), or [`NO_TARGET`].
    pub class: String,
    /// The target's truth, `None` on a frame without it.
    pub target: Option<TargetTruth>,
}

/// Where the target is in a labelled frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetTruth {
    /// Horizontal range to the target's axis, m.
    pub range_m: f64,
    /// Image bearing, rad, counter-clockwise.
    pub alpha_image: f64,
    /// Ball centre column, px.
    pub center_u_px: f64,
    /// Ball centre row, px.
    pub center_v_px: f64,
    /// Ball radius, px.
    pub radius_px: f64,
}

#[derive(Deserialize)]
struct Row {
    file: String,
    has_target: u8,
    difficulty: String,
    range_m: Option<f64>,
    alpha_image_deg: Option<f64>,
    ball_center_x_px: Option<f64>,
    ball_center_y_px: Option<f64>,
    ball_radius_px: Option<f64>,
}

/// Reads a `truth.csv`.
pub fn read_truth(path: &Path) -> Result<Vec<LabelledFrame>, VisionError> {
    let err = |line: u64, field: &str, reason: String| VisionError::Labels {
        path: path.to_path_buf(),
        line,
        field: field.to_owned(),
        reason,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| err(0, "-", e.to_string()))?;
    let headers = reader
        .headers()
        .map_err(|e| err(1, "-", e.to_string()))?
        .clone();
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            err(line, "-", e.to_string())
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let row: Row = record.deserialize(Some(&headers)).map_err(|e| {
            let field = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => err.field(),
                _ => None,
            }
            .and_then(|k| headers.get(k as usize))
            .unwrap_or("-")
            .to_owned();
            err(line, &field, e.to_string())
        })?;
        let target = match row.has_target {
            0 => None,
            1 => {
                let need = |v: Option<f64>, field: &str| {
                    v.filter(|x| x.is_finite())
                        .ok_or_else(|| err(line, field, "a frame with the target needs it".into()))
                };
                let t = TargetTruth {
                    range_m: need(row.range_m, "range_m")?,
                    alpha_image: need(row.alpha_image_deg, "alpha_image_deg")?.to_radians(),
                    center_u_px: need(row.ball_center_x_px, "ball_center_x_px")?,
                    center_v_px: need(row.ball_center_y_px, "ball_center_y_px")?,
                    radius_px: need(row.ball_radius_px, "ball_radius_px")?,
                };
                if !(t.range_m > 0.0 && t.radius_px > 0.0) {
                    return Err(err(
                        line,
                        "range_m",
                        "range and radius must be positive".into(),
                    ));
                }
                Some(t)
            }
            other => return Err(err(line, "has_target", format!("{other} is not 0 or 1"))),
        };
        if row.file.is_empty() || row.file.contains(['/', '\\']) {
            return Err(err(
                line,
                "file",
                format!("'{}' is not a file name", row.file),
            ));
        }
        let class = if target.is_some() {
            row.difficulty
        } else {
            NO_TARGET.to_owned()
        };
        out.push(LabelledFrame {
            file: row.file,
            class,
            target,
        });
    }
    Ok(out)
}

/// One class's outcome on a labelled set; `failures` index into `files`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClassReport {
    /// The class.
    pub class: String,
    /// The frames scored, in order.
    pub files: Vec<String>,
    /// Their outcome.
    pub report: QualityReport,
}

/// Scores a detector on every frame of a labelled folder (`dir/truth.csv`, `dir/frames/`),
/// per class in order of first appearance. A frame that cannot be read or decoded is an error
/// naming it.
pub fn evaluate(
    detector: &dyn Detector,
    config: &VisionConfig,
    model: RangeModel,
    dir: &Path,
) -> Result<Vec<ClassReport>, VisionError> {
    let labels = read_truth(&dir.join("truth.csv"))?;
    let mut classes: Vec<ClassReport> = Vec::new();
    for l in &labels {
        let path: PathBuf = dir.join("frames").join(&l.file);
        let bytes = std::fs::read(&path).map_err(|e| VisionError::Folder {
            dir: path.clone(),
            reason: e.to_string(),
        })?;
        let frame = decode(&bytes)?;
        let result = measure(detector, config, model, &frame);
        if let Err(e @ VisionError::FrameSize { .. }) = result {
            return Err(e);
        }
        let k = match classes.iter().position(|c| c.class == l.class) {
            Some(k) => k,
            None => {
                classes.push(ClassReport {
                    class: l.class.clone(),
                    ..ClassReport::default()
                });
                classes.len() - 1
            }
        };
        let c = &mut classes[k];
        let truth = l.target.map(|t| Truth {
            center_u: t.center_u_px,
            center_v: t.center_v_px,
            radius_u: t.radius_px,
            bearing: t.alpha_image,
            range_m: t.range_m,
        });
        c.report.frames += 1;
        c.report.score(c.files.len(), truth, &result);
        c.files.push(l.file.clone());
    }
    for c in &mut classes {
        c.report.finish();
    }
    Ok(classes)
}

/// A markdown table of class reports: frames, found, wrong, bearing median / p90 / max and
/// range median / p90 / max (quantiles as [`crate::quality::quantile`]).
pub fn markdown(classes: &[ClassReport]) -> String {
    use crate::quality::quantile;
    use std::fmt::Write as _;
    let max = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    let mut md = String::from(
        "| class | frames | found | wrong | bearing median / p90 / max | range median / p90 / max |\n\
         |---|---|---|---|---|---|\n",
    );
    for c in classes {
        let r = &c.report;
        if r.with_target == 0 {
            let _ = writeln!(md, "| {} | {} | — | {} | | |", c.class, r.frames, r.wrong);
        } else {
            let b = &r.bearing_err_deg;
            let e = &r.range_rel_err;
            let _ = writeln!(
                md,
                "| {} | {} | {}/{} | {} | {:.3}° / {:.3}° / {:.3}° | {:.2} % / {:.2} % / {:.2} % |",
                c.class,
                r.frames,
                r.found,
                r.with_target,
                r.wrong,
                quantile(b, 0.5),
                quantile(b, 0.9),
                max(b),
                100.0 * quantile(e, 0.5),
                100.0 * quantile(e, 0.9),
                100.0 * max(e),
            );
        }
    }
    md
}
