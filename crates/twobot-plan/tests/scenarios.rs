//! The thesis' single-step scenarios (a)-(d) against an independent solution, and ill-posed
//! problems.

use twobot_plan::{PlanError, PlanOptions, Scenario, plan};

fn fixture(name: &str) -> Scenario {
    let path = format!(
        "{}/../../fixtures/plan/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scenario::from_toml(&std::fs::read_to_string(path).expect("fixture")).expect("valid fixture")
}

/// t_f of an independent CasADi + IPOPT solution of the same transcribed problem (trapezoidal,
/// grid-extrapolated), written in each fixture's header: (a) 3.635, (b) 3.7235, (c) 4.657,
/// (d) 4.813 s.
const REFERENCE: [(&str, f64); 4] = [("a", 3.635), ("b", 3.7235), ("c", 4.657), ("d", 4.813)];

#[test]
fn scenarios_a_to_d_reach_the_independent_optimum_within_1_percent() {
    for (name, reference) in REFERENCE {
        let p = plan(&fixture(name), &PlanOptions::default()).expect("plan");
        assert!(
            p.converged,
            "({name}) did not converge: violation {}",
            p.max_violation
        );
        let rel = p.t_f / reference - 1.0;
        assert!(rel.abs() < 0.01, "({name}) t_f {} vs {reference}", p.t_f);
        // Re-integrated with RK4 on a fine grid: every constraint cleared to 1 mm, end on target.
        assert!(
            p.min_clearance_m >= -1e-3,
            "({name}) clearance {} ({})",
            p.min_clearance_m,
            p.tightest
        );
        assert!(
            p.final_position_error_m < 1e-2,
            "({name}) end error {}",
            p.final_position_error_m
        );
        // Controls within their limits at every node.
        assert!(
            p.controls
                .iter()
                .all(|u| u[0] >= -1e-9 && u[0] <= 5.0 + 1e-9)
        );
        assert!(
            p.controls
                .iter()
                .all(|u| u[1].abs() <= std::f64::consts::PI / 8.0 + 1e-9)
        );
        eprintln!(
            "({name}) t_f {:.4} s ({:+.3} %), {} iterations, {:.0} ms",
            p.t_f,
            100.0 * rel,
            p.iterations,
            p.solve_ms
        );
    }
}

/// A short `twobot explore` step whose start heading points at the tunnel wall
/// (`fixtures/plan/explore_seed2_step7.toml`): IPOPT, independently, reaches t_f = 1.40017 s at
/// N = 100 and 200 (the fixture's header). Before the initial guess offered a turn on the spot
/// for heading errors under 60°, the planner ended at 1.80 s at N = 200.
#[test]
fn a_short_step_pointing_at_a_wall_turns_first() {
    for n in [100, 200] {
        let p = plan(
            &fixture("explore_seed2_step7"),
            &PlanOptions {
                intervals: n,
                ..PlanOptions::default()
            },
        )
        .expect("plan");
        assert!(p.converged, "N = {n}: violation {}", p.max_violation);
        assert!(
            (p.t_f / 1.40017 - 1.0).abs() < 0.01,
            "N = {n}: t_f {} s, IPOPT 1.40017 s",
            p.t_f
        );
        assert!(p.min_clearance_m >= -1e-3, "N = {n}: {}", p.tightest);
    }
}

const BASE: &str = r#"
[robot]
position = [0.0, 0.0]
theta_deg = 90.0
v_max = 5.0
w_max_deg_s = 22.5
[stationary]
position = [8.0, 6.0]
[visibility]
r_max = 10.0
eps = 0.5
[bounds]
x = [-2.0, 10.0]
y = [0.0, inf]
"#;

fn with(extra: &str) -> Result<Scenario, PlanError> {
    Scenario::from_toml(&format!("{BASE}{extra}"))
}

#[test]
fn ill_posed_problems_name_the_violated_constraint() {
    let cases: [(&str, &str); 6] = [
        ("[target]\nposition = [8.0, 17.0]\n", "visibility range"),
        (
            "[target]\nposition = [8.0, 16.0]\n[[ellipse]]\ncenter = [8.0, 15.5]\nsemi_axes = [1.0, 1.0]\nangle_deg = 0.0\n",
            "ellipse 1",
        ),
        (
            "[target]\nposition = [8.0, 16.0]\n[[rectangle]]\ncenter = [0.0, 0.5]\nhalf_sizes = [1.0, 1.0]\n",
            "rectangle 1",
        ),
        ("[target]\nposition = [8.0, 6.2]\n", "clearance r ≥ eps"),
        ("[target]\nposition = [9.8, 12.0]\n", "x upper bound"),
        ("[target]\nposition = [0.0, 0.0]\n", "equals the start"),
    ];
    for (extra, expect) in cases {
        let e = with(extra).expect_err(expect);
        assert!(e.to_string().contains(expect), "{e} (expected '{expect}')");
    }
    let nan = BASE.replace("r_max = 10.0", "r_max = nan");
    assert!(Scenario::from_toml(&format!("{nan}[target]\nposition = [8.0, 16.0]\n")).is_err());
    let empty = BASE.replace("eps = 0.5", "eps = 12.0");
    let e = Scenario::from_toml(&format!("{empty}[target]\nposition = [8.0, 16.0]\n"))
        .expect_err("empty ring");
    assert!(e.to_string().contains("empty visibility ring"), "{e}");
    let unknown = format!("{BASE}[target]\nposition = [8.0, 16.0]\ncolour = 3\n");
    assert!(matches!(
        Scenario::from_toml(&unknown),
        Err(PlanError::Parse { .. })
    ));
}

#[test]
fn a_walled_off_target_is_reported_infeasible() {
    // A rectangle spanning the tunnel between start and target leaves no path.
    let s = with(
        "[target]\nposition = [8.0, 16.0]\n[[rectangle]]\ncenter = [4.0, 8.0]\nhalf_sizes = [8.0, 0.5]\n",
    )
    .expect("start and target themselves are clear");
    let e = plan(&s, &PlanOptions::default()).expect_err("no path");
    assert!(matches!(e, PlanError::Infeasible(..)), "{e}");
}

/// Multi-step exploration (sec. 7.1.4(2)) on the Table 7.7 tunnel with two new obstacles per
/// step, all kept, two steps: every completed step's path is re-integrated and clears every
/// constraint by >= -1 mm, each step's problem holds every obstacle placed so far, targets are
/// admissible ring points (Appendix E `finalPos`: clear, ahead), movers alternate, and a seed gives the same
/// run.
#[test]
fn explore_keeps_every_obstacle_and_verifies_every_step() {
    use twobot_plan::explore::{TunnelConfig, explore};
    let cfg =
        TunnelConfig::from_toml("max_steps = 2\npolicy = \"thesis\"\n[obstacles]\nper_step = 2\n")
            .unwrap();
    let o = PlanOptions {
        intervals: 100,
        ..PlanOptions::default()
    };
    let run = explore(&cfg, 5, &o, |_, _| {}).unwrap();
    assert!(!run.steps.is_empty(), "{:?}", run.failure);
    // Stopped early (two steps do not cross 30 m): the reason is given.
    assert!(
        !run.reached_end
            && run
                .failure
                .as_deref()
                .is_some_and(|f| f.contains("2 steps")),
        "{:?}",
        run.failure
    );
    // Every stop leaves the step it could not take, with every obstacle known then.
    let failed = run
        .failed
        .as_ref()
        .expect("a stop gives its next step's problem");
    assert_eq!(failed.ellipses, run.obstacles);
    let mut expected = 2;
    for (k, st) in run.steps.iter().enumerate() {
        // Robots alternate, except where they swap roles because the mover was stuck.
        if st.swapped {
            expected = 3 - expected;
        }
        assert_eq!(st.mover, expected);
        expected = 3 - expected;
        assert_eq!(st.scenario.ellipses.len(), 2 * (k + 1));
        assert_eq!(st.scenario.ellipses[..], run.obstacles[..2 * (k + 1)]);
        assert!(
            st.plan.min_clearance_m >= -1e-3,
            "step {}: {}",
            k + 1,
            st.plan.min_clearance_m
        );
        let t = st.scenario.target;
        // Admissible: clear of the walls and of every obstacle with ε, ahead of the mover.
        assert!(st.scenario.min_margin(t).0 >= 0.0, "step {}", k + 1);
        assert!(t[1] > st.scenario.start[1], "step {}", k + 1);
        let r = (t[0] - st.scenario.stationary[0]).hypot(t[1] - st.scenario.stationary[1]);
        assert!((r - cfg.visibility.r_max).abs() < 1e-9);
        // The path ends at the target.
        assert!(st.plan.final_position_error_m < 1e-3);
    }
    let again = explore(&cfg, 5, &o, |_, _| {}).unwrap();
    assert_eq!(again.obstacles, run.obstacles);
    assert_eq!(again.steps.len(), run.steps.len());
}

/// The search policy (backtracking, targets inside the ring, a look-ahead) gets through seed 2
/// of Table 7.7's tunnel, where the thesis' greedy policy stops at step 2 (docs/performance.md):
/// every driven step is verified by the RK4 re-integration and ends in the stationary robot's
/// visibility annulus, a backtracking step returns its robot to where the step it undoes
/// started, and the obstacles only ever grow.
#[test]
fn search_policy_gets_through_where_the_greedy_one_stops() {
    use twobot_plan::explore::{Policy, TunnelConfig, explore};
    let o = PlanOptions {
        intervals: 100,
        ..PlanOptions::default()
    };
    let mut cfg = TunnelConfig {
        policy: Policy::Thesis,
        ..TunnelConfig::default()
    };
    let greedy = explore(&cfg, 2, &o, |_, _| {}).unwrap();
    assert!(
        !greedy.reached_end && greedy.steps.len() < 3,
        "{:?}",
        greedy.failure
    );
    assert!(greedy.failed.is_some());
    cfg.policy = Policy::Search;
    let run = explore(&cfg, 2, &o, |_, _| {}).unwrap();
    assert!(run.reached_end, "{:?}", run.failure);
    assert_eq!(run.policy, Policy::Search);
    let (eps, r_max) = (cfg.visibility.eps, cfg.visibility.r_max);
    let mut seen = 0;
    for (k, st) in run.steps.iter().enumerate() {
        let p = &st.plan;
        assert!(
            p.min_clearance_m >= -1e-3
                && p.final_position_error_m < 1e-2
                && p.max_violation <= 1e-3,
            "step {}",
            k + 1
        );
        let (t, s) = (st.scenario.target, st.scenario.stationary);
        let r = (t[0] - s[0]).hypot(t[1] - s[1]);
        assert!(
            r >= eps - 1e-9 && r <= r_max + 1e-9,
            "step {}: r {r}",
            k + 1
        );
        let n = st.scenario.ellipses.len();
        assert!(n >= seen);
        assert_eq!(st.scenario.ellipses[..], run.obstacles[..n]);
        seen = n;
        if st.backtrack {
            let undone = run.steps[..k]
                .iter()
                .rev()
                .find(|e| {
                    !e.backtrack
                        && e.mover == st.mover
                        && e.scenario.target == st.scenario.start[..2]
                })
                .expect("a backtrack undoes an earlier step of its robot");
            assert_eq!(
                st.scenario.target,
                [undone.scenario.start[0], undone.scenario.start[1]]
            );
        }
    }
    assert_eq!(
        run.backtracks,
        run.steps.iter().filter(|s| s.backtrack).count()
    );
    assert!(run.steps.last().unwrap().scenario.target[1] >= cfg.tunnel.y[1] - eps);
}

/// Backing out of dead ends: with one candidate planned per configuration (seed 3 of Table
/// 7.7's tunnel) every failed plan is a dead end. Each backtracking step drives its robot back
/// to where the step it undoes started, among the same stationary robot; once the start's
/// candidates are spent the run stops with the policy's reason and the step it could not take.
#[test]
fn search_policy_backs_out_of_dead_ends() {
    use twobot_plan::explore::{TunnelConfig, explore};
    let o = PlanOptions {
        intervals: 100,
        ..PlanOptions::default()
    };
    let cfg = TunnelConfig::from_toml("search_candidates = 1\n").unwrap();
    let run = explore(&cfg, 3, &o, |_, _| {}).unwrap();
    assert!(run.backtracks >= 2, "{} backtracks", run.backtracks);
    assert_eq!(
        run.backtracks,
        run.steps.iter().filter(|s| s.backtrack).count()
    );
    // The forward steps not yet undone, as a stack.
    let mut open: Vec<&twobot_plan::explore::ExploreStep> = Vec::new();
    for st in &run.steps {
        if st.backtrack {
            let undone = open.pop().expect("a backtrack undoes a forward step");
            assert_eq!(st.mover, undone.mover);
            assert_eq!(st.scenario.stationary, undone.scenario.stationary);
            assert_eq!(st.scenario.start[..2], undone.scenario.target[..]);
            assert_eq!(st.scenario.target[..], undone.scenario.start[..2]);
        } else {
            open.push(st);
        }
        assert!(st.plan.min_clearance_m >= -1e-3 && st.plan.final_position_error_m < 1e-2);
    }
    assert!(!run.reached_end);
    assert!(
        run.failure
            .as_deref()
            .is_some_and(|f| f.contains("tried every step sequence")),
        "{:?}",
        run.failure
    );
    assert_eq!(
        run.failed.as_ref().map(|f| f.ellipses.len()),
        Some(run.obstacles.len())
    );
}

/// Known obstacles (`[[ellipse]]` in TUNNEL.toml): a row of them across the tunnel at y = 15 m
/// closes it for a disc of radius ε, which is reported before any step with where it closes;
/// a single known one stays in every step's problem, first, and the search gets past it.
#[test]
fn known_obstacles_are_kept_and_a_closed_tunnel_is_reported_up_front() {
    use twobot_plan::explore::{TunnelConfig, explore};
    let o = PlanOptions {
        intervals: 60,
        ..PlanOptions::default()
    };
    let mut wall = String::new();
    for k in 0..7 {
        wall.push_str(&format!(
            "[[ellipse]]\ncenter = [{}, 15.0]\nsemi_axes = [1.0, 0.5]\nangle_deg = 0.0\n",
            -2.0 + 1.5 * k as f64
        ));
    }
    let cfg = TunnelConfig::from_toml(&wall).unwrap();
    let run = explore(&cfg, 1, &o, |_, _| panic!("no step in a closed tunnel")).unwrap();
    assert!(run.steps.is_empty() && !run.reached_end);
    let why = run.failure.unwrap();
    assert!(
        why.contains("impassable") && why.contains("y ≈ 13."),
        "{why}"
    );
    assert_eq!(run.failed.map(|f| f.ellipses.len()), Some(7));
    let one = "[[ellipse]]\ncenter = [2.5, 10.0]\nsemi_axes = [1.5, 1.0]\nangle_deg = 30.0\n";
    let cfg = TunnelConfig::from_toml(one).unwrap();
    let known = cfg.ellipse[0];
    assert!((known.rho - 30f64.to_radians()).abs() < 1e-12);
    let run = explore(&cfg, 1, &o, |_, _| {}).unwrap();
    assert!(run.reached_end, "{:?}", run.failure);
    for st in &run.steps {
        assert_eq!(st.scenario.ellipses[0], known);
        assert!(st.plan.min_clearance_m >= -1e-3);
    }
    // A known obstacle over a robot's start is refused, named.
    let bad = "[[ellipse]]\ncenter = [0.0, 0.5]\nsemi_axes = [1.0, 1.0]\nangle_deg = 0.0\n";
    let e = TunnelConfig::from_toml(bad).unwrap_err().to_string();
    assert!(e.contains("ellipse 1") && e.contains("robot 2"), "{e}");
}

/// The issue's "at least twenty" in a whole run: the 100 m tunnel of
/// `fixtures/plan/tunnel_long.toml` (Table 7.7's cross-section, smaller random ellipses), seed
/// 3, N = 60: the run reaches the end with twenty obstacles, every step's problem holds every
/// obstacle placed before it, every step's path is verified by the RK4 re-integration.
#[test]
fn explore_a_100_m_tunnel_keeping_twenty_obstacles() {
    use twobot_plan::explore::{TunnelConfig, explore};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/plan/tunnel_long.toml"
    );
    let cfg = TunnelConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    let o = PlanOptions {
        intervals: 60,
        ..PlanOptions::default()
    };
    let run = explore(&cfg, 3, &o, |_, _| {}).unwrap();
    assert!(run.reached_end, "{:?}", run.failure);
    assert!(
        run.obstacles.len() >= 20,
        "{} obstacles",
        run.obstacles.len()
    );
    let mut seen = 0;
    for (k, st) in run.steps.iter().enumerate() {
        let n = st.scenario.ellipses.len();
        assert!(n >= seen, "step {}: {n} obstacles, {seen} before", k + 1);
        assert_eq!(st.scenario.ellipses[..], run.obstacles[..n]);
        seen = n;
        assert!(
            st.plan.min_clearance_m >= -1e-3 && st.plan.final_position_error_m < 1e-2,
            "step {}: clearance {} end error {}",
            k + 1,
            st.plan.min_clearance_m,
            st.plan.final_position_error_m
        );
    }
    assert!(seen >= 20, "the last step saw {seen} obstacles");
    let end = run.robots.iter().map(|r| r[1]).fold(f64::MIN, f64::max);
    assert!(
        end >= cfg.tunnel.y[1] - cfg.visibility.eps,
        "leading robot at y = {end}"
    );
}

/// The issue's "at least twenty": one step among 20 obstacles (12 ellipses, 8 squares,
/// `fixtures/plan/twenty.toml`) converges and its RK4 re-integration clears all of them; it
/// cannot be faster than the same step without obstacles (scenario (a), IPOPT 3.635 s).
#[test]
fn twenty_obstacles_in_one_step() {
    let s = fixture("twenty");
    assert_eq!(s.ellipses.len() + s.rectangles.len(), 20);
    let p = plan(&s, &PlanOptions::default()).expect("plan");
    assert!(
        p.converged && p.min_clearance_m >= -1e-3,
        "converged {} violation {:.2e} clearance {} ({})",
        p.converged,
        p.max_violation,
        p.min_clearance_m,
        p.tightest
    );
    assert!(p.t_f >= 3.635 * (1.0 - 1e-3), "t_f {}", p.t_f);
    eprintln!(
        "twenty obstacles: t_f {:.4} s, {} iterations, {:.0} ms",
        p.t_f, p.iterations, p.solve_ms
    );
}

#[test]
fn bad_tunnel_configs_are_rejected() {
    use twobot_plan::explore::TunnelConfig;
    for (text, needle) in [
        ("[visibility]\neps = 3.0\n", "r_max"),
        ("[robots]\nrobot1_position = [50.0, 0.0]\n", "apart"),
        ("[tunnel]\nx = [0.0, 1.0]\n", "wider"),
        ("[tunel]\n", "tunel"),
        // The earlier pose format (heading clockwise from +y) is refused with the conversion.
        (
            "[robots]\nrobot1 = [5.0, 0.0, 0.0]\n",
            "theta_deg = 90 − heading_deg",
        ),
    ] {
        let e = TunnelConfig::from_toml(text).unwrap_err();
        assert!(e.to_string().contains(needle), "{text}: {e}");
    }
}

/// Files of the earlier format (heading clockwise from +y) are refused, naming the key and the
/// conversion; the REP-103 heading means what it says: a start facing +x (θ = 0) turns left to a
/// target straight ahead-left and the plan's first heading is θ = 0, its turn rate positive
/// (counter-clockwise) at first.
#[test]
fn headings_are_counter_clockwise_from_x_and_old_keys_say_how_to_convert() {
    let old = BASE.replace(
        "position = [0.0, 0.0]\ntheta_deg = 90.0",
        "start = [0.0, 0.0, 0.0]",
    );
    let e = Scenario::from_toml(&format!("{old}[target]\nposition = [8.0, 16.0]\n")).unwrap_err();
    assert!(
        matches!(&e, PlanError::Invalid { field, .. } if field == "robot.start")
            && e.to_string().contains("theta_deg = 90 − heading_deg"),
        "{e}"
    );
    // BASE ends inside [bounds].
    let e = with("heading_deg = [-10.0, 10.0]\n[target]\nposition = [8.0, 16.0]\n").unwrap_err();
    assert!(e.to_string().contains("bounds.theta_deg"), "{e}");
    // Facing +x at the origin, target on the ring up and to the right: the first turn is to
    // the left (counter-clockwise, ω > 0) towards +y.
    let facing_x = with("[target]\nposition = [8.0, 16.0]\n")
        .map(|mut s| {
            s.start[2] = 0.0;
            s
        })
        .expect("scenario");
    let p = plan(&facing_x, &PlanOptions::default()).expect("plan");
    assert!(p.converged);
    assert!(
        p.states[0][2].abs() < 1e-9,
        "first heading {}",
        p.states[0][2]
    );
    let last = p.states[p.states.len() - 1][2];
    assert!(
        last > 0.2,
        "the path ends heading up-left of +x: θ = {last}"
    );
    assert!(
        p.controls[0][1] > 0.0,
        "first turn counter-clockwise: ω = {}",
        p.controls[0][1]
    );
    // The trajectory moves along its heading: Δx ≈ h v cos θ, Δy ≈ h v sin θ at the start.
    let (dx, dy) = (
        p.states[1][0] - p.states[0][0],
        p.states[1][1] - p.states[0][1],
    );
    if dx.hypot(dy) > 1e-6 {
        let along = dy.atan2(dx);
        assert!(
            (along - p.states[0][2]).abs() < 0.2,
            "moving at {along}, heading {}",
            p.states[0][2]
        );
    }
}

/// The passability verdict does not depend on any policy: an empty Table 7.7 tunnel lets a
/// disc of radius ε through; an ellipse spanning the walls at y = 12 m closes it there (the
/// disc's centre stops ε + the semi-axis below the centre, about 12 − 0.5 − 1 = 10.5 m).
#[test]
fn passability_is_a_verdict_on_the_tunnel() {
    use twobot_plan::Ellipse;
    use twobot_plan::explore::{TunnelConfig, passability};
    let cfg = TunnelConfig::default();
    let open = passability(&cfg, &[]);
    assert!(open.passable && open.reached_y_m > 28.0, "{open:?}");
    let wall = Ellipse {
        cx: 2.5,
        cy: 12.0,
        a: 8.0,
        b: 0.5,
        rho: 0.0,
    };
    let closed = passability(&cfg, &[wall]);
    assert!(!closed.passable, "{closed:?}");
    assert!(
        (closed.reached_y_m - 10.5).abs() < 0.3,
        "closes at {}",
        closed.reached_y_m
    );
}
