//! `twobot fuse`, `twobot path --robots N` and `twobot simulate --fuse`: the file contracts,
//! the two-robot case equal to `localize`, the time form, bad input (exit 2, located, no
//! output).

use super::*;

const COLUMNS: &str = "step,robot,x_m,y_m,theta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,cov_xx_m2,cov_xy_m2,cov_xtheta_m_rad,cov_yy_m2,cov_ytheta_m_rad,cov_thetatheta_rad2";

/// The thesis' two-robot steps as fuse rows: range and bearing from the stationary robot,
/// bearing back.
const TWO: &str = "step,movers,observer,target,range_m,bearing_deg\n1,2,1,2,10,0\n1,2,2,1,,180\n2,1,2,1,5,0\n2,1,1,2,,180\n";

#[test]
fn two_robots_with_the_thesis_measurements_are_localize() {
    let d = tmpdir();
    fs::write(d.path().join("m.csv"), TWO).unwrap();
    fs::write(
        d.path().join("s.csv"),
        "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0,180\n1,5,0,180\n",
    )
    .unwrap();
    let sig = ["--sigma-d", "0.02", "--sigma-alpha-deg", "0.5"];
    let o = twobot(
        &[
            &[
                "fuse",
                "m.csv",
                "--initial",
                "1:0,0,0",
                "--initial",
                "2:0,0,0",
                "--out",
                "f.csv",
                "--json",
                "f.json",
            ][..],
            &sig[..],
        ]
        .concat(),
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twobot(
        &[&["localize", "s.csv", "--out", "l.csv"][..], &sig[..]].concat(),
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (hf, rf) = read_csv(&d.path().join("f.csv"));
    let (hl, rl) = read_csv(&d.path().join("l.csv"));
    assert_eq!(hf.join(","), COLUMNS);
    assert_eq!(hf, hl);
    // fuse writes every robot at every step; localize the mover only: compare the movers.
    for l in &rl {
        let f = rf
            .iter()
            .find(|f| f[0] == l[0] && f[1] == l[1])
            .expect("same step and robot");
        for c in 2..hf.len() {
            let (a, b) = (num(&f[c]), num(&l[c]));
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{}: {a} vs {b}",
                hf[c]
            );
        }
    }
    assert_eq!(rf.len(), 6, "two robots × steps 0, 1, 2");
    let j: serde_json::Value =
        serde_json::from_slice(&fs::read(d.path().join("f.json")).unwrap()).unwrap();
    assert_eq!(j["status"], "converged");
    assert_eq!(j["mode"], "smoother");
    assert_eq!(j["dof"], 0);
    let res = j["residuals"].as_array().unwrap();
    assert_eq!(res.len(), 4);
    assert_eq!(res[0]["line"], 2);
    assert_eq!(res[3]["line"], 5);
}

#[test]
fn a_three_robot_formation_fuses_and_simulates() {
    let d = tmpdir();
    let o = twobot(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--robots",
            "3",
            "--steps",
            "9",
            "--length",
            "72",
            "--out",
            "p.csv",
            "--measurements-out",
            "m.csv",
            "--mover-range",
            "--odometry-out",
            "odo.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("m.csv"));
    assert_eq!(
        h,
        [
            "step",
            "movers",
            "observer",
            "target",
            "range_m",
            "bearing_deg"
        ]
    );
    assert_eq!(
        rows.len(),
        9 * 4,
        "two stationary robots, both ways, per step"
    );
    // Noise-free measurements: the smoother returns the true poses of robots 2 and 3 found from
    // the measurements (only robot 1 is given).
    let o = twobot(
        &[
            "fuse",
            "m.csv",
            "--odometry",
            "odo.csv",
            "--odometry-sigma",
            "0.05,0.05,0.5",
            "--initial",
            "1:0,0,90",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
            "--out",
            "f.csv",
            "--plot",
            "f.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (hp, truth) = read_csv(&d.path().join("p.csv"));
    let (hf, est) = read_csv(&d.path().join("f.csv"));
    for t in &truth {
        let e = est
            .iter()
            .find(|e| e[0] == t[0] && e[1] == t[1])
            .expect("estimate");
        for c in ["x_m", "y_m"] {
            assert!(
                (num(&e[col(&hf, c)]) - num(&t[col(&hp, c)])).abs() < 1e-6,
                "{t:?} vs {e:?}"
            );
        }
    }
    assert!(
        fs::read_to_string(d.path().join("f.svg"))
            .unwrap()
            .contains("robot 3")
    );
    // An outlier (one range 30 % long, file line 14) is set aside by the χ² gate and reported.
    let text = fs::read_to_string(d.path().join("m.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut f: Vec<String> = lines[13].split(',').map(str::to_owned).collect();
    f[4] = (num(&f[4]) * 1.3).to_string();
    lines[13] = f.join(",");
    fs::write(d.path().join("out.csv"), lines.join("\n") + "\n").unwrap();
    let o = twobot(
        &[
            "fuse",
            "out.csv",
            "--odometry",
            "odo.csv",
            "--odometry-sigma",
            "0.05,0.05,0.5",
            "--initial",
            "1:0,0,90",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
            "--gate",
            "0.999",
            "--out",
            "g.csv",
            "--json",
            "g.json",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_slice(&fs::read(d.path().join("g.json")).unwrap()).unwrap();
    let gated = j["gated"].as_array().unwrap();
    assert_eq!(gated.len(), 1, "{j}");
    assert_eq!(gated[0]["line"], 14);
    // Filter mode: what was known at each step.
    let o = twobot(
        &[
            "fuse",
            "m.csv",
            "--initial",
            "1:0,0,90",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
            "--mode",
            "filter",
            "--out",
            "ff.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Monte Carlo of the fused estimate, identical for a seed whatever the threads.
    let sim = |threads: &str, out: &str| {
        twobot(
            &[
                "simulate",
                "p.csv",
                "--fuse",
                "m.csv",
                "--sigma-d",
                "0.01",
                "--sigma-alpha-deg",
                "0.3",
                "--samples",
                "64",
                "--threads",
                threads,
                "--out",
                out,
                "--json",
                "s.json",
            ],
            d.path(),
        )
    };
    let o = sim("1", "a.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(sim("2", "b.csv").status.success());
    assert_eq!(
        fs::read(d.path().join("a.csv")).unwrap(),
        fs::read(d.path().join("b.csv")).unwrap()
    );
    let (hs, srows) = read_csv(&d.path().join("a.csv"));
    assert!(hs.contains(&"fused_sigma_total_m".to_string()) && hs.contains(&"nees".to_string()));
    assert_eq!(srows.len(), 10 * 3, "steps 0-9, three robots");
}

#[test]
fn the_time_form_links_poses_by_velocity_commands() {
    let d = tmpdir();
    // Robot 2 drives along +x at 1 m/s from (5, 0); robot 1 stands at the origin and measures
    // range and bearing to it at t = 1 s and 2 s; robot 2 measures the bearing back.
    fs::write(
        d.path().join("m.csv"),
        "t_s,observer,target,range_m,bearing_deg\n1,1,2,6,0\n1,2,1,,180\n2,1,2,7,0\n2,2,1,,180\n",
    )
    .unwrap();
    fs::write(
        d.path().join("o.csv"),
        "t_s,robot,v_m_s,w_deg_s\n0,2,1,0\n0,1,0,0\n",
    )
    .unwrap();
    let o = twobot(
        &[
            "fuse",
            "m.csv",
            "--odometry",
            "o.csv",
            "--velocity-sigma",
            "0.05,1",
            "--initial",
            "1:0,0,0",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
            "--out",
            "f.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("f.csv"));
    assert_eq!(h[0], "t_s");
    let last = rows.iter().rfind(|r| r[1] == "2").unwrap();
    assert!((num(&last[0]) - 2.0).abs() < 1e-9);
    assert!((num(&last[col(&h, "x_m")]) - 7.0).abs() < 1e-9, "{last:?}");
}

#[test]
fn bad_fuse_input_exits_2_naming_file_line_and_field() {
    let sig = [
        "--initial",
        "1:0,0,0",
        "--sigma-d",
        "0.01",
        "--sigma-alpha-deg",
        "0.3",
        "--out",
        "f.csv",
    ];
    let cases: [(&str, &[&str], &[&str]); 8] = [
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,1,10,0\n",
            &[],
            &["m.csv:2", "target", "itself"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,2,10,0\n1,3,2,1,,180\n",
            &[],
            &["m.csv:3", "movers", "differ"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,2,NaN,0\n",
            &[],
            &["m.csv:2", "range_m", "non-finite"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg,sigma_range_m,sigma_bearing_deg\n1,2,1,2,10,0,0,0.3\n",
            &[],
            &["m.csv:2", "sigma_range_m", "positive"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,0,10,0\n",
            &[],
            &["m.csv:2", "target", "robot id"],
        ),
        // Robot 2 (known at step 0) seen by range only after it moved: its pose is free.
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,2,10,\n",
            &["--initial", "2:5,5,0"],
            &["m.csv", "robot 2", "not determined", "step 1"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg\n1,2,1,2,10,0\n1,2,2,1,,180\n",
            &["--initial", "9:0,0,0"],
            &["--initial", "robot 9"],
        ),
        (
            "step,movers,observer,target,range_m,bearing_deg\n2,2,1,2,10,0\n1,2,2,1,,180\n",
            &[],
            &["m.csv:3", "step", "decrease"],
        ),
    ];
    for (file, extra, expect) in cases {
        let d = tmpdir();
        fs::write(d.path().join("m.csv"), file).unwrap();
        let o = twobot(
            &[&["fuse", "m.csv"][..], &sig[..], extra].concat(),
            d.path(),
        );
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {msg}");
        for e in expect {
            assert!(msg.contains(e), "'{e}' not in {msg}");
        }
        assert!(!d.path().join("f.csv").exists());
    }
    // No reference frame.
    let d = tmpdir();
    fs::write(d.path().join("m.csv"), TWO).unwrap();
    let o = twobot(
        &[
            "fuse",
            "m.csv",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no reference frame"), "{}", stderr(&o));
    // No σ for a range.
    let o = twobot(
        &[
            "fuse",
            "m.csv",
            "--initial",
            "1:0,0,0",
            "--sigma-alpha-deg",
            "0.3",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("m.csv:2") && stderr(&o).contains("--sigma-d"),
        "{}",
        stderr(&o)
    );
}
