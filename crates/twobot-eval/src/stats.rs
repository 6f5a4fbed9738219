//! Summary statistics of a set of errors: RMSE, mean, median, maximum (evo's figures).

use serde::Serialize;
use statrs::statistics::{Data, OrderStatistics};

/// Statistics of non-negative error magnitudes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// How many errors.
    pub n: usize,
    /// Root mean square.
    pub rmse: f64,
    /// Mean.
    pub mean: f64,
    /// Median (R type 8 quantile).
    pub median: f64,
    /// Largest.
    pub max: f64,
}

impl ErrorStats {
    /// Statistics of `values` (absolute values are taken); `None` for an empty set.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let v: Vec<f64> = values.into_iter().map(f64::abs).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let rmse = (v.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let max = v.iter().copied().fold(0.0, f64::max);
        let median = Data::new(v).median();
        Some(Self {
            n,
            rmse,
            mean,
            median,
            max,
        })
    }
}

impl ErrorStats {
    /// The statistics of no errors (n = 0, every figure NaN).
    pub fn empty() -> Self {
        Self {
            n: 0,
            rmse: f64::NAN,
            mean: f64::NAN,
            median: f64::NAN,
            max: f64::NAN,
        }
    }
}
