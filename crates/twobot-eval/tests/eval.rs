//! twobot-eval against independent references: evo's APE/RPE on a committed trajectory pair
//! (`xtask/scripts/evo_oracle.py`), textbook χ² quantiles, closed-form NEES, and properties of
//! the alignment and the TUM reader/writer.

use std::path::PathBuf;

use proptest::prelude::*;
use twobot_eval::nalgebra::{Matrix3, Vector3};
use twobot_eval::{
    ErrorStats, EvalError, NeesStats, Options, Sample, Trajectory, Verdict, align_se2, chi2_bounds,
    evaluate, nees, nees_heading, nees_position, tum,
};
use twobot_geom::Se2;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/eval")
        .join(name)
}

fn read_tum(robot: u32, name: &str) -> (String, Trajectory) {
    let text = std::fs::read_to_string(fixture(name)).expect("fixture");
    let poses = tum::read(&text).expect("TUM");
    let samples = poses.iter().map(|(t, p)| Sample::new(*t, *p)).collect();
    (text, Trajectory::new(robot, samples).expect("trajectory"))
}

fn expected() -> serde_json::Value {
    let text = std::fs::read_to_string(fixture("evo_expected.json")).expect("fixture");
    serde_json::from_str(&text).expect("json")
}

fn assert_stats(ours: &ErrorStats, evo: &serde_json::Value, what: &str) {
    assert_eq!(ours.n as u64, evo["n"].as_u64().expect("n"), "{what}: n");
    for (name, v) in [
        ("rmse", ours.rmse),
        ("mean", ours.mean),
        ("median", ours.median),
        ("max", ours.max),
    ] {
        let e = evo[name].as_f64().expect("number");
        assert!(
            (v - e).abs() <= 1e-9 * e.abs().max(1e-3),
            "{what} {name}: ours {v}, evo {e}"
        );
    }
}

#[test]
fn ape_and_rpe_equal_evo() {
    let (_, truth) = read_tum(1, "truth.tum");
    let (_, est) = read_tum(1, "estimate.tum");
    let evo = expected();
    let o = Options {
        rpe_window_m: Some(evo["rpe_window_m"].as_f64().expect("window")),
        ..Options::default()
    };
    let e =
        evaluate(std::slice::from_ref(&truth), std::slice::from_ref(&est), &o).expect("evaluate");
    let r = &e.robots[0];
    assert_stats(
        &r.summary.position_m,
        &evo["ape_translation_m"],
        "APE translation",
    );
    assert_stats(
        &r.summary.heading_rad,
        &evo["ape_rotation_rad"],
        "APE rotation",
    );
    let rpe = r.rpe.expect("rpe");
    assert_stats(
        &rpe.translation_m,
        &evo["rpe_translation_m"],
        "RPE translation",
    );
    assert_stats(&rpe.rotation_rad, &evo["rpe_rotation_rad"], "RPE rotation");
    let length = evo["path_length_m"].as_f64().expect("length");
    assert!((truth.length() - length).abs() < 1e-9, "path length");
    assert!((r.distance_m - length).abs() < 1e-9, "distance travelled");

    let aligned = evaluate(
        &[truth],
        &[est],
        &Options {
            align: true,
            ..Options::default()
        },
    )
    .expect("aligned");
    assert_stats(
        &aligned.robots[0].summary.position_m,
        &evo["ape_translation_aligned_m"],
        "aligned APE translation",
    );
}

/// What the writer prints for the poses read from a file evo read is that file, line for
/// line and number for number (the quaternion recomputed from the heading may differ in the
/// last bit).
#[test]
fn the_writer_reproduces_the_files_evo_read() {
    for name in ["truth.tum", "estimate.tum"] {
        let (text, traj) = read_tum(1, name);
        let poses: Vec<(f64, Se2)> = traj.samples().iter().map(|s| (s.t, s.pose)).collect();
        let ours = tum::write(&poses);
        assert_eq!(ours.lines().count(), text.lines().count(), "{name}");
        for (a, b) in ours.lines().zip(text.lines()) {
            if a.starts_with('#') {
                assert_eq!(a, b);
                continue;
            }
            let parse = |l: &str| -> Vec<f64> {
                l.split(' ').map(|v| v.parse().expect("number")).collect()
            };
            let (x, y) = (parse(a), parse(b));
            assert_eq!(x.len(), 8);
            assert_eq!(x[..6], y[..6], "{name}: {a} / {b}");
            assert!(
                (x[6] - y[6]).abs() < 1e-15 && (x[7] - y[7]).abs() < 1e-15,
                "{a} / {b}"
            );
        }
    }
}

#[test]
fn chi2_bounds_match_the_tables() {
    // χ²(3) 2.5 % and 97.5 % points: 0.2158 and 9.348 (e.g. Abramowitz & Stegun, table 26.8).
    let (lo, hi) = chi2_bounds(3, 0.95, 1.0).expect("bounds");
    assert!(
        (lo - 0.2158).abs() < 5e-5 && (hi - 9.348).abs() < 5e-4,
        "{lo} {hi}"
    );
    // Average NEES of 50 three-dimensional errors: χ²(150)/50, 2.5 % and 97.5 % points
    // 117.98 and 185.80 (Bar-Shalom et al. 2001, sec. 5.4.2's 95 % region [2.36, 3.72]).
    let (lo, hi) = chi2_bounds(150, 0.95, 50.0).expect("bounds");
    assert!(
        (lo - 2.3596).abs() < 1e-3 && (hi - 3.7160).abs() < 1e-3,
        "{lo} {hi}"
    );
    assert!(matches!(
        chi2_bounds(3, 1.0, 1.0),
        Err(EvalError::Invalid { .. })
    ));
}

#[test]
fn nees_is_the_mahalanobis_distance() {
    // Diagonal covariance: NEES = Σ eᵢ²/σᵢ².
    let p = Matrix3::from_diagonal(&Vector3::new(0.04, 0.01, 1e-4));
    let e = Vector3::new(0.2, -0.1, 0.01);
    let v = nees(&e, &p).expect("pd");
    assert!((v - (1.0 + 1.0 + 1.0)).abs() < 1e-12, "{v}");
    // A correlated covariance, against the explicit inverse.
    let p = Matrix3::new(0.04, 0.01, 0.001, 0.01, 0.03, -0.002, 0.001, -0.002, 0.01);
    let direct = (e.transpose() * p.try_inverse().expect("invertible") * e)[(0, 0)];
    assert!((nees(&e, &p).expect("pd") - direct).abs() < 1e-10);
    // Not positive definite: no NEES.
    assert!(nees(&e, &Matrix3::zeros()).is_none());
}

/// The position and heading parts, by hand: position block `[[4, 1], [1, 2]]` has inverse
/// `[[2, −1], [−1, 4]]/7`, so `(1, 2)` gives `(2 − 4 + 16)/7 = 2`; the heading `0.1²/0.04 = 0.25`.
/// Through `evaluate`, every pose erring so: averages 2 and 0.25, of 2 and 1 degrees of freedom,
/// and their per-pose bounds χ²(2) 0.0506-7.378 and χ²(1) 0.000982-5.024 (tables).
#[test]
fn nees_splits_into_position_and_heading() {
    let e = Vector3::new(1.0, 2.0, 0.1);
    let p = Matrix3::new(4.0, 1.0, 0.2, 1.0, 2.0, 0.1, 0.2, 0.1, 0.04);
    assert!((nees_position(&e, &p).expect("pd") - 2.0).abs() < 1e-12);
    assert!((nees_heading(&e, &p).expect("positive") - 0.25).abs() < 1e-12);
    assert!(nees_heading(&e, &Matrix3::zeros()).is_none());
    let truth: Vec<Sample> = (0..20)
        .map(|i| Sample::new(f64::from(i), Se2::new(0.3 * f64::from(i), 0.0, 0.0)))
        .collect();
    let estimate: Vec<Sample> = truth
        .iter()
        .map(|s| Sample {
            t: s.t,
            pose: Se2::new(s.pose.x + e.x, s.pose.y + e.y, s.pose.theta + e.z),
            covariance: Some(p),
        })
        .collect();
    let truth = Trajectory::new(1, truth).expect("truth");
    let estimate = Trajectory::new(1, estimate).expect("estimate");
    let ev = evaluate(&[truth], &[estimate], &Options::default()).expect("evaluate");
    let pos = ev.team.nees_position.expect("position NEES");
    let head = ev.team.nees_heading.expect("heading NEES");
    assert_eq!((pos.dof, head.dof, pos.n), (2, 1, 20));
    assert!((pos.mean - 2.0).abs() < 1e-9 && (head.mean - 0.25).abs() < 1e-9);
    assert!((pos.pose_bounds.0 - 0.0506).abs() < 1e-4 && (pos.pose_bounds.1 - 7.378).abs() < 1e-3);
    assert!(
        (head.pose_bounds.0 - 0.000982).abs() < 1e-6 && (head.pose_bounds.1 - 5.024).abs() < 1e-3
    );
    assert_eq!(head.verdict, Verdict::Conservative);
}

#[test]
fn verdicts_follow_the_average() {
    let s = NeesStats::of(&[3.0; 50], 0.95).expect("ok").expect("some");
    assert_eq!(s.verdict, Verdict::Consistent);
    assert_eq!(s.fraction_inside, 1.0);
    let s = NeesStats::of(&[4.0; 50], 0.95).expect("ok").expect("some");
    assert_eq!(s.verdict, Verdict::Overconfident);
    let s = NeesStats::of(&[2.0; 50], 0.95).expect("ok").expect("some");
    assert_eq!(s.verdict, Verdict::Conservative);
    assert!(NeesStats::of(&[], 0.95).expect("ok").is_none());
}

#[test]
fn truth_is_interpolated_only_between_close_samples() {
    let truth = Trajectory::new(
        2,
        vec![
            Sample::new(0.0, Se2::new(0.0, 0.0, 3.0)),
            Sample::new(0.02, Se2::new(0.02, 0.0, -3.0)),
            Sample::new(1.0, Se2::new(1.0, 0.0, 0.0)),
        ],
    )
    .expect("truth");
    // Halfway between headings 3 and −3 rad is ±π (the shorter arc), not 0.
    let (p, d) = truth.at(0.01, 0.02).expect("inside");
    assert!((p.x - 0.01).abs() < 1e-12 && (d - 0.01).abs() < 1e-12);
    assert!(
        (p.theta.abs() - std::f64::consts::PI).abs() < 1e-9,
        "{}",
        p.theta
    );
    // A gap longer than max_dt_s on either side: no truth.
    assert!(truth.at(0.5, 0.02).is_none());
    assert!(truth.at(-0.001, 1.0).is_none());
    // Exact times always match.
    assert!(truth.at(1.0, 0.0).is_some());
}

#[test]
fn bad_input_is_named() {
    let err = tum::read("# c\n1 2 3 0 0 0 0 1\n2 2 x 0 0 0 0 1\n").expect_err("bad");
    assert_eq!(
        err,
        EvalError::Parse {
            line: 3,
            field: "ty",
            reason: "not a finite number: 'x'".into()
        }
    );
    let err = tum::read("1 2 3 0 0 0\n").expect_err("short");
    assert!(
        matches!(
            err,
            EvalError::Parse {
                line: 1,
                field: "qz",
                ..
            }
        ),
        "{err}"
    );
    let err = tum::read("1 2 3 0 0 0 0 0\n").expect_err("zero quaternion");
    assert!(err.to_string().contains("zero"), "{err}");
    let twice = vec![
        Sample::new(1.0, Se2::identity()),
        Sample::new(1.0, Se2::identity()),
    ];
    assert!(Trajectory::new(1, twice).is_err());
    let one = Trajectory::new(1, vec![Sample::new(0.0, Se2::identity())]).expect("one");
    let other = Trajectory::new(3, vec![Sample::new(0.0, Se2::identity())]).expect("one");
    let err =
        evaluate(std::slice::from_ref(&one), &[other], &Options::default()).expect_err("no truth");
    assert!(err.to_string().contains("robot 3"), "{err}");
    let late = Trajectory::new(1, vec![Sample::new(5.0, Se2::identity())]).expect("one");
    assert!(evaluate(&[one], &[late], &Options::default()).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    /// Estimates that are the truth moved rigidly by `g⁻¹` are aligned back exactly by `g`,
    /// and a heading read back from TUM is the heading written, near ±π too.
    #[test]
    fn alignment_undoes_a_rigid_motion(
        x in -50.0..50.0f64, y in -50.0..50.0f64, th in -3.1..3.1f64,
        pts in proptest::collection::vec((-10.0..10.0f64, -10.0..10.0f64, -3.2..3.2f64), 3..30),
    ) {
        let g = Se2::new(x, y, th);
        let truth: Vec<Se2> = pts.iter().map(|p| Se2::new(p.0, p.1, p.2)).collect();
        let est: Vec<Se2> = truth.iter().map(|p| g.inverse().compose(p)).collect();
        let pairs: Vec<([f64; 2], [f64; 2])> =
            est.iter().zip(&truth).map(|(e, t)| ([e.x, e.y], [t.x, t.y])).collect();
        let spread = pairs.iter().any(|p| (p.0[0] - pairs[0].0[0]).hypot(p.0[1] - pairs[0].0[1]) > 1e-3);
        prop_assume!(spread);
        let found = align_se2(&pairs).expect("align");
        prop_assert!((found.x - g.x).abs() < 1e-8 && (found.y - g.y).abs() < 1e-8);
        prop_assert!(twobot_geom::wrap_angle(found.theta - g.theta).abs() < 1e-9);
        let text = tum::write(&truth.iter().enumerate().map(|(k, p)| (k as f64, *p)).collect::<Vec<_>>());
        let back = tum::read(&text).expect("read");
        for (a, b) in truth.iter().zip(&back) {
            prop_assert!(twobot_geom::wrap_angle(a.theta - b.1.theta).abs() < 1e-12);
            prop_assert_eq!(a.x, b.1.x);
        }
    }
}
