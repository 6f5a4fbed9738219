//! Least-squares ellipses: the small dense solver, the axis-aligned ellipse (or circle of a
//! given aspect) through points, and a point's distance from it.

/// Solves a small dense system by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)]
pub(crate) fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-14 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

/// Least-squares axis-aligned ellipse through points, or (with `aspect = Some(ru/rv)`) a circle
/// in coordinates where the ellipse of that aspect is round. Returns `(uc, vc, ru, rv)`.
pub(super) fn fit_ellipse(pts: &[(f64, f64)], aspect: Option<f64>) -> Option<(f64, f64, f64, f64)> {
    if pts.len() < if aspect.is_some() { 3 } else { 4 } {
        return None;
    }
    let n = pts.len() as f64;
    let (mu, mv) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let scale = pts.iter().map(|p| (p.0 - mu).hypot(p.1 - mv)).sum::<f64>() / n;
    if scale.is_nan() || scale <= 1e-6 {
        return None;
    }
    if let Some(k) = aspect {
        // x = (u − mu)/(k s), y = (v − mv)/s: circle x² + y² + C x + D y + E = 0.
        let mut ata = [[0.0; 3]; 3];
        let mut atb = [0.0; 3];
        for p in pts {
            let (x, y) = ((p.0 - mu) / (k * scale), (p.1 - mv) / scale);
            let row = [x, y, 1.0];
            let rhs = -(x * x + y * y);
            for i in 0..3 {
                for j in 0..3 {
                    ata[i][j] += row[i] * row[j];
                }
                atb[i] += row[i] * rhs;
            }
        }
        let [c, d, e] = solve(ata, atb)?;
        let (xc, yc) = (-c / 2.0, -d / 2.0);
        let r2 = xc * xc + yc * yc - e;
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let r = r2.sqrt();
        return Some((
            mu + xc * k * scale,
            mv + yc * scale,
            r * k * scale,
            r * scale,
        ));
    }
    // A x² + B y² + C x + D y = 1.
    let mut ata = [[0.0; 4]; 4];
    let mut atb = [0.0; 4];
    for p in pts {
        let (x, y) = ((p.0 - mu) / scale, (p.1 - mv) / scale);
        let row = [x * x, y * y, x, y];
        for i in 0..4 {
            for j in 0..4 {
                ata[i][j] += row[i] * row[j];
            }
            atb[i] += row[i];
        }
    }
    let [a, b, c, d] = solve(ata, atb)?;
    if !(a > 0.0 && b > 0.0) {
        return None;
    }
    let (xc, yc) = (-c / (2.0 * a), -d / (2.0 * b));
    let g = 1.0 + a * xc * xc + b * yc * yc;
    if g.is_nan() || g <= 0.0 {
        return None;
    }
    Some((
        mu + xc * scale,
        mv + yc * scale,
        (g / a).sqrt() * scale,
        (g / b).sqrt() * scale,
    ))
}

/// Approximate geometric distance of a point from an axis-aligned ellipse, px.
pub(super) fn residual(e: (f64, f64, f64, f64), p: (f64, f64)) -> f64 {
    let (du, dv) = (p.0 - e.0, p.1 - e.1);
    let q = ((du / e.2).powi(2) + (dv / e.3).powi(2)).sqrt();
    let d = du.hypot(dv);
    if q < 1e-12 {
        e.2.min(e.3)
    } else {
        (d * (1.0 - 1.0 / q)).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_fit_recovers_parameters() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.157;
                (300.0 + 21.0 * a.cos(), 200.0 + 19.0 * a.sin())
            })
            .collect();
        let (u, v, ru, rv) = fit_ellipse(&pts, None).unwrap();
        assert!((u - 300.0).abs() < 1e-9 && (v - 200.0).abs() < 1e-9);
        assert!((ru - 21.0).abs() < 1e-9 && (rv - 19.0).abs() < 1e-9);
        let (u, v, ru, rv) = fit_ellipse(&pts[..10], Some(21.0 / 19.0)).unwrap();
        assert!(
            (u - 300.0).abs() < 1e-9
                && (v - 200.0).abs() < 1e-9
                && (ru - 21.0).abs() < 1e-9
                && (rv - 19.0).abs() < 1e-9
        );
    }
}
