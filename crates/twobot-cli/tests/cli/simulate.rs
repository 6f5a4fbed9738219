//! `twobot simulate`: the poses-CSV contract, determinism across thread counts.

use super::*;

#[test]
fn bad_poses_files_are_located() {
    let cases: [(&str, &[&str]); 4] = [
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n1,2,5,0,0\n",
            &["step 0 must give the initial poses of both"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n2,2,5,0,0\n",
            &["step 1 is missing"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,0,0,0\n",
            &["p.csv:4", "step 1", "coincide"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,5,0,0\n1,1,6,0,0\n",
            &["p.csv:5", "field 'step'", "already given on line 4"],
        ),
    ];
    for (file, expect) in cases {
        let d = tmpdir();
        fs::write(d.path().join("p.csv"), file).expect("write");
        let o = twobot(
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.01",
                "--sigma-alpha-deg",
                "0.1",
                "--out",
                "s.csv",
                "--json",
                "s.json",
            ],
            d.path(),
        );
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{msg}");
        for e in expect {
            assert!(msg.contains(e), "'{e}' not in {msg}");
        }
        assert!(!d.path().join("s.csv").exists() && !d.path().join("s.json").exists());
    }
}

fn simulate(dir: &Path, threads: &str, extra: &[&str]) -> (PathBuf, Output) {
    let out = dir.join(format!("stats-{threads}.csv"));
    let mut args = vec![
        "simulate",
        "poses.csv",
        "--sigma-d",
        "0.02",
        "--sigma-alpha-deg",
        "0.5",
        "--samples",
        "5000",
        "--seed",
        "11",
        "--threads",
        threads,
        "--out",
    ];
    let out_s = out.to_string_lossy().into_owned();
    args.push(&out_s);
    args.extend_from_slice(extra);
    let o = twobot(&args, dir);
    (out, o)
}

#[test]
fn simulate_contract_determinism_and_outputs() {
    let d = tmpdir();
    let o = twobot(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--out",
            "poses.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (one, o1) = simulate(d.path(), "1", &["--json", "sum.json", "--plot", "fig.svg"]);
    assert!(o1.status.success(), "{}", stderr(&o1));
    let (two, o2) = simulate(d.path(), "2", &[]);
    assert!(o2.status.success(), "{}", stderr(&o2));
    let a = fs::read(&one).expect("stats");
    assert_eq!(
        a,
        fs::read(&two).expect("stats"),
        "same seed, different thread count"
    );
    let (h, rows) = read_csv(&one);
    assert_eq!(
        h.join(","),
        "step,robot,method,mean_err_x_m,mean_err_y_m,mean_err_theta_deg,sigma_total_m,sigma_1_m,sigma_2_m,beta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,analytic_sigma_x_m,analytic_sigma_y_m,analytic_sigma_theta_deg,analytic_sigma_total_m"
    );
    assert_eq!(rows.len(), 50, "25 steps × 2 methods");
    let last_fo = &rows[49];
    assert_eq!(&last_fo[0..3], ["25", "2", "first-order"]);
    // Table 5.2, parallel, σ_d = 2 %, σ_α = 0.5°: total σ 7.23 m after 200 m.
    let total = num(&last_fo[col(&h, "sigma_total_m")]);
    assert!((total / 7.23 - 1.0).abs() < 0.04, "{total}");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("sum.json")).expect("json"))
            .expect("valid json");
    assert_eq!(json["samples"], 5000);
    assert_eq!(json["steps"], 25);
    assert!(json["exact"]["sigma_total_m"].as_f64().expect("number") > 6.0);
    assert_eq!(json["difference"].as_array().expect("array").len(), 25);
    let svg = fs::read_to_string(d.path().join("fig.svg")).expect("svg");
    assert!(svg.contains("position σ of the mover after each step") && svg.contains("1σ ellipse"));
}
