//! Integration tests of the Monte Carlo engine and the analytic covariance.

use proptest::prelude::*;
use twobot_geom::{StepMeasurement, localize};
use twobot_mc::{
    Advance, HistogramSpec, McConfig, McError, MeasurementNoise, Methods, Path, PathSpec, PathStep,
    Robot, Se2, Shape, analytic, run,
};

fn noise(sd: f64, sa_deg: f64) -> MeasurementNoise {
    MeasurementNoise::new(sd, sa_deg.to_radians()).expect("valid noise")
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}

#[test]
fn identical_for_a_seed_whatever_the_thread_count() {
    let path = PathSpec::thesis_straight(Advance::Alternating)
        .generate()
        .expect("path");
    let cfg = McConfig {
        samples: 5 * twobot_mc::CHUNK + 17,
        seed: 42,
        methods: Methods::BOTH,
        histogram: Some(HistogramSpec {
            bins: 16,
            half_width_sigmas: 3.0,
        }),
        cloud: 1500,
    };
    let n = noise(0.02, 0.5);
    let one = in_pool(1, || run(&path, &n, &cfg)).expect("run");
    let two = in_pool(2, || run(&path, &n, &cfg)).expect("run");
    let three = in_pool(3, || run(&path, &n, &cfg)).expect("run");
    assert_eq!(one, two);
    assert_eq!(one, three);
    let other_seed = run(&path, &n, &McConfig { seed: 43, ..cfg }).expect("run");
    assert_ne!(one, other_seed);
    let last = one.steps.last().expect("steps");
    let fo = last.first_order.as_ref().expect("first-order");
    assert_eq!(fo.cloud.len(), 1500);
    let h = fo.histogram.as_ref().expect("histogram");
    let inside: u64 = h.counts.iter().map(|&c| u64::from(c)).sum();
    assert_eq!(inside + h.outside, cfg.samples as u64);
}

#[test]
fn single_method_runs_match_the_both_run_on_the_same_draws() {
    let path = PathSpec::thesis_straight(Advance::Parallel)
        .generate()
        .expect("path");
    let n = noise(0.05, 1.0);
    let both = run(&path, &n, &McConfig::new(3000, 9)).expect("run");
    let exact = run(
        &path,
        &n,
        &McConfig {
            methods: Methods::EXACT,
            ..McConfig::new(3000, 9)
        },
    )
    .expect("run");
    let first = run(
        &path,
        &n,
        &McConfig {
            methods: Methods::FIRST_ORDER,
            ..McConfig::new(3000, 9)
        },
    )
    .expect("run");
    for k in 0..path.len() {
        assert_eq!(both.steps[k].exact, exact.steps[k].exact);
        assert_eq!(both.steps[k].first_order, first.steps[k].first_order);
        assert!(exact.steps[k].first_order.is_none() && first.steps[k].exact.is_none());
    }
}

/// Table 5.2 (thesis, first-order MC, N = 10,000): total, advancing (σ_y) and perpendicular (σ_x)
/// standard deviations after 200 m, columns parallel, alternating, following; rows the four sensor
/// settings of Table 5.1. Geometries: see `PathSpec::thesis_straight`.
/// `((σ_d, σ_α in degrees), [[total; 3], [advancing σ_y; 3], [perpendicular σ_x; 3]])`.
type TableRow = ((f64, f64), [[f64; 3]; 3]);

// 3.14 m is a thesis value (σ_d = 5 %, following, advancing), not an approximation of π.
#[allow(clippy::approx_constant)]
const TABLE_5_2: [TableRow; 4] = [
    (
        (0.01, 0.1),
        [
            [1.51, 1.49, 1.51],
            [0.404, 0.403, 0.631],
            [1.46, 1.43, 1.37],
        ],
    ),
    (
        (0.05, 0.1),
        [[2.86, 2.66, 3.43], [1.97, 1.99, 3.14], [2.08, 1.77, 1.38]],
    ),
    (
        (0.02, 0.5),
        [[7.23, 7.16, 6.97], [0.836, 0.840, 1.26], [7.18, 7.11, 6.86]],
    ),
    (
        (0.05, 1.0),
        [[14.3, 14.4, 14.1], [2.06, 2.08, 3.17], [14.2, 14.2, 13.8]],
    ),
];

#[test]
fn table_5_2_straight_path_within_2_5_percent() {
    let advances = [Advance::Parallel, Advance::Alternating, Advance::Following];
    let mut worst: f64 = 0.0;
    for ((sd, sa), cells) in TABLE_5_2 {
        for (col, adv) in advances.iter().enumerate() {
            let path = PathSpec::thesis_straight(*adv).generate().expect("path");
            let cfg = McConfig {
                methods: Methods::FIRST_ORDER,
                ..McConfig::new(10_000, 2020)
            };
            let res = run(&path, &noise(sd, sa), &cfg).expect("run");
            let st = &res.steps[24].first_order.as_ref().expect("fo").stats;
            for (row, ours) in [st.sigma_total(), st.sigma_y(), st.sigma_x()]
                .into_iter()
                .enumerate()
            {
                let thesis = cells[row][col];
                let rel = (ours / thesis - 1.0).abs();
                worst = worst.max(rel);
                assert!(
                    rel < 0.025,
                    "σ_d={sd} σ_α={sa}° {adv} quantity {row}: ours {ours:.4} thesis {thesis}"
                );
            }
        }
    }
    eprintln!(
        "Table 5.2 worst relative difference: {:.2} %",
        worst * 100.0
    );
}

#[test]
fn first_order_mc_converges_to_the_analytic_covariance_for_any_mover_sequence() {
    // A path where robot 2 moves three times in a row, then robot 1 twice, with turns.
    let poses = [
        (Robot::Two, Se2::new(5.0, 3.0, 0.3)),
        (Robot::Two, Se2::new(8.0, -2.0, -0.4)),
        (Robot::Two, Se2::new(9.0, 1.0, 1.2)),
        (Robot::One, Se2::new(14.0, 6.0, 0.1)),
        (Robot::One, Se2::new(12.0, -4.0, 2.0)),
        (Robot::Two, Se2::new(20.0, 0.0, 0.0)),
    ];
    let path = Path::new(
        [Se2::identity(), Se2::new(-3.0, 0.0, 0.0)],
        poses
            .iter()
            .map(|&(mover, pose)| PathStep { mover, pose })
            .collect(),
    )
    .expect("path");
    let n = noise(0.03, 0.8);
    let samples = 40_000;
    let res = run(&path, &n, &McConfig::new(samples, 5)).expect("run");
    for s in &res.steps {
        let fo = &s.first_order.as_ref().expect("fo").stats;
        let an = &s.analytic;
        // Each entry within 4 standard errors: se(Σ_ij) ≈ √((Σ_ii Σ_jj + Σ_ij²)/N).
        for i in 0..3 {
            for j in 0..3 {
                let a = an.covariance[(i, j)];
                let se = ((an.covariance[(i, i)] * an.covariance[(j, j)] + a * a) / samples as f64)
                    .sqrt();
                let d = fo.covariance[(i, j)] - a;
                assert!(
                    d.abs() < 4.0 * se + 1e-15,
                    "step {} ({i},{j}): mc {} analytic {a}",
                    s.step,
                    fo.covariance[(i, j)]
                );
            }
            let se_mean = (an.covariance[(i, i)] / samples as f64).sqrt();
            assert!(fo.mean_error[i].abs() < 4.5 * se_mean + 1e-15);
        }
    }
}

#[test]
fn eq42_heading_sigma_and_fig_5_3_exact_vs_first_order() {
    let path = PathSpec::thesis_straight(Advance::Parallel)
        .generate()
        .expect("path");
    // Eq. 42: σ_θ = √(2n) σ_α (both methods: heading is linear in the bearings).
    let res = run(&path, &noise(0.02, 0.5), &McConfig::new(20_000, 3)).expect("run");
    for s in &res.steps {
        let expect = (2.0 * s.step as f64).sqrt() * 0.5f64.to_radians();
        for m in [&s.exact, &s.first_order] {
            let got = m.as_ref().expect("method").stats.sigma_theta();
            assert!(
                (got / expect - 1.0).abs() < 0.025,
                "step {}: {got} vs {expect}",
                s.step
            );
        }
        assert!((s.analytic.sigma_theta() / expect - 1.0).abs() < 1e-12);
    }
    // Fig. 5.3: for σ_α ≤ 0.5° the two methods differ by < 0.1 % of the 200 m travelled.
    for sa in [0.1, 0.3, 0.5] {
        let res = run(&path, &noise(0.02, sa), &McConfig::new(10_000, 4)).expect("run");
        let d = res.steps[24]
            .difference
            .expect("both ran")
            .thesis_error_bar();
        assert!(d / 200.0 < 1e-3, "σ_α = {sa}°: {d} m");
    }
    // ... and the difference grows with σ_α (≈ 1.5 % of 200 m at 2°).
    let res = run(&path, &noise(0.02, 2.0), &McConfig::new(10_000, 4)).expect("run");
    let d2 = res.steps[24]
        .difference
        .expect("both ran")
        .thesis_error_bar();
    assert!(d2 / 200.0 > 5e-3 && d2 / 200.0 < 3e-2, "σ_α = 2°: {d2} m");
}

/// A 12-step 'S' path, alternating, 100 m, lanes 5 m apart.
fn s_path() -> Path {
    PathSpec {
        shape: Shape::S,
        advance: Advance::Alternating,
        steps: 12,
        length: 100.0,
        spacing: 5.0,
    }
    .generate()
    .expect("path")
}

#[test]
fn exact_method_equals_chained_localization_of_perturbed_measurements() {
    // The exact method's statistics against an independent simulation: the path's true
    // measurements perturbed here (r by σ_d·r, each bearing by σ_α, Gaussian, another
    // generator stream) and chained by twobot-geom's localize(). N = 20 000 each: the
    // variances' standard error is √(2/N) ≈ 1 % per estimate, so 6 % is over 4 σ of their
    // difference; the means agree within 4 standard errors.
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let path = s_path();
    let (sd, sa) = (0.02, 0.5f64.to_radians());
    let n = 20_000;
    let res = run(&path, &noise(0.02, 0.5), &McConfig::new(n, 1)).expect("run");
    let last = path.steps().len() - 1;
    let truth = path.steps()[last].pose;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(77);
    let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
    let errors: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let steps: Vec<twobot_geom::Step> = path
                .measurements()
                .iter()
                .map(|st| {
                    let m = st.measurement;
                    let r = m.r() * (1.0 + sd * z());
                    let m = StepMeasurement::new(r, m.alpha_s() + sa * z(), m.alpha_t() + sa * z())
                        .expect("r stays positive at σ_d = 2 %");
                    twobot_geom::Step::new(st.mover, m)
                })
                .collect();
            let e = localize(path.initial(), &steps)[last].error_from(&truth);
            [e[0], e[1], e[2]]
        })
        .collect();
    let mean: Vec<f64> = (0..3)
        .map(|i| errors.iter().map(|e| e[i]).sum::<f64>() / n as f64)
        .collect();
    let cov = |i: usize, j: usize| {
        errors
            .iter()
            .map(|e| (e[i] - mean[i]) * (e[j] - mean[j]))
            .sum::<f64>()
            / (n - 1) as f64
    };
    let exact = res.steps[last].exact.as_ref().expect("exact").stats;
    for (i, &m) in mean.iter().enumerate() {
        let var = cov(i, i);
        let rel = exact.covariance[(i, i)] / var - 1.0;
        assert!(
            rel.abs() < 0.06,
            "variance {i}: MC {} vs independent {var}",
            exact.covariance[(i, i)]
        );
        let se = (var / n as f64).sqrt();
        assert!(
            (exact.mean_error[i] - m).abs() < 4.0 * se * 2f64.sqrt(),
            "mean {i}"
        );
    }
    // The position correlation too (an S path correlates x and y).
    let rho = |c: &dyn Fn(usize, usize) -> f64| c(0, 1) / (c(0, 0) * c(1, 1)).sqrt();
    let rho_mc = rho(&|i, j| exact.covariance[(i, j)]);
    assert!(
        (rho_mc - rho(&cov)).abs() < 0.03,
        "ρ_xy {rho_mc} vs {}",
        rho(&cov)
    );
}

#[test]
fn noise_free_runs_reproduce_the_truth() {
    let path = s_path();
    let res = run(&path, &noise(0.0, 0.0), &McConfig::new(2, 1)).expect("run");
    for s in &res.steps {
        for m in [&s.exact, &s.first_order] {
            let st = m.as_ref().expect("method").stats;
            assert!(st.mean_error.amax() < 1e-9 && st.covariance.amax() < 1e-18);
        }
    }
    let est = localize(path.initial(), path.measurements());
    for (e, s) in est.iter().zip(path.steps()) {
        assert!(e.error_from(&s.pose).amax() < 1e-9);
    }
}

#[test]
fn bad_runs_are_rejected() {
    let path = PathSpec::thesis_straight(Advance::Parallel)
        .generate()
        .expect("path");
    let n = noise(0.01, 0.1);
    assert_eq!(
        run(&path, &n, &McConfig::new(1, 0)),
        Err(McError::TooFewSamples(1))
    );
    let none = McConfig {
        methods: Methods {
            exact: false,
            first_order: false,
        },
        ..McConfig::new(10, 0)
    };
    assert_eq!(run(&path, &n, &none), Err(McError::NoMethod));
    let bad_hist = McConfig {
        histogram: Some(HistogramSpec {
            bins: 0,
            half_width_sigmas: 3.0,
        }),
        ..McConfig::new(10, 0)
    };
    assert!(matches!(
        run(&path, &n, &bad_hist),
        Err(McError::InvalidSpec { .. })
    ));
    let coincident = Path::new(
        [Se2::identity(), Se2::new(1.0, 0.0, 0.0)],
        vec![PathStep {
            mover: Robot::Two,
            pose: Se2::identity(),
        }],
    );
    assert!(matches!(coincident, Err(McError::Step { step: 1, .. })));
    assert_eq!(
        Path::new([Se2::identity(); 2], vec![]),
        Err(McError::EmptyPath)
    );
}

fn arb_alternating() -> impl Strategy<Value = Vec<StepMeasurement>> {
    prop::collection::vec((0.5..30.0f64, -3.1..3.1f64, -3.1..3.1f64), 1..30).prop_map(|v| {
        v.into_iter()
            .map(|(r, a, b)| StepMeasurement::new(r, a, b).expect("valid"))
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Appendix A's closed forms (eq. 42-45, implemented term by term) equal the propagated
    /// covariance on strictly alternating paths.
    #[test]
    fn propagation_equals_eq_43_45(ms in arb_alternating(), sd in 0.0..0.1f64, sa in 0.0..0.03f64) {
        let n = MeasurementNoise::new(sd, sa).expect("valid");
        let steps: Vec<twobot_geom::Step> = ms.iter().enumerate().map(|(i, m)| {
            twobot_geom::Step::new(if i % 2 == 0 { Robot::Two } else { Robot::One }, *m)
        }).collect();
        let truth = localize([Se2::identity(), Se2::new(2.0, 2.0, 0.0)], &steps);
        let path = Path::new(
            [Se2::identity(), Se2::new(2.0, 2.0, 0.0)],
            steps.iter().zip(&truth).map(|(s, p)| PathStep { mover: s.mover, pose: *p }).collect(),
        ).expect("path");
        let cov = analytic::covariances(&path, &n);
        let closed = analytic::thesis_closed_form(&ms, &n);
        for (c, t) in cov.iter().zip(&closed) {
            for (i, sigma) in t.iter().enumerate() {
                let ours = c[(i, i)].sqrt();
                prop_assert!((ours - sigma).abs() <= 1e-9 * (1.0 + sigma), "{i}: {ours} vs {sigma}");
            }
        }
    }
}

#[test]
fn variance_coefficients_rebuild_the_covariance() {
    let path = PathSpec {
        shape: Shape::Square,
        advance: Advance::Parallel,
        steps: 16,
        length: 120.0,
        spacing: 4.0,
    }
    .generate()
    .expect("path");
    let n = noise(0.04, 0.7);
    let cov = analytic::covariances(&path, &n);
    let coef = analytic::variance_coefficients(&path);
    for (c, (a, b)) in cov.iter().zip(coef) {
        let rebuilt = a * n.sigma_d().powi(2) + b * n.sigma_alpha().powi(2);
        assert!((c - rebuilt).amax() < 1e-12 * (1.0 + c.amax()));
    }
}
