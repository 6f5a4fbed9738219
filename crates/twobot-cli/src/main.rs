//! `twobot`: two-robot cooperative self-localization from the command line.
//!
//! * `twobot localize STEPS.csv` — both robots' poses and covariances from step measurements.
//! * `twobot fuse MEAS.csv` — N robots, every measurement, maximum likelihood (twobot-fuse).
//! * `twobot evaluate --truth … --estimate …` — errors and NEES against ground truth.
//! * `twobot mrclam DATASET_DIR` — real robots: MRCLAM logs fused and evaluated.
//! * `twobot path --shape … --advance …` — the thesis' path families as pose and step files.
//! * `twobot simulate POSES.csv --sigma-d … --sigma-alpha-deg …` — Monte Carlo accuracy.
//! * `twobot follow …` — closed-loop polar path following (twobot-follow).
//! * `twobot plan SCENARIO.toml` — minimum-time step planning (twobot-plan).
//! * `twobot explore [--config TUNNEL.toml] [--seed S] [--out DIR]` — multi-step tunnel run.
//! * `twobot vision FRAME…` — ball, bearing and range from turret frames (twobot-vision).
//! * `twobot vision-steps --frames DIR --turret TURRET.csv` — an experiment's frames to steps.
//!
//! Exit codes: 0 success, 2 bad input (the message names the file, line and field), 1 any other
//! failure. Output files are written only when everything succeeded, each atomically.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod common;
mod evaluate_cmd;
mod explore_cmd;
mod follow_cmd;
mod fuse_cmd;
mod io;
mod limits;
mod localize;
mod mrclam_cmd;
mod output;
mod path_cmd;
mod plan_cmd;
mod pose_csv;
mod simulate;
mod simulate_fused;
mod vision_cmd;
mod wording;

use twobot_plot as plot;

/// Two-robot (and N-robot) cooperative self-localization from range and mutual bearings:
/// localize, fuse, evaluate, mrclam, path, simulate, follow, plan, explore, vision, vision-steps. Files use
/// metres and degrees counter-clockwise from +x (REP-103).
#[derive(Parser)]
#[command(name = "twobot", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Localize both robots from a steps CSV (mover, r_m, alpha_s_deg, alpha_t_deg), with
    /// first-order covariances.
    Localize(localize::Args),
    /// Fuse every measurement of N robots (ranges, bearings, odometry) by maximum likelihood,
    /// with marginal covariances: smoother or fixed-lag filter.
    Fuse(fuse_cmd::Args),
    /// Evaluate estimated poses against ground truth: position and heading errors, RPE, NEES
    /// with χ² bounds and a consistency verdict (poses CSVs or TUM files).
    Evaluate(evaluate_cmd::Args),
    /// A UTIAS MRCLAM dataset's raw logs fused in the configurations a user compares, each
    /// evaluated against the Vicon truth, plus the thesis' single steps: a report folder.
    Mrclam(mrclam_cmd::Args),
    /// Generate a thesis path family (straight, s, square × parallel, alternating, following).
    Path(path_cmd::Args),
    /// Monte Carlo simulation of the localization error along a poses CSV.
    Simulate(simulate::Args),
    /// Closed-loop polar path following about the stationary robot (sec. 7.2).
    Follow(follow_cmd::Args),
    /// Minimum-time step planning with bounds, visibility ring and obstacles (sec. 7.1).
    Plan(plan_cmd::Args),
    /// Multi-step tunnel exploration (sec. 7.1.4(2), Table 7.7): random obstacles, alternating
    /// minimum-time steps to the most advanced point on the ring.
    Explore(explore_cmd::Args),
    /// Find the target ball in turret frames: bearing (eq. 46-47) and range (eq. 48-49 or
    /// pinhole).
    Vision(vision_cmd::Args),
    /// An experiment folder of per-step frame pairs + turret angles -> steps CSV for `localize`.
    VisionSteps(vision_cmd::StepsArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Localize(a) => localize::run(&a),
        Command::Fuse(a) => fuse_cmd::run(&a),
        Command::Evaluate(a) => evaluate_cmd::run(&a),
        Command::Mrclam(a) => mrclam_cmd::run(&a),
        Command::Path(a) => path_cmd::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Follow(a) => follow_cmd::run(&a),
        Command::Plan(a) => plan_cmd::run(&a),
        Command::Explore(a) => explore_cmd::run(&a),
        Command::Vision(a) => vision_cmd::run(&a),
        Command::VisionSteps(a) => vision_cmd::run_steps(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("twobot: error: {e:#}");
            if e.downcast_ref::<io::InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
