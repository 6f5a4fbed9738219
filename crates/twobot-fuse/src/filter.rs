//! The fixed-lag filter: what the robots know online. Measurements arrive step by step; after
//! each step the poses of the last `lag_steps` steps (and every robot's current pose) are
//! re-estimated from everything so far, and older poses are marginalized into a Gaussian prior
//! on the poses they were linked to (the Schur complement of their linearized factors). The
//! window's size, and so the cost of a step, does not grow with the length of the run.
//!
//! For a linear problem the filter's estimate of a pose at its own step equals the smoother's
//! on the measurements up to that step; for the nonlinear one it differs by the linearization
//! of the marginalized factors at their estimate when they left the window.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{DMatrix, DVector, Matrix3};
use twobot_geom::{Se2, wrap_angle};

use crate::factor::{Linearized, whitening};
use crate::init::{Known, apply_rules};
use crate::steps::StepSink;
use crate::{Factor, FuseError, Kernel, Observation, ObservationNoise, PoseKey, chi2_quantile};

/// Options of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// Steps a pose stays in the window after it stopped being a robot's current pose.
    pub lag_steps: usize,
    /// Gauss–Newton iterations per step at most.
    pub max_iterations: usize,
    /// Converged when the step norm is at most this times `1 + ‖x‖` (window coordinates), or
    /// when the step's Mahalanobis length `√(δᵀHδ)` is below 1e-2 (of a standard deviation).
    pub tolerance: f64,
    /// Robust kernel on the sensor readings (odometry and priors stay Gaussian).
    pub kernel: Kernel,
    /// χ² gate probability for each step's new measurements.
    pub gate: Option<f64>,
}

impl Default for FilterOptions {
    fn default() -> Self {
        Self {
            lag_steps: 5,
            max_iterations: 50,
            tolerance: 1e-10,
            kernel: Kernel::None,
            gate: None,
        }
    }
}

/// One robot's estimate at the end of a step, from the measurements up to that step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterEstimate {
    /// The step.
    pub step: usize,
    /// The pose (robot and the step it was taken at).
    pub key: PoseKey,
    /// The estimate.
    pub pose: Se2,
    /// Its marginal covariance (world axes; zero for a pose known exactly).
    pub covariance: Matrix3<f64>,
}

#[derive(Debug, Clone)]
struct Slot {
    key: PoseKey,
    fixed: bool,
    value: Se2,
    known: Known,
    /// The pose's marginal covariance as last estimated (or predicted through odometry), for
    /// gating new measurements; `None` while unknown.
    cov: Option<Matrix3<f64>>,
}

#[derive(Debug, Clone)]
struct Item {
    factor: Factor,
    tag: u64,
    w: Option<Matrix3<f64>>,
}

/// The marginalized past: `½ δᵀ H δ + gᵀ δ` over `slots`, `δ = x − lin`.
#[derive(Debug, Clone)]
struct Prior {
    slots: Vec<usize>,
    lin: Vec<Se2>,
    h: DMatrix<f64>,
    g: DVector<f64>,
}

/// Statistics of a filter run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FilterStats {
    /// Gauss–Newton iterations, all steps.
    pub iterations: usize,
    /// Tags of the measurements the gate set aside.
    pub gated: Vec<u64>,
    /// Largest number of estimated poses in the window.
    pub max_window: usize,
    /// Steps whose Gauss–Newton iterations ran out before converging; each kept its best
    /// estimate (lowest cost) so far, as a robot online must.
    pub unconverged_steps: usize,
}

/// A fixed-lag filter fed step by step (the same calls as [`crate::StepGraph`]).
#[derive(Debug, Clone)]
pub struct Filter {
    o: FilterOptions,
    slots: Vec<Slot>,
    index: HashMap<PoseKey, usize>,
    current: BTreeMap<u32, PoseKey>,
    items: Vec<Item>,
    pending: Vec<Item>,
    prior: Option<Prior>,
    step: usize,
    stats: FilterStats,
}

fn remap(f: &Factor, m: &dyn Fn(usize) -> usize) -> Factor {
    let mut f = f.clone();
    match &mut f {
        Factor::Robot {
            observer, target, ..
        } => {
            *observer = m(*observer);
            *target = m(*target);
        }
        Factor::Landmark { observer, .. } => *observer = m(*observer),
        Factor::Odometry { from, to, .. } => {
            *from = m(*from);
            *to = m(*to);
        }
        Factor::Prior { pose, .. } => *pose = m(*pose),
    }
    f
}

impl Filter {
    /// An empty filter.
    pub fn new(o: FilterOptions) -> Result<Self, FuseError> {
        o.kernel.validate()?;
        if let Some(p) = o.gate
            && !(p > 0.0 && p < 1.0)
        {
            return Err(FuseError::Invalid {
                what: "gate",
                why: format!("a probability in (0, 1), got {p}"),
            });
        }
        Ok(Self {
            o,
            slots: Vec::new(),
            index: HashMap::new(),
            current: BTreeMap::new(),
            items: Vec::new(),
            pending: Vec::new(),
            prior: None,
            step: 0,
            stats: FilterStats::default(),
        })
    }

    /// Statistics so far.
    pub fn stats(&self) -> &FilterStats {
        &self.stats
    }

    fn push_slot(&mut self, key: PoseKey, fixed: Option<Se2>) -> Result<(), FuseError> {
        if self.index.contains_key(&key) {
            return Err(FuseError::DuplicatePose(key));
        }
        self.index.insert(key, self.slots.len());
        self.slots.push(Slot {
            key,
            fixed: fixed.is_some(),
            value: fixed.unwrap_or_else(Se2::identity),
            known: if fixed.is_some() {
                Known::Pose
            } else {
                Known::Nothing
            },
            cov: fixed.map(|_| Matrix3::zeros()),
        });
        self.current.insert(key.robot, key);
        Ok(())
    }

    fn slot_of(&self, robot: u32) -> Result<usize, FuseError> {
        self.current
            .get(&robot)
            .and_then(|k| self.index.get(k))
            .copied()
            .ok_or(FuseError::UnknownPose(PoseKey::new(robot, 0)))
    }

    fn push_item(&mut self, factor: Factor, tag: u64, w: Option<Matrix3<f64>>) {
        self.pending.push(Item { factor, tag, w });
    }

    fn is_var(&self, s: usize) -> bool {
        !self.slots[s].fixed && self.slots[s].known == Known::Pose
    }

    fn ready(&self, f: &Factor) -> bool {
        f.poses()
            .iter()
            .flatten()
            .all(|&p| self.slots[p].known == Known::Pose)
    }

    /// Ends the step: estimates every robot's current pose from the measurements so far, then
    /// marginalizes the poses that left the window. Robots whose pose is not determined yet
    /// are left out.
    pub fn end_step(&mut self) -> Result<Vec<FilterEstimate>, FuseError> {
        // Starting values for the new poses, then the measurements that can enter.
        let mut value: Vec<Se2> = self.slots.iter().map(|s| s.value).collect();
        let mut known: Vec<Known> = self.slots.iter().map(|s| s.known).collect();
        while apply_rules(
            self.items.iter().chain(&self.pending).map(|i| &i.factor),
            &mut value,
            &mut known,
        ) {}
        for (s, (v, k)) in self.slots.iter_mut().zip(value.into_iter().zip(known)) {
            if s.known != Known::Pose {
                s.value = v;
                s.known = k;
            }
        }
        let pending = std::mem::take(&mut self.pending);
        let (ready, waiting): (Vec<Item>, Vec<Item>) =
            pending.into_iter().partition(|i| self.ready(&i.factor));
        self.pending = waiting;
        self.predict_covariances(&ready);
        let ready = self.gate_innovations(ready);
        let first_new = self.items.len();
        self.items.extend(ready);
        let vars: Vec<usize> = (0..self.slots.len()).filter(|&s| self.is_var(s)).collect();
        self.stats.max_window = self.stats.max_window.max(vars.len());
        let h = loop {
            let h = self.optimize(&vars)?;
            let Some(p) = self.o.gate else { break h };
            let x: Vec<Se2> = self.slots.iter().map(|s| s.value).collect();
            let before = self.items.len();
            let mut kept = Vec::with_capacity(before);
            for (k, it) in std::mem::take(&mut self.items).into_iter().enumerate() {
                let lin = it.factor.linearize_with(&x, it.w.as_ref());
                if k >= first_new
                    && it.factor.is_measurement()
                    && lin.e.rows(0, lin.dim).norm_squared() > chi2_quantile(lin.dim, p)
                {
                    self.stats.gated.push(it.tag);
                } else {
                    kept.push(it);
                }
            }
            self.items = kept;
            if self.items.len() == before {
                break h;
            }
        };
        // The current poses' marginal covariances: their columns of H⁻¹ only.
        let pos: HashMap<usize, usize> = vars.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        let chol = h.cholesky();
        let mut out = Vec::new();
        let current: Vec<PoseKey> = self.current.values().copied().collect();
        for key in current {
            let s = self.index[&key];
            if self.slots[s].known != Known::Pose {
                continue;
            }
            let covariance = match (self.slots[s].fixed, &chol, pos.get(&s)) {
                (true, _, _) => Matrix3::zeros(),
                (false, Some(c), Some(&i)) => {
                    let mut e = DMatrix::zeros(3 * vars.len(), 3);
                    for k in 0..3 {
                        e[(3 * i + k, k)] = 1.0;
                    }
                    let cols = c.solve(&e);
                    let b: Matrix3<f64> = cols.fixed_view::<3, 3>(3 * i, 0).into_owned();
                    (b + b.transpose()) * 0.5
                }
                _ => continue,
            };
            self.slots[s].cov = Some(covariance);
            out.push(FilterEstimate {
                step: self.step,
                key,
                pose: self.slots[s].value,
                covariance,
            });
        }
        self.marginalize()?;
        Ok(out)
    }

    /// Predicts the covariance of each pose new in this step from its predecessor's through
    /// its odometry (`P_to = J P_from Jᵀ + R Σ Rᵀ`, world axes).
    fn predict_covariances(&mut self, ready: &[Item]) {
        for it in ready {
            let Factor::Odometry {
                from,
                to,
                covariance,
                ..
            } = &it.factor
            else {
                continue;
            };
            if self.slots[*to].cov.is_some() {
                continue;
            }
            let Some(pf) = self.slots[*from].cov else {
                continue;
            };
            let (a, b) = (self.slots[*from].value, self.slots[*to].value);
            let j = Matrix3::new(1.0, 0.0, a.y - b.y, 0.0, 1.0, b.x - a.x, 0.0, 0.0, 1.0);
            let (sn, cs) = b.theta.sin_cos();
            let r = Matrix3::new(cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0);
            self.slots[*to].cov = Some(j * pf * j.transpose() + r * covariance * r.transpose());
        }
    }

    /// With a gate, sets aside the new measurements whose innovation — the whitened residual at
    /// the predicted poses, against `I + J P Jᵀ` with each pose's predicted covariance `P`
    /// (cross-covariances between poses left out) — exceeds the gate's χ² quantile, before
    /// they can pull the estimate (a range-bearing outlier can otherwise drag two robots onto
    /// one point, where its bearing no longer constrains anything). Measurements on a pose
    /// without a prediction are kept.
    fn gate_innovations(&mut self, ready: Vec<Item>) -> Vec<Item> {
        let Some(p) = self.o.gate else { return ready };
        let x: Vec<Se2> = self.slots.iter().map(|s| s.value).collect();
        let mut kept = Vec::with_capacity(ready.len());
        for it in ready {
            if !it.factor.is_measurement() {
                kept.push(it);
                continue;
            }
            let lin = it.factor.linearize_with(&x, it.w.as_ref());
            let d = lin.dim;
            let mut s = DMatrix::<f64>::identity(d, d);
            let mut predicted = true;
            for (pose, j) in lin.jac.iter().flatten() {
                let Some(pc) = self.slots[*pose].cov else {
                    predicted = false;
                    break;
                };
                let jd = DMatrix::from_fn(d, 3, |r, c| j[(r, c)]);
                let pd = DMatrix::from_fn(3, 3, |r, c| pc[(r, c)]);
                s += &jd * pd * jd.transpose();
            }
            let e = DVector::from_fn(d, |r, _| lin.e[r]);
            let chi2 = s.cholesky().map(|c| e.dot(&c.solve(&e)));
            match chi2 {
                Some(v) if predicted && v > chi2_quantile(d, p) => self.stats.gated.push(it.tag),
                _ => kept.push(it),
            }
        }
        kept
    }

    /// Linearizes the window's factors and the prior at the current values: `(H, g, cost)`
    /// over `vars` (3 coordinates each).
    fn system(&self, vars: &[usize], x: &[Se2]) -> (DMatrix<f64>, DVector<f64>, f64) {
        let n = 3 * vars.len();
        let pos: HashMap<usize, usize> = vars.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        let mut h = DMatrix::zeros(n, n);
        let mut g = DVector::zeros(n);
        let mut cost = 0.0;
        for it in &self.items {
            let lin: Linearized = it.factor.linearize_with(x, it.w.as_ref());
            let s = lin.e.rows(0, lin.dim).norm_squared();
            let k = self.o.kernel.on(&it.factor);
            cost += 0.5 * k.cost(s);
            let w = k.weight(s);
            let js: Vec<(usize, Matrix3<f64>)> = lin
                .jac
                .iter()
                .flatten()
                .filter_map(|(p, j)| pos.get(p).map(|&i| (i, *j)))
                .collect();
            for &(a, ja) in &js {
                let ja = ja.rows(0, lin.dim);
                let ga = ja.transpose() * lin.e.rows(0, lin.dim) * w;
                for c in 0..3 {
                    g[3 * a + c] += ga[c];
                }
                for &(b, jb) in &js {
                    let blk = ja.transpose() * jb.rows(0, lin.dim) * w;
                    for r in 0..3 {
                        for c in 0..3 {
                            h[(3 * a + r, 3 * b + c)] += blk[(r, c)];
                        }
                    }
                }
            }
        }
        if let Some(p) = &self.prior {
            let m = p.slots.len();
            let mut d = DVector::zeros(3 * m);
            for (k, &s) in p.slots.iter().enumerate() {
                let (v, l) = (&x[s], &p.lin[k]);
                d[3 * k] = v.x - l.x;
                d[3 * k + 1] = v.y - l.y;
                d[3 * k + 2] = wrap_angle(v.theta - l.theta);
            }
            let grad = &p.g + &p.h * &d;
            cost += (p.g.dot(&d)) + 0.5 * d.dot(&(&p.h * &d));
            for (a, &sa) in p.slots.iter().enumerate() {
                let Some(&ia) = pos.get(&sa) else { continue };
                for c in 0..3 {
                    g[3 * ia + c] += grad[3 * a + c];
                }
                for (b, &sb) in p.slots.iter().enumerate() {
                    let Some(&ib) = pos.get(&sb) else { continue };
                    for r in 0..3 {
                        for c in 0..3 {
                            h[(3 * ia + r, 3 * ib + c)] += p.h[(3 * a + r, 3 * b + c)];
                        }
                    }
                }
            }
        }
        (h, g, cost)
    }

    /// Gauss–Newton on the window (halving a step that raises the cost); returns `H` at the
    /// optimum.
    fn optimize(&mut self, vars: &[usize]) -> Result<DMatrix<f64>, FuseError> {
        let mut x: Vec<Se2> = self.slots.iter().map(|s| s.value).collect();
        let mut step_norm = f64::INFINITY;
        for _ in 0..self.o.max_iterations {
            self.stats.iterations += 1;
            let (h, g, cost) = self.system(vars, &x);
            let Some(chol) = h.clone().cholesky() else {
                return Err(self.undetermined(vars, &h));
            };
            let delta = -chol.solve(&g);
            let scale: f64 = vars
                .iter()
                .map(|&s| x[s].x * x[s].x + x[s].y * x[s].y + x[s].theta * x[s].theta)
                .sum::<f64>()
                .sqrt();
            // A step under the tolerance is taken as it is: the cost cannot tell it from
            // rounding, so a line search on it would only shrink it.
            // Converged also when the step is statistically nothing: its Mahalanobis length
            // √(δᵀHδ) below 1e-2 of a standard deviation. (After long runs the window's global
            // position and heading are known only through the prior, to tens of metres, and
            // Gauss–Newton creeps along that flat direction at a linear rate: the step-norm
            // test alone would take hundreds of iterations to pass.)
            let mahalanobis2 = -g.dot(&delta);
            let tiny = delta.norm() <= self.o.tolerance * (1.0 + scale);
            // A statistically small step still has to lower the cost to be taken (along a
            // nearly flat direction it can be long), but it ends the iteration either way.
            let negligible = mahalanobis2 <= 1e-4;
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let mut trial = x.clone();
                for (i, &s) in vars.iter().enumerate() {
                    let q = &mut trial[s];
                    q.x += t * delta[3 * i];
                    q.y += t * delta[3 * i + 1];
                    q.theta = wrap_angle(q.theta + t * delta[3 * i + 2]);
                }
                let (_, _, c) = self.system(vars, &trial);
                if tiny || c <= cost * (1.0 + 1e-12) + 1e-300 {
                    x = trial;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            step_norm = t * delta.norm();
            if tiny || negligible || !accepted || step_norm <= self.o.tolerance * (1.0 + scale) {
                for (s, v) in self.slots.iter_mut().zip(&x) {
                    s.value = *v;
                }
                return Ok(self.system(vars, &x).0);
            }
        }
        // Out of iterations: keep the best point found (each accepted step lowered the cost).
        let _ = step_norm;
        self.stats.unconverged_steps += 1;
        for (s, v) in self.slots.iter_mut().zip(&x) {
            s.value = *v;
        }
        Ok(self.system(vars, &x).0)
    }

    /// The first window pose whose leading block makes `h` singular.
    fn undetermined(&self, vars: &[usize], h: &DMatrix<f64>) -> FuseError {
        for k in 1..=h.nrows() {
            if h.view((0, 0), (k, k)).into_owned().cholesky().is_none() {
                let s = vars[(k - 1) / 3];
                return FuseError::Undetermined {
                    pose: self.slots[s].key,
                    direction: ["x", "y", "θ"][(k - 1) % 3],
                };
            }
        }
        FuseError::Linear("singular window".into())
    }

    /// Marginalizes the poses that left the window into the prior.
    fn marginalize(&mut self) -> Result<(), FuseError> {
        let current: Vec<usize> = self.current.values().map(|k| self.index[k]).collect();
        let old: Vec<usize> = (0..self.slots.len())
            .filter(|&s| {
                !current.contains(&s)
                    && self.slots[s].known == Known::Pose
                    && self.slots[s].key.index + self.o.lag_steps < self.step
                    && !self
                        .pending
                        .iter()
                        .any(|i| i.factor.poses().contains(&Some(s)))
            })
            .collect();
        if old.is_empty() {
            return Ok(());
        }
        // The factors touching a leaving pose, and the prior, over the poses they involve.
        let (leaving, staying): (Vec<Item>, Vec<Item>) = std::mem::take(&mut self.items)
            .into_iter()
            .partition(|i| i.factor.poses().iter().flatten().any(|p| old.contains(p)));
        self.items = staying;
        let mut involved: Vec<usize> = leaving
            .iter()
            .flat_map(|i| i.factor.poses())
            .flatten()
            .chain(self.prior.iter().flat_map(|p| p.slots.iter().copied()))
            .filter(|&s| self.is_var(s))
            .collect();
        involved.sort_unstable();
        involved.dedup();
        let x: Vec<Se2> = self.slots.iter().map(|s| s.value).collect();
        let saved = std::mem::replace(&mut self.items, leaving);
        let (h, g, _) = self.system(&involved, &x);
        self.items = saved;
        let (keep, drop): (Vec<usize>, Vec<usize>) =
            (0..involved.len()).partition(|i| !old.contains(&involved[*i]));
        let idx = |set: &[usize]| -> Vec<usize> {
            set.iter()
                .flat_map(|&i| [3 * i, 3 * i + 1, 3 * i + 2])
                .collect()
        };
        let (ik, id) = (idx(&keep), idx(&drop));
        let sub = |rows: &[usize], cols: &[usize]| {
            DMatrix::from_fn(rows.len(), cols.len(), |r, c| h[(rows[r], cols[c])])
        };
        let (hkk, hkd, hdd) = (sub(&ik, &ik), sub(&ik, &id), sub(&id, &id));
        let gk = DVector::from_fn(ik.len(), |r, _| g[ik[r]]);
        let gd = DVector::from_fn(id.len(), |r, _| g[id[r]]);
        let chol = hdd.clone().cholesky().ok_or_else(|| {
            self.undetermined(&drop.iter().map(|&i| involved[i]).collect::<Vec<_>>(), &hdd)
        })?;
        let hkk = hkk - &hkd * chol.solve(&hkd.transpose());
        let gk = gk - &hkd * chol.solve(&gd);
        let kept_slots: Vec<usize> = keep.iter().map(|&i| involved[i]).collect();
        self.prior = (!kept_slots.is_empty()).then(|| Prior {
            lin: kept_slots.iter().map(|&s| x[s]).collect(),
            slots: kept_slots,
            h: (&hkk + hkk.transpose()) * 0.5,
            g: gk,
        });
        // Drop the leaving poses, and fixed poses nothing refers to any more.
        let referenced = |s: usize, me: &Self| {
            me.items
                .iter()
                .chain(&me.pending)
                .any(|i| i.factor.poses().contains(&Some(s)))
                || me.prior.as_ref().is_some_and(|p| p.slots.contains(&s))
                || current.contains(&s)
        };
        let remove: Vec<bool> = (0..self.slots.len())
            .map(|s| old.contains(&s) || (self.slots[s].fixed && !referenced(s, self)))
            .collect();
        let mut map = vec![usize::MAX; self.slots.len()];
        let mut slots = Vec::new();
        for (s, slot) in self.slots.drain(..).enumerate() {
            if !remove[s] {
                map[s] = slots.len();
                slots.push(slot);
            }
        }
        self.slots = slots;
        self.index = self
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| (s.key, i))
            .collect();
        let m = |i: usize| map[i];
        for it in self.items.iter_mut().chain(self.pending.iter_mut()) {
            it.factor = remap(&it.factor, &m);
        }
        if let Some(p) = &mut self.prior {
            for s in &mut p.slots {
                *s = map[*s];
            }
        }
        Ok(())
    }
}

impl StepSink for Filter {
    fn add_robot(&mut self, robot: u32, initial: Option<Se2>) -> Result<(), FuseError> {
        if let Some(p) = &initial {
            for (what, v) in [("pose x", p.x), ("pose y", p.y), ("pose heading", p.theta)] {
                if !v.is_finite() {
                    return Err(FuseError::NonFinite { what, value: v });
                }
            }
        }
        self.push_slot(PoseKey::new(robot, 0), initial)
    }

    fn begin_step(&mut self, step: usize, movers: &[u32]) -> Result<(), FuseError> {
        if step <= self.step {
            return Err(FuseError::Invalid {
                what: "step",
                why: format!("steps must increase: {step} after {}", self.step),
            });
        }
        self.step = step;
        for &m in movers {
            if !self.current.contains_key(&m) {
                return Err(FuseError::UnknownPose(PoseKey::new(m, 0)));
            }
            self.push_slot(PoseKey::new(m, step), None)?;
        }
        Ok(())
    }

    fn observe(
        &mut self,
        observer: u32,
        target: u32,
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        let (o, t) = (self.slot_of(observer)?, self.slot_of(target)?);
        if o == t {
            return Err(FuseError::SelfMeasurement(self.slots[o].key));
        }
        crate::graph::check_observation(&observation, &noise)?;
        self.push_item(
            Factor::Robot {
                observer: o,
                target: t,
                observation,
                noise,
            },
            tag,
            None,
        );
        Ok(())
    }

    fn observe_landmark(
        &mut self,
        observer: u32,
        point: [f64; 2],
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        let o = self.slot_of(observer)?;
        crate::graph::check_observation(&observation, &noise)?;
        if !(point[0].is_finite() && point[1].is_finite()) {
            return Err(FuseError::NonFinite {
                what: "landmark",
                value: f64::NAN,
            });
        }
        self.push_item(
            Factor::Landmark {
                observer: o,
                point,
                observation,
                noise,
            },
            tag,
            None,
        );
        Ok(())
    }

    fn odometry(
        &mut self,
        robot: u32,
        delta: Se2,
        covariance: Matrix3<f64>,
        tag: u64,
    ) -> Result<(), FuseError> {
        let to = self.slot_of(robot)?;
        let key = self.slots[to].key;
        if key.index != self.step || self.step == 0 {
            return Err(FuseError::Invalid {
                what: "odometry",
                why: format!("robot {robot} did not move in step {}", self.step),
            });
        }
        let from = self
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.key.robot == robot && s.key.index < key.index)
            .max_by_key(|(_, s)| s.key.index)
            .map(|(i, _)| i)
            .ok_or(FuseError::Invalid {
                what: "odometry",
                why: format!("robot {robot}'s previous pose has left the window"),
            })?;
        let w = whitening(&covariance, "odometry covariance")?;
        self.push_item(
            Factor::Odometry {
                from,
                to,
                delta,
                covariance,
            },
            tag,
            Some(w),
        );
        Ok(())
    }
}
