//! Agreement with an independent factor graph: GTSAM 4.3 (LevenbergMarquardt to 1e-15,
//! `Marginals`) on the same redundant graphs — 3 and 4 robots, the mover's range, odometry,
//! noisy measurements. Fixtures from `xtask/scripts/gtsam_fuse.py` (fixtures/fuse/).

use std::collections::BTreeMap;

use twobot_fuse::nalgebra::Matrix3;
use twobot_fuse::{
    LoggedObservation, LoggedOdometry, LoggedStep, Observation, ObservationNoise, SolveOptions,
    StepLog,
};
use twobot_geom::Se2;

fn fixture(name: &str) -> Vec<Vec<f64>> {
    let path = format!("{}/../../fixtures/fuse/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("fixture");
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse::<f64>().expect(l)).collect())
        .collect()
}

fn log(case: &str, n: u32) -> StepLog {
    let meas = fixture(&format!("{case}_meas.csv"));
    let odo = fixture(&format!("{case}_odo.csv"));
    let mut steps: BTreeMap<usize, LoggedStep> = BTreeMap::new();
    for (tag, r) in meas.iter().enumerate() {
        let step = r[0] as usize;
        let s = steps.entry(step).or_insert_with(|| LoggedStep {
            step,
            movers: vec![r[1] as u32],
            observations: Vec::new(),
            odometry: Vec::new(),
            landmarks: Vec::new(),
        });
        s.observations.push(LoggedObservation {
            observer: r[2] as u32,
            target: r[3] as u32,
            observation: Observation::RangeBearing {
                range: r[4],
                bearing: r[5].to_radians(),
            },
            noise: ObservationNoise::fixed(r[6], r[7].to_radians()),
            tag: tag as u64,
        });
    }
    for r in &odo {
        let s = steps.get_mut(&(r[0] as usize)).expect("odometry step");
        s.odometry.push(LoggedOdometry {
            robot: r[1] as u32,
            delta: Se2::new(r[2], r[3], r[4].to_radians()),
            covariance: Matrix3::from_diagonal(&twobot_fuse::nalgebra::Vector3::new(
                r[5] * r[5],
                r[6] * r[6],
                r[7].to_radians().powi(2),
            )),
            tag: 0,
        });
    }
    // Robot 1's initial pose is the reference; the others' are found from the measurements.
    let mut robots = vec![(1, Some(Se2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2)))];
    robots.extend((2..=n).map(|r| (r, None)));
    StepLog {
        robots,
        steps: steps.into_values().collect(),
    }
}

fn agree(case: &str, robots: u32) {
    let s = log(case, robots)
        .smooth(&SolveOptions::default())
        .expect("solve");
    let want = fixture(&format!("{case}_gtsam.csv"));
    let mut worst = (0.0f64, 0.0f64);
    for w in &want {
        let (robot, index) = (w[0] as u32, w[1] as usize);
        let (key, p, c) = s.at(robot, index).expect("pose");
        assert_eq!(key.index, index);
        worst.0 = worst.0.max((p.x - w[2]).abs()).max((p.y - w[3]).abs());
        worst.0 = worst.0.max(twobot_geom::wrap_angle(p.theta - w[4]).abs());
        if robot == 1 && index == 0 {
            continue; // GTSAM holds it by a 1e-9 prior, twobot exactly.
        }
        let g = [w[5], w[6], w[7], w[8], w[9], w[10]];
        let ours = [
            c[(0, 0)],
            c[(0, 1)],
            c[(0, 2)],
            c[(1, 1)],
            c[(1, 2)],
            c[(2, 2)],
        ];
        let scale = g[0].abs().max(g[3].abs()).max(g[5].abs());
        for (a, b) in ours.iter().zip(&g) {
            worst.1 = worst.1.max((a - b).abs() / scale);
        }
    }
    eprintln!(
        "{case}: poses within {:.1e}, covariances within {:.1e} of their scale",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-6, "{case}: poses differ by {:.3e}", worst.0);
    assert!(
        worst.1 < 1e-6,
        "{case}: covariances differ by {:.3e} of their scale",
        worst.1
    );
    assert!(
        s.solution.dof > 0 && s.solution.chi2 > 0.0,
        "a redundant, noisy case"
    );
}

#[test]
fn three_robots_agree_with_gtsam() {
    agree("three_robots", 3);
}

#[test]
fn four_robots_agree_with_gtsam() {
    agree("four_robots", 4);
}
