//! Fuzz-style properties of every file the CLI parses (steps CSV, poses CSV, trajectory CSV,
//! scenario TOML, camera TOML; the tunnel TOML's parser is fuzzed in twobot-plan's tests):
//! random bytes and mutated valid files never panic or abort, and either run or are refused
//! with exit 2 and a message naming the file.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use super::*;

/// One edit of a file's bytes.
#[derive(Debug, Clone)]
enum Mutation {
    /// Overwrite the byte at (position mod length).
    Replace(usize, u8),
    /// Insert bytes at (position mod length + 1).
    Insert(usize, Vec<u8>),
    /// Remove up to `n` bytes from (position mod length).
    Delete(usize, usize),
    /// Repeat the line holding (position mod length).
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let byte = prop_oneof![
        Just(b','),
        Just(b'\n'),
        Just(b'"'),
        Just(b'='),
        Just(b'['),
        Just(b'-'),
        Just(b'e'),
        Just(b'9'),
        Just(b'.'),
        any::<u8>()
    ];
    prop_oneof![
        (any::<usize>(), byte).prop_map(|(p, b)| Mutation::Replace(p, b)),
        (
            any::<usize>(),
            prop_oneof![
                Just(b"nan".to_vec()),
                Just(b"1e308".to_vec()),
                Just(b"-0".to_vec()),
                Just(b"99999999999999999999".to_vec()),
                proptest::collection::vec(any::<u8>(), 1..8),
            ]
        )
            .prop_map(|(p, v)| Mutation::Insert(p, v)),
        (any::<usize>(), 1usize..20).prop_map(|(p, n)| Mutation::Delete(p, n)),
        any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Mutation]) -> Vec<u8> {
    for m in edits {
        let len = bytes.len().max(1);
        match m {
            Mutation::Replace(p, b) => {
                if let Some(slot) = bytes.get_mut(p % len) {
                    *slot = *b;
                }
            }
            Mutation::Insert(p, v) => {
                let at = (p % len + 1).min(bytes.len());
                bytes.splice(at..at, v.iter().copied());
            }
            Mutation::Delete(p, n) => {
                let at = (p % len).min(bytes.len());
                let end = (at + n).min(bytes.len());
                bytes.drain(at..end);
            }
            Mutation::DuplicateLine(p) => {
                let at = (p % len).min(bytes.len());
                let start = bytes[..at]
                    .iter()
                    .rposition(|b| *b == b'\n')
                    .map_or(0, |i| i + 1);
                let end = bytes[at..]
                    .iter()
                    .position(|b| *b == b'\n')
                    .map_or(bytes.len(), |i| at + i + 1);
                let line = bytes[start..end].to_vec();
                bytes.splice(end..end, line);
            }
        }
    }
    bytes
}

/// A file's contents: random bytes, or a valid file with a few mutations.
fn contents(valid: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..300),
        4 => proptest::collection::vec(mutation(), 1..4).prop_map(move |m| apply(valid.to_vec(), &m)),
    ]
}

/// Runs `args` with `files` written; the outcome must be a run or a refusal naming one of them.
fn check(files: &[(&str, &[u8])], args: &[&str]) -> Result<(), TestCaseError> {
    let d = tmpdir();
    for (name, bytes) in files {
        fs::write(d.path().join(name), bytes).expect("write the fuzzed file");
    }
    let o = twobot(args, d.path());
    let err = stderr(&o);
    prop_assert!(!err.contains("panicked"), "panic: {err}");
    let code = o.status.code();
    prop_assert!(code.is_some(), "killed by a signal: {err}");
    match code {
        Some(0) => {}
        Some(2) => prop_assert!(
            files.iter().any(|(name, _)| err.contains(name)),
            "exit 2 without naming the file: {err}"
        ),
        other => prop_assert!(
            other == Some(1) && err.contains("error"),
            "exit {other:?}: {err}"
        ),
    }
    Ok(())
}

const STEPS: &[u8] =
    b"step,mover,r_m,alpha_s_deg,alpha_t_deg\n1,2,10,0,180\n2,1,5,10,-170\n3,2,8,-20,160\n";
const POSES: &[u8] =
    b"step,robot,x_m,y_m,theta_deg\n0,1,0,0,90\n0,2,6,0,90\n1,2,6,8,90\n2,1,0,8,90\n";
const TRAJ: &[u8] =
    b"t_s,x_m,y_m,theta_deg\n0,-15,0,0\n1,-10,5,30\n2,-5,8,45\n3,0,10,60\n4,5,12,80\n5,10,12,95\n";
/// docs/vision.md's CAMERA.toml: the thesis' camera and target.
const CAMERA: &[u8] = b"[camera]\nwidth_px = 1080\nheight_px = 1920\nfov_x_deg = 40.0\nfov_y_deg = 70.0\n\n[target]\nball_diameter_m = 0.062\nl_m = 0.21\nbody_radius_m = 0.05\n\n[color]\nhue_deg = [63.28125, 140.625]\nsaturation = [0.09765625, 0.78125]\nvalue_min = 0.06\n\n[detector]\nmin_radius_px = 3.0\nmax_radius_px = 260.0\nmin_confidence = 0.5\nmin_chroma = 0.4\n";
const FRAME: &[u8] = include_bytes!("../../../../fixtures/vision/frames/medium_1.jpg");
const SCENARIO: &[u8] = include_bytes!("../../../../fixtures/plan/a.toml");

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 40,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(23),
        ..ProptestConfig::default()
    })]

    #[test]
    fn steps_csv(bytes in contents(STEPS)) {
        check(&[("st.csv", &bytes)], &["localize", "st.csv", "--sigma-d", "0.01", "--sigma-alpha-deg", "0.3", "--out", "o.csv"])?;
    }

    #[test]
    fn poses_csv(bytes in contents(POSES)) {
        check(&[("p.csv", &bytes)], &["simulate", "p.csv", "--sigma-d", "0.01", "--sigma-alpha-deg", "0.3", "--samples", "4", "--out", "o.csv"])?;
    }

    #[test]
    fn trajectory_csv(bytes in contents(TRAJ)) {
        check(&[("t.csv", &bytes)], &["follow", "--path", "t.csv", "--poly-order", "3", "--rate", "20", "--out", "o.csv"])?;
    }

    #[test]
    fn scenario_toml(bytes in contents(SCENARIO)) {
        check(&[("s.toml", &bytes)], &["plan", "s.toml", "--intervals", "10", "--candidates", "1", "--out", "o.csv"])?;
    }

    #[test]
    fn camera_toml(bytes in contents(CAMERA)) {
        check(&[("c.toml", &bytes), ("f.jpg", FRAME)], &["vision", "--camera", "c.toml", "f.jpg", "--out", "o.csv"])?;
    }
}
