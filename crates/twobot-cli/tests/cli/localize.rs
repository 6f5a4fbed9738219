//! `twobot localize`: the steps-CSV contract, hand-derived poses, located errors.

use super::*;

#[test]
fn path_then_localize_recovers_the_true_poses() {
    let d = tmpdir();
    let o = twobot(
        &[
            "path",
            "--shape",
            "square",
            "--advance",
            "alternating",
            "--steps",
            "16",
            "--length",
            "120",
            "--out",
            "poses.csv",
            "--steps-out",
            "steps.csv",
            "--plot",
            "path.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (ph, poses) = read_csv(&d.path().join("poses.csv"));
    assert_eq!(ph, ["step", "robot", "x_m", "y_m", "theta_deg"]);
    assert_eq!(poses.len(), 18);
    let init1 = &poses[0];
    let init2 = &poses[1];
    let initial = |r: &[String]| format!("{}:{},{},{}", r[1], r[2], r[3], r[4]);
    let o = twobot(
        &[
            "localize",
            "steps.csv",
            "--initial",
            &initial(init1),
            "--initial",
            &initial(init2),
            "--out",
            "loc.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("default"),
        "stderr says which σ were used"
    );
    let (h, loc) = read_csv(&d.path().join("loc.csv"));
    assert_eq!(
        h.join(","),
        "step,robot,x_m,y_m,theta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,cov_xx_m2,cov_xy_m2,cov_xtheta_m_rad,cov_yy_m2,cov_ytheta_m_rad,cov_thetatheta_rad2"
    );
    assert_eq!(loc.len(), poses.len());
    for (a, b) in loc.iter().zip(&poses) {
        assert_eq!(a[0], b[0]);
        assert_eq!(a[1], b[1]);
        for i in 2..4 {
            assert!((num(&a[i]) - num(&b[i])).abs() < 1e-9, "{a:?} vs {b:?}");
        }
        let dth = (num(&a[4]) - num(&b[4]) + 540.0).rem_euclid(360.0) - 180.0;
        assert!(dth.abs() < 1e-9);
    }
    // Step 0 has zero covariance; later σ_θ follows eq. 42 with the default σ_α = 0.3°.
    let st = col(&h, "sigma_theta_deg");
    assert_eq!(num(&loc[0][st]), 0.0);
    let last = &loc[loc.len() - 1];
    let expect = (2.0f64 * 16.0).sqrt() * 0.3;
    assert!((num(&last[st]) - expect).abs() < 1e-9);
    let svg = fs::read_to_string(d.path().join("path.svg")).expect("svg");
    assert!(svg.starts_with("<svg") && svg.contains("robot 2"));
}

#[test]
fn localize_reads_columns_by_name_and_ignores_extras() {
    let d = tmpdir();
    fs::write(
        d.path().join("s.csv"),
        "comment,alpha_t_deg,r_m,mover,alpha_s_deg\nx,180,10,2,0\ny,180,5,1,0\n",
    )
    .expect("write");
    let o = twobot(
        &[
            "localize",
            "s.csv",
            "--sigma-d",
            "0.02",
            "--sigma-alpha-deg",
            "0.5",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = out.lines().collect();
    // Robot 2 moves first, so its unknown initial pose is left out.
    assert_eq!(rows.len(), 4, "header, robot 1's initial pose, two steps");
    assert!(rows[1].starts_with("0,1,0.0,0.0,0.0,"), "{}", rows[1]);
    // Robot 2 at (10, 0) with θ = 0 + 0 + 180° − 180° = 0; robot 1 then 5 m ahead of it.
    assert!(rows[2].starts_with("1,2,10.0,0.0,0.0,"), "{}", rows[2]);
    assert!(rows[3].starts_with("2,1,15.0,0.0,0.0,"), "{}", rows[3]);
    // Robot 1 moving first needs robot 2's initial pose: refused without it, used with it.
    fs::write(
        d.path().join("r1.csv"),
        "mover,r_m,alpha_s_deg,alpha_t_deg\n1,5,0,180\n",
    )
    .expect("write");
    let o = twobot(
        &[
            "localize",
            "r1.csv",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("r1.csv") && stderr(&o).contains("--initial 2:"),
        "{}",
        stderr(&o)
    );
    let o = twobot(
        &[
            "localize",
            "r1.csv",
            "--initial",
            "2:3,4,90",
            "--sigma-d",
            "0.01",
            "--sigma-alpha-deg",
            "0.3",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = out.lines().collect();
    assert!(rows[2].starts_with("0,2,3.0,4.0,90.0,"), "{}", rows[2]);
    // From robot 2 at (3, 4) facing +y, 5 m straight ahead: (3, 9).
    assert!(
        rows[3].starts_with("1,1,3.0") && rows[3].contains(",9.0,"),
        "{}",
        rows[3]
    );
    // Without σ's the thesis' defaults are used, with a warning.
    let o = twobot(&["localize", "s.csv"], d.path());
    assert!(
        o.status.success() && stderr(&o).contains("warning"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_steps_files_exit_2_naming_file_line_and_field_without_output() {
    let cases = [
        BadCase {
            name: "missing column",
            file: "mover,r_m,alpha_s_deg\n2,10,0\n",
            expect: &["bad.csv", "missing column 'alpha_t_deg'"],
        },
        BadCase {
            name: "non-numeric",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0,180\n1,ten,0,180\n",
            expect: &["bad.csv:3", "field 'r_m'", "not a number: 'ten'"],
        },
        BadCase {
            name: "non-finite",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,NaN,180\n",
            expect: &["bad.csv:2", "field 'alpha_s_deg'", "non-finite"],
        },
        BadCase {
            name: "r <= 0",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,0,0,180\n",
            expect: &["bad.csv:2", "field 'r_m'", "positive"],
        },
        BadCase {
            name: "mover not 1/2",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n3,10,0,180\n",
            expect: &["bad.csv:2", "field 'mover'", "1 or 2"],
        },
        BadCase {
            name: "empty file",
            file: "",
            expect: &["bad.csv", "empty"],
        },
        BadCase {
            name: "header only",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n",
            expect: &["bad.csv", "no data rows"],
        },
        BadCase {
            name: "ragged row",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0\n",
            expect: &["bad.csv", "line 2", "fields"],
        },
    ];
    for c in cases {
        let d = tmpdir();
        fs::write(d.path().join("bad.csv"), c.file).expect("write");
        let o = twobot(&["localize", "bad.csv", "--out", "out.csv"], d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {msg}", c.name);
        for e in c.expect {
            assert!(msg.contains(e), "{}: '{e}' not in: {msg}", c.name);
        }
        assert!(!msg.contains("panicked"), "{}: {msg}", c.name);
        assert!(
            !d.path().join("out.csv").exists(),
            "{}: partial output",
            c.name
        );
    }
}

#[test]
fn mixed_mover_fixture_matches_the_hand_derivation() {
    // fixtures/examples/mixed_movers_steps.csv: expected poses derived by hand (see its comments).
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/examples/mixed_movers_steps.csv");
    let d = tmpdir();
    let f = fixture.to_string_lossy().into_owned();
    let o = twobot(&["localize", &f, "--out", "loc.csv"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = read_csv(&d.path().join("loc.csv"));
    let expect = [(2, 10.0, 0.0), (2, 0.0, 5.0), (1, 5.0, 5.0), (1, 0.0, 0.0)];
    // Robot 2 moves first: its initial pose is unknown and left out (one step-0 row).
    assert_eq!(rows.iter().filter(|r| r[0] == "0").count(), 1);
    for (row, (robot, x, y)) in rows[1..].iter().zip(expect) {
        assert_eq!(row[1], robot.to_string());
        assert!(
            (num(&row[2]) - x).abs() < 1e-9 && (num(&row[3]) - y).abs() < 1e-9,
            "{row:?}"
        );
        let th = num(&row[4]).rem_euclid(360.0);
        assert!(th.min(360.0 - th) < 1e-9, "{row:?}");
    }
    // σ_x by hand with the defaults σ_d = 1 %, σ_α = 0.3° (a = σ_α in rad):
    //   step 2: x₂ = 5 cos(90° + Δα_s2) → δx₂ = −5 Δα_s2, σ = 5a;
    //   step 3: δx₃ = δx₂ + Δr₃ → σ = √((5a)² + 0.05²);
    //   step 4: δx₄ = δx₂ + 5 (δθ₂ + Δα_s4) with δθ₂ = Δα_s2 − Δα_t2 → −5 Δα_t2 + 5 Δα_s4, σ = 5√2 a.
    // Step 4 is *smaller* than step 3: the x–θ correlation of robot 2's pose cancels Δα_s2,
    // which only full covariances capture.
    let a = 0.3f64.to_radians();
    let want = [
        (5.0 * a).hypot(0.0),
        (5.0 * a).hypot(0.05),
        5.0 * 2f64.sqrt() * a,
    ];
    for (row, w) in rows[2..].iter().zip(want) {
        assert!((num(&row[5]) - w).abs() < 1e-12, "{row:?}: σ_x {w}");
    }
}

/// Per-step σ's: a step's `sigma_r_m` of 2 cm at r = 2 m is σ_d = 1 %, and bearing σ's of 0.2°
/// and 0.3° are σ_α = 0.3° (the larger), so the poses and covariances equal those of
/// `--sigma-d 0.01 --sigma-alpha-deg 0.3` exactly; a flag overrides its column.
#[test]
fn per_step_sigmas_equal_the_global_model_they_amount_to() {
    let d = tmpdir();
    let with = d.path().join("with.csv");
    fs::write(
        &with,
        "step,mover,r_m,alpha_s_deg,alpha_t_deg,sigma_r_m,sigma_alpha_s_deg,sigma_alpha_t_deg\n\
         1,2,2.0,10,-170,0.02,0.2,0.3\n2,1,2.0,20,-160,0.02,0.3,0.1\n",
    )
    .unwrap();
    let plain = d.path().join("plain.csv");
    fs::write(
        &plain,
        "step,mover,r_m,alpha_s_deg,alpha_t_deg\n1,2,2.0,10,-170\n2,1,2.0,20,-160\n",
    )
    .unwrap();
    let run = |steps: &Path, extra: &[&str], out: &str| {
        let out = d.path().join(out);
        let mut args = vec![
            "localize",
            steps.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = twobot(&args, d.path());
        assert!(o.status.success(), "{}", stderr(&o));
        read_csv(&out)
    };
    let (h, a) = run(&with, &[], "a.csv");
    let (_, b) = run(
        &plain,
        &["--sigma-d", "0.01", "--sigma-alpha-deg", "0.3"],
        "b.csv",
    );
    // The flag wins over the column: 5 % of 2 m instead of the column's 2 cm.
    let (_, c) = run(&with, &["--sigma-d", "0.05"], "c.csv");
    for (ra, rb) in a.iter().zip(&b) {
        for name in [
            "x_m",
            "y_m",
            "theta_deg",
            "sigma_x_m",
            "sigma_y_m",
            "cov_xtheta_m_rad",
        ] {
            let (x, y) = (num(&ra[col(&h, name)]), num(&rb[col(&h, name)]));
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
                "{name}: {x} vs {y}"
            );
        }
    }
    let last = |rows: &[Vec<String>]| num(&rows[rows.len() - 1][col(&h, "sigma_x_m")]);
    assert!(last(&c) > 2.0 * last(&a), "{} vs {}", last(&c), last(&a));
}
