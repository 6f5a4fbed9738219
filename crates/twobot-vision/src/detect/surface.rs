//! The body's top surface below a ball: the row that best separates the background above from
//! a dark body below, refined to the 50 % crossing, with its σ from the column spread.

use super::View;
use crate::Target;

/// The body's top surface below a ball.
pub(crate) fn find_surface(
    view: &View,
    target: &Target,
    ball: (f64, f64, f64, f64),
) -> Option<Surface> {
    let (uc, vc, ru, rv) = ball;
    let k = (target.l_m - target.ball_radius()) / target.ball_radius();
    let expected = vc + k * rv;
    let (w, h) = view.size();
    let (w, h) = (w as isize, h as isize);
    // Columns beside the stick, within the body.
    let inner = 0.35 * ru + 1.5;
    let outer = (1.25 * ru).max(inner + 2.0);
    let cols: Vec<usize> = (((uc - outer).ceil() as isize).max(0)
        ..=((uc + outer).floor() as isize).min(w - 1))
        .filter(|&u| (u as f64 - uc).abs() >= inner)
        .map(|u| u as usize)
        .collect();
    if cols.len() < 2 {
        return None;
    }
    let v_lo = (vc + 0.6 * k * rv).max(vc + rv + 2.0);
    let v_hi = vc + 1.45 * k * rv + 3.0;
    let depth = (0.3 * k * rv).max(3.0);
    let gap = 1.0 + 0.05 * rv;
    let row_lo = ((v_lo - depth - gap).floor() as isize).max(0);
    let row_hi = ((v_hi + depth + gap).ceil() as isize).min(h - 1);
    if row_hi - row_lo < 6 || expected > (h - 1) as f64 {
        return None;
    }
    let rows: Vec<f64> = (row_lo..=row_hi)
        .map(|v| {
            cols.iter()
                .map(|&u| view.luminance(u, v as usize) as f64)
                .sum::<f64>()
                / cols.len() as f64
        })
        .collect();
    let mut prefix = vec![0.0; rows.len() + 1];
    for (i, y) in rows.iter().enumerate() {
        prefix[i + 1] = prefix[i] + y;
    }
    let mean = |a: f64, b: f64| -> Option<f64> {
        let (a, b) = (
            (a - row_lo as f64).ceil().max(0.0) as usize,
            ((b - row_lo as f64).floor() as usize).min(rows.len() - 1),
        );
        (b >= a).then(|| (prefix[b + 1] - prefix[a]) / (b + 1 - a) as f64)
    };
    let mut best: Option<(f64, f64)> = None;
    let mut v = v_lo.ceil();
    while v <= v_hi.min((h - 1) as f64) {
        let above = mean(v - gap - depth, v - gap);
        let below = mean(v + gap, v + gap + depth);
        if let (Some(a), Some(b)) = (above, below)
            && a > 1e-5
        {
            let ratio = b / a;
            if best.is_none_or(|(_, r)| ratio < r) {
                best = Some((v, ratio));
            }
        }
        v += 1.0;
    }
    let (v0, ratio) = best?;
    let above = mean(v0 - gap - depth, v0 - gap)?;
    let below = mean(v0 + gap, v0 + gap + depth)?;
    // Darkness must hold across the band: most columns dark just below the edge.
    let probe = (v0 + gap + 0.5 * depth).round() as isize;
    if probe >= h {
        return None;
    }
    let dark_cols = cols
        .iter()
        .filter(|&&u| (view.luminance(u, probe as usize) as f64) < 0.5 * above)
        .count();
    if (dark_cols as f64) < 0.8 * cols.len() as f64 {
        return None;
    }
    // Sub-pixel: the 50 % crossing between both levels near v0.
    let thr = 0.5 * (above + below);
    let (s0, s1) = (
        ((v0 - gap - 2.0) as isize).max(row_lo),
        ((v0 + gap + 2.0) as isize).min(row_hi),
    );
    // Row centres at integers: with box-filtered pixels the 50 % level is reached exactly at
    // the edge, between the centres of rows v and v + 1.
    let crossing = |level: &dyn Fn(isize) -> f64| {
        (s0..s1).find_map(|v| {
            let (y0, y1) = (level(v), level(v + 1));
            (y0 >= thr && y1 < thr).then(|| v as f64 + (y0 - thr) / (y0 - y1))
        })
    };
    let edge = crossing(&|v| rows[(v - row_lo) as usize]).unwrap_or(v0);
    // Uncertainty: the spread of the same crossing column by column (texture, noise, a tilted
    // edge), over √n; at least a twentieth of a pixel.
    let mut per_col: Vec<f64> = cols
        .iter()
        .filter_map(|&u| crossing(&|v| view.luminance(u, v as usize) as f64))
        .collect();
    let sigma = if per_col.len() >= 3 {
        per_col.sort_by(f64::total_cmp);
        let med = per_col[per_col.len() / 2];
        let mut dev: Vec<f64> = per_col.iter().map(|x| (x - med).abs()).collect();
        dev.sort_by(f64::total_cmp);
        1.4826 * dev[dev.len() / 2] / (per_col.len() as f64).sqrt()
    } else {
        0.5
    };
    Some(Surface {
        row: edge,
        ratio,
        body_luminance: below,
        sigma_px: sigma.max(0.05),
    })
}

/// The body's top surface found below a ball.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Surface {
    /// Image row of the top surface's edge, px.
    pub row: f64,
    /// Mean luminance below the edge over that above.
    pub ratio: f64,
    /// Mean luminance of the body just below the edge.
    pub body_luminance: f64,
    /// Standard deviation of `row`, px.
    pub sigma_px: f64,
}
