//! `cargo xtask explore-study [--seeds N] [--long-seeds M]`: both exploration policies over
//! seeds 1..=N of Table 7.7's tunnel (default 100) and 1..=M of `fixtures/plan/tunnel_long.toml`
//! (default 30), N = 100 intervals per step, one run at a time. Writes `docs/exploration.md`:
//! per tunnel and policy the runs completed out of the passable ones, the driving time and steps
//! against the greedy policy on the seeds both complete, the solving time per step, and every
//! stop with its reason. The times are this machine's; the outcomes are the code's for the seed,
//! whatever the thread count.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use twobot_plan::PlanOptions;
use twobot_plan::explore::{Exploration, Policy, TunnelConfig, explore, passability};

/// One run's outcome.
struct Run {
    seed: u64,
    reached: bool,
    passable: bool,
    steps: usize,
    obstacles: usize,
    backtracks: usize,
    plans: usize,
    driving_s: f64,
    /// Solving time of each driven step, ms.
    step_ms: Vec<f64>,
    /// Wall time of the whole run (every planner call and the policy's own work), s.
    wall_s: f64,
    failure: Option<String>,
}

fn run_one(cfg: &TunnelConfig, seed: u64) -> Result<Run> {
    let options = PlanOptions {
        intervals: 100,
        ..PlanOptions::default()
    };
    let t0 = Instant::now();
    let e: Exploration =
        explore(cfg, seed, &options, |_, _| {}).with_context(|| format!("seed {seed}"))?;
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(Run {
        seed,
        reached: e.reached_end,
        passable: passability(cfg, &e.obstacles).passable,
        steps: e.steps.len(),
        obstacles: e.obstacles.len(),
        backtracks: e.backtracks,
        plans: e.plans,
        driving_s: e.driving_time_s(),
        step_ms: e.steps.iter().map(|s| s.plan.solve_ms).collect(),
        wall_s,
        failure: e.failure,
    })
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The markdown of one tunnel's runs under both policies.
fn section(name: &str, command: &str, thesis: &[Run], search: &[Run]) -> Result<String> {
    let mut md = String::new();
    writeln!(md, "### {name}\n\n`{command}`, seeds 1-{}.\n", thesis.len())?;
    writeln!(
        md,
        "| policy | runs | passable | reached the end | stopped though passable | steps per run (median) | obstacles per run (median) | backtracks (all runs) | planner calls per driven step | solving per driven step: median / p90 / max | wall time per driven step (every planner call and the policy's own work) |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (policy, runs) in [("thesis", thesis), ("search", search)] {
        let reached = runs.iter().filter(|r| r.reached).count();
        let passable = runs.iter().filter(|r| r.passable).count();
        let stuck = runs.iter().filter(|r| !r.reached && r.passable).count();
        let mut steps: Vec<f64> = runs.iter().map(|r| r.steps as f64).collect();
        let mut obstacles: Vec<f64> = runs.iter().map(|r| r.obstacles as f64).collect();
        let backtracks: usize = runs.iter().map(|r| r.backtracks).sum();
        let driven: usize = runs.iter().map(|r| r.steps).sum();
        let plans: usize = runs.iter().map(|r| r.plans).sum();
        let mut ms: Vec<f64> = runs
            .iter()
            .flat_map(|r| r.step_ms.iter().copied())
            .collect();
        let wall: f64 = runs.iter().map(|r| r.wall_s).sum();
        writeln!(
            md,
            "| {policy} | {} | {passable} | {reached} | {stuck} | {:.0} | {:.0} | {backtracks} | {:.2} | {:.0} / {:.0} / {:.0} ms | {:.0} ms |",
            runs.len(),
            quantile(&mut steps, 0.5),
            quantile(&mut obstacles, 0.5),
            plans as f64 / driven.max(1) as f64,
            quantile(&mut ms, 0.5),
            quantile(&mut ms, 0.9),
            quantile(&mut ms, 1.0),
            1e3 * wall / driven.max(1) as f64,
        )?;
    }
    let both: Vec<(&Run, &Run)> = thesis
        .iter()
        .zip(search)
        .filter(|(t, s)| t.reached && s.reached)
        .collect();
    if both.is_empty() {
        writeln!(md, "\nNo seed is completed by both policies.")?;
    } else {
        let (dt, ds): (f64, f64) = (
            both.iter().map(|p| p.0.driving_s).sum(),
            both.iter().map(|p| p.1.driving_s).sum(),
        );
        let (st, ss): (usize, usize) = (
            both.iter().map(|p| p.0.steps).sum(),
            both.iter().map(|p| p.1.steps).sum(),
        );
        let mut ratio: Vec<f64> = both.iter().map(|p| p.1.driving_s / p.0.driving_s).collect();
        writeln!(
            md,
            "\nOn the {} seed{} both complete: driving time {:.1} s (thesis) and {:.1} s (search) in all, \
             search / thesis {:.2} (per seed median {:.2}, range {:.2}-{:.2}); steps {st} and {ss}.",
            both.len(),
            if both.len() == 1 { "" } else { "s" },
            dt,
            ds,
            ds / dt,
            quantile(&mut ratio.clone(), 0.5),
            quantile(&mut ratio.clone(), 0.0),
            quantile(&mut ratio, 1.0),
        )?;
    }
    let stops: Vec<(&str, &Run)> = thesis
        .iter()
        .map(|r| ("thesis", r))
        .chain(search.iter().map(|r| ("search", r)))
        .filter(|(_, r)| !r.reached)
        .collect();
    let search_stops: Vec<&(&str, &Run)> = stops.iter().filter(|s| s.0 == "search").collect();
    if search_stops.is_empty() {
        writeln!(md, "\nThe search policy stopped on no seed.")?;
    } else {
        writeln!(md, "\nStops of the search policy:\n")?;
        for (_, r) in search_stops {
            writeln!(
                md,
                "- seed {} ({}): {}",
                r.seed,
                if r.passable { "passable" } else { "impassable" },
                r.failure.as_deref().unwrap_or("")
            )?;
        }
    }
    let mut reasons: Vec<(String, usize)> = Vec::new();
    for (_, r) in stops.iter().filter(|s| s.0 == "thesis") {
        let why = r.failure.as_deref().unwrap_or("");
        let why = if why.contains("no final position") {
            "no admissible ring point ahead of the mover"
        } else if why.contains("infeasible") || why.contains("no path") {
            "no path to a ring target inside the ring"
        } else if why.contains("did not converge") {
            "a plan that did not converge"
        } else {
            why.split_once(": ").map_or(why, |w| w.1)
        };
        match reasons.iter_mut().find(|(w, _)| w == why) {
            Some((_, n)) => *n += 1,
            None => reasons.push((why.to_owned(), 1)),
        }
    }
    if !reasons.is_empty() {
        writeln!(md, "\nStops of the thesis policy, by reason:\n")?;
        for (why, n) in reasons {
            writeln!(md, "- {n} × {why}")?;
        }
    }
    Ok(md)
}

/// Runs the study and writes `docs/exploration.md`.
pub fn run(root: &Path, args: &[String]) -> Result<()> {
    let mut seeds = 100u64;
    let mut long_seeds = 30u64;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let value = |v: Option<&String>| -> Result<u64> {
            v.and_then(|s| s.parse().ok())
                .with_context(|| format!("explore-study: {a} needs a whole number"))
        };
        match a.as_str() {
            "--seeds" => seeds = value(it.next())?,
            "--long-seeds" => long_seeds = value(it.next())?,
            other => bail!("explore-study: unknown argument '{other}' (--seeds N, --long-seeds M)"),
        }
    }
    let long_path = root.join("fixtures/plan/tunnel_long.toml");
    let long = TunnelConfig::from_toml(
        &std::fs::read_to_string(&long_path)
            .with_context(|| format!("reading {}", long_path.display()))?,
    )?;
    let tunnels = [
        (
            "Table 7.7's tunnel (9 m × 30 m, one ellipse of 0.5-2 m semi-axes per step)",
            "twobot explore --policy P --seed S",
            TunnelConfig::default(),
            seeds,
        ),
        (
            "fixtures/plan/tunnel_long.toml (9 m × 100 m, ellipses of 0.3-0.8 m)",
            "twobot explore --config fixtures/plan/tunnel_long.toml --policy P --seed S",
            long,
            long_seeds,
        ),
    ];
    let total: u64 = tunnels.iter().map(|t| 2 * t.3).sum();
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{pos}/{len} runs, {elapsed}, about {eta} left]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut md = String::from(
        "# Exploration: the thesis' greedy policy and the search policy\n\n\
         Generated by `cargo xtask explore-study` (both policies, every seed, N = 100 intervals \
         per step, one run at a time on this 2-core machine; the outcomes depend only on the \
         seed, the times on the machine). A run *reaches the end* when a mover comes within ε \
         of the tunnel's end; every driven step's path is re-integrated by RK4 and clears every \
         constraint by −1 mm. *Passable* is the policy-free verdict of \
         `twobot_plan::explore::passability` on every obstacle the run placed: a disc of radius \
         ε gets from the tunnel's start to its end between the walls and the obstacles, each \
         grown by ε, on a 0.2 m grid.\n\n\
         The policies (rustdoc of `twobot_plan::explore`): **thesis** — Appendix E's greedy \
         step to the most advanced point of the ring r = r_max, with fall-backs (next ring \
         points, a role swap, up to ten draws of the new obstacle), new obstacles before every \
         step; **search** — a depth-first search over steps to points on the ring and on two \
         circles inside it, screened by the mover's grid reach, forward steps (0.1 m nearer the \
         end along the free space) before sideways ones, ranked by a look-ahead and the distance \
         left, the better progress per driving time of two verified plans driven, planned steps \
         back out of dead ends; new obstacles when the stationary robot stands further along \
         than ever, never redrawn. So the two runs of a seed meet different obstacles once \
         their steps differ.\n\n",
    );
    for (name, command, cfg, n) in &tunnels {
        let mut by_policy = Vec::new();
        for policy in [Policy::Thesis, Policy::Search] {
            let cfg = TunnelConfig {
                policy,
                ..cfg.clone()
            };
            let mut runs = Vec::new();
            for seed in 1..=*n {
                bar.set_message(format!("{} policy, seed {seed}", policy.name()));
                runs.push(run_one(&cfg, seed)?);
                bar.inc(1);
            }
            by_policy.push(runs);
        }
        md.push_str(&section(name, command, &by_policy[0], &by_policy[1])?);
        md.push('\n');
    }
    bar.finish_and_clear();
    let path = root.join("docs/exploration.md");
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, md.trim_end().to_owned() + "\n")
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
