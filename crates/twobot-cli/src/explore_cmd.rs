//! `twobot explore`: the multi-step tunnel exploration (twobot-plan's `explore`).

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use serde::Serialize;
use twobot_plan::explore::{Exploration, ExploreStep, Policy, TunnelConfig, explore, passability};
use twobot_plan::{Ellipse, PlanOptions};
use twobot_plot::{TunnelFigure, render_tunnel};

use crate::io::{csv_bytes, input_err};
use crate::output::Outputs;

/// Arguments of `twobot explore`.
#[derive(clap::Args)]
pub struct Args {
    /// Tunnel, robots, visibility and obstacle settings (default: Table 7.7 / Appendix E).
    #[arg(long, value_name = "TUNNEL.toml")]
    pub config: Option<PathBuf>,
    /// Seed of the random obstacles.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How the steps are chosen: `search` (backtracks out of dead ends; the default) or
    /// `thesis` (Appendix E's greedy policy, Table 7.7's runs). Overrides the config's `policy`.
    #[arg(long, value_enum)]
    pub policy: Option<PolicyArg>,
    /// Transcription intervals per step.
    #[arg(long, default_value_t = 100)]
    pub intervals: usize,
    /// Output folder: step_NN.csv (trajectory), step_NN.toml (the step's problem, for
    /// `twobot plan`), summary.json, run.svg, frames/frame_NN.svg, and on a stop
    /// failed_step.toml (the step that could not be taken, with every obstacle known then).
    /// The folder must be new or empty.
    #[arg(long, short, value_name = "DIR", default_value = "explore-out")]
    pub out: PathBuf,
    /// Write into a non-empty --out folder: the files an earlier run wrote there (step_NN.*,
    /// frames/frame_NN.svg, run.svg, summary.json, failed_step.toml) are replaced or removed;
    /// every other file is kept.
    #[arg(long)]
    pub force: bool,
}

/// `--policy`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum PolicyArg {
    /// Depth-first search with backtracking.
    Search,
    /// The thesis' greedy policy.
    Thesis,
}

/// The files `twobot explore` writes in its folder (relative paths).
fn owned(rel: &Path) -> bool {
    let Some(name) = rel.to_str() else {
        return false;
    };
    let numbered = |s: &str, prefix: &str, ext: &str| {
        s.strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(ext))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    matches!(name, "summary.json" | "run.svg" | "failed_step.toml")
        || numbered(name, "step_", ".csv")
        || numbered(name, "step_", ".toml")
        || numbered(name, "frames/frame_", ".svg")
}

#[derive(Serialize)]
struct StepSummary {
    step: usize,
    mover: u8,
    /// The step drives back out of a dead end.
    backtrack: bool,
    start: [f64; 2],
    target: [f64; 2],
    stationary: [f64; 2],
    obstacles: usize,
    converged: bool,
    t_f_s: f64,
    path_length_m: f64,
    iterations: usize,
    max_violation: f64,
    min_clearance_m: f64,
    solve_ms: f64,
}

#[derive(Serialize)]
struct Summary {
    status: &'static str,
    /// The exploration policy: `search` or `thesis`.
    policy: &'static str,
    /// Whether the tunnel with every obstacle placed lets a disc of radius ε through, whatever
    /// the policy does (the way closes at `closes_at_y_m` when it does not).
    passable: bool,
    closes_at_y_m: Option<f64>,
    /// Steps driven back out of dead ends (the thesis' policy never backtracks).
    backtracks: usize,
    /// Dead ends whose way back could not be planned (the search went on from where the
    /// robots stood).
    unreturned: usize,
    /// Planner calls, the driven steps' included.
    plans: usize,
    failure: Option<String>,
    seed: u64,
    steps: usize,
    obstacles: usize,
    obstacles_redrawn: usize,
    /// New obstacles not placed for want of room (search policy).
    obstacles_unplaced: usize,
    /// Steps in which the robots swapped roles because the mover was stuck.
    role_swaps: usize,
    total_time_s: f64,
    total_solve_ms: f64,
    final_y_m: [f64; 2],
    per_step: Vec<StepSummary>,
}

/// The tunnel after `upto` steps, titled `title`; `ring` draws the last step's visibility
/// ring.
fn tunnel_svg(
    cfg: &TunnelConfig,
    run: &Exploration,
    upto: usize,
    obstacles: &[Ellipse],
    ring: bool,
    title: String,
) -> Result<String> {
    let steps = &run.steps[..upto.min(run.steps.len())];
    let mut robots = [
        (
            1,
            (cfg.robots.robot1_position[0], cfg.robots.robot1_position[1]),
        ),
        (
            2,
            (cfg.robots.robot2_position[0], cfg.robots.robot2_position[1]),
        ),
    ];
    for st in steps {
        if let Some(end) = st.plan.states.last() {
            robots[usize::from(st.mover) - 1].1 = (end[0], end[1]);
        }
    }
    let fig = TunnelFigure {
        title,
        walls_x_m: cfg.tunnel.x,
        y_m: cfg.tunnel.y,
        eps_m: cfg.visibility.eps,
        obstacles: obstacles.iter().map(crate::plan_cmd::obstacle).collect(),
        paths: steps
            .iter()
            .map(|st| {
                let path = st.plan.states.iter().map(|s| (s[0], s[1])).collect();
                (usize::from(st.mover), path)
            })
            .collect(),
        ring: steps.last().filter(|_| ring).map(|st| {
            (
                (st.scenario.stationary[0], st.scenario.stationary[1]),
                st.scenario.r_max,
            )
        }),
        robots: robots.to_vec(),
        // The mover of the step that could not be planned, where it stood.
        stop: (upto == run.steps.len())
            .then_some(run.failure.as_ref())
            .flatten()
            .map(|why| {
                let mover = run.steps.last().map_or(2, |st| 3 - usize::from(st.mover));
                let step = why.split(':').next().unwrap_or("the last step").to_owned();
                (robots[mover - 1].1, step)
            }),
    };
    Ok(render_tunnel(&fig)?)
}

/// `failed_step.toml`: the problem of the step that could not be taken (a `twobot plan`
/// scenario holding every obstacle known at the stop), headed by the reason and both robots'
/// poses.
fn failed_step_toml(
    run: &Exploration,
    problem: &twobot_plan::Scenario,
    why: &str,
) -> Result<String> {
    let mut text = format!(
        "# twobot explore ({} policy) stopped: {why}\n",
        run.policy.name()
    );
    for (k, r) in run.robots.iter().enumerate() {
        text.push_str(&format!(
            "# robot {} at x = {:.4} m, y = {:.4} m, theta = {:.3} deg (counter-clockwise from +x)\n",
            k + 1,
            r[0],
            r[1],
            r[2].to_degrees()
        ));
    }
    text.push_str(&format!(
        "# {} obstacles known; the target below is the next step's most advanced ring point\n",
        problem.ellipses.len()
    ));
    text.push_str(&problem.to_toml()?);
    Ok(text)
}

fn trajectory_csv(st: &ExploreStep) -> Result<Vec<u8>> {
    csv_bytes(&crate::plan_cmd::trajectory_rows(&st.plan))
}

/// Runs the subcommand.
pub fn run(a: &Args) -> Result<()> {
    let mut out = Outputs::new(a.config.as_slice());
    let dir = out.declare_dir("--out", &a.out, a.force, owned)?;
    let mut cfg = match &a.config {
        None => TunnelConfig::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| input_err(format!("{}: cannot read: {e}", p.display())))?;
            TunnelConfig::from_toml(&text)
                .map_err(|e| input_err(format!("{}: {e}", p.display())))?
        }
    };
    match a.policy {
        Some(PolicyArg::Search) => cfg.policy = Policy::Search,
        Some(PolicyArg::Thesis) => cfg.policy = Policy::Thesis,
        None => {}
    }
    if a.intervals < 10 {
        return Err(input_err(format!(
            "--intervals must be at least 10, got {}",
            a.intervals
        )));
    }
    let options = PlanOptions {
        intervals: a.intervals,
        ..PlanOptions::default()
    };
    options
        .validate()
        .map_err(|e| input_err(format!("--intervals: {e}")))?;
    // Steps are bounded by max_steps: the bar shows the step being solved, done / at most,
    // and an estimate of the time left at the pace so far (a run may end sooner).
    let bar = indicatif::ProgressBar::new(cfg.max_steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {msg} [{pos}/{len} steps done, {elapsed}, at most {eta} left]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.set_message("solving step 1");
    let run = explore(&cfg, a.seed, &options, |k, st| {
        bar.set_position(k as u64);
        bar.set_message(format!(
            "solving step {} (step {k}: robot {} to ({:.2}, {:.2}) in {:.3} s, {} obstacles)",
            k + 1,
            st.mover,
            st.scenario.target[0],
            st.scenario.target[1],
            st.plan.t_f,
            st.scenario.ellipses.len()
        ));
    })
    .map_err(|e| input_err(e.to_string()))?;
    bar.finish_and_clear();
    let mut per_step = Vec::new();
    for (k, st) in run.steps.iter().enumerate() {
        out.add_in_dir(
            &dir,
            Path::new(&format!("step_{:02}.csv", k + 1)),
            trajectory_csv(st)?,
        )?;
        out.add_in_dir(
            &dir,
            &Path::new("frames").join(format!("frame_{:02}.svg", k + 1)),
            tunnel_svg(
                &cfg,
                &run,
                k + 1,
                &st.scenario.ellipses,
                true,
                format!(
                    "twobot explore, seed {}: step {} of {}, robot {} {}",
                    a.seed,
                    k + 1,
                    run.steps.len(),
                    st.mover,
                    if st.backtrack {
                        "drives back out of a dead end"
                    } else {
                        "moves"
                    }
                ),
            )?
            .into_bytes(),
        )?;
        out.add_in_dir(
            &dir,
            Path::new(&format!("step_{:02}.toml", k + 1)),
            st.scenario.to_toml()?.into_bytes(),
        )?;
        let p = &st.plan;
        per_step.push(StepSummary {
            step: k + 1,
            mover: st.mover,
            backtrack: st.backtrack,
            start: [st.scenario.start[0], st.scenario.start[1]],
            target: st.scenario.target,
            stationary: st.scenario.stationary,
            obstacles: st.scenario.ellipses.len(),
            converged: p.converged,
            t_f_s: p.t_f,
            path_length_m: p.path_length_m,
            iterations: p.iterations,
            max_violation: p.max_violation,
            min_clearance_m: p.min_clearance_m,
            solve_ms: p.solve_ms,
        });
    }
    if let (Some(f), Some(why)) = (&run.failed, &run.failure) {
        out.add_in_dir(
            &dir,
            Path::new("failed_step.toml"),
            failed_step_toml(&run, f, why)?.into_bytes(),
        )?;
    }
    out.add_in_dir(
        &dir,
        Path::new("run.svg"),
        tunnel_svg(
            &cfg,
            &run,
            run.steps.len(),
            &run.obstacles,
            false,
            format!(
                "twobot explore, seed {}: {} after {} steps, {:.1} s of driving",
                a.seed,
                if run.reached_end {
                    "reached the end"
                } else {
                    "stopped (see summary.json)"
                },
                run.steps.len(),
                run.driving_time_s()
            ),
        )?
        .into_bytes(),
    )?;
    let verdict = passability(&cfg, &run.obstacles);
    let summary = Summary {
        policy: run.policy.name(),
        passable: verdict.passable,
        closes_at_y_m: (!verdict.passable).then_some(verdict.reached_y_m),
        backtracks: run.backtracks,
        unreturned: run.unreturned,
        plans: run.plans,
        status: if run.reached_end {
            "reached_end"
        } else {
            "failed"
        },
        failure: run.failure.clone(),
        seed: a.seed,
        steps: run.steps.len(),
        obstacles: run.obstacles.len(),
        obstacles_redrawn: run.redrawn,
        obstacles_unplaced: run.unplaced,
        role_swaps: run.swaps,
        total_time_s: run.driving_time_s(),
        total_solve_ms: run.steps.iter().map(|s| s.plan.solve_ms).sum(),
        final_y_m: [run.robots[0][1], run.robots[1][1]],
        per_step,
    };
    out.add_in_dir(
        &dir,
        Path::new("summary.json"),
        serde_json::to_vec_pretty(&summary)?,
    )?;
    out.clear_stale(&dir);
    out.commit()?;
    eprintln!(
        "twobot explore: {}, {}, robots at y = {:.2} / {:.2} m, {:.2} s of driving, {:.0} ms solving{}",
        crate::wording::count(summary.steps, "step"),
        crate::wording::count(summary.obstacles, "obstacle"),
        summary.final_y_m[0],
        summary.final_y_m[1],
        summary.total_time_s,
        summary.total_solve_ms,
        run.failure
            .as_ref()
            .map(|f| format!(" — stopped: {f}"))
            .unwrap_or_default()
    );
    if run.reached_end {
        Ok(())
    } else {
        Err(anyhow!(
            "exploration stopped: {}; {}",
            run.failure.unwrap_or_default(),
            if verdict.passable {
                format!(
                    "the tunnel is passable for the robots' ε: the {} policy gave up{}",
                    run.policy.name(),
                    if run.policy == Policy::Search {
                        " (a policy failure: please report it with failed_step.toml)"
                    } else {
                        " (--policy search backtracks out of dead ends)"
                    }
                )
            } else {
                format!(
                    "the tunnel is impassable for the robots' ε: it closes at y ≈ {:.1} m",
                    verdict.reached_y_m
                )
            }
        ))
    }
}
