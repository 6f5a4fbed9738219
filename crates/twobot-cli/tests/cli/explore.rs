//! `twobot explore`: the run folder and bad configurations.

use super::*;

#[test]
fn explore_bad_config_exits_2_without_output() {
    let d = tmpdir();
    let cfg = d.path().join("tunnel.toml");
    fs::write(&cfg, "[visibility]\nr_max = 1.0\n").unwrap();
    let out = d.path().join("run");
    let o = twobot(
        &[
            "explore",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("tunnel.toml") && stderr(&o).contains("r_max"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// A 12 m tunnel (seed 3, 40 intervals) explored to its end: exit 0, a summary whose steps
/// match the step files, every step's trajectory starting where its problem starts and ending
/// at its target, one frame per step and a run figure with both robots in its legend.
#[test]
fn explore_a_short_tunnel_to_its_end() {
    let d = tmpdir();
    let cfg = d.path().join("tunnel.toml");
    fs::write(&cfg, "max_steps = 8\n[tunnel]\ny = [0.0, 12.0]\n").unwrap();
    let out = d.path().join("run");
    let o = twobot(
        &[
            "explore",
            "--config",
            cfg.to_str().unwrap(),
            "--seed",
            "3",
            "--intervals",
            "40",
            "--out",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "reached_end");
    assert_eq!(summary["policy"], "search");
    assert_eq!(summary["passable"], true);
    assert_eq!(summary["backtracks"], 0);
    assert_eq!(summary["unreturned"], 0);
    let steps = summary["steps"].as_u64().unwrap() as usize;
    assert!(steps >= 2, "{summary}");
    let final_y = summary["final_y_m"].as_array().unwrap();
    assert!(
        final_y
            .iter()
            .any(|y| y.as_f64().unwrap() >= 12.0 - 1.0 - 1e-6)
    );
    for k in 1..=steps {
        let (header, rows) = read_csv(&out.join(format!("step_{k:02}.csv")));
        assert_eq!(header[..3], ["t_s", "x_m", "y_m"]);
        let step = &summary["per_step"][k - 1];
        let xy = |r: &Vec<String>| [r[1].parse::<f64>().unwrap(), r[2].parse::<f64>().unwrap()];
        let (first, last) = (xy(&rows[0]), xy(&rows[rows.len() - 1]));
        for i in 0..2 {
            assert!((first[i] - step["start"][i].as_f64().unwrap()).abs() < 1e-6);
            assert!((last[i] - step["target"][i].as_f64().unwrap()).abs() < 1e-3);
        }
        assert!(out.join(format!("frames/frame_{k:02}.svg")).exists());
        assert!(out.join(format!("step_{k:02}.toml")).exists());
    }
    assert!(!out.join(format!("step_{:02}.csv", steps + 1)).exists());
    let svg = fs::read_to_string(out.join("run.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("robot 1") && svg.contains("robot 2"));
    assert!(svg.contains("seed 3: reached the end"));
}

/// Every stop writes `failed_step.toml` — here the step budget running out, with the thesis'
/// policy chosen by flag: the file names the reason and both robots' poses, holds every
/// obstacle placed, and is a problem `twobot plan` reads.
#[test]
fn explore_stop_writes_the_step_it_could_not_take() {
    let d = tmpdir();
    let cfg = d.path().join("tunnel.toml");
    fs::write(&cfg, "max_steps = 1\n").unwrap();
    let out = d.path().join("run");
    let o = twobot(
        &[
            "explore",
            "--config",
            cfg.to_str().unwrap(),
            "--policy",
            "thesis",
            "--intervals",
            "40",
            "--out",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("not reached in 1 step"),
        "{}",
        stderr(&o)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["policy"], "thesis");
    assert_eq!(summary["status"], "failed");
    let failed = fs::read_to_string(out.join("failed_step.toml")).unwrap();
    assert!(failed.starts_with("# twobot explore (thesis policy) stopped: the tunnel's end"));
    assert!(failed.contains("# robot 1 at x = ") && failed.contains("# robot 2 at x = "));
    let ellipses = failed.matches("[[ellipse]]").count();
    assert_eq!(ellipses as u64, summary["obstacles"].as_u64().unwrap());
    let plan_out = d.path().join("plan.csv");
    let p = twobot(
        &[
            "plan",
            out.join("failed_step.toml").to_str().unwrap(),
            "--intervals",
            "40",
            "--out",
            plan_out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert_ne!(p.status.code(), Some(2), "{}", stderr(&p));
}
