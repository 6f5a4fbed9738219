//! Candidate blobs: the colour mask on block means, connected components, compact ones.

use image::RgbImage;

use super::Candidate;
use super::view::greenness;
use crate::ColorMask;

/// Connected components of the colour mask sampled every `step` pixels.
pub(super) fn blobs(
    frame: &RgbImage,
    mask: &ColorMask,
    (lut, min_chroma): (&[f32; 256], f64),
    step: usize,
    min_r: f64,
    max_r: f64,
) -> Vec<Candidate> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let raw = frame.as_raw();
    let (dw, dh) = (w.div_ceil(step), h.div_ceil(step));
    // Runs per decimated row, labelled with union-find.
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new(); // (row, start, end_excl, label)
    let mut parent: Vec<usize> = Vec::new();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut prev_row: (usize, usize) = (0, 0);
    // The mask of each step × step block's mean colour: averaging halves sensor noise, which
    // otherwise gives dark grey pixels random hues and saturations above Appendix C's 25/256.
    let mut row_mask = vec![false; dw];
    let n = (step * step) as u32;
    for dy in 0..dh {
        let v0 = dy * step;
        for (du, m) in row_mask.iter_mut().enumerate() {
            let u0 = du * step;
            let (mut r, mut g, mut b, mut k) = (0u32, 0u32, 0u32, 0u32);
            for v in v0..(v0 + step).min(h) {
                let row = &raw[3 * (v * w + u0)..3 * (v * w + (u0 + step).min(w))];
                for px in row.chunks_exact(3) {
                    r += px[0] as u32;
                    g += px[1] as u32;
                    b += px[2] as u32;
                    k += 1;
                }
            }
            let k = if k == n { n } else { k.max(1) };
            let (r, g, b) = ((r / k) as u8, (g / k) as u8, (b / k) as u8);
            // Besides the hue band, a chroma floor in linear light: warm greys (hue ≈ 64°,
            // saturation ≈ 0.12, inside Appendix C's band) are not green.
            let (lr, lg, lb) = (lut[r as usize], lut[g as usize], lut[b as usize]);
            *m = g > r
                && g > b
                && mask.contains(r, g, b)
                && f64::from(greenness([lr, lg, lb])) >= min_chroma * f64::from(lg);
        }
        let row_start = runs.len();
        let mut du = 0;
        while du < dw {
            if row_mask[du] {
                let s = du;
                while du < dw && row_mask[du] {
                    du += 1;
                }
                let label = parent.len();
                parent.push(label);
                for &(_, ps, pe, pl) in &runs[prev_row.0..prev_row.1] {
                    if ps < du && s < pe {
                        let (a, b) = (find(&mut parent, pl), find(&mut parent, label));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
                runs.push((dy, s, du, label));
            } else {
                du += 1;
            }
        }
        prev_row = (row_start, runs.len());
    }
    // Moments per root.
    #[derive(Default, Clone, Copy)]
    struct M {
        n: f64,
        su: f64,
        sv: f64,
        u0: usize,
        u1: usize,
        v0: usize,
        v1: usize,
    }
    let mut moments: std::collections::HashMap<usize, M> = std::collections::HashMap::new();
    for &(dy, s, e, l) in &runs {
        let root = find(&mut parent, l);
        let m = moments.entry(root).or_insert(M {
            u0: usize::MAX,
            v0: usize::MAX,
            ..M::default()
        });
        let len = (e - s) as f64;
        m.n += len;
        m.su += len * (s + e - 1) as f64 / 2.0;
        m.sv += len * dy as f64;
        m.u0 = m.u0.min(s);
        m.u1 = m.u1.max(e - 1);
        m.v0 = m.v0.min(dy);
        m.v1 = m.v1.max(dy);
    }
    let st = step as f64;
    let mut out: Vec<(f64, Candidate)> = moments
        .values()
        .filter_map(|m| {
            let area = m.n * st * st;
            let half_w = ((m.u1 - m.u0 + 1) as f64) * st / 2.0;
            let half_h = ((m.v1 - m.v0 + 1) as f64) * st / 2.0;
            let r = (area / std::f64::consts::PI)
                .sqrt()
                .max(half_w.max(half_h) * 0.8);
            // Compact blobs only: a disc fills π/4 of its box, a half disc as much; speckle
            // and thin strokes much less.
            let fill = m.n / (((m.u1 - m.u0 + 1) * (m.v1 - m.v0 + 1)) as f64);
            let elongation = half_w.max(half_h) / half_w.min(half_h);
            (m.n >= 3.0
                && fill >= 0.45
                && elongation <= 3.0
                && r >= min_r * 0.7
                && r <= max_r * 1.3)
                .then(|| {
                    (
                        area,
                        Candidate {
                            uc: m.su / m.n * st,
                            vc: m.sv / m.n * st,
                            r,
                        },
                    )
                })
        })
        .collect();
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.truncate(40);
    out.into_iter().map(|(_, c)| c).collect()
}
