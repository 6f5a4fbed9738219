//! Command-line arguments out of range: exit 2 with the flag named.

use super::*;

#[test]
fn bad_arguments_exit_2() {
    let d = tmpdir();
    fs::write(
        d.path().join("p.csv"),
        "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,5,0,0\n",
    )
    .expect("write");
    let runs: [(&[&str], &str); 7] = [
        (
            &["path", "--shape", "circle", "--advance", "parallel"],
            "circle",
        ),
        (
            &[
                "path",
                "--shape",
                "s",
                "--advance",
                "parallel",
                "--steps",
                "0",
            ],
            "steps",
        ),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "-0.1",
                "--sigma-alpha-deg",
                "1",
            ],
            "--sigma-d",
        ),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
                "--samples",
                "0",
            ],
            "--samples",
        ),
        (
            &[
                "simulate",
                "nonexistent.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
            ],
            "nonexistent.csv",
        ),
        (&["localize", "p.csv", "--initial", "3:0,0,0"], "--initial"),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
                "--method",
                "magic",
            ],
            "magic",
        ),
    ];
    for (args, expect) in runs {
        let o = twobot(args, d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {msg}");
        assert!(msg.contains(expect), "{args:?}: {msg}");
    }
}
