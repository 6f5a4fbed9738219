//! Reading CSV tables with located errors; input errors (exit 2).

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::Result;

/// A problem with the user's input: the process exits with code 2.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Shorthand for an input error as an `anyhow::Error`.
pub fn input_err(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

/// A CSV file read whole, with columns looked up by header name.
pub struct Table {
    path: PathBuf,
    headers: Vec<String>,
    rows: Vec<Row>,
}

/// One data row and the line it came from (1-based, the header is line 1).
pub struct Row {
    /// Line number in the file.
    pub line: u64,
    record: csv::StringRecord,
}

impl Table {
    /// Reads `path`. Empty files, files with only a header and malformed CSV are input errors.
    pub fn read(path: &Path) -> Result<Table> {
        let shown = path.display();
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .flexible(false)
            .from_path(path)
            .map_err(|e| input_err(format!("{shown}: cannot read: {}", io_reason(&e))))?;
        let headers: Vec<String> = rdr
            .headers()
            .map_err(|e| input_err(format!("{shown}: {}", csv_reason(&e))))?
            .iter()
            .map(str::to_owned)
            .collect();
        if headers.iter().all(String::is_empty) {
            return Err(input_err(format!(
                "{shown}: the file is empty (expected a header line)"
            )));
        }
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let record = rec.map_err(|e| input_err(format!("{shown}: {}", csv_reason(&e))))?;
            let line = record.position().map_or(0, csv::Position::line);
            rows.push(Row { line, record });
        }
        if rows.is_empty() {
            return Err(input_err(format!("{shown}: no data rows after the header")));
        }
        Ok(Table {
            path: path.to_owned(),
            headers,
            rows,
        })
    }

    /// The data rows.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// Index of a required column.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.headers.iter().position(|h| h == name).ok_or_else(|| {
            input_err(format!(
                "{}: missing column '{name}' (columns present: {})",
                self.path.display(),
                self.headers.join(", ")
            ))
        })
    }

    /// A finite number from `row`, column `col` named `name`.
    pub fn number(&self, row: &Row, col: usize, name: &str) -> Result<f64> {
        let raw = row.record.get(col).unwrap_or("");
        match raw.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.at(row, name, format!("non-finite value '{raw}'"))),
            Err(_) if raw.is_empty() => Err(self.at(row, name, "empty value".into())),
            Err(_) => Err(self.at(row, name, format!("not a number: '{raw}'"))),
        }
    }

    /// The raw text of a field (trimmed).
    pub fn text<'a>(&self, row: &'a Row, col: usize) -> &'a str {
        row.record.get(col).unwrap_or("")
    }

    /// An integer from `row`, column `col` named `name`.
    pub fn integer(&self, row: &Row, col: usize, name: &str) -> Result<i64> {
        let raw = row.record.get(col).unwrap_or("");
        raw.parse::<i64>()
            .map_err(|_| self.at(row, name, format!("not an integer: '{raw}'")))
    }

    /// An input error located at `row`, field `name`.
    pub fn at(&self, row: &Row, name: &str, what: String) -> anyhow::Error {
        input_err(format!(
            "{}:{}: field '{name}': {what}",
            self.path.display(),
            row.line
        ))
    }
}

fn io_reason(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::Io(io) => io.to_string(),
        _ => e.to_string(),
    }
}

fn csv_reason(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => format!(
            "line {}: {len} fields where the header has {expected_len}",
            pos.as_ref().map_or(0, csv::Position::line)
        ),
        csv::ErrorKind::Utf8 { pos, .. } => format!(
            "line {}: not valid UTF-8 text",
            pos.as_ref().map_or(0, csv::Position::line)
        ),
        _ => e.to_string(),
    }
}

/// Serialises rows with the `csv` crate into memory.
pub fn csv_bytes<R: serde::Serialize>(rows: &[R]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    w.into_inner()
        .map_err(|e| anyhow::anyhow!("csv buffer: {}", e.error()))
}
