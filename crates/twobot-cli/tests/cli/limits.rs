//! Resource limits: requests no machine serves are refused up front with the limit (exit 2),
//! quickly and without an abort.

use super::*;

fn refused(args: &[&str], dir: &Path, needle: &str) {
    let o = twobot(args, dir);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
}

#[test]
fn oversized_requests_are_refused_with_the_limit() {
    let d = tmpdir();
    let p = d.path();
    fs::write(p.join("huge.toml"), "[tunnel]\ny = [0.0, 1e9]\n").unwrap();
    refused(
        &["explore", "--config", "huge.toml", "--out", "run"],
        p,
        "limit",
    );
    assert!(!p.join("run").exists());
    fs::write(p.join("budget.toml"), "search_candidates = 1000000\n").unwrap();
    refused(
        &["explore", "--config", "budget.toml", "--out", "run"],
        p,
        "limit of 1000",
    );
    refused(
        &["explore", "--intervals", "10000000", "--out", "run"],
        p,
        "limit of 10000",
    );
    refused(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--steps",
            "1000000000",
        ],
        p,
        "1000000",
    );
    let a = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plan/a.toml");
    let a = a.to_str().unwrap();
    refused(&["plan", a, "--intervals", "10000000"], p, "limit of 10000");
    refused(&["plan", a, "--candidates", "100000"], p, "limit of 32");
    fs::write(
        p.join("wide.toml"),
        fs::read_to_string(a)
            .unwrap()
            .replace("r_max = ", "r_max = 1e6 # "),
    )
    .unwrap();
    refused(&["plan", "wide.toml"], p, "grid cells");
    refused(&["follow", "--v", "1e308"], p, "limit");
    refused(&["follow", "--rate", "1e12"], p, "limit");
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
        p,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let sim = [
        "simulate",
        "poses.csv",
        "--sigma-d",
        "0.01",
        "--sigma-alpha-deg",
        "0.3",
    ];
    refused(
        &[&sim[..], &["--samples", "1000000000000000"]].concat(),
        p,
        "at most 100000000",
    );
    let o = twobot(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--steps",
            "2000",
            "--out",
            "long.csv",
        ],
        p,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let long = [
        "simulate",
        "long.csv",
        "--sigma-d",
        "0.01",
        "--sigma-alpha-deg",
        "0.3",
    ];
    refused(
        &[&long[..], &["--samples", "100000000"]].concat(),
        p,
        "would take about",
    );
    refused(
        &[&sim[..], &["--threads", "100000"]].concat(),
        p,
        "per core",
    );
    refused(
        &[&sim[..], &["--plot", "f.svg", "--cloud", "1000000"]].concat(),
        p,
        "at most 10000",
    );
}
