//! Every figure the commands draw is a valid SVG: it parses and renders (resvg, pure Rust) to a
//! picture with content, its title names the command, its legend names what it draws, and no
//! line carries more points than the eye can see.

use super::*;

/// Parses and renders `svg`: the picture has the declared size and is not blank.
fn renders(svg: &str, what: &str) {
    let tree = resvg::usvg::Tree::from_str(svg, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{what}: not a valid SVG: {e}"));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .unwrap_or_else(|| panic!("{what}: empty size"));
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let inked = pixmap
        .pixels()
        .iter()
        .filter(|p| p.alpha() > 0 && (p.red() < 200 || p.green() < 200 || p.blue() < 200))
        .count();
    assert!(
        inked > 500,
        "{what}: only {inked} drawn pixels of {}",
        pixmap.pixels().len()
    );
}

/// The most points of any `<polyline>` in `svg`.
fn longest_line(svg: &str) -> usize {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|l| l.split("points=\"").nth(1))
        .filter_map(|p| p.split('"').next())
        .map(|p| p.split_whitespace().count())
        .max()
        .unwrap_or(0)
}

/// The numbers written as text (the axes' tick labels).
fn tick_labels(svg: &str) -> Vec<f64> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1))
        .filter_map(|t| t.split('<').next())
        .filter_map(|t| t.trim().parse::<f64>().ok())
        .collect()
}

fn check(dir: &Path, file: &str, title: &str, legend: &[&str]) {
    let svg = fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    renders(&svg, file);
    assert!(svg.contains(title), "{file}: title without '{title}'");
    for entry in legend {
        // plotters writes a text element's content on a line of its own.
        let shown = svg.contains(&format!(">{entry}<")) || svg.contains(&format!(">\n{entry}\n<"));
        assert!(shown, "{file}: no legend entry '{entry}'");
    }
    let n = longest_line(&svg);
    assert!(n <= 2001, "{file}: a line of {n} points");
}

#[test]
fn every_command_draws_a_figure_that_renders() {
    let d = tmpdir();
    let p = d.path();
    let run = |args: &[&str]| {
        let o = twobot(args, p);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    run(&[
        "path",
        "--shape",
        "s",
        "--advance",
        "alternating",
        "--steps",
        "10",
        "--out",
        "poses.csv",
        "--steps-out",
        "steps.csv",
        "--plot",
        "path.svg",
    ]);
    check(
        p,
        "path.svg",
        "s path, alternating advancing",
        &["robot 1", "robot 2"],
    );
    run(&[
        "simulate",
        "poses.csv",
        "--sigma-d",
        "0.02",
        "--sigma-alpha-deg",
        "0.5",
        "--samples",
        "2000",
        "--out",
        "stats.csv",
        "--plot",
        "sim.svg",
    ]);
    check(
        p,
        "sim.svg",
        "poses.csv",
        &[
            "robot 1",
            "robot 2",
            "exact MC",
            "first-order MC",
            "analytic (eq. 36-37)",
        ],
    );
    run(&[
        "localize",
        "steps.csv",
        "--initial",
        "1:0,0,90",
        "--initial",
        "2:6,0,90",
        "--sigma-d",
        "0.01",
        "--sigma-alpha-deg",
        "0.3",
        "--out",
        "loc.csv",
        "--plot",
        "loc.svg",
    ]);
    check(
        p,
        "loc.svg",
        "steps.csv",
        &["robot 1", "robot 2", "1σ ellipse (39.3 % inside)"],
    );
    run(&[
        "follow",
        "--start=-15,0,179.36",
        "--out",
        "series.csv",
        "--plot",
        "follow.svg",
    ]);
    // Its axes stay near the data: a 15 s run of a path within ±25 m, ω clipped after the
    // first tick's −4342 °/s (no tick beyond 100).
    let follow = fs::read_to_string(p.join("follow.svg")).expect("follow.svg");
    let ticks = tick_labels(&follow);
    assert!(ticks.len() > 20, "{} tick labels", ticks.len());
    let far = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(far <= 100.0, "follow.svg: an axis reaches {far}");
    check(
        p,
        "follow.svg",
        "twobot follow",
        &["desired", "travelled", "stationary robot", "target", "ω"],
    );
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plan/d.toml");
    run(&[
        "plan",
        scenario.to_str().unwrap_or_default(),
        "--out",
        "traj.csv",
        "--plot",
        "plan.svg",
    ]);
    check(
        p,
        "plan.svg",
        "twobot plan",
        &[
            "path",
            "obstacle",
            "start",
            "target",
            "stationary robot",
            "θ",
            "v",
            "ω",
        ],
    );
    fs::write(
        p.join("tunnel.toml"),
        "max_steps = 8\n[tunnel]\ny = [0.0, 12.0]\n",
    )
    .expect("write");
    run(&[
        "explore",
        "--config",
        "tunnel.toml",
        "--seed",
        "3",
        "--intervals",
        "40",
        "--out",
        "run",
    ]);
    check(
        p,
        "run/run.svg",
        "twobot explore, seed 3",
        &["robot 1", "robot 2", "obstacle"],
    );
    // A run that stops marks where, in its legend too (it exits non-zero): the thesis' greedy
    // policy on seed 1.
    let o = twobot(
        &[
            "explore",
            "--policy",
            "thesis",
            "--seed",
            "1",
            "--intervals",
            "40",
            "--out",
            "stopped",
        ],
        p,
    );
    assert!(!o.status.success());
    check(p, "stopped/run.svg", "stopped", &["stopped: step 7"]);
    check(
        p,
        "run/frames/frame_01.svg",
        "step 1 of",
        &["robot 2", "visibility ring"],
    );
    run(&[
        "path",
        "--shape",
        "straight",
        "--advance",
        "parallel",
        "--robots",
        "3",
        "--steps",
        "9",
        "--out",
        "team.csv",
        "--measurements-out",
        "meas.csv",
        "--mover-range",
        "--odometry-out",
        "odo.csv",
    ]);
    run(&[
        "fuse",
        "meas.csv",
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
        "fused.csv",
        "--plot",
        "fused.svg",
    ]);
    check(p, "fused.svg", "fuse", &["robot 1", "robot 2", "robot 3"]);
    run(&[
        "evaluate",
        "--truth",
        "team.csv",
        "--estimate",
        "fused.csv",
        "--plot",
        "evaluated.svg",
    ]);
    check(
        p,
        "evaluated.svg",
        "twobot evaluate",
        &[
            "robot 1 error",
            "robot 1 3σ",
            "robot 2 truth",
            "robot 3 estimate",
            "2σ ellipse",
        ],
    );
    let excerpt = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/mrclam/excerpt");
    run(&["mrclam", excerpt.to_str().expect("path"), "--out", "mr"]);
    check(
        p,
        "mr/team_error.svg",
        "team position error",
        &[
            "odometry / smoother",
            "robots / filter",
            "robots / smoother",
        ],
    );
    check(
        p,
        "mr/nees.svg",
        "NEES",
        &[
            "robots / smoother",
            "NEES bound for one pose (χ²(3), 97.5 %)",
        ],
    );
    check(
        p,
        "mr/path_robot1.svg",
        "robot 1",
        &["robot 1: truth (Vicon)", "robots / smoother"],
    );
}
