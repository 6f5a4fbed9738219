//! The Monte Carlo engine (sec. 5, Fig. 5.1): N samples of the sensor errors through every step,
//! by the exact method (chained perturbed transforms, sec. 4.1) and/or the first-order method
//! (eq. 36-37), on the same draws.
//!
//! Determinism: samples are processed in fixed chunks of [`CHUNK`] samples; chunk `c` draws from
//! its own xoshiro256++ stream (the seed's stream advanced by `c` jumps of 2¹²⁸), and chunk results
//! are summed in chunk order. The result for a seed is therefore bit-identical whatever the number
//! of threads. Memory is O(steps · batch), independent of N, unless a histogram (O(steps · bins²))
//! or a sample cloud (O(steps · cloud)) is requested.

use std::str::FromStr;
use std::sync::atomic::{AtomicU32, Ordering};

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use rayon::prelude::*;
use twobot_geom::{Mat3, MeasurementNoise, Robot, Se2, Vec3};

use crate::stats::ErrorStats;
use crate::{McError, Path, analytic};

/// Samples per chunk: the unit of random-stream assignment and of parallel work.
pub const CHUNK: usize = 1024;
/// Chunks per batch: results are folded after each batch, bounding memory.
const BATCH: usize = 64;

/// Which error-propagation methods to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Methods {
    /// Chained perturbed transforms (sec. 4.1).
    pub exact: bool,
    /// First-order (Jacobian) propagation, eq. 36-37.
    pub first_order: bool,
}

impl Methods {
    /// Both methods on the same draws.
    pub const BOTH: Methods = Methods {
        exact: true,
        first_order: true,
    };
    /// The exact method only.
    pub const EXACT: Methods = Methods {
        exact: true,
        first_order: false,
    };
    /// The first-order method only (what the thesis' tables report).
    pub const FIRST_ORDER: Methods = Methods {
        exact: false,
        first_order: true,
    };
}

impl FromStr for Methods {
    type Err = McError;
    fn from_str(s: &str) -> Result<Self, McError> {
        match s.to_ascii_lowercase().as_str() {
            "exact" => Ok(Methods::EXACT),
            "first-order" | "first_order" | "firstorder" => Ok(Methods::FIRST_ORDER),
            "both" => Ok(Methods::BOTH),
            _ => Err(McError::InvalidSpec {
                field: "method",
                reason: format!("unknown method '{s}' (expected exact, first-order or both)"),
            }),
        }
    }
}

/// A 2-D histogram request: `bins × bins` cells spanning `±half_width_sigmas` analytic standard
/// deviations (of the major axis) around each step's true position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistogramSpec {
    /// Cells per axis (1..=2048).
    pub bins: usize,
    /// Half width of the window in analytic σ₁.
    pub half_width_sigmas: f64,
}

/// Run parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McConfig {
    /// Number of samples N (≥ 2).
    pub samples: usize,
    /// Seed of the random streams.
    pub seed: u64,
    /// Methods to run.
    pub methods: Methods,
    /// Optional 2-D histogram of positions per step and method.
    pub histogram: Option<HistogramSpec>,
    /// Keep the first `cloud` samples' positions per step and method (for plots).
    pub cloud: usize,
}

impl McConfig {
    /// `samples` samples of both methods with `seed`, no histogram, no cloud.
    pub fn new(samples: usize, seed: u64) -> Self {
        Self {
            samples,
            seed,
            methods: Methods::BOTH,
            histogram: None,
            cloud: 0,
        }
    }
}

/// A 2-D histogram of positions (row-major, `counts[iy * bins + ix]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram2d {
    /// x range `[min, max)`, m.
    pub x_range: (f64, f64),
    /// y range `[min, max)`, m.
    pub y_range: (f64, f64),
    /// Cells per axis.
    pub bins: usize,
    /// Counts, row-major by y then x.
    pub counts: Vec<u32>,
    /// Samples that fell outside the window.
    pub outside: u64,
}

/// One method's result at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodResult {
    /// Mean error and sample covariance (N − 1) of `(x, y, θ)`.
    pub stats: ErrorStats,
    /// The histogram, when requested.
    pub histogram: Option<Histogram2d>,
    /// The first samples' absolute positions, when requested.
    pub cloud: Vec<(f64, f64)>,
}

/// Difference between the exact and first-order positions of the same samples (sec. 5.1,
/// Fig. 5.3; Appendix B1's `errorBar`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodDifference {
    /// Mean |x_exact − x_first-order|, m.
    pub mean_abs_dx: f64,
    /// Mean |y_exact − y_first-order|, m.
    pub mean_abs_dy: f64,
    /// Root-mean-square distance between the two positions, m.
    pub rms_distance: f64,
}

impl MethodDifference {
    /// The thesis' measure, `√(mean|Δx|² + mean|Δy|²)` (Appendix B1), m.
    pub fn thesis_error_bar(&self) -> f64 {
        self.mean_abs_dx.hypot(self.mean_abs_dy)
    }
}

/// Everything known about one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// Step number, 1-based.
    pub step: usize,
    /// The robot that moved.
    pub robot: Robot,
    /// Its true pose.
    pub truth: Se2,
    /// The analytic first-order covariance (zero mean).
    pub analytic: ErrorStats,
    /// Exact-method statistics, if run.
    pub exact: Option<MethodResult>,
    /// First-order statistics, if run.
    pub first_order: Option<MethodResult>,
    /// Exact vs first-order on the same draws, if both ran.
    pub difference: Option<MethodDifference>,
}

/// A whole run.
#[derive(Debug, Clone, PartialEq)]
pub struct McResult {
    /// Number of samples.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// Per-step results.
    pub steps: Vec<StepResult>,
}

/// Runs the Monte Carlo simulation on the current rayon pool.
pub fn run(path: &Path, noise: &MeasurementNoise, config: &McConfig) -> Result<McResult, McError> {
    run_with_progress(path, noise, config, &|_| {})
}

/// [`run`], calling `progress(samples_done)` after each batch of samples.
pub fn run_with_progress(
    path: &Path,
    noise: &MeasurementNoise,
    config: &McConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<McResult, McError> {
    if config.samples < 2 {
        return Err(McError::TooFewSamples(config.samples));
    }
    let m = config.methods;
    if !m.exact && !m.first_order {
        return Err(McError::NoMethod);
    }
    if let Some(h) = config.histogram {
        if !(1..=2048).contains(&h.bins)
            || !(h.half_width_sigmas.is_finite() && h.half_width_sigmas > 0.0)
        {
            return Err(McError::InvalidSpec {
                field: "histogram",
                reason: format!(
                    "bins must be 1..=2048 and the half width positive, got {} bins, {}",
                    h.bins, h.half_width_sigmas
                ),
            });
        }
    }
    let analytic = analytic::covariances(path, noise);
    let consts = StepConst::for_path(path, noise);
    let n_steps = consts.len();
    let hist = config
        .histogram
        .map(|spec| SharedHistograms::new(spec, path, &analytic));
    let truth: Vec<(f64, f64)> = path.steps().iter().map(|s| (s.pose.x, s.pose.y)).collect();
    let ctx = Kernel {
        truth: &truth,
        consts: &consts,
        sigma_alpha: noise.sigma_alpha(),
        cloud: config.cloud,
        hist: hist.as_ref(),
    };

    let n_chunks = config.samples.div_ceil(CHUNK);
    let mut stream = Xoshiro256PlusPlus::seed_from_u64(config.seed);
    let mut total = ChunkOut::new(n_steps);
    let mut first_chunk = 0;
    while first_chunk < n_chunks {
        let last = (first_chunk + BATCH).min(n_chunks);
        let rngs: Vec<Xoshiro256PlusPlus> = (first_chunk..last)
            .map(|_| {
                let r = stream.clone();
                stream.jump();
                r
            })
            .collect();
        let outs: Vec<ChunkOut> = rngs
            .into_par_iter()
            .enumerate()
            .map(|(i, mut rng)| {
                let c = first_chunk + i;
                let start = c * CHUNK;
                let len = CHUNK.min(config.samples - start);
                match (m.exact, m.first_order) {
                    (true, true) => ctx.chunk::<true, true>(&mut rng, start, len),
                    (true, false) => ctx.chunk::<true, false>(&mut rng, start, len),
                    _ => ctx.chunk::<false, true>(&mut rng, start, len),
                }
            })
            .collect();
        for o in outs {
            total.merge(o);
        }
        progress((last * CHUNK).min(config.samples));
        first_chunk = last;
    }

    let n = config.samples as f64;
    let mut hists = hist.map(SharedHistograms::into_histograms);
    let steps = path
        .steps()
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut take_hist = |method: usize| {
                hists
                    .as_mut()
                    .map(|h| std::mem::replace(&mut h[k * 2 + method], empty_hist()))
            };
            let exact = m.exact.then(|| MethodResult {
                stats: total.exact[k].finish(n),
                histogram: take_hist(0),
                cloud: std::mem::take(&mut total.cloud_exact[k]),
            });
            let first_order = m.first_order.then(|| MethodResult {
                stats: total.first[k].finish(n),
                histogram: take_hist(1),
                cloud: std::mem::take(&mut total.cloud_first[k]),
            });
            let difference = (m.exact && m.first_order).then(|| {
                let d = &total.diff[k];
                MethodDifference {
                    mean_abs_dx: d[0] / n,
                    mean_abs_dy: d[1] / n,
                    rms_distance: (d[2] / n).sqrt(),
                }
            });
            StepResult {
                step: k + 1,
                robot: s.mover,
                truth: s.pose,
                analytic: ErrorStats::from_covariance(analytic[k]),
                exact,
                first_order,
                difference,
            }
        })
        .collect();
    Ok(McResult {
        samples: config.samples,
        seed: config.seed,
        steps,
    })
}

fn empty_hist() -> Histogram2d {
    Histogram2d {
        x_range: (0.0, 0.0),
        y_range: (0.0, 0.0),
        bins: 0,
        counts: Vec::new(),
        outside: 0,
    }
}

/// Per-step constants of the kernel, linearised about the truth.
#[derive(Debug, Clone, Copy)]
struct StepConst {
    mover: usize,
    stationary: usize,
    r: f64,
    /// cos φ, sin φ with φ = θ_s + α_s (true).
    c: f64,
    s: f64,
    /// r cos φ, r sin φ.
    rc: f64,
    rs: f64,
    /// σ_d · r.
    sdr: f64,
}

impl StepConst {
    fn for_path(path: &Path, noise: &MeasurementNoise) -> Vec<StepConst> {
        path.measurements()
            .iter()
            .zip(path.stationary_poses())
            .map(|(step, st)| {
                let m = &step.measurement;
                let (s, c) = (st.theta + m.alpha_s()).sin_cos();
                StepConst {
                    mover: step.mover.index(),
                    stationary: step.mover.other().index(),
                    r: m.r(),
                    c,
                    s,
                    rc: m.r() * c,
                    rs: m.r() * s,
                    sdr: noise.sigma_d() * m.r(),
                }
            })
            .collect()
    }
}

/// Running sums `Σe` and `Σe eᵀ` of an error vector `(x, y, θ)`.
#[derive(Debug, Clone, Copy, Default)]
struct Moments([f64; 9]);

impl Moments {
    #[inline(always)]
    fn add(&mut self, e: &[f64; 3]) {
        let a = &mut self.0;
        a[0] += e[0];
        a[1] += e[1];
        a[2] += e[2];
        a[3] += e[0] * e[0];
        a[4] += e[0] * e[1];
        a[5] += e[0] * e[2];
        a[6] += e[1] * e[1];
        a[7] += e[1] * e[2];
        a[8] += e[2] * e[2];
    }

    fn merge(&mut self, o: &Moments) {
        for (a, b) in self.0.iter_mut().zip(o.0) {
            *a += b;
        }
    }

    fn finish(&self, n: f64) -> ErrorStats {
        let a = &self.0;
        let mean = Vec3::new(a[0] / n, a[1] / n, a[2] / n);
        let c = |sxy: f64, mx: f64, my: f64| (sxy - n * mx * my) / (n - 1.0);
        let (xx, xy, xt) = (
            c(a[3], mean.x, mean.x),
            c(a[4], mean.x, mean.y),
            c(a[5], mean.x, mean.z),
        );
        let (yy, yt, tt) = (
            c(a[6], mean.y, mean.y),
            c(a[7], mean.y, mean.z),
            c(a[8], mean.z, mean.z),
        );
        ErrorStats {
            mean_error: mean,
            covariance: Mat3::new(xx, xy, xt, xy, yy, yt, xt, yt, tt),
        }
    }
}

/// What one chunk (or the running total) accumulates.
struct ChunkOut {
    exact: Vec<Moments>,
    first: Vec<Moments>,
    /// Σ|Δx|, Σ|Δy|, Σ(Δx² + Δy²).
    diff: Vec<[f64; 3]>,
    cloud_exact: Vec<Vec<(f64, f64)>>,
    cloud_first: Vec<Vec<(f64, f64)>>,
}

impl ChunkOut {
    fn new(n_steps: usize) -> Self {
        Self {
            exact: vec![Moments::default(); n_steps],
            first: vec![Moments::default(); n_steps],
            diff: vec![[0.0; 3]; n_steps],
            cloud_exact: vec![Vec::new(); n_steps],
            cloud_first: vec![Vec::new(); n_steps],
        }
    }

    fn merge(&mut self, o: ChunkOut) {
        for k in 0..self.exact.len() {
            self.exact[k].merge(&o.exact[k]);
            self.first[k].merge(&o.first[k]);
            for j in 0..3 {
                self.diff[k][j] += o.diff[k][j];
            }
        }
        for (a, b) in self.cloud_exact.iter_mut().zip(o.cloud_exact) {
            a.extend(b);
        }
        for (a, b) in self.cloud_first.iter_mut().zip(o.cloud_first) {
            a.extend(b);
        }
    }
}

/// Histogram counters shared by all chunks. Integer additions commute, so the counts do not
/// depend on the thread schedule.
struct SharedHistograms {
    bins: usize,
    /// Per step: x0, y0, cell width (same for both axes).
    windows: Vec<(f64, f64, f64)>,
    /// `[step][method][bins²]`, method 0 = exact, 1 = first-order.
    counts: Vec<AtomicU32>,
    outside: Vec<AtomicU32>,
}

impl SharedHistograms {
    fn new(spec: HistogramSpec, path: &Path, analytic: &[Mat3]) -> Self {
        let windows = path
            .steps()
            .iter()
            .zip(analytic)
            .map(|(s, cov)| {
                let e = crate::stats::Ellipse::from_covariance(cov);
                let half = (spec.half_width_sigmas * e.sigma_1).max(1e-9);
                (
                    s.pose.x - half,
                    s.pose.y - half,
                    2.0 * half / spec.bins as f64,
                )
            })
            .collect::<Vec<_>>();
        let n = windows.len() * 2;
        Self {
            bins: spec.bins,
            counts: (0..n * spec.bins * spec.bins)
                .map(|_| AtomicU32::new(0))
                .collect(),
            outside: (0..n).map(|_| AtomicU32::new(0)).collect(),
            windows,
        }
    }

    #[inline]
    fn add(&self, step: usize, method: usize, x: f64, y: f64) {
        let (x0, y0, w) = self.windows[step];
        let ix = ((x - x0) / w).floor();
        let iy = ((y - y0) / w).floor();
        let b = self.bins as f64;
        let slot = step * 2 + method;
        if ix >= 0.0 && ix < b && iy >= 0.0 && iy < b {
            let idx = slot * self.bins * self.bins + iy as usize * self.bins + ix as usize;
            self.counts[idx].fetch_add(1, Ordering::Relaxed);
        } else {
            self.outside[slot].fetch_add(1, Ordering::Relaxed);
        }
    }

    fn into_histograms(self) -> Vec<Histogram2d> {
        let bb = self.bins * self.bins;
        let counts: Vec<u32> = self.counts.into_iter().map(AtomicU32::into_inner).collect();
        let outside: Vec<u32> = self
            .outside
            .into_iter()
            .map(AtomicU32::into_inner)
            .collect();
        (0..self.windows.len() * 2)
            .map(|slot| {
                let (x0, y0, w) = self.windows[slot / 2];
                let span = w * self.bins as f64;
                Histogram2d {
                    x_range: (x0, x0 + span),
                    y_range: (y0, y0 + span),
                    bins: self.bins,
                    counts: counts[slot * bb..(slot + 1) * bb].to_vec(),
                    outside: u64::from(outside[slot]),
                }
            })
            .collect()
    }
}

struct Kernel<'a> {
    consts: &'a [StepConst],
    sigma_alpha: f64,
    cloud: usize,
    hist: Option<&'a SharedHistograms>,
    /// True position of each step's mover.
    truth: &'a [(f64, f64)],
}

impl Kernel<'_> {
    /// Processes samples `start..start + len` with `rng`. `EX`/`FO` select the methods at compile
    /// time so that the hot loop carries no branches for methods not run.
    fn chunk<const EX: bool, const FO: bool>(
        &self,
        rng: &mut Xoshiro256PlusPlus,
        start: usize,
        len: usize,
    ) -> ChunkOut {
        let n_steps = self.consts.len();
        let mut out = ChunkOut::new(n_steps);
        let sa = self.sigma_alpha;
        let keep = self.cloud.saturating_sub(start).min(len);
        for i in 0..len {
            let mut fo = [[0.0f64; 3]; 2];
            let mut ex = [[0.0f64; 3]; 2];
            for (k, c) in self.consts.iter().enumerate() {
                let z1: f64 = StandardNormal.sample(rng);
                let z2: f64 = StandardNormal.sample(rng);
                let z3: f64 = StandardNormal.sample(rng);
                let dr = c.sdr * z1;
                let das = sa * z2;
                let dat = sa * z3;
                let mut new_fo = [0.0; 3];
                let mut new_ex = [0.0; 3];
                if FO {
                    // Eq. 36: E_n = E_s + [−r sin φ ε + Δr cos φ; r cos φ ε + Δr sin φ; Δα_s − Δα_t].
                    let e = fo[c.stationary];
                    let d = e[2] + das;
                    new_fo = [
                        e[0] - c.rs * d + c.c * dr,
                        e[1] + c.rc * d + c.s * dr,
                        d - dat,
                    ];
                    fo[c.mover] = new_fo;
                    out.first[k].add(&new_fo);
                }
                if EX {
                    // Exact: p_m = p_s + (r + Δr)(cos, sin)(φ + δθ_s + Δα_s); θ_m = θ_s + ψ + …
                    let e = ex[c.stationary];
                    let d = e[2] + das;
                    let (sd, cd) = d.sin_cos();
                    let cp = c.c * cd - c.s * sd;
                    let sp = c.s * cd + c.c * sd;
                    let rr = c.r + dr;
                    new_ex = [e[0] + rr * cp - c.rc, e[1] + rr * sp - c.rs, d - dat];
                    ex[c.mover] = new_ex;
                    out.exact[k].add(&new_ex);
                }
                if EX && FO {
                    let dx = new_ex[0] - new_fo[0];
                    let dy = new_ex[1] - new_fo[1];
                    let acc = &mut out.diff[k];
                    acc[0] += dx.abs();
                    acc[1] += dy.abs();
                    acc[2] += dx * dx + dy * dy;
                }
                if self.hist.is_some() || i < keep {
                    self.record::<EX, FO>(&mut out, k, i < keep, &new_ex, &new_fo);
                }
            }
        }
        out
    }

    #[cold]
    fn record<const EX: bool, const FO: bool>(
        &self,
        out: &mut ChunkOut,
        k: usize,
        keep: bool,
        ex: &[f64; 3],
        fo: &[f64; 3],
    ) {
        let truth = self.truth[k];
        if EX {
            let p = (truth.0 + ex[0], truth.1 + ex[1]);
            if let Some(h) = self.hist {
                h.add(k, 0, p.0, p.1);
            }
            if keep {
                out.cloud_exact[k].push(p);
            }
        }
        if FO {
            let p = (truth.0 + fo[0], truth.1 + fo[1]);
            if let Some(h) = self.hist {
                h.add(k, 1, p.0, p.1);
            }
            if keep {
                out.cloud_first[k].push(p);
            }
        }
    }
}
