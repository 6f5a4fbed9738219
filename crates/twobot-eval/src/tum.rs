//! TUM trajectory files (the format of the TUM RGB-D benchmark, read by evo and most SLAM
//! tools): one pose per line, `timestamp tx ty tz qx qy qz qw`, separated by spaces, `#` lines
//! are comments. A planar pose is `tz = qx = qy = 0`, `qz = sin(θ/2)`, `qw = cos(θ/2)`.

use twobot_geom::{Se2, wrap_angle};

use crate::EvalError;

/// The header comment written first.
pub const HEADER: &str = "# timestamp tx ty tz qx qy qz qw";

/// Formats a number as the shortest text that reads back to the same `f64`.
fn number(v: f64) -> String {
    let mut s = format!("{v}");
    if !s.contains(['.', 'e', 'i', 'N']) {
        s.push_str(".0");
    }
    s
}

/// One TUM line for a planar pose at time `t` (no newline).
pub fn line(t: f64, pose: &Se2) -> String {
    let h = 0.5 * pose.theta;
    [t, pose.x, pose.y, 0.0, 0.0, 0.0, h.sin(), h.cos()]
        .iter()
        .map(|v| number(*v))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A TUM file (header comment and one line per pose).
pub fn write(poses: &[(f64, Se2)]) -> String {
    let mut out = String::from(HEADER);
    out.push('\n');
    for (t, p) in poses {
        out.push_str(&line(*t, p));
        out.push('\n');
    }
    out
}

const FIELDS: [&str; 8] = ["timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"];

/// Reads a TUM file's poses: position `(tx, ty)` and the heading of the quaternion's rotation
/// about z (`atan2(2(qw·qz + qx·qy), 1 − 2(qy² + qz²))` after normalising it), in file order.
/// Names the line and field of anything unreadable.
pub fn read(text: &str) -> Result<Vec<(f64, Se2)>, EvalError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let parts: Vec<&str> = l
            .split([' ', '\t', ','])
            .filter(|s| !s.is_empty())
            .collect();
        if parts.len() != 8 {
            return Err(EvalError::Parse {
                line,
                field: if parts.len() < 8 {
                    FIELDS[parts.len()]
                } else {
                    "qw"
                },
                reason: format!(
                    "expected 8 values `timestamp tx ty tz qx qy qz qw`, got {}",
                    parts.len()
                ),
            });
        }
        let mut v = [0.0; 8];
        for (k, p) in parts.iter().enumerate() {
            v[k] = p
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| EvalError::Parse {
                    line,
                    field: FIELDS[k],
                    reason: format!("not a finite number: '{p}'"),
                })?;
        }
        let [t, x, y, _z, qx, qy, qz, qw] = v;
        let n = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
        if n < 1e-9 {
            return Err(EvalError::Parse {
                line,
                field: "qw",
                reason: "the quaternion is zero".into(),
            });
        }
        let (qx, qy, qz, qw) = (qx / n, qy / n, qz / n, qw / n);
        let theta = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
        out.push((t, Se2::new(x, y, wrap_angle(theta))));
    }
    Ok(out)
}
