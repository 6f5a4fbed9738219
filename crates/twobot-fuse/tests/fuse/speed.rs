//! Odometry speed scales estimated with the smoother: on a leapfrog whose odometry overstates
//! one robot's motion and understates another's, the scales and the true poses come back.

use twobot_fuse::{SolveOptions, SpeedOptions, StepLog, Team, TeamSensors};
use twobot_geom::Se2;

#[test]
fn speed_scales_and_true_poses_come_back_from_exact_readings() {
    let team = Team::straight_leapfrog(3, 45, 6.0, 6.0);
    let sensors = TeamSensors {
        sigma_d: 0.02,
        sigma_alpha: 0.5f64.to_radians(),
        mover_range: true,
        odometry_per_sqrt_m: Some([0.05, 0.05, 0.01]),
    };
    let mut log = StepLog::from_team(&team, &sensors, false).unwrap();
    // Robot 2 truly drives 0.9 of what its odometry says, robot 3 1.05 of it.
    let truth_scale = |r: u32| match r {
        2 => 0.9,
        3 => 1.05,
        _ => 1.0,
    };
    for step in &mut log.steps {
        for o in &mut step.odometry {
            let s = truth_scale(o.robot);
            o.delta = Se2::new(o.delta.x / s, o.delta.y / s, o.delta.theta);
        }
    }
    let o = SolveOptions::default();
    let truth = team.poses();
    let worst = |sm: &twobot_fuse::Smoothed| {
        let mut e: f64 = 0.0;
        for (k, poses) in truth.iter().enumerate() {
            for (i, t) in poses.iter().enumerate() {
                let (_, p, _) = sm.at(i as u32 + 1, k).unwrap();
                e = e.max((p.x - t.x).hypot(p.y - t.y));
            }
        }
        e
    };
    // Without the scales the smoother compromises between the readings and the odometry.
    let plain = log.smooth(&o).unwrap();
    assert!(worst(&plain) > 0.05, "{}", worst(&plain));
    let (sm, found) = log
        .smooth_estimating_speed(
            &[],
            &[],
            &o,
            &SpeedOptions {
                max_rounds: 30,
                tolerance: 1e-10,
                per_robot: true,
            },
        )
        .unwrap();
    assert!(found.residual <= 1e-10, "{found:?}");
    for &(r, s) in &found.scales {
        assert!(
            (s - truth_scale(r)).abs() < 1e-8,
            "robot {r}: {s} ({found:?})"
        );
    }
    assert!(worst(&sm) < 1e-6, "{}", worst(&sm));
    // The returned solve is the log with those scales.
    let again = log.with_speed_scales(&found.scales).smooth(&o).unwrap();
    assert!((again.solution.cost - sm.solution.cost).abs() < 1e-9);
}

#[test]
fn a_team_scale_comes_back_when_every_robot_shares_it() {
    let team = Team::straight_leapfrog(4, 40, 6.0, 6.0);
    let sensors = TeamSensors {
        sigma_d: 0.02,
        sigma_alpha: 0.5f64.to_radians(),
        mover_range: false,
        odometry_per_sqrt_m: Some([0.05, 0.05, 0.01]),
    };
    let mut log = StepLog::from_team(&team, &sensors, false).unwrap();
    for step in &mut log.steps {
        for o in &mut step.odometry {
            o.delta = Se2::new(o.delta.x / 0.93, o.delta.y / 0.93, o.delta.theta);
        }
    }
    let (sm, found) = log
        .smooth_estimating_speed(
            &[],
            &[],
            &SolveOptions::default(),
            &SpeedOptions {
                tolerance: 1e-10,
                max_rounds: 30,
                ..SpeedOptions::default()
            },
        )
        .unwrap();
    assert_eq!(found.scales.len(), 4, "{found:?}");
    for &(_, s) in &found.scales {
        assert!((s - 0.93).abs() < 1e-8, "{found:?}");
    }
    let (_, p, _) = sm.at(2, 40).unwrap();
    let t = team.poses()[40][1];
    assert!((p.x - t.x).hypot(p.y - t.y) < 1e-6, "{p:?} vs {t:?}");
}

#[test]
fn a_search_without_rounds_is_refused() {
    let team = Team::straight_leapfrog(2, 4, 6.0, 6.0);
    let sensors = TeamSensors {
        sigma_d: 0.02,
        sigma_alpha: 0.01,
        mover_range: false,
        odometry_per_sqrt_m: Some([0.05, 0.05, 0.01]),
    };
    let log = StepLog::from_team(&team, &sensors, false).unwrap();
    let err = log
        .smooth_estimating_speed(
            &[],
            &[],
            &SolveOptions::default(),
            &SpeedOptions {
                max_rounds: 0,
                tolerance: 1e-3,
                per_robot: false,
            },
        )
        .err()
        .expect("refused");
    assert!(err.to_string().contains("speed-scale"), "{err}");
}
