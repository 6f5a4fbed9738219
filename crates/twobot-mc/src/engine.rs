//! The Monte Carlo engine (sec. 5, Fig. 5.1): N samples of the sensor errors through every step,
//! by the exact method (chained perturbed transforms, sec. 4.1) and/or the first-order method
//! (eq. 36-37), on the same draws.
//!
//! Determinism: samples are processed in fixed chunks of [`CHUNK`] samples; chunk `c` draws from
//! its own xoshiro256++ stream (the seed's stream advanced by `c` jumps of 2¹²⁸), and chunk results
//! are summed in chunk order. The result for a seed is therefore bit-identical whatever the number
//! of threads. Memory is O(steps · batch), independent of N, unless a histogram (O(steps · bins²))
//! or a sample cloud (O(steps · cloud)) is requested.

// The kernels index several structure-of-arrays buffers with one sample index; iterator
// chains over five arrays at once would obscure them without helping the vectoriser.
#![allow(clippy::needless_range_loop)]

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
        let valid = (1..=2048).contains(&h.bins)
            && h.half_width_sigmas.is_finite()
            && h.half_width_sigmas > 0.0;
        if !valid {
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

impl StepConst {
    /// First-order update (eq. 36-37) of the mover's error from the stationary robot's error
    /// `e_s = (x, y, θ)` and the measurement errors `(Δr, Δα_s, Δα_t)`:
    /// `E_n = E_s + [−r sin φ ε + Δr cos φ; r cos φ ε + Δr sin φ; Δα_s − Δα_t]`, `ε = θ_s + Δα_s`.
    #[inline(always)]
    fn first_order(&self, es: [f64; 3], d: [f64; 3]) -> [f64; 3] {
        let eps = es[2] + d[1];
        [
            es[0] - self.rs * eps + self.c * d[0],
            es[1] + self.rc * eps + self.s * d[0],
            eps - d[2],
        ]
    }

    /// Exact update (sec. 4.1) as an error about the truth: the perturbed transform puts the mover
    /// at `p_s + (r + Δr)(cos, sin)(φ + δ)` with `δ = θ_s error + Δα_s`; `sc = (sin δ, cos δ)`.
    /// The heading is linear in the bearings, so its error is the same as to first order.
    #[inline(always)]
    fn exact(&self, es: [f64; 3], d: [f64; 3], sc: (f64, f64)) -> [f64; 3] {
        let cp = self.c * sc.1 - self.s * sc.0;
        let sp = self.s * sc.1 + self.c * sc.0;
        let rr = self.r + d[0];
        [
            es[0] + rr * cp - self.rc,
            es[1] + rr * sp - self.rs,
            es[2] + d[1] - d[2],
        ]
    }
}

/// Running sums `Σe` and `Σe eᵀ` of an error vector `(x, y, θ)`.
#[derive(Debug, Clone, Copy, Default)]
struct Moments([f64; 9]);

impl Moments {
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

/// Samples processed together, step by step, inside a chunk (state arrays stay in L1).
const BLOCK: usize = 256;
/// Independent partial sums per statistic, so that the reductions vectorise.
const LANES: usize = 2;

/// Structure-of-arrays state of a block: per robot, `x`, `y`, `θ` errors of each sample.
type State = [[[f64; BLOCK]; 3]; 2];

/// Scratch memory of one block.
struct Scratch {
    fo: State,
    ex: State,
    /// Draws per sample: `Δr`, `Δα_s`, `Δα_t` (already scaled).
    dr: [f64; BLOCK],
    das: [f64; BLOCK],
    dat: [f64; BLOCK],
    sin: [f64; BLOCK],
    cos: [f64; BLOCK],
}

impl Scratch {
    fn new() -> Box<Self> {
        Box::new(Self {
            fo: [[[0.0; BLOCK]; 3]; 2],
            ex: [[[0.0; BLOCK]; 3]; 2],
            dr: [0.0; BLOCK],
            das: [0.0; BLOCK],
            dat: [0.0; BLOCK],
            sin: [0.0; BLOCK],
            cos: [0.0; BLOCK],
        })
    }
}

/// Lane-wise partial sums of the nine moments; folded in a fixed order.
#[derive(Clone, Copy)]
struct LaneMoments([[f64; LANES]; 9]);

impl LaneMoments {
    fn new() -> Self {
        Self([[0.0; LANES]; 9])
    }

    #[inline(always)]
    fn add(&mut self, l: usize, x: f64, y: f64, t: f64) {
        let a = &mut self.0;
        a[0][l] += x;
        a[1][l] += y;
        a[2][l] += t;
        a[3][l] += x * x;
        a[4][l] += x * y;
        a[5][l] += x * t;
        a[6][l] += y * y;
        a[7][l] += y * t;
        a[8][l] += t * t;
    }

    fn fold_into(&self, m: &mut Moments) {
        for (dst, lanes) in m.0.iter_mut().zip(&self.0) {
            *dst += lanes.iter().sum::<f64>();
        }
    }
}

/// `(sin d, cos d)` by Taylor polynomials through d¹⁷ / d¹⁶: the truncation error is below
/// 1e-17 for |d| ≤ π/4, under the rounding of the result. Callers fall back to `f64::sin_cos`
/// outside that range.
#[inline(always)]
fn sin_cos_small(d: f64) -> (f64, f64) {
    let z = d * d;
    let s = d
        * (1.0
            + z * (-1.0 / 6.0
                + z * (1.0 / 120.0
                    + z * (-1.0 / 5040.0
                        + z * (1.0 / 362_880.0
                            + z * (-1.0 / 39_916_800.0
                                + z * (1.0 / 6_227_020_800.0
                                    + z * (-1.0 / 1_307_674_368_000.0
                                        + z * (1.0 / 355_687_428_096_000.0)))))))));
    let c = 1.0
        + z * (-0.5
            + z * (1.0 / 24.0
                + z * (-1.0 / 720.0
                    + z * (1.0 / 40_320.0
                        + z * (-1.0 / 3_628_800.0
                            + z * (1.0 / 479_001_600.0
                                + z * (-1.0 / 87_178_291_200.0
                                    + z * (1.0 / 20_922_789_888_000.0))))))));
    (s, c)
}

/// Adds one error vector to the nine running sums `Σe`, `Σe eᵀ` (sequentially).
#[inline(always)]
fn add_moments(m: &mut [f64; 9], x: f64, y: f64, t: f64) {
    m[0] += x;
    m[1] += y;
    m[2] += t;
    m[3] += x * x;
    m[4] += x * y;
    m[5] += x * t;
    m[6] += y * y;
    m[7] += y * t;
    m[8] += t * t;
}

/// Mutable views of the stationary robot's (read) and the mover's (write) state.
fn split_state(
    state: &mut State,
    stationary: usize,
) -> (&[[f64; BLOCK]; 3], &mut [[f64; BLOCK]; 3]) {
    let (a, b) = state.split_at_mut(1);
    if stationary == 0 {
        (&a[0], &mut b[0])
    } else {
        (&b[0], &mut a[0])
    }
}

impl Kernel<'_> {
    /// Processes samples `start..start + len` with `rng`, in blocks of [`BLOCK`] samples taken
    /// step by step. `EX`/`FO` select the methods at compile time.
    fn chunk<const EX: bool, const FO: bool>(
        &self,
        rng: &mut Xoshiro256PlusPlus,
        start: usize,
        len: usize,
    ) -> ChunkOut {
        let mut out = ChunkOut::new(self.consts.len());
        let mut sc = Scratch::new();
        let mut done = 0;
        while done < len {
            let n = BLOCK.min(len - done);
            self.block::<EX, FO>(rng, &mut sc, &mut out, start + done, n);
            done += n;
        }
        out
    }

    fn block<const EX: bool, const FO: bool>(
        &self,
        rng: &mut Xoshiro256PlusPlus,
        sc: &mut Scratch,
        out: &mut ChunkOut,
        first: usize,
        n: usize,
    ) {
        // Both initial poses are exact: zero error.
        sc.fo = [[[0.0; BLOCK]; 3]; 2];
        sc.ex = [[[0.0; BLOCK]; 3]; 2];
        let sa = self.sigma_alpha;
        // The vector loops run over whole lane groups. The padded tail of a short block gets
        // zero draws; starting from zero error, zero draws give exactly zero error in both
        // methods (r·cos φ is computed identically on both sides of the subtraction), so the
        // tail adds exact zeros to every sum.
        let full = n.div_ceil(LANES) * LANES;
        for (k, c) in self.consts.iter().enumerate() {
            if FO && !EX {
                // First-order only: fused with the draws (no draw buffers); nine scalar running
                // sums stay in registers.
                let (es, em) = split_state(&mut sc.fo, c.stationary);
                let mut m = [0.0f64; 9];
                let mut local = rng.clone();
                for i in 0..n {
                    let z1: f64 = StandardNormal.sample(&mut local);
                    let z2: f64 = StandardNormal.sample(&mut local);
                    let z3: f64 = StandardNormal.sample(&mut local);
                    let [x, y, t] = c.first_order(
                        [es[0][i], es[1][i], es[2][i]],
                        [c.sdr * z1, sa * z2, sa * z3],
                    );
                    em[0][i] = x;
                    em[1][i] = y;
                    em[2][i] = t;
                    add_moments(&mut m, x, y, t);
                }
                *rng = local;
                for (dst, v) in out.first[k].0.iter_mut().zip(m) {
                    *dst += v;
                }
                let keep = self.cloud.saturating_sub(first).min(n);
                if self.hist.is_some() || keep > 0 {
                    self.record::<EX, FO>(out, sc, k, n, keep);
                }
                continue;
            }
            // A local copy keeps the generator's state in registers while the draws are stored.
            let mut local = rng.clone();
            for i in 0..n {
                let z1: f64 = StandardNormal.sample(&mut local);
                let z2: f64 = StandardNormal.sample(&mut local);
                let z3: f64 = StandardNormal.sample(&mut local);
                sc.dr[i] = c.sdr * z1;
                sc.das[i] = sa * z2;
                sc.dat[i] = sa * z3;
            }
            *rng = local;
            for i in n..full {
                sc.dr[i] = 0.0;
                sc.das[i] = 0.0;
                sc.dat[i] = 0.0;
            }
            if FO {
                // Sequential sums, in the same order as the fused first-order-only loop above,
                // so that a first-order result does not depend on which methods ran.
                let mut m = [0.0f64; 9];
                let (es, em) = split_state(&mut sc.fo, c.stationary);
                for i in 0..full {
                    let [x, y, t] = c.first_order(
                        [es[0][i], es[1][i], es[2][i]],
                        [sc.dr[i], sc.das[i], sc.dat[i]],
                    );
                    em[0][i] = x;
                    em[1][i] = y;
                    em[2][i] = t;
                    add_moments(&mut m, x, y, t);
                }
                for (dst, v) in out.first[k].0.iter_mut().zip(m) {
                    *dst += v;
                }
            }
            if EX {
                let mut acc = LaneMoments::new();
                let (es, em) = split_state(&mut sc.ex, c.stationary);
                let mut wide = false;
                for i in 0..full {
                    let d = es[2][i] + sc.das[i];
                    let (s, co) = sin_cos_small(d);
                    sc.sin[i] = s;
                    sc.cos[i] = co;
                    wide |= d.abs() > std::f64::consts::FRAC_PI_4;
                }
                if wide {
                    for i in 0..full {
                        let d = es[2][i] + sc.das[i];
                        if d.abs() > std::f64::consts::FRAC_PI_4 {
                            (sc.sin[i], sc.cos[i]) = d.sin_cos();
                        }
                    }
                }
                for j in (0..full).step_by(LANES) {
                    for l in 0..LANES {
                        let i = j + l;
                        let [x, y, t] = c.exact(
                            [es[0][i], es[1][i], es[2][i]],
                            [sc.dr[i], sc.das[i], sc.dat[i]],
                            (sc.sin[i], sc.cos[i]),
                        );
                        em[0][i] = x;
                        em[1][i] = y;
                        em[2][i] = t;
                        acc.add(l, x, y, t);
                    }
                }
                acc.fold_into(&mut out.exact[k]);
            }
            let m = c.mover;
            if EX && FO {
                let mut a = [[0.0; LANES]; 3];
                for j in (0..full).step_by(LANES) {
                    for l in 0..LANES {
                        let i = j + l;
                        let dx = sc.ex[m][0][i] - sc.fo[m][0][i];
                        let dy = sc.ex[m][1][i] - sc.fo[m][1][i];
                        a[0][l] += dx.abs();
                        a[1][l] += dy.abs();
                        a[2][l] += dx * dx + dy * dy;
                    }
                }
                for (q, lanes) in a.iter().enumerate() {
                    out.diff[k][q] += lanes.iter().sum::<f64>();
                }
            }
            let keep = self.cloud.saturating_sub(first).min(n);
            if self.hist.is_some() || keep > 0 {
                self.record::<EX, FO>(out, sc, k, n, keep);
            }
        }
    }

    #[cold]
    fn record<const EX: bool, const FO: bool>(
        &self,
        out: &mut ChunkOut,
        sc: &Scratch,
        k: usize,
        n: usize,
        keep: usize,
    ) {
        let m = self.consts[k].mover;
        let truth = self.truth[k];
        for (method, on, state, cloud) in [
            (0, EX, &sc.ex, &mut out.cloud_exact[k]),
            (1, FO, &sc.fo, &mut out.cloud_first[k]),
        ] {
            if !on {
                continue;
            }
            for i in 0..n {
                let p = (truth.0 + state[m][0][i], truth.1 + state[m][1][i]);
                if let Some(h) = self.hist {
                    h.add(k, method, p.0, p.1);
                }
                if i < keep {
                    cloud.push(p);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twobot_geom::{Robot, StepMeasurement, locate, locate_with_jacobians};

    #[test]
    fn small_angle_sin_cos_matches_libm() {
        let mut worst: f64 = 0.0;
        for i in -1000..=1000 {
            let d = f64::from(i) / 1000.0 * std::f64::consts::FRAC_PI_4;
            let (s, c) = sin_cos_small(d);
            worst = worst.max((s - d.sin()).abs()).max((c - d.cos()).abs());
        }
        assert!(worst < 4e-16, "{worst}");
    }

    /// The kernel's per-sample updates against twobot-geom: the exact update must equal
    /// `locate` on the perturbed pose and measurement; the first-order update must equal the
    /// Jacobian product `J_s e_s + J_m Δ` of eq. 35.
    #[test]
    fn per_sample_updates_match_geometry() {
        let st_true = Se2::new(3.0, -2.0, 0.7);
        let m_true = StepMeasurement::new(9.0, 0.4, -2.2).unwrap();
        let mover_true = locate(&st_true, &m_true);
        let (s, c) = (st_true.theta + m_true.alpha_s()).sin_cos();
        let k = StepConst {
            mover: Robot::Two.index(),
            stationary: Robot::One.index(),
            r: m_true.r(),
            c,
            s,
            rc: m_true.r() * c,
            rs: m_true.r() * s,
            sdr: 0.0,
        };
        let es = [0.05, -0.03, 0.02];
        let d = [0.2, -0.01, 0.015];
        let st_est = Se2::new(st_true.x + es[0], st_true.y + es[1], st_true.theta + es[2]);
        let m_est = StepMeasurement::new(
            m_true.r() + d[0],
            m_true.alpha_s() + d[1],
            m_true.alpha_t() + d[2],
        )
        .unwrap();
        let want = locate(&st_est, &m_est).error_from(&mover_true);
        let got = k.exact(es, d, (es[2] + d[1]).sin_cos());
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() < 1e-12,
                "exact {i}: {} vs {}",
                got[i],
                want[i]
            );
        }
        let (_, js, jm) = locate_with_jacobians(&st_true, &m_true);
        let lin = js * Vec3::from(es) + jm * Vec3::from(d);
        let fo = k.first_order(es, d);
        for i in 0..3 {
            assert!((fo[i] - lin[i]).abs() < 1e-12, "first-order {i}");
        }
    }
}
