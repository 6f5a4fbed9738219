//! Argument helpers shared by the subcommands.

use anyhow::Result;
use twobot_geom::{MeasurementNoise, Robot, Se2};

use crate::io::input_err;

/// Parses `ROBOT:X,Y,THETA_DEG` for any robot id ≥ 1, e.g. `3:6,-8,90`.
pub fn parse_initial_any(s: &str) -> Result<(u32, Se2)> {
    let bad = |why: &str| {
        input_err(format!(
            "--initial '{s}': {why} (expected ROBOT:X,Y,THETA_DEG, e.g. 2:6,-8,90)"
        ))
    };
    let (robot, rest) = s.split_once(':').ok_or_else(|| bad("missing ':'"))?;
    let robot = robot
        .trim()
        .parse::<u32>()
        .ok()
        .filter(|r| *r >= 1)
        .ok_or_else(|| bad("the robot must be a whole number ≥ 1"))?;
    let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad("need three numbers"));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(&format!("'{p}' is not a finite number")))?;
    }
    Ok((robot, Se2::new(v[0], v[1], v[2].to_radians())))
}

/// Parses `ROBOT:X,Y,THETA_DEG` for robot 1 or 2, e.g. `2:6,-8,90`.
pub fn parse_initial(s: &str) -> Result<(Robot, Se2)> {
    let (n, pose) = parse_initial_any(s)?;
    let robot = Robot::from_number(i64::from(n)).map_err(|_| {
        input_err(format!(
            "--initial '{s}': robot must be 1 or 2 (expected ROBOT:X,Y,THETA_DEG, e.g. 2:6,-8,90)"
        ))
    })?;
    Ok((robot, pose))
}

/// Initial poses of both robots: `0,0,0` unless given; a robot given twice is an error.
/// The two robots' initial poses from `--initial` values; a robot without one is `None`.
pub fn initial_poses(specs: &[String]) -> Result<[Option<Se2>; 2]> {
    let mut poses = [None; 2];
    for s in specs {
        let (robot, pose) = parse_initial(s)?;
        if poses[robot.index()].replace(pose).is_some() {
            return Err(input_err(format!(
                "--initial given twice for robot {robot}"
            )));
        }
    }
    Ok(poses)
}

/// `n` finite numbers separated by commas, the value of flag `flag` (e.g. `--start 1,2,90`).
pub fn numbers(flag: &str, s: &str, n: usize) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| {
            input_err(format!(
                "{flag} '{s}': expected {n} finite numbers separated by commas"
            ))
        })?;
    if v.len() != n {
        return Err(input_err(format!(
            "{flag} '{s}': expected {n} numbers, got {}",
            v.len()
        )));
    }
    Ok(v)
}

/// [`numbers`], each positive (standard deviations).
pub fn positive_numbers(flag: &str, s: &str, n: usize) -> Result<Vec<f64>> {
    let v = numbers(flag, s, n)?;
    if v.iter().any(|x| *x <= 0.0) {
        return Err(input_err(format!(
            "{flag} '{s}': every value must be positive"
        )));
    }
    Ok(v)
}

/// The sensor noise from `--sigma-d` (fraction of range) and `--sigma-alpha-deg`.
pub fn noise(sigma_d: f64, sigma_alpha_deg: f64) -> Result<MeasurementNoise> {
    if !(sigma_d.is_finite() && sigma_d >= 0.0) {
        return Err(input_err(format!(
            "--sigma-d must be a non-negative fraction of range (0.01 = 1 %), got {sigma_d}"
        )));
    }
    if !(sigma_alpha_deg.is_finite() && sigma_alpha_deg >= 0.0) {
        return Err(input_err(format!(
            "--sigma-alpha-deg must be a non-negative angle in degrees, got {sigma_alpha_deg}"
        )));
    }
    MeasurementNoise::new(sigma_d, sigma_alpha_deg.to_radians())
        .map_err(|e| input_err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_pose_parsing() {
        let (r, p) = parse_initial("2:6,-8,90").unwrap();
        assert_eq!(r, Robot::Two);
        assert!((p.x - 6.0).abs() < 1e-12 && (p.y + 8.0).abs() < 1e-12);
        assert!((p.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        for bad in ["3:0,0,0", "1:0,0", "1-0,0,0", "1:a,0,0", "1:0,0,inf"] {
            assert!(parse_initial(bad).is_err(), "{bad}");
        }
        assert!(initial_poses(&["1:0,0,0".into(), "1:1,1,1".into()]).is_err());
        assert!(noise(-0.1, 1.0).is_err() && noise(0.1, f64::NAN).is_err());
    }
}
