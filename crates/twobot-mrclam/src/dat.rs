//! The dataset's `.dat` text files: `#` header lines, then rows of numbers separated by tabs
//! and spaces.

use std::path::Path;

use crate::MrclamError;

/// One data row: its 1-based line and its values.
pub(crate) struct DatRow {
    pub line: usize,
    pub values: Vec<f64>,
}

/// Reads `path`'s rows of `columns.len()` numbers (named for errors). Blank and `#` lines are
/// skipped; a short, long or non-numeric row is an error naming its line and field.
pub(crate) fn read(path: &Path, columns: &[&'static str]) -> Result<Vec<DatRow>, MrclamError> {
    let text = std::fs::read_to_string(path).map_err(|e| MrclamError::Missing {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let parts: Vec<&str> = l.split_whitespace().collect();
        if parts.len() != columns.len() {
            return Err(MrclamError::Parse {
                path: path.to_owned(),
                line,
                field: columns[parts.len().min(columns.len() - 1)],
                reason: format!(
                    "{} values where the file has {} columns ({})",
                    parts.len(),
                    columns.len(),
                    columns.join(", ")
                ),
            });
        }
        let mut values = Vec::with_capacity(columns.len());
        for (p, name) in parts.iter().zip(columns) {
            let v = p
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| MrclamError::Parse {
                    path: path.to_owned(),
                    line,
                    field: name,
                    reason: format!("not a finite number: '{p}'"),
                })?;
            values.push(v);
        }
        rows.push(DatRow { line, values });
    }
    Ok(rows)
}
