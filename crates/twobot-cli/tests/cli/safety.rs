//! Output safety (docs/conventions.md): an input is never overwritten, two outputs never share a
//! file, a failed run leaves every file as it was, all outputs or none, special paths written
//! in place, `explore --out` refuses a used folder unless `--force`.

use super::*;

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(rel)
}

const STEPS: &str = "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0,180\n1,5,0,180\n";

fn assert_refused(o: &Output, what: &str) {
    assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(o));
    assert!(o.stdout.is_empty(), "{what}: wrote to stdout");
}

#[test]
fn an_output_on_an_input_is_refused_by_path_link_or_hard_link() {
    let d = tmpdir();
    let steps = d.path().join("st.csv");
    fs::write(&steps, STEPS).unwrap();
    fs::create_dir(d.path().join("sub")).unwrap();
    std::os::unix::fs::symlink(&steps, d.path().join("link.csv")).unwrap();
    fs::hard_link(&steps, d.path().join("hard.csv")).unwrap();
    for out in [
        "st.csv",
        "./st.csv",
        "sub/../st.csv",
        "link.csv",
        "hard.csv",
    ] {
        let o = twobot(&["localize", "st.csv", "--out", out], d.path());
        assert_refused(&o, out);
        assert!(stderr(&o).contains("input"), "{out}: {}", stderr(&o));
        assert_eq!(fs::read_to_string(&steps).unwrap(), STEPS, "{out}");
    }
    // Every command that reads a file: its input survives being named as an output.
    let scenario = d.path().join("s.toml");
    fs::copy(fixture("plan/a.toml"), &scenario).unwrap();
    let before = fs::read(&scenario).unwrap();
    let o = twobot(&["plan", "s.toml", "--json", "s.toml"], d.path());
    assert_refused(&o, "plan --json");
    assert_eq!(fs::read(&scenario).unwrap(), before);

    let o = twobot(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--out",
            "p.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let poses = fs::read(d.path().join("p.csv")).unwrap();
    let o = twobot(
        &[
            "simulate",
            "p.csv",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
            "--samples",
            "10",
            "--json",
            "p.csv",
        ],
        d.path(),
    );
    assert_refused(&o, "simulate --json");
    assert_eq!(fs::read(d.path().join("p.csv")).unwrap(), poses);

    let traj = d.path().join("t.csv");
    fs::write(&traj, "x_m,y_m\n-15,0\n-10,5\n-5,8\n0,10\n5,12\n10,12\n").unwrap();
    let o = twobot(&["follow", "--path", "t.csv", "--out", "t.csv"], d.path());
    assert_refused(&o, "follow --out");
    assert!(fs::read_to_string(&traj).unwrap().starts_with("x_m,y_m"));

    let frame = d.path().join("frame.jpg");
    fs::copy(fixture("vision/frames/easy_0.jpg"), &frame).unwrap();
    let jpeg = fs::read(&frame).unwrap();
    let o = twobot(&["vision", "frame.jpg", "--out", "frame.jpg"], d.path());
    assert_refused(&o, "vision --out");
    assert_eq!(fs::read(&frame).unwrap(), jpeg);

    let exp = fixture("vision/experiment");
    let turret = d.path().join("turret.csv");
    fs::copy(exp.join("turret.csv"), &turret).unwrap();
    let o = twobot(
        &[
            "vision-steps",
            "--frames",
            exp.to_str().unwrap(),
            "--turret",
            "turret.csv",
            "--out",
            "turret.csv",
        ],
        d.path(),
    );
    assert_refused(&o, "vision-steps --out");
    assert_eq!(
        fs::read(&turret).unwrap(),
        fs::read(exp.join("turret.csv")).unwrap()
    );
}

#[test]
fn two_outputs_on_one_file_are_refused() {
    let d = tmpdir();
    fs::copy(fixture("plan/a.toml"), d.path().join("s.toml")).unwrap();
    let o = twobot(&["plan", "s.toml", "--out", "x", "--json", "./x"], d.path());
    assert_refused(&o, "plan --out x --json x");
    assert!(stderr(&o).contains("same output"), "{}", stderr(&o));
    assert!(!d.path().join("x").exists());
    fs::write(d.path().join("st.csv"), STEPS).unwrap();
    // Standard output twice.
    let o = twobot(&["localize", "st.csv", "--plot", "-"], d.path());
    assert_refused(&o, "localize --plot - (with --out on stdout)");
}

#[test]
fn a_failed_run_leaves_existing_outputs_as_they_were() {
    let d = tmpdir();
    fs::write(d.path().join("bad.png"), b"not a png").unwrap();
    fs::write(d.path().join("old.csv"), "precious\n").unwrap();
    let o = twobot(&["vision", "bad.png", "--out", "old.csv"], d.path());
    assert_ne!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(d.path().join("old.csv")).unwrap(),
        "precious\n"
    );
    // A bad steps file: the earlier outputs stay.
    fs::write(
        d.path().join("st.csv"),
        "mover,r_m,alpha_s_deg,alpha_t_deg\n3,1,0,0\n",
    )
    .unwrap();
    fs::write(d.path().join("fig.svg"), "old figure").unwrap();
    let o = twobot(
        &[
            "localize", "st.csv", "--out", "old.csv", "--plot", "fig.svg",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        fs::read_to_string(d.path().join("old.csv")).unwrap(),
        "precious\n"
    );
    assert_eq!(
        fs::read_to_string(d.path().join("fig.svg")).unwrap(),
        "old figure"
    );
}

#[test]
fn every_output_location_is_checked_before_computing() {
    let d = tmpdir();
    fs::write(d.path().join("st.csv"), STEPS).unwrap();
    let o = twobot(
        &[
            "localize",
            "st.csv",
            "--out",
            "a.csv",
            "--plot",
            "nodir/f.svg",
        ],
        d.path(),
    );
    assert_refused(&o, "--plot nodir/f.svg");
    assert!(stderr(&o).contains("nodir"), "{}", stderr(&o));
    assert!(
        !d.path().join("a.csv").exists(),
        "a.csv written although --plot cannot be"
    );
    fs::copy(fixture("plan/a.toml"), d.path().join("s.toml")).unwrap();
    let o = twobot(
        &["plan", "s.toml", "--out", "t.csv", "--json", "nodir/s.json"],
        d.path(),
    );
    assert_refused(&o, "--json nodir/s.json");
    assert!(!d.path().join("t.csv").exists());
    // A folder as an output file.
    let o = twobot(&["localize", "st.csv", "--out", "."], d.path());
    assert_refused(&o, "--out .");
}

#[test]
fn special_paths_are_written_in_place_and_links_are_kept() {
    let d = tmpdir();
    fs::write(d.path().join("st.csv"), STEPS).unwrap();
    // Standard output redirected to a file, named as /dev/stdout and /proc/self/fd/1.
    let dev_stdout_was_link =
        fs::symlink_metadata("/dev/stdout").map(|m| m.file_type().is_symlink());
    for name in ["/dev/stdout", "/proc/self/fd/1", "-"] {
        let file = d.path().join("captured.csv");
        let o = Command::new(env!("CARGO_BIN_EXE_twobot"))
            .args(["localize", "st.csv", "--out", name])
            .current_dir(d.path())
            .stdout(fs::File::create(&file).unwrap())
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let text = fs::read_to_string(&file).unwrap();
        assert!(text.starts_with("step,robot,x_m"), "{name}: {text}");
    }
    assert_eq!(
        fs::symlink_metadata("/dev/stdout")
            .map(|m| m.file_type().is_symlink())
            .ok(),
        dev_stdout_was_link.ok(),
        "/dev/stdout itself was replaced"
    );
    let o = twobot(&["localize", "st.csv", "--out", "/dev/null"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    // A symlink named as the output: the link stays, its target gets the contents.
    fs::write(d.path().join("real.csv"), "old").unwrap();
    std::os::unix::fs::symlink("real.csv", d.path().join("link.csv")).unwrap();
    let o = twobot(&["localize", "st.csv", "--out", "link.csv"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        fs::symlink_metadata(d.path().join("link.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        fs::read_to_string(d.path().join("real.csv"))
            .unwrap()
            .starts_with("step,robot")
    );
    // A dangling symlink: the file is created where it points.
    std::os::unix::fs::symlink("new.csv", d.path().join("dangling.csv")).unwrap();
    let o = twobot(&["localize", "st.csv", "--out", "dangling.csv"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        fs::symlink_metadata(d.path().join("dangling.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(d.path().join("new.csv").is_file());
}

/// A tunnel short enough that an exploration ends in a few steps.
const SHORT_TUNNEL: &str = "max_steps = 6\n[tunnel]\nx = [-2.0, 7.0]\ny = [0.0, 8.0]\n";

#[test]
fn explore_refuses_a_used_folder_unless_forced_and_then_clears_only_its_files() {
    let d = tmpdir();
    fs::write(d.path().join("tunnel.toml"), SHORT_TUNNEL).unwrap();
    let run = d.path().join("run");
    fs::create_dir_all(run.join("frames")).unwrap();
    fs::write(run.join("notes.txt"), "mine").unwrap();
    fs::write(run.join("step_99.csv"), "stale").unwrap();
    fs::write(run.join("frames/frame_99.svg"), "stale").unwrap();
    let args = [
        "explore",
        "--config",
        "tunnel.toml",
        "--seed",
        "1",
        "--out",
        "run",
    ];
    let o = twobot(&args, d.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(run.join("step_99.csv")).unwrap(),
        "stale"
    );
    let o = twobot(&[&args[..], &["--force"]].concat(), d.path());
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(1),
        "{}",
        stderr(&o)
    );
    assert_eq!(fs::read_to_string(run.join("notes.txt")).unwrap(), "mine");
    assert!(!run.join("step_99.csv").exists() && !run.join("frames/frame_99.svg").exists());
    let summary: serde_json::Value =
        serde_json::from_slice(&fs::read(run.join("summary.json")).unwrap()).unwrap();
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps >= 1 && run.join("step_01.csv").is_file(), "{summary}");
    assert!(!run.join(format!("step_{:02}.csv", steps + 1)).exists());
    // The configuration inside the folder is an input: --force must not clear it.
    fs::write(run.join("failed_step.toml"), "x").unwrap();
    let o = twobot(
        &[
            "explore",
            "--config",
            "run/failed_step.toml",
            "--out",
            "run",
            "--force",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(run.join("failed_step.toml")).unwrap(),
        "x"
    );
}
