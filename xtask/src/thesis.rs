//! The thesis' values, transcribed once in `fixtures/thesis/values.csv`.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Deserialize;

/// One transcribed cell.
#[derive(Debug, Clone, Deserialize)]
pub struct ThesisValue {
    /// "Table 5.2", "sec. 5.2", "Fig. 5.3", "eq. 21", …
    pub table: String,
    /// straight, s, square, two-point.
    pub path: String,
    /// parallel, alternating, following (empty where not applicable).
    pub advance: String,
    /// σ_d, fraction of range.
    pub sigma_d: f64,
    /// σ_α, degrees.
    pub sigma_alpha_deg: f64,
    /// What the value is (`sigma_total`, `sigma_x`, …).
    pub quantity: String,
    /// The thesis' value.
    pub value: f64,
    /// Unit of `value`.
    pub unit: String,
    /// Table, row and column it was transcribed from.
    pub source: String,
}

/// Reads `fixtures/thesis/values.csv`.
pub fn load(root: &Path) -> Result<Vec<ThesisValue>> {
    let file = root.join("fixtures/thesis/values.csv");
    let mut r =
        csv::Reader::from_path(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut out = Vec::new();
    for (i, rec) in r.deserialize().enumerate() {
        let v: ThesisValue = rec.with_context(|| format!("{}: row {}", file.display(), i + 2))?;
        if !v.value.is_finite() {
            bail!("{}: row {}: non-finite value", file.display(), i + 2);
        }
        out.push(v);
    }
    Ok(out)
}

/// The cells of one table / path / advance group.
pub fn select<'a>(
    all: &'a [ThesisValue],
    table: &str,
    path: &str,
    advance: &str,
) -> Vec<&'a ThesisValue> {
    all.iter()
        .filter(|v| v.table == table && v.path == path && v.advance == advance)
        .collect()
}
