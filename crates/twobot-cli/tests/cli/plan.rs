//! `twobot plan`: scenario (a) and the file contract, bad scenarios.

use super::*;

#[test]
fn plan_scenario_a_contract_and_fusion_with_follow() {
    let d = tmpdir();
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plan/a.toml");
    let f = fixture.to_string_lossy().into_owned();
    let o = twobot(
        &[
            "plan",
            &f,
            "--intervals",
            "60",
            "--out",
            "traj.csv",
            "--json",
            "plan.json",
            "--plot",
            "plan.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("traj.csv"));
    assert_eq!(h.join(","), "t_s,x_m,y_m,theta_deg,v_m_s,w_deg_s");
    assert_eq!(rows.len(), 61);
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("plan.json")).expect("json"))
            .expect("json");
    assert_eq!(j["status"], "converged");
    // Scenario (a): independent CasADi + IPOPT reference t_f = 3.635 s (fixture header).
    let tf = j["t_f_s"].as_f64().expect("number");
    assert!((tf / 3.635 - 1.0).abs() < 0.01, "{tf}");
    for k in [
        "path_length_m",
        "iterations",
        "max_violation",
        "min_clearance_m",
        "solve_ms",
    ] {
        assert!(j.get(k).is_some(), "{k}");
    }
    assert!(j["min_clearance_m"].as_f64().expect("number") >= -1e-3);
    // The planner's trajectory followed by the polar controller at 5 m/s (sec. 7.3).
    let o = twobot(
        &[
            "follow",
            "--path",
            "traj.csv",
            "--stationary",
            "8,6",
            "--v",
            "5",
            "--poly-order",
            "6",
            "--rate",
            "2000",
            "--json",
            "f.json",
            "--out",
            "f.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let fj: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("f.json")).expect("json"))
            .expect("json");
    assert!(fj["reached"].as_bool().expect("bool"));
    assert!(fj["final_position_error_m"].as_f64().expect("number") < 0.05);
}

#[test]
fn plan_bad_scenarios_exit_2() {
    let d = tmpdir();
    let base = "[robot]\nposition = [0.0, 0.0]\ntheta_deg = 90.0\nv_max = 5.0\nw_max_deg_s = 22.5\n[stationary]\nposition = [8.0, 6.0]\n[visibility]\nr_max = 10.0\neps = 0.5\n[bounds]\nx = [-2.0, 10.0]\ny = [0.0, inf]\n";
    let cases: [(&str, &str); 3] = [
        ("[target]\nposition = [8.0, 17.0]\n", "visibility range"),
        (
            "[target]\nposition = [8.0, 16.0]\n[[ellipse]]\ncenter = [8.0, 15.5]\nsemi_axes = [1.0, 1.0]\nangle_deg = 0.0\n",
            "ellipse 1",
        ),
        ("[target]\nposition = [8.0, oops]\n", "s.toml"),
    ];
    for (extra, expect) in cases {
        fs::write(d.path().join("s.toml"), format!("{base}{extra}")).expect("write");
        let o = twobot(&["plan", "s.toml", "--out", "t.csv"], d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{msg}");
        assert!(msg.contains(expect), "'{expect}' not in {msg}");
        assert!(!d.path().join("t.csv").exists());
    }
}
