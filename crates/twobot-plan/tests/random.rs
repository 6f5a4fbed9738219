//! Property tests on random single-step problems: feasible ones converge and their RK4
//! re-integration clears every constraint; infeasible ones are rejected with the violated
//! constraint named.
//!
//! The feasible family is built so that a path provably exists: stationary robot at (4, 6),
//! ring 0.5-10 m, walls beyond the ring; start and target at radius 1.5-9 m (inside the walls);
//! at most one ellipse, centred 3.5-6.5 m from the stationary robot with semi-axes ≤ 1.2 m, so
//! that with its 0.5 m margin it leaves a gap of at least 0.3 m towards the inner ring and
//! 1.8 m towards the outer one — it cannot wall off either robot. Start and target are kept
//! out of the obstacle (the case is discarded otherwise). A third family puts a narrow gap
//! (1-10 cm) on the short way.

use proptest::prelude::*;
use twobot_plan::{Ellipse, PlanError, PlanOptions, Scenario, plan};

const STATIONARY: [f64; 2] = [4.0, 6.0];

fn polar(r: f64, a_deg: f64) -> [f64; 2] {
    let a = a_deg.to_radians();
    [STATIONARY[0] + r * a.cos(), STATIONARY[1] + r * a.sin()]
}

fn scenario(start: [f64; 3], target: [f64; 2], ellipses: Vec<Ellipse>) -> Scenario {
    Scenario {
        start,
        v_max: 5.0,
        w_max: 22.5f64.to_radians(),
        stationary: STATIONARY,
        r_max: 10.0,
        eps: 0.5,
        x_bounds: [-6.5, 14.5],
        y_bounds: [-4.5, f64::INFINITY],
        heading_bounds: None,
        target,
        ellipses,
        rectangles: Vec::new(),
    }
}

#[allow(clippy::too_many_arguments)]
fn feasible_case(
    r0: f64,
    a0: f64,
    heading: f64,
    r1: f64,
    a1: f64,
    obstacle: Option<(f64, f64, f64, f64, f64)>,
) -> Scenario {
    let p0 = polar(r0, a0);
    let ellipses = obstacle
        .map(|(r, a, sa, sb, rho)| {
            let c = polar(r, a);
            Ellipse {
                cx: c[0],
                cy: c[1],
                a: sa,
                b: sb,
                rho: rho.to_radians(),
            }
        })
        .into_iter()
        .collect();
    scenario(
        [p0[0], p0[1], heading.to_radians()],
        polar(r1, a1),
        ellipses,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(2026), ..ProptestConfig::default() })]

    #[test]
    fn random_feasible_scenarios_converge_and_verify(
        r0 in 1.5f64..9.0, a0 in 0.0f64..360.0, heading in -180.0f64..180.0,
        r1 in 1.5f64..9.0, a1 in 0.0f64..360.0,
        obstacle in proptest::option::of((3.5f64..6.5, 0.0f64..360.0, 0.3f64..1.2, 0.3f64..1.2, 0.0f64..180.0)),
    ) {
        let s = feasible_case(r0, a0, heading, r1, a1, obstacle);
        let (p0, p1) = ([s.start[0], s.start[1]], s.target);
        prop_assume!((p0[0] - p1[0]).hypot(p0[1] - p1[1]) > 1.0);
        // Start and target must be clear of the obstacle (else the case is not in the family).
        prop_assume!(s.validate().is_ok());
        let p = plan(&s, &PlanOptions { intervals: 40, ..PlanOptions::default() });
        let p = p.map_err(|e| TestCaseError::fail(format!("{}: {e}", s.describe())))?;
        prop_assert!(p.converged, "{}: not converged, violation {:.2e}, clearance {:+.4} ({})",
            s.describe(), p.max_violation, p.min_clearance_m, p.tightest);
        prop_assert!(p.min_clearance_m >= -1e-3, "{}: clearance {}", s.describe(), p.min_clearance_m);
        prop_assert!(p.final_position_error_m < 1e-2);
        // No path is shorter than the straight line, none faster than it at full speed.
        let line = (p0[0] - p1[0]).hypot(p0[1] - p1[1]);
        prop_assert!(p.path_length_m >= line - 1e-6);
        prop_assert!(p.t_f >= line / 5.0 - 1e-9);
    }

    #[test]
    fn random_infeasible_scenarios_are_rejected(
        r0 in 1.5f64..9.0, a0 in 0.0f64..360.0,
        r1 in 1.5f64..9.0, a1 in 0.0f64..360.0,
        kind in 0usize..4, beyond in 0.01f64..3.0,
    ) {
        let good = feasible_case(r0, a0, 0.0, r1, a1, None);
        prop_assume!(good.validate().is_ok());
        let (s, expect) = match kind {
            // Target beyond the visibility range.
            0 => {
                let mut s = good;
                s.target = polar(10.0 + beyond, a1);
                (s, "visibility range")
            }
            // Target inside an obstacle (its centre, or within the margin).
            1 => {
                let t = good.target;
                let e = Ellipse { cx: t[0] + 0.3 * beyond / 3.0, cy: t[1], a: 1.0, b: 0.4, rho: 0.0 };
                (scenario(good.start, t, vec![e]), "ellipse 1")
            }
            // Start within eps of the stationary robot.
            2 => {
                let p = polar(0.45 * beyond / 3.0, a0);
                (scenario([p[0], p[1], 0.0], good.target, Vec::new()), "clearance r ≥ eps")
            }
            // Target past the x wall (less its eps margin).
            _ => {
                let mut s = good;
                s.x_bounds[1] = s.target[0] + 0.5 - (0.01 + 0.49 * beyond / 3.0);
                (s, "x upper bound")
            }
        };
        let e = plan(&s, &PlanOptions { intervals: 40, ..PlanOptions::default() })
            .expect_err("an infeasible problem must be rejected");
        prop_assert!(matches!(e, PlanError::Infeasible(..)), "{e}");
        prop_assert!(e.to_string().contains(expect), "{e} (expected '{expect}')");
    }
}

/// Found by an earlier version of the property test above (fixtures/plan/known_hard_thin_ellipse.toml
/// and its neighbour with the ellipse at (2.437, 5.039), angle 0°): thin ellipses next to the
/// path. Both must converge and verify.
#[test]
fn known_hard_thin_ellipses_converge() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/plan/known_hard_thin_ellipse.toml"
    );
    let base =
        Scenario::from_toml(&std::fs::read_to_string(path).expect("fixture")).expect("valid");
    let mut neighbour = base.clone();
    neighbour.ellipses[0].cy = 5.039;
    neighbour.ellipses[0].rho = 0.0;
    for (name, s) in [("fixture", base), ("neighbour", neighbour)] {
        for n in [60, 100] {
            let p = plan(
                &s,
                &PlanOptions {
                    intervals: n,
                    ..PlanOptions::default()
                },
            )
            .expect("plan");
            assert!(
                p.converged && p.min_clearance_m >= -1e-3,
                "{name} N={n}: converged {} violation {:.2e} clearance {:+.4} ({})",
                p.converged,
                p.max_violation,
                p.min_clearance_m,
                p.tightest
            );
        }
    }
}

/// A tunnel TOML that sets every key (the defaults of Table 7.7).
const TUNNEL: &str = "max_steps = 40\nswap_when_stuck = true\n[tunnel]\nx = [-2.0, 7.0]\ny = [0.0, 30.0]\n[robots]\nrobot1_position = [5.0, 0.0]\nrobot1_theta_deg = 90.0\nrobot2_position = [0.0, 0.0]\nrobot2_theta_deg = 90.0\nv_max = 5.0\nw_max_deg_s = 22.5\n[visibility]\nr_max = 5.0\neps = 1.0\n[obstacles]\nper_step = 1\nsemi_axes = [0.5, 2.0]\nrobot_clearance_m = 0.5\ntarget_clearance_m = 0.5\n";

/// `TUNNEL` with `edits` (position, replacement) applied, each replacing one character.
fn mutated(edits: &[(usize, String)]) -> String {
    let mut chars: Vec<String> = TUNNEL.chars().map(String::from).collect();
    for (p, s) in edits {
        let n = chars.len();
        chars[p % n].clone_from(s);
    }
    chars.concat()
}

/// Whether the polyline `path` crosses the segment `a`-`b`.
fn crosses(path: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> bool {
    let side = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    path.windows(2).any(|w| {
        side(a, b, w[0]) * side(a, b, w[1]) <= 0.0
            && side(w[0], w[1], a) * side(w[0], w[1], b) <= 0.0
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(61), ..ProptestConfig::default() })]

    /// A narrow gap, 1-10 cm, between the stationary robot's ε disc and an ellipse that reaches
    /// out past the ring (so the ellipse cannot be passed on its far side), in any direction:
    /// start and target beside the ellipse on either side of the gap, the straight line between
    /// them through the ellipse. The way through the gap is the short one (the other goes
    /// round the disc's far side), and the plan takes it: its path crosses the gap's chord.
    /// The initialisation's 0.2 m grid keeps 0.15 m from every constraint, so the gap's class
    /// comes from the obstacles' geometry.
    #[test]
    fn narrow_gaps_between_keep_out_sets_are_passed(
        gap in 0.01f64..0.10, dir in 0.0f64..360.0, radial in 1.0f64..1.8,
        lateral in 0.5f64..1.5, radial_axis_first in any::<bool>(),
        along in 0.3f64..1.0, off0 in 0.2f64..1.0, off1 in 0.2f64..1.0,
    ) {
        let eps = 1.0;
        let s0 = [0.0, 0.0];
        let phi = dir.to_radians();
        // n: from the ellipse towards the stationary robot; t: along the gap.
        let n = [-phi.cos(), -phi.sin()];
        let tg = [-n[1], n[0]];
        let (ra, la) = (radial + eps, lateral + eps);
        let c = [-n[0] * (eps + gap + ra), -n[1] * (eps + gap + ra)];
        // The ellipse's first axis along n (or across it), semi-axes `radial` along n.
        let (a, b, rho) = if radial_axis_first {
            (radial, lateral, (-n[1]).atan2(-n[0]))
        } else {
            (lateral, radial, tg[1].atan2(tg[0]))
        };
        let e = Ellipse { cx: c[0], cy: c[1], a, b, rho };
        let mid = [-n[0] * (eps + gap / 2.0), -n[1] * (eps + gap / 2.0)];
        let at = |l: f64, off: f64| [mid[0] + l * tg[0] - off * n[0], mid[1] + l * tg[1] - off * n[1]];
        let p0 = at(-(la + along), off0);
        let p1 = at(la + along, off1);
        let heading = (p1[1] - p0[1]).atan2(p1[0] - p0[0]);
        let s = Scenario {
            start: [p0[0], p0[1], heading],
            v_max: 5.0,
            w_max: 22.5f64.to_radians(),
            stationary: s0,
            r_max: 5.0,
            eps,
            x_bounds: [-20.0, 20.0],
            y_bounds: [-20.0, 20.0],
            heading_bounds: None,
            target: p1,
            ellipses: vec![e],
            rectangles: Vec::new(),
        };
        prop_assume!(s.validate().is_ok());
        prop_assume!(s.min_margin(p0).0 > 0.05 && s.min_margin(p1).0 > 0.05);
        let p = plan(&s, &PlanOptions { intervals: 60, ..PlanOptions::default() })
            .map_err(|err| TestCaseError::fail(format!("{}: {err}", s.describe())))?;
        prop_assert!(p.converged && p.min_clearance_m >= -1e-3, "{}: violation {:.2e}, clearance {:+.4}",
            s.describe(), p.max_violation, p.min_clearance_m);
        let path: Vec<[f64; 2]> = p.states.iter().map(|q| [q[0], q[1]]).collect();
        let (ga, gb) = ([-n[0] * eps, -n[1] * eps], [-n[0] * (eps + gap), -n[1] * (eps + gap)]);
        prop_assert!(crosses(&path, ga, gb), "{}: the path does not pass the {:.3} m gap (t_f {:.3} s)",
            s.describe(), gap, p.t_f);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(23), ..ProptestConfig::default() })]

    /// Random text and mutated valid files never panic: they parse and validate, or give an
    /// error that says what is wrong (a TOML error carries its line and column).
    #[test]
    fn tunnel_toml_parses_or_is_refused_with_a_reason(
        random in "\\PC{0,200}",
        edits in proptest::collection::vec((any::<usize>(), prop_oneof![
            Just(String::new()), Just("\n".to_owned()), Just("1e9".to_owned()), Just("-".to_owned()),
            Just("nan".to_owned()), Just("[".to_owned()), Just("\"".to_owned()), Just("0".to_owned()),
            "\\PC{1,4}",
        ]), 1..4),
    ) {
        for text in [random, mutated(&edits)] {
            match twobot_plan::explore::TunnelConfig::from_toml(&text) {
                Ok(cfg) => prop_assert!(cfg.validate().is_ok()),
                Err(e) => prop_assert!(!e.to_string().trim().is_empty()),
            }
        }
    }
}
