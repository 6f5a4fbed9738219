//! What real logs need: an outlier gated on its innovation before it can pull the estimate,
//! odometry never gated or down-weighted, node times giving every robot a pose, times a
//! rounding apart taken as one, and a standing robot's odometry staying invertible.

use std::collections::BTreeMap;

use twobot_fuse::odometry::{Command, VelocityNoise};
use twobot_fuse::{
    FilterOptions, Kernel, Observation, ObservationNoise, SolveOptions, TimeLog, TimedObservation,
};
use twobot_geom::Se2;

/// Two robots 1 m apart driving side by side along +x at 0.2 m/s for 10 s; robot 1 reads
/// robot 2's range and bearing twice a second (truth: 1 m at +90°), and once, at t = 5.05 s,
/// an outlier: 3.8 m at −170° (another barcode behind it, read as robot 2's).
fn log(outlier: bool) -> TimeLog {
    let commands: BTreeMap<u32, Vec<Command>> = [1, 2]
        .into_iter()
        .map(|r| {
            (
                r,
                vec![Command {
                    t_s: 0.0,
                    v_m_s: 0.2,
                    w_rad_s: 0.0,
                }],
            )
        })
        .collect();
    let noise = ObservationNoise::fixed(0.04, 0.8f64.to_radians());
    let mut observations: Vec<TimedObservation> = (1..20)
        .map(|k| TimedObservation {
            t_s: 0.5 * k as f64,
            observer: 1,
            target: 2,
            observation: Observation::RangeBearing {
                range: 1.0,
                bearing: std::f64::consts::FRAC_PI_2,
            },
            noise,
            tag: k,
        })
        .collect();
    if outlier {
        observations.push(TimedObservation {
            t_s: 5.05,
            observer: 1,
            target: 2,
            observation: Observation::RangeBearing {
                range: 3.8,
                bearing: -170f64.to_radians(),
            },
            noise,
            tag: 99,
        });
    }
    TimeLog {
        robots: vec![
            (1, Some(Se2::new(0.0, 0.0, 0.0))),
            (2, Some(Se2::new(0.0, 1.0, 0.0))),
        ],
        observations,
        landmarks: Vec::new(),
        commands,
        velocity_noise: Some(VelocityNoise::new(0.02, 2f64.to_radians())),
        start_s: Some(0.0),
        nodes_s: Vec::new(),
    }
}

fn worst_error(times: &[f64], est: &[twobot_fuse::FilterEstimate]) -> f64 {
    est.iter()
        .map(|e| {
            let t = times[e.step];
            let truth_y = if e.key.robot == 1 { 0.0 } else { 1.0 };
            (e.pose.x - 0.2 * t).hypot(e.pose.y - truth_y)
        })
        .fold(0.0, f64::max)
}

#[test]
fn an_outlier_is_gated_on_its_innovation_before_it_pulls() {
    let (steps, times) = log(true).to_steps().expect("steps");
    let o = FilterOptions {
        kernel: Kernel::Huber(1.345),
        gate: Some(0.999),
        ..FilterOptions::default()
    };
    let (est, stats) = steps.filter(&o).expect("filter");
    assert_eq!(stats.gated, vec![99], "{stats:?}");
    // Without the outlier the estimate is the same to rounding.
    let (clean, clean_times) = log(false).to_steps().expect("steps");
    let (est_clean, _) = clean.filter(&o).expect("filter");
    let a = worst_error(&times, &est);
    let b = worst_error(&clean_times, &est_clean);
    assert!(a < 0.02 && b < 0.02, "worst errors {a} m / {b} m");
    // The smoother started from the filter leaves the gated reading out.
    let s = steps
        .smooth_from_filter(&est, &stats.gated, &SolveOptions::default())
        .expect("smoother");
    assert!(s.graph.factors().all(|(_, tag)| tag != 99));
}

#[test]
fn nodes_give_every_robot_a_pose_and_near_times_are_one_step() {
    let mut l = log(false);
    l.observations.clear();
    // 0.5 s and a value a float rounding away from it: one node.
    l.nodes_s = vec![0.5, 0.5 + 1e-9, 1.0, 1.5];
    let (steps, times) = l.to_steps().expect("steps");
    assert_eq!(times.len(), 4, "{times:?}");
    for s in &steps.steps {
        assert_eq!(s.movers, vec![1, 2]);
        assert_eq!(s.odometry.len(), 2);
        for o in &s.odometry {
            // Invertible, with some sideways uncertainty although the model has no slip.
            let c = o.covariance;
            assert!(c.cholesky().is_some(), "{c}");
            assert!(c[(1, 1)] > 0.0);
        }
    }
    // Dead reckoning: the smoother on odometry alone puts the robots where they drove.
    let s = steps.smooth(&SolveOptions::default()).expect("smoother");
    let (_, p, c) = s.at(2, 3).expect("pose");
    assert!(
        (p.x - 0.3).abs() < 1e-9 && (p.y - 1.0).abs() < 1e-9,
        "{p:?}"
    );
    // σ_v² t along the track after 1.5 s, plus the slip term (a tenth of σ_v, both axes).
    let expected = 0.02f64.powi(2) * 1.5 * (1.0 + 0.1f64.powi(2));
    assert!((c[(0, 0)] - expected).abs() < 1e-12, "{c}");
}
