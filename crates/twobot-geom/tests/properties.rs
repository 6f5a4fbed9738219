//! Property tests of twobot-geom: every Jacobian against central finite differences (one tester,
//! as in manif), the group laws, poses → measurements → poses, and eq. 30-31 = the chained product.

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use twobot_geom::{
    MeasurementNoise, PoseEstimate, Robot, Se2, Step, StepMeasurement, closed_form_alternating,
    localize, localize_with_covariance, locate_with_jacobians, wrap_angle,
};

/// Which output components are angles (their differences are wrapped).
type AngleMask = &'static [bool];

/// Central finite-difference Jacobian of `f` at `x`, compared with `analytic` (max abs error).
fn fd_check(
    f: &dyn Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    analytic: &DMatrix<f64>,
    out_angles: AngleMask,
) -> f64 {
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for j in 0..x.len() {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..fp.len() {
            let mut d = fp[i] - fm[i];
            if out_angles[i] {
                d = wrap_angle(d);
            }
            let num = d / (2.0 * h);
            worst = worst.max((num - analytic[(i, j)]).abs());
        }
    }
    worst
}

fn pose(v: &DVector<f64>, k: usize) -> Se2 {
    Se2::new(v[k], v[k + 1], v[k + 2])
}

fn pose_vec(p: &Se2) -> Vec<f64> {
    vec![p.x, p.y, p.theta]
}

fn dm<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

fn hstack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(a.nrows(), a.ncols() + b.ncols());
    m.view_mut((0, 0), a.shape()).copy_from(a);
    m.view_mut((0, a.ncols()), b.shape()).copy_from(b);
    m
}

const POSE: AngleMask = &[false, false, true];
const MEAS: AngleMask = &[false, true, true];
const POINT: AngleMask = &[false, false];

fn arb_pose() -> impl Strategy<Value = Se2> {
    (-50.0..50.0f64, -50.0..50.0f64, -3.2..3.2f64).prop_map(|(x, y, t)| Se2::new(x, y, t))
}

fn arb_meas() -> impl Strategy<Value = StepMeasurement> {
    (0.5..30.0f64, -3.1..3.1f64, -3.1..3.1f64)
        .prop_map(|(r, a, b)| StepMeasurement::new(r, a, b).expect("valid by construction"))
}

const TOL: f64 = 2e-6;

/// The Jacobian checks, one per operation (max abs error against central differences); the
/// property tests run them at random states, [`jacobians_at_pinned_states`] at the pinned ones.
fn err_compose(a: &Se2, b: &Se2) -> f64 {
    let (_, ja, jb) = a.compose_with_jacobians(b);
    let x = DVector::from_vec([pose_vec(a), pose_vec(b)].concat());
    let f = |v: &DVector<f64>| DVector::from_vec(pose_vec(&pose(v, 0).compose(&pose(v, 3))));
    fd_check(&f, &x, &hstack(&dm(&ja), &dm(&jb)), POSE)
}

fn err_inverse(a: &Se2) -> f64 {
    let (_, j) = a.inverse_with_jacobian();
    let x = DVector::from_vec(pose_vec(a));
    let f = |v: &DVector<f64>| DVector::from_vec(pose_vec(&pose(v, 0).inverse()));
    fd_check(&f, &x, &dm(&j), POSE)
}

fn err_between(a: &Se2, b: &Se2) -> f64 {
    let (_, ja, jb) = a.between_with_jacobians(b);
    let x = DVector::from_vec([pose_vec(a), pose_vec(b)].concat());
    let f = |v: &DVector<f64>| DVector::from_vec(pose_vec(&pose(v, 0).between(&pose(v, 3))));
    fd_check(&f, &x, &hstack(&dm(&ja), &dm(&jb)), POSE)
}

fn err_log(a: &Se2) -> f64 {
    let (_, j) = a.log_with_jacobian();
    let x = DVector::from_vec(pose_vec(a));
    let f = |q: &DVector<f64>| {
        let l = pose(q, 0).log();
        DVector::from_vec(vec![l.x, l.y, l.z])
    };
    fd_check(&f, &x, &dm(&j), POSE)
}

fn err_act(a: &Se2, px: f64, py: f64) -> f64 {
    let p = twobot_geom::Vec2::new(px, py);
    let (_, jp, jq) = a.act_with_jacobians(&p);
    let x = DVector::from_vec(vec![a.x, a.y, a.theta, px, py]);
    let f = |v: &DVector<f64>| {
        let q = pose(v, 0).act(&twobot_geom::Vec2::new(v[3], v[4]));
        DVector::from_vec(vec![q.x, q.y])
    };
    fd_check(&f, &x, &hstack(&dm(&jp), &dm(&jq)), POINT)
}

fn err_locate(s: &Se2, m: &StepMeasurement) -> f64 {
    let (_, js, jm) = locate_with_jacobians(s, m);
    let x = DVector::from_vec(vec![s.x, s.y, s.theta, m.r(), m.alpha_s(), m.alpha_t()]);
    let f = |v: &DVector<f64>| {
        let m = StepMeasurement::new(v[3], v[4], v[5]).expect("r stays positive");
        DVector::from_vec(pose_vec(&twobot_geom::locate(&pose(v, 0), &m)))
    };
    fd_check(&f, &x, &hstack(&dm(&js), &dm(&jm)), POSE)
}

fn err_from_poses(s: &Se2, m: &StepMeasurement) -> f64 {
    let mover = twobot_geom::locate(s, m);
    let (_, js, jm) = StepMeasurement::from_poses_with_jacobians(s, &mover).expect("r > 0");
    let x = DVector::from_vec([pose_vec(s), pose_vec(&mover)].concat());
    let f = |v: &DVector<f64>| {
        let m = StepMeasurement::from_poses(&pose(v, 0), &pose(v, 3)).expect("r > 0");
        DVector::from_vec(vec![m.r(), m.alpha_s(), m.alpha_t()])
    };
    fd_check(&f, &x, &hstack(&dm(&js), &dm(&jm)), MEAS)
}

/// manif's pinned states: the identity, a near-identity pose (1e-8) and headings within 1e-5 of
/// ±π (the finite-difference step, 1e-6, stays on one side of the wrap).
fn pinned() -> [Se2; 4] {
    [
        Se2::identity(),
        Se2::new(1e-8, -1e-8, 1e-8),
        Se2::new(-3.0, 4.0, std::f64::consts::PI - 1e-5),
        Se2::new(2.0, -1.0, -std::f64::consts::PI + 1e-5),
    ]
}

/// Every operation's Jacobian at every pinned state and pair of pinned states.
#[test]
fn jacobians_at_pinned_states() {
    let m = StepMeasurement::new(7.0, 0.4, std::f64::consts::PI - 1e-5).expect("valid");
    for a in pinned() {
        assert!(err_inverse(&a) < TOL, "inverse {a:?}");
        assert!(err_log(&a) < TOL, "log {a:?}");
        assert!(err_act(&a, 1e-8, -2.0) < TOL, "act {a:?}");
        assert!(err_locate(&a, &m) < TOL, "locate {a:?}");
        assert!(err_from_poses(&a, &m) < TOL, "from_poses {a:?}");
        for b in pinned() {
            assert!(err_compose(&a, &b) < TOL, "compose {a:?} {b:?}");
            assert!(err_between(&a, &b) < TOL, "between {a:?} {b:?}");
        }
    }
}

/// The log's Jacobian at the states where its formula changes or is delicate (manif's
/// pinned identity, near-identity and θ ≈ ±π).
#[test]
fn jacobian_log_at_pinned_states() {
    for a in [
        Se2::identity(),
        Se2::new(1e-8, -1e-8, 1e-8),
        Se2::new(2.0, -1.0, 5e-5),
        Se2::new(2.0, -1.0, 2e-4),
        // θ within 1e-5 of ±π: the finite-difference step (1e-6) stays on one side of the wrap.
        Se2::new(-3.0, 4.0, std::f64::consts::PI - 1e-5),
        Se2::new(-3.0, 4.0, -std::f64::consts::PI + 1e-5),
    ] {
        let (_, j) = a.log_with_jacobian();
        let x = DVector::from_vec(pose_vec(&a));
        let f = |q: &DVector<f64>| {
            let l = pose(q, 0).log();
            DVector::from_vec(vec![l.x, l.y, l.z])
        };
        assert!(fd_check(&f, &x, &dm(&j), POSE) < TOL, "{a:?}");
        let back = Se2::exp(&a.log());
        assert!(
            (back.x - a.x).abs() < 1e-12 && (back.y - a.y).abs() < 1e-12,
            "{a:?}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn jacobian_compose(a in arb_pose(), b in arb_pose()) {
        prop_assert!(err_compose(&a, &b) < TOL);
    }

    #[test]
    fn jacobian_inverse(a in arb_pose()) {
        prop_assert!(err_inverse(&a) < TOL);
    }

    #[test]
    fn jacobian_between(a in arb_pose(), b in arb_pose()) {
        prop_assert!(err_between(&a, &b) < TOL);
    }

    #[test]
    fn jacobian_log_and_exp_inverts_it(a in arb_pose()) {
        prop_assert!(err_log(&a) < TOL);
        let back = Se2::exp(&a.log());
        prop_assert!((back.x - a.x).abs() < 1e-9 && (back.y - a.y).abs() < 1e-9);
        prop_assert!(wrap_angle(back.theta - a.theta).abs() < 1e-12);
    }

    #[test]
    fn jacobian_act(a in arb_pose(), px in -20.0..20.0f64, py in -20.0..20.0f64) {
        prop_assert!(err_act(&a, px, py) < TOL);
    }

    #[test]
    fn jacobian_relative_transform(m in arb_meas()) {
        let (_, j) = m.relative_transform_with_jacobian();
        let x = DVector::from_vec(vec![m.r(), m.alpha_s(), m.alpha_t()]);
        let f = |v: &DVector<f64>| {
            let m = StepMeasurement::new(v[0], v[1], v[2]).expect("r stays positive");
            DVector::from_vec(pose_vec(&m.relative_transform()))
        };
        prop_assert!(fd_check(&f, &x, &dm(&j), POSE) < TOL);
    }

    #[test]
    fn jacobian_locate_eq35(s in arb_pose(), m in arb_meas()) {
        prop_assert!(err_locate(&s, &m) < TOL);
        let (_, _, jm) = locate_with_jacobians(&s, &m);
        // Eq. 35 literally, with φ = θ_s + α_s.
        let phi = s.theta + m.alpha_s();
        let eq35 = twobot_geom::Mat3::new(
            phi.cos(), -m.r() * phi.sin(), 0.0,
            phi.sin(), m.r() * phi.cos(), 0.0,
            0.0, 1.0, -1.0);
        prop_assert!((jm - eq35).amax() < 1e-12);
    }

    #[test]
    fn jacobian_from_poses(s in arb_pose(), m in arb_meas()) {
        prop_assert!(err_from_poses(&s, &m) < TOL);
    }

    #[test]
    fn group_laws(a in arb_pose(), b in arb_pose(), c in arb_pose()) {
        let lhs = a.compose(&b).compose(&c);
        let rhs = a.compose(&b.compose(&c));
        prop_assert!(lhs.error_from(&rhs).amax() < 1e-9);
        prop_assert!(a.compose(&a.inverse()).error_from(&Se2::identity()).amax() < 1e-9);
        prop_assert!(a.compose(&Se2::identity()).error_from(&a).amax() < 1e-12);
        prop_assert!(a.compose(&b).inverse().error_from(&b.inverse().compose(&a.inverse())).amax() < 1e-9);
    }

    #[test]
    fn poses_measurement_poses_round_trip(s in arb_pose(), m in arb_meas()) {
        let mover = twobot_geom::locate(&s, &m);
        let back = StepMeasurement::from_poses(&s, &mover).expect("r > 0");
        prop_assert!((back.r() - m.r()).abs() < 1e-9);
        prop_assert!(wrap_angle(back.alpha_s() - m.alpha_s()).abs() < 1e-9);
        prop_assert!(wrap_angle(back.alpha_t() - m.alpha_t()).abs() < 1e-9);
        let again = twobot_geom::locate(&s, &back);
        prop_assert!(again.error_from(&mover).amax() < 1e-9);
    }

    #[test]
    fn closed_form_equals_chained_product(ms in prop::collection::vec(arb_meas(), 1..40)) {
        // Strict alternation, robot 2 first, robot 1's initial pose the frame (eq. 30-31).
        let steps: Vec<Step> = ms.iter().enumerate().map(|(i, m)| {
            Step::new(if i % 2 == 0 { Robot::Two } else { Robot::One }, *m)
        }).collect();
        let chained = localize([Se2::identity(), Se2::new(3.0, -1.0, 0.2)], &steps);
        // Product of homogeneous matrices, eq. 25.
        let mut a = twobot_geom::Mat3::identity();
        let closed = closed_form_alternating(&ms);
        for (k, m) in ms.iter().enumerate() {
            a *= m.relative_transform().to_matrix();
            let from_matrix = Se2::from_matrix(&a).expect("rigid");
            prop_assert!(chained[k].error_from(&from_matrix).amax() < 1e-8);
            prop_assert!(closed[k].error_from(&chained[k]).amax() < 1e-8);
        }
    }

    #[test]
    fn any_sequence_localizes_true_poses(
        moves in prop::collection::vec((any::<bool>(), arb_pose()), 1..30)
    ) {
        // Build true poses for an arbitrary mover sequence, measure, localize, compare.
        let mut truth = [Se2::identity(), Se2::new(4.0, 1.0, 0.5)];
        let mut steps = Vec::new();
        let mut expected = Vec::new();
        for (first, target) in &moves {
            let mover = if *first { Robot::One } else { Robot::Two };
            let st = truth[mover.other().index()];
            let Ok(m) = StepMeasurement::from_poses(&st, target) else { continue };
            truth[mover.index()] = *target;
            steps.push(Step::new(mover, m));
            expected.push(*target);
        }
        let got = localize([Se2::identity(), Se2::new(4.0, 1.0, 0.5)], &steps);
        for (g, e) in got.iter().zip(&expected) {
            prop_assert!(g.error_from(e).amax() < 1e-8);
        }
    }

    #[test]
    fn covariance_is_psd_and_heading_variance_is_eq42(ms in prop::collection::vec(arb_meas(), 1..30),
                                                      sd in 0.0..0.1f64, sa in 0.0..0.05f64) {
        let noise = MeasurementNoise::new(sd, sa).expect("valid");
        let steps: Vec<Step> = ms.iter().enumerate().map(|(i, m)| {
            Step::new(if i % 2 == 0 { Robot::Two } else { Robot::One }, *m)
        }).collect();
        let est = localize_with_covariance([PoseEstimate::exact(Se2::identity()); 2], &steps, &noise);
        for (n, e) in est.iter().enumerate() {
            // Eq. 42: σ_θ² = 2 n σ_α² (n = number of steps so far).
            let expect = 2.0 * (n as f64 + 1.0) * sa * sa;
            prop_assert!((e.covariance[(2, 2)] - expect).abs() <= 1e-12 * (1.0 + expect));
            let eig = e.covariance.symmetric_eigenvalues();
            prop_assert!(eig.min() >= -1e-9 * (1.0 + eig.max()));
        }
    }
}
