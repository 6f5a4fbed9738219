//! `twobot follow`: Table 7.8 defaults, trajectory following, bad input.

use super::*;

#[test]
fn follow_defaults_are_table_7_8_and_outputs_follow_the_contract() {
    let d = tmpdir();
    let o = twobot(
        &[
            "follow",
            "--rate",
            "2000",
            "--out",
            "series.csv",
            "--json",
            "sum.json",
            "--plot",
            "f.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("series.csv"));
    assert_eq!(
        h.join(","),
        "t_s,s_m,x_m,y_m,theta_deg,r_m,alpha_deg,phi_deg,e_r_m,e_phi,v_m_s,w_deg_s"
    );
    let last = &rows[rows.len() - 1];
    // Table 7.8's target: r_e = 21.2 m at α_e = 45° from the initial radius → (−14.99, 14.99).
    assert!(
        (num(&last[2]) + 14.99).abs() < 0.01 && (num(&last[3]) - 14.99).abs() < 0.01,
        "{last:?}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("sum.json")).expect("json"))
            .expect("json");
    for k in [
        "max_cross_track_m",
        "final_position_error_m",
        "settling_distance_m",
        "overshoot_pct",
        "peak_w_deg_s",
        "path_length_m",
        "saturated",
    ] {
        assert!(j.get(k).is_some(), "{k} missing");
    }
    let len = j["path_length_m"].as_f64().expect("number");
    assert!(j["max_cross_track_m"].as_f64().expect("number") <= 1e-4 * len);
    assert!(
        fs::read_to_string(d.path().join("f.svg"))
            .expect("svg")
            .contains("errors over distance")
    );
}

#[test]
fn follow_a_curved_trajectory_through_a_polynomial() {
    // A planner-like trajectory: a circular arc from (−15, 0) to (−15, 15) bulging away from the
    // stationary robot at the origin; headings counter-clockwise from +x.
    let d = tmpdir();
    let mut csv = String::from("t_s,x_m,y_m,theta_deg,v_m_s,w_deg_s\n");
    let (cx, cy, rad) = (-10.0f64, 7.5f64, 9.013878f64);
    let a0 = (0.0 - cy).atan2(-15.0 - cx);
    // The short way round, through x = −19 (angle π): clockwise about the centre.
    let a1 = (15.0 - cy).atan2(-15.0 - cx) - 2.0 * std::f64::consts::PI;
    for i in 0..=60 {
        let a = a0 + (a1 - a0) * f64::from(i) / 60.0;
        let (x, y) = (cx + rad * a.cos(), cy + rad * a.sin());
        let theta = (a - std::f64::consts::FRAC_PI_2).to_degrees(); // clockwise travel around (cx, cy)
        csv += &format!("{},{x},{y},{theta},1,0\n", f64::from(i) * 0.2);
    }
    fs::write(d.path().join("traj.csv"), csv).expect("write");
    let o = twobot(
        &[
            "follow",
            "--path",
            "traj.csv",
            "--poly-order",
            "6",
            "--rate",
            "2000",
            "--json",
            "s.json",
            "--out",
            "s.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("s.json")).expect("json"))
            .expect("json");
    assert_eq!(j["desired_path"], "polynomial");
    assert!(j["reached"].as_bool().expect("bool"));
    assert!(j["poly_residual_max_m"].as_f64().expect("number") < 0.01);
    assert!(j["final_position_error_m"].as_f64().expect("number") < 0.02);
    assert!(j["max_cross_track_m"].as_f64().expect("number") < 0.02);
}

#[test]
fn follow_bad_input_exits_2() {
    let d = tmpdir();
    fs::write(d.path().join("two.csv"), "x_m,y_m\n-15,0\n-14,3\n").expect("write");
    let runs: [(&[&str], &str); 6] = [
        (&["follow", "--start", "0,0,0"], "on the stationary robot"),
        (
            &["follow", "--start", "-15,0,0", "--target", "-15,0"],
            "equals the start",
        ),
        (
            &["follow", "--path", "two.csv", "--poly-order", "4"],
            "order 4 needs at least 5 points",
        ),
        (&["follow", "--start", "NaN,0,0"], "--start"),
        (&["follow", "--zeta", "1.5"], "--zeta"),
        (&["follow", "--target", "-15,0,5"], "--target"),
    ];
    for (args, expect) in runs {
        let o = twobot(&[args, &["--out", "o.csv"]].concat(), d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {msg}");
        assert!(msg.contains(expect), "{args:?}: {msg}");
        assert!(!d.path().join("o.csv").exists());
    }
}

/// A trajectory in the earlier format (`heading_deg`, clockwise from +y) is refused, naming the
/// file and the conversion, and nothing is written.
#[test]
fn follow_refuses_the_earlier_heading_column() {
    let d = tmpdir();
    fs::write(
        d.path().join("old.csv"),
        "t_s,x_m,y_m,heading_deg\n0,-15,0,0\n1,-10,5,30\n2,-5,8,45\n",
    )
    .expect("write");
    let o = twobot(&["follow", "--path", "old.csv", "--out", "s.csv"], d.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("old.csv") && e.contains("theta_deg = 90 − heading_deg"),
        "{e}"
    );
    assert!(!d.path().join("s.csv").exists());
}
