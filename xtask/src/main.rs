//! Project automation, run as `cargo xtask <command>` (alias in `.cargo/config.toml`).
//!
//! * `cargo xtask ci` — every check CI runs: rustfmt, clippy `-D warnings`, all tests and doc
//!   tests (the OpenCV backend's too), rustdoc `-D warnings`, `cargo package`, and the
//!   `--check` of mrclam, readme, fusion-study and reproduce-tables.
//! * `cargo xtask reproduce-tables [--check]` — the thesis' tables regenerated as golden tests.
//! * `cargo xtask fit-geometry` — reconstructs the paths the thesis does not specify.
//! * `cargo xtask mrclam [DIR]` — real robots: raw MRCLAM dataset 6 fused and evaluated.
//! * `cargo xtask vision` — regenerates the vision fixtures and the eq. 49 model-error table.
//! * `cargo xtask explore-study [--seeds N] [--long-seeds M]` — both exploration policies over
//!   many seeds (docs/exploration.md).
//! * `cargo xtask fusion-study [--check]` — what more robots buy (docs/fusion-study.md).
//! * `cargo xtask readme [--check]` — runs the README's commands and regenerates (checks) the
//!   output it shows.
#![forbid(unsafe_code)]

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

mod explore_study;
mod fusion_study;
mod geometry;
mod mrclam;
mod mrclam_inflation;
mod mrclam_model_world;
mod readme;
mod reproduce;
mod thesis;
mod vision;

fn main() -> Result<()> {
    let args: Vec<String> = env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("fit-geometry") => fit_geometry(),
        Some("vision") => vision::run(&workspace_root()),
        Some("explore-study") => explore_study::run(&workspace_root(), &args[1..]),
        Some("fusion-study") => {
            let check = args.iter().skip(1).any(|a| a == "--check");
            fusion_study::run(&workspace_root(), check)
        }
        Some("mrclam") => mrclam::run(
            &workspace_root(),
            args.get(1).map(String::as_str).filter(|a| *a != "--check"),
            args.iter().any(|a| a == "--check"),
        ),
        Some("readme") => {
            let check = args.iter().skip(1).any(|a| a == "--check");
            readme::run(&workspace_root(), check)
        }
        Some("reproduce-tables") => {
            let check = args.iter().skip(1).any(|a| a == "--check");
            if let Some(bad) = args.iter().skip(1).find(|a| *a != "--check") {
                bail!("reproduce-tables: unknown argument '{bad}' (only --check)");
            }
            reproduce::reproduce(&workspace_root(), check)
        }
        Some("help" | "--help" | "-h") | None => {
            print_help();
            Ok(())
        }
        Some(other) => {
            print_help();
            bail!("unknown xtask command '{other}'")
        }
    }
}

fn print_help() {
    eprintln!(
        "cargo xtask <command>\n\n\
         commands:\n  \
         ci                        rustfmt check, clippy -D warnings, all tests and doc tests,\n                            \
         OpenCV backend, rustdoc -D warnings, cargo package, mrclam/readme/fusion-study/\n                            \
         reproduce-tables --check\n  \
         reproduce-tables [--check] the thesis' tables as golden tests; writes docs/reproduction.*\n  \
         fit-geometry              reconstruct the 'S'/square geometries (fixtures/thesis/geometry.csv)\n  \
         mrclam [DIR] [--check]    real robots: raw MRCLAM dataset 6 fused and evaluated; writes docs/mrclam.md\n  \
         vision                    regenerate fixtures/vision/ and the eq. 49 model-error table\n  \
         explore-study [--seeds N] [--long-seeds M]
                                     thesis vs search exploration policy over seeds: writes docs/exploration.md
           fusion-study [--check]    2-4 robots, mover range, odometry: writes docs/fusion-study.md\n  \
         readme [--check]          run the README's commands; rewrite (check) the output it shows"
    );
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// Runs `cargo <args>` in the workspace root with extra environment variables.
fn cargo(args: &[&str], envs: &[(&str, &str)]) -> Result<()> {
    let cargo = env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let t0 = Instant::now();
    eprintln!("==> cargo {}", args.join(" "));
    let status = Command::new(cargo)
        .args(args)
        .envs(envs.iter().copied())
        .current_dir(workspace_root())
        .status()
        .with_context(|| format!("cannot run cargo {}", args.join(" ")))?;
    eprintln!(
        "<== cargo {} ({:.1} s, {})",
        args.first().copied().unwrap_or(""),
        t0.elapsed().as_secs_f64(),
        if status.success() { "ok" } else { "FAILED" }
    );
    if !status.success() {
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

fn ci() -> Result<()> {
    let t0 = Instant::now();
    let on_ci = env::var("CI").is_ok_and(|v| v == "true");
    eprintln!("cargo xtask ci{}", if on_ci { " (CI=true)" } else { "" });
    cargo(&["fmt", "--all", "--", "--check"], &[])?;
    cargo(
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
        &[],
    )?;
    cargo(&["test", "--workspace"], &[])?;
    // The OpenCV backend: mandatory under CI=true (.ci/run installs libopencv-dev, clang and
    // libclang-dev); elsewhere run when pkg-config finds OpenCV, skipped with a note otherwise.
    let have_opencv = Command::new("pkg-config")
        .args(["--exists", "opencv4"])
        .status()
        .is_ok_and(|s| s.success());
    if on_ci || have_opencv {
        let feat = [
            "-p",
            "twobot-vision",
            "-p",
            "twobot-cli",
            "--features",
            "twobot-vision/opencv,twobot-cli/opencv",
        ];
        let mut clippy = vec!["clippy", "--all-targets"];
        clippy.extend(feat);
        clippy.extend(["--", "-D", "warnings"]);
        cargo(&clippy, &[])?;
        let mut test = vec!["test"];
        test.extend(feat);
        cargo(&test, &[])?;
    } else {
        eprintln!(
            "note: OpenCV not found (pkg-config opencv4): the opencv backend's checks are skipped; CI=true makes them mandatory"
        );
    }
    cargo(
        &["doc", "--workspace", "--no-deps"],
        &[("RUSTDOCFLAGS", "-D warnings")],
    )?;
    // Every library crate packages on its own (README, metadata, no file outside the crate).
    cargo(
        &["package", "--workspace", "--no-verify", "--allow-dirty"],
        &[],
    )?;
    // The tests on the real data beside the project: mandatory under CI=true, run whenever the
    // folder exists, skipped with a note otherwise.
    let shared = workspace_root().join("../shared/data/mrclam/MRCLAM_Dataset6");
    if on_ci || shared.is_dir() {
        let t = Instant::now();
        eprintln!("==> mrclam --check");
        mrclam::run(&workspace_root(), None, true)?;
        eprintln!("<== mrclam ({:.1} s, ok)", t.elapsed().as_secs_f64());
    } else {
        eprintln!(
            "note: ../shared/data/mrclam not found: the real-data checks are skipped; CI=true makes them mandatory"
        );
    }
    let t = Instant::now();
    eprintln!("==> readme --check");
    readme::run(&workspace_root(), true)?;
    eprintln!("<== readme ({:.1} s, ok)", t.elapsed().as_secs_f64());
    let t = Instant::now();
    eprintln!("==> fusion-study --check");
    fusion_study::run(&workspace_root(), true)?;
    eprintln!("<== fusion-study ({:.1} s, ok)", t.elapsed().as_secs_f64());
    let t = Instant::now();
    eprintln!("==> reproduce-tables --check");
    reproduce::reproduce(&workspace_root(), true)?;
    eprintln!(
        "<== reproduce-tables ({:.1} s, ok)",
        t.elapsed().as_secs_f64()
    );
    eprintln!(
        "cargo xtask ci: all checks passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn fit_geometry() -> Result<()> {
    let root = workspace_root();
    let values = thesis::load(&root)?;
    let t0 = Instant::now();
    let geoms = geometry::fit(&values)?;
    println!(
        "table      path      advance      pattern               steps length spacing rot   rms%   max%  cells"
    );
    for g in &geoms {
        println!(
            "{:<10} {:<9} {:<12} {:<21} {:>5} {:>6} {:>7} {:>3} {:>6.2} {:>6.2} {:>5}",
            g.table,
            g.path,
            g.advance,
            g.pattern,
            g.steps,
            g.length_m,
            g.spacing_m,
            g.rotation_deg,
            g.fit_rms_pct,
            g.fit_max_pct,
            g.fit_cells
        );
    }
    geometry::save(&root, &geoms)?;
    eprintln!(
        "fit-geometry: wrote fixtures/thesis/geometry.csv in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
