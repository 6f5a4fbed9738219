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
