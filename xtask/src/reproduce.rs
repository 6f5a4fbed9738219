//! `cargo xtask reproduce-tables`: the thesis' tables and claims regenerated, compared cell by
//! cell, written to `docs/reproduction.md`, `docs/reproduction.json` and `docs/figures/*.svg`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path as FsPath;

use anyhow::{Context, Result, bail};
use serde::Serialize;
use twobot_mc::{McConfig, McResult, MeasurementNoise, Methods, Path, StepResult, run};
use twobot_plot::{self as plot, Series, SigmaPoint, TrackFigure};

use crate::geometry::{self, Geometry, quantity};
use crate::thesis::{self, ThesisValue};

/// Monte Carlo samples per table cell, as in the thesis.
const N: usize = 10_000;
/// Samples of the eq. 42 check (σ_θ's standard error 0.22 %).
const N_EQ42: usize = 100_000;

/// How a cell is judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
enum Kind {
    /// Asserted by `--check`.
    Asserted,
    /// Against a reconstructed geometry: asserted against its tolerance like `Asserted`, and
    /// labelled, because the geometry is ours, not the thesis' (see the report).
    Reconstruction,
    /// Shown side by side only; the report gives the evidence why no tolerance applies.
    Shown,
}

/// One compared cell (one record of docs/reproduction.json).
#[derive(Debug, Clone, Serialize)]
struct Cell {
    table: String,
    path: String,
    advance: String,
    method: String,
    sensors: String,
    quantity: String,
    unit: String,
    thesis: f64,
    mc: Option<f64>,
    mc_exact: Option<f64>,
    analytic: Option<f64>,
    /// (compared value) / thesis − 1, where the compared value is named by `method`.
    rel_diff: f64,
    tolerance: f64,
    kind: Kind,
    status: String,
    source: String,
}

fn sensors(sd: f64, sa: f64) -> String {
    format!("σ_d={}%, σ_α={}°", fmt_g(sd * 100.0), fmt_g(sa))
}

fn fmt_g(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// Rounds for the committed report: 6 significant digits.
fn r6(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let mag = 10f64.powi(5 - v.abs().log10().floor() as i32);
    (v * mag).round() / mag
}

struct Runs {
    seed: u64,
    cache: BTreeMap<String, McResult>,
}

impl Runs {
    fn get(
        &mut self,
        key: &str,
        path: &Path,
        sd: f64,
        sa: f64,
        cfg: McConfig,
    ) -> Result<&McResult> {
        let k = format!("{key}|{sd}|{sa}|{}", cfg.samples);
        if !self.cache.contains_key(&k) {
            self.seed += 1;
            let noise = MeasurementNoise::new(sd, sa.to_radians())?;
            let res = run(
                path,
                &noise,
                &McConfig {
                    seed: self.seed,
                    ..cfg
                },
            )?;
            self.cache.insert(k.clone(), res);
        }
        self.cache.get(&k).context("cached run")
    }
}

fn last(r: &McResult) -> &StepResult {
    &r.steps[r.steps.len() - 1]
}

fn table_config() -> McConfig {
    McConfig {
        samples: N,
        seed: 0,
        methods: Methods::BOTH,
        histogram: None,
        cloud: 30,
    }
}

/// Everything the report needs.
struct Outcome {
    cells: Vec<Cell>,
    geometries: Vec<Geometry>,
    figures: Vec<(String, String)>,
    fig53: Vec<(f64, f64)>,
}

fn tolerance_of(v: &ThesisValue, g: &Geometry) -> (f64, Kind) {
    match v.table.as_str() {
        "Table 5.2" => (0.025, Kind::Asserted),
        "Table 5.3" | "Table 5.4" => (0.06, Kind::Reconstruction),
        "Table 6.3" if g.origin == "appendix-c" => (0.025, Kind::Asserted),
        "Table 6.3" if g.fit_max_pct < 2.5 => (0.025, Kind::Reconstruction),
        "Table 6.3" => (f64::NAN, Kind::Shown),
        _ => (f64::NAN, Kind::Shown),
    }
}

fn judge(rel: f64, tol: f64, kind: Kind) -> String {
    if kind == Kind::Shown || !tol.is_finite() {
        "shown".into()
    } else if rel.abs() <= tol {
        "pass".into()
    } else {
        "FAIL".into()
    }
}

fn compute(root: &FsPath) -> Result<Outcome> {
    let values = thesis::load(root)?;
    let fitted = geometry::load(root)?;
    let mut runs = Runs {
        seed: 20_201_000,
        cache: BTreeMap::new(),
    };
    let mut cells = Vec::new();
    let mut geometries: Vec<Geometry> = Vec::new();
    let mut paths: BTreeMap<String, Path> = BTreeMap::new();

    for v in &values {
        let (sd, sa) = (v.sigma_d, v.sigma_alpha_deg);
        match v.table.as_str() {
            "Table 5.2" | "Table 5.3" | "Table 5.4" | "Table 6.3" | "Table 10.1" => {
                let g = geometry::for_group(&fitted, &v.table, &v.path, &v.advance)?;
                let key = format!("{}|{}|{}", g.table, g.path, g.advance);
                if !paths.contains_key(&key) {
                    paths.insert(key.clone(), g.build()?);
                    geometries.push(g.clone());
                }
                let path = &paths[&key];
                let res = runs.get(&key, path, sd, sa, table_config())?;
                let st = last(res);
                let fo = &st.first_order.as_ref().context("first-order")?.stats;
                let ex = &st.exact.as_ref().context("exact")?.stats;
                let (mc, exact, an) = (
                    quantity(fo, &v.quantity)?,
                    quantity(ex, &v.quantity)?,
                    quantity(&st.analytic, &v.quantity)?,
                );
                let (method, compared, reference, tol, kind) = match v.quantity.as_str() {
                    // Table 10.1's simulation column: our MC against our analytic value.
                    "sigma_total_mc" => (
                        "first-order MC vs our analytic",
                        mc,
                        an,
                        0.015,
                        Kind::Asserted,
                    ),
                    "sigma_total_analytic" => ("analytic", an, v.value, 0.01, Kind::Reconstruction),
                    _ => {
                        let (tol, kind) = tolerance_of(v, &g);
                        ("first-order MC", mc, v.value, tol, kind)
                    }
                };
                let rel = compared / reference - 1.0;
                cells.push(Cell {
                    table: v.table.clone(),
                    path: v.path.clone(),
                    advance: v.advance.clone(),
                    method: method.into(),
                    sensors: sensors(sd, sa),
                    quantity: v.quantity.clone(),
                    unit: v.unit.clone(),
                    thesis: v.value,
                    mc: Some(mc),
                    mc_exact: Some(exact),
                    analytic: Some(an),
                    rel_diff: rel,
                    tolerance: tol,
                    kind,
                    status: judge(rel, tol, kind),
                    source: v.source.clone(),
                });
            }
            _ => {}
        }
    }

    // sec. 5.2: σ of the last step / distance travelled = 0.036 (2 %, 0.5°, straight path).
    let straight = geometry::stated_straight(twobot_mc::Advance::Parallel);
    let sp = straight.build()?;
    let distance = 200.0;
    if let Some(v) = values.iter().find(|v| v.table == "sec. 5.2") {
        let res = runs.get(
            "Table 5.2|straight|parallel",
            &sp,
            v.sigma_d,
            v.sigma_alpha_deg,
            table_config(),
        )?;
        let st = last(res);
        let mc = st.first_order.as_ref().context("fo")?.stats.sigma_total() / distance;
        let an = st.analytic.sigma_total() / distance;
        // The thesis prints two significant digits: [0.0355, 0.0365) rounds to 0.036.
        let rel = mc / v.value - 1.0;
        let tol = 0.0005 / v.value;
        cells.push(Cell {
            table: v.table.clone(),
            path: v.path.clone(),
            advance: v.advance.clone(),
            method: "first-order MC".into(),
            sensors: sensors(v.sigma_d, v.sigma_alpha_deg),
            quantity: v.quantity.clone(),
            unit: v.unit.clone(),
            thesis: v.value,
            mc: Some(mc),
            mc_exact: Some(st.exact.as_ref().context("ex")?.stats.sigma_total() / distance),
            analytic: Some(an),
            rel_diff: rel,
            tolerance: tol,
            kind: Kind::Asserted,
            status: judge(rel, tol, Kind::Asserted),
            source: v.source.clone(),
        });
    }

    // Fig. 5.3 / 5.6 sweeps on the straight parallel path, both methods on the same draws.
    let sweep_sa = [0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5, 2.0];
    let sweep_sd = [0.005, 0.01, 0.02, 0.03, 0.04, 0.05];
    let mut fig53 = Vec::new();
    let mut diff_sa = Vec::new();
    let mut rel_sa = (Vec::new(), Vec::new(), Vec::new());
    for &sa in &sweep_sa {
        let res = runs.get("Table 5.2|straight|parallel", &sp, 0.02, sa, table_config())?;
        let st = last(res);
        let d = st.difference.context("both methods")?.thesis_error_bar() / distance;
        fig53.push((sa, d));
        diff_sa.push((sa, 100.0 * d));
        push_rel(&mut rel_sa, sa, st, distance)?;
    }
    let mut diff_sd = Vec::new();
    let mut rel_sd = (Vec::new(), Vec::new(), Vec::new());
    for &sd in &sweep_sd {
        let res = runs.get("Table 5.2|straight|parallel", &sp, sd, 0.5, table_config())?;
        let st = last(res);
        diff_sd.push((
            100.0 * sd,
            100.0 * st.difference.context("both")?.thesis_error_bar() / distance,
        ));
        push_rel(&mut rel_sd, 100.0 * sd, st, distance)?;
    }
    for v in values.iter().filter(|v| v.table == "Fig. 5.3") {
        let (ours, tol, kind, status) = if v.quantity.starts_with("max_difference") {
            let m = fig53
                .iter()
                .filter(|(sa, _)| *sa <= 0.5)
                .map(|p| p.1)
                .fold(0.0, f64::max);
            let st = if m < v.value { "pass" } else { "FAIL" };
            (m, f64::NAN, Kind::Asserted, st.to_owned())
        } else {
            let d = fig53
                .iter()
                .find(|(sa, _)| (*sa - v.sigma_alpha_deg).abs() < 1e-9)
                .map_or(f64::NAN, |p| p.1);
            // Read off a figure and printed with two digits: 10 % tolerance.
            (
                d,
                0.10,
                Kind::Asserted,
                judge(d / v.value - 1.0, 0.10, Kind::Asserted),
            )
        };
        cells.push(Cell {
            table: v.table.clone(),
            path: v.path.clone(),
            advance: v.advance.clone(),
            method: "exact − first-order MC, same draws".into(),
            sensors: if v.quantity.starts_with("max_difference") {
                "σ_d=2%, σ_α ≤ 0.5°".into()
            } else {
                sensors(v.sigma_d, v.sigma_alpha_deg)
            },
            quantity: v.quantity.clone(),
            unit: v.unit.clone(),
            thesis: v.value,
            mc: Some(ours),
            mc_exact: None,
            analytic: None,
            rel_diff: ours / v.value - 1.0,
            tolerance: tol,
            kind,
            status,
            source: v.source.clone(),
        });
    }

    // Eq. 42: σ_θ = √(2n) σ_α at every step (first-order MC, N = 100,000).
    {
        let cfg = McConfig {
            samples: N_EQ42,
            methods: Methods::FIRST_ORDER,
            cloud: 0,
            ..table_config()
        };
        let res = runs.get("eq42", &sp, 0.02, 0.5, cfg)?;
        let mut worst: f64 = 0.0;
        for s in &res.steps {
            let expect = (2.0 * s.step as f64).sqrt() * 0.5f64.to_radians();
            let got = s.first_order.as_ref().context("fo")?.stats.sigma_theta();
            if (got / expect - 1.0).abs() > worst.abs() {
                worst = got / expect - 1.0;
            }
        }
        let expect25 = 50f64.sqrt() * 0.5f64.to_radians();
        cells.push(Cell {
            table: "eq. 42".into(),
            path: "straight".into(),
            advance: "parallel".into(),
            method: "first-order MC, worst of 25 steps".into(),
            sensors: sensors(0.02, 0.5),
            quantity: "sigma_theta (step 25)".into(),
            unit: "rad".into(),
            thesis: expect25,
            mc: Some(expect25 * (1.0 + worst)),
            mc_exact: None,
            analytic: Some(last(res).analytic.sigma_theta()),
            rel_diff: worst,
            tolerance: 0.01,
            kind: Kind::Asserted,
            status: judge(worst, 0.01, Kind::Asserted),
            source: "eq. 42: σ_θ = √(2n)·σ_α (checked at every step; the worst step's relative difference is shown)".into(),
        });
    }

    // Eq. 21's example.
    if let Some(v) = values.iter().find(|v| v.table == "eq. 21") {
        let d = twobot_geom::two_point::max_heading_error(
            0.02,
            0.02,
            0.5,
            45f64.to_radians(),
            30f64.to_radians(),
        )?
        .to_degrees();
        let rel = d / v.value - 1.0;
        cells.push(Cell {
            table: v.table.clone(),
            path: v.path.clone(),
            advance: String::new(),
            method: "eq. 21".into(),
            sensors: "Δr = 2 cm, l = 0.5 m, α = 45°, θ = 30°".into(),
            quantity: v.quantity.clone(),
            unit: v.unit.clone(),
            thesis: v.value,
            mc: None,
            mc_exact: None,
            analytic: Some(d),
            rel_diff: rel,
            tolerance: 0.02,
            kind: Kind::Asserted,
            status: judge(rel, 0.02, Kind::Asserted),
            source: v.source.clone(),
        });
    }

    // Figures.
    let mut figures = Vec::new();
    {
        let res = runs.get(
            "Table 5.2|straight|parallel",
            &sp,
            0.02,
            0.5,
            table_config(),
        )?;
        let mut ellipses = Vec::new();
        let mut clouds = Vec::new();
        let mut sig = Vec::new();
        for s in &res.steps {
            let m = s.first_order.as_ref().context("fo")?;
            let e = m.stats.ellipse();
            sig.push(SigmaPoint {
                step: s.step,
                total: m.stats.sigma_total(),
                major: e.sigma_1,
                minor: e.sigma_2,
            });
            if [1, 2, 8, 14, 20, 25].contains(&s.step) {
                ellipses.push((
                    (
                        s.truth.x + m.stats.mean_error.x,
                        s.truth.y + m.stats.mean_error.y,
                    ),
                    e,
                ));
                clouds.push(m.cloud.clone());
            }
        }
        let fig = TrackFigure {
            title: "Fig. 5.4: straight 200 m path, parallel; first-order MC (N = 10,000, 30 samples drawn), steps 1, 2, 8, 14, 20, 25, 1σ/2σ ellipses; σ_d = 2 %, σ_α = 0.5°".into(),
            tracks: sp.robot_tracks().iter()
                .map(|t| t.iter().map(|p| (p.x, p.y)).collect())
                .collect(),
            ellipses,
            clouds,
            sigmas: None,
            ..Default::default()
        };
        figures.push(("fig_5_4.svg".into(), plot::render(&fig)?));
        let series = vec![
            Series {
                name: "σ (total)".into(),
                points: sig.iter().map(|s| (s.step as f64, s.total)).collect(),
            },
            Series {
                name: "σ₁ (major axis)".into(),
                points: sig.iter().map(|s| (s.step as f64, s.major)).collect(),
            },
            Series {
                name: "σ₂ (minor axis)".into(),
                points: sig.iter().map(|s| (s.step as f64, s.minor)).collect(),
            },
        ];
        figures.push((
            "fig_5_5.svg".into(),
            plot::render_lines(
                "Fig. 5.5: standard deviations per step, straight 200 m path (parallel), σ_d = 2 %, σ_α = 0.5°, first-order MC",
                &[("σ, σ₁, σ₂".into(), "step".into(), "σ [m]".into(), series)],
            )?,
        ));
    }
    figures.push((
        "fig_5_3.svg".into(),
        plot::render_lines(
            "Fig. 5.3: exact vs first-order difference after 200 m (same draws, N = 10,000, straight parallel)",
            &[
                ("vs σ_α (σ_d = 2 %)".into(), "σ_α [°]".into(), "difference / 200 m [%]".into(),
                 vec![Series { name: "√(mean|Δx|² + mean|Δy|²) / 200 m".into(), points: diff_sa }]),
                ("vs σ_d (σ_α = 0.5°)".into(), "σ_d [%]".into(), "difference / 200 m [%]".into(),
                 vec![Series { name: "√(mean|Δx|² + mean|Δy|²) / 200 m".into(), points: diff_sd }]),
            ],
        )?,
    ));
    let rel_series = |r: RelSeries| {
        vec![
            Series {
                name: "σ total / 200 m, first-order".into(),
                points: r.0,
            },
            Series {
                name: "σ total / 200 m, exact".into(),
                points: r.1,
            },
            Series {
                name: "RMS position error / 200 m, exact".into(),
                points: r.2,
            },
        ]
    };
    figures.push((
        "fig_5_6.svg".into(),
        plot::render_lines(
            "Fig. 5.6: relative localization error after 200 m (straight parallel, N = 10,000)",
            &[
                (
                    "vs σ_α (σ_d = 2 %)".into(),
                    "σ_α [°]".into(),
                    "relative error [%]".into(),
                    rel_series(rel_sa),
                ),
                (
                    "vs σ_d (σ_α = 0.5°)".into(),
                    "σ_d [%]".into(),
                    "relative error [%]".into(),
                    rel_series(rel_sd),
                ),
            ],
        )?,
    ));
    let mut panels = Vec::new();
    for (table, path) in [
        ("Table 5.2", "straight"),
        ("Table 5.3", "s"),
        ("Table 5.4", "square"),
    ] {
        for adv in ["parallel", "alternating", "following"] {
            let g = geometry::for_group(&fitted, table, path, adv)?;
            let key = format!("{}|{}|{}", g.table, g.path, g.advance);
            let p = match paths.get(&key) {
                Some(p) => p.clone(),
                None => g.build()?,
            };
            let res = runs.get(&key, &p, 0.02, 0.5, table_config())?;
            let clouds = res
                .steps
                .iter()
                .filter_map(|s| s.exact.as_ref().map(|m| m.cloud.clone()))
                .collect();
            panels.push(TrackFigure {
                title: format!(
                    "{path} / {adv}{}",
                    if g.origin == "fitted" {
                        " (reconstructed)"
                    } else {
                        ""
                    }
                ),
                tracks: p
                    .robot_tracks()
                    .iter()
                    .map(|t| t.iter().map(|q| (q.x, q.y)).collect())
                    .collect(),
                ellipses: Vec::new(),
                clouds,
                sigmas: None,
                ..Default::default()
            });
        }
    }
    figures.push((
        "fig_5_7.svg".into(),
        plot::render_grid(
            "Fig. 5.7: the nine scenarios, 30 sampled localizations per step (exact method), σ_d = 2 %, σ_α = 0.5°",
            &panels,
            3,
        )?,
    ));
    Ok(Outcome {
        cells,
        geometries,
        figures,
        fig53,
    })
}

type RelSeries = (Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn push_rel(r: &mut RelSeries, x: f64, st: &StepResult, distance: f64) -> Result<()> {
    let fo = &st.first_order.as_ref().context("fo")?.stats;
    let ex = &st.exact.as_ref().context("ex")?.stats;
    let bias2 = ex.mean_error.x.powi(2) + ex.mean_error.y.powi(2);
    r.0.push((x, 100.0 * fo.sigma_total() / distance));
    r.1.push((x, 100.0 * ex.sigma_total() / distance));
    r.2.push((
        x,
        100.0 * (ex.sigma_total().powi(2) + bias2).sqrt() / distance,
    ));
    Ok(())
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:+.2} %", 100.0 * v)
    } else {
        "—".into()
    }
}

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => {
            if x == 0.0 {
                return "0".into();
            }
            // Four significant digits, never in exponent form.
            let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
            format!("{x:.digits$}")
        }
        _ => "—".into(),
    }
}

fn tol(c: &Cell) -> String {
    if c.tolerance.is_finite() {
        format!("{:.1} %", 100.0 * c.tolerance)
    } else if c.kind == Kind::Asserted {
        "bound".into()
    } else {
        "—".into()
    }
}

fn render_markdown(o: &Outcome) -> String {
    let mut md = String::new();
    let count = |k: Kind, s: &str| {
        o.cells
            .iter()
            .filter(|c| c.kind == k && c.status == s)
            .count()
    };
    let _ = writeln!(md, "# Reproduction of the thesis' numbers\n");
    let _ = writeln!(
        md,
        "Generated by `cargo xtask reproduce-tables` (deterministic: fixed seeds; do not edit by hand). \
         `cargo xtask reproduce-tables --check` (run by `cargo xtask ci`) fails when an asserted or reconstruction \
         cell is out of tolerance or when this file is stale. Thesis values: `fixtures/thesis/values.csv` (source of every cell \
         beside it); reconstructed geometries: `fixtures/thesis/geometry.csv` (`cargo xtask fit-geometry`). \
         Machine-readable: `docs/reproduction.json`.\n"
    );
    let _ = writeln!(
        md,
        "**Summary.** Asserted cells: {} pass, {} fail. Reconstruction cells (our geometry, the thesis' tolerance): \
         {} pass, {} outside. Shown only: {}.\n",
        count(Kind::Asserted, "pass"),
        count(Kind::Asserted, "FAIL"),
        count(Kind::Reconstruction, "pass"),
        count(Kind::Reconstruction, "FAIL"),
        o.cells.iter().filter(|c| c.kind == Kind::Shown).count()
    );
    let _ = writeln!(
        md,
        "Monte Carlo: N = {N} samples per cell (the thesis' N), both methods on the same draws; *MC* is the \
         first-order method, which is what the thesis' tables report; *exact* the chained perturbed transforms; \
         *analytic* the propagated first-order covariance (Appendix A generalised). Relative difference = \
         compared value / thesis − 1, the compared value being the one the *method* column names.\n"
    );
    let mut tables: Vec<&str> = Vec::new();
    for c in &o.cells {
        if !tables.contains(&c.table.as_str()) {
            tables.push(&c.table);
        }
    }
    for t in tables {
        let _ = writeln!(md, "## {t}\n");
        let _ = writeln!(
            md,
            "| path | advance | sensors | quantity | thesis | MC (first-order) | MC (exact) | analytic | method | rel. diff | tol. | status |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for c in o.cells.iter().filter(|c| c.table == t) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} [{}] | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.path,
                c.advance,
                c.sensors,
                c.quantity,
                c.unit,
                num(Some(c.thesis)),
                num(c.mc),
                num(c.mc_exact),
                num(c.analytic),
                c.method,
                pct(c.rel_diff),
                tol(c),
                match c.kind {
                    Kind::Reconstruction if c.status == "FAIL" =>
                        "outside (reconstruction)".to_owned(),
                    Kind::Reconstruction => "pass (reconstruction)".to_owned(),
                    _ => c.status.clone(),
                }
            );
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Geometries used\n");
    let _ = writeln!(
        md,
        "| table | path | advance | geometry | origin | fit RMS | fit max | cells fitted |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for g in &o.geometries {
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:.2} %")
            } else {
                "—".into()
            }
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            g.table,
            g.path,
            g.advance,
            g.describe(),
            g.origin,
            f(g.fit_rms_pct),
            f(g.fit_max_pct),
            g.fit_cells
        );
    }
    let _ = writeln!(md);
    let fig2 = o
        .fig53
        .iter()
        .find(|p| (p.0 - 2.0).abs() < 1e-9)
        .map_or(f64::NAN, |p| p.1);
    let s_rot: Vec<String> = o
        .geometries
        .iter()
        .filter(|g| g.table == "Table 5.3")
        .map(|g| format!("{}° ({})", g.rotation_deg, g.advance))
        .collect();
    let text = DEVIATIONS
        .replace("{FIG53_2DEG}", &format!("{:.2} %", 100.0 * fig2))
        .replace("{T63_ROWS}", &table_6_3_text(&o.geometries))
        .replace("{S_ROT}", &s_rot.join(", "));
    let _ = writeln!(md, "{text}");
    let _ = writeln!(md, "## Figures\n");
    for (name, _) in &o.figures {
        let _ = writeln!(md, "- [`docs/figures/{name}`](figures/{name})");
    }
    md
}

/// The Table 6.3 square/'S' bullet, from the fits.
fn table_6_3_text(geoms: &[Geometry]) -> String {
    let mut out = String::new();
    for (path, label, spec) in [
        ("s", "'S' parallel", "8 steps, 6 m"),
        ("square", "square parallel", "16 steps, 12 m"),
    ] {
        let Some(g) = geoms
            .iter()
            .find(|g| g.table == "Table 6.3" && g.path == path)
        else {
            continue;
        };
        let _ = if g.fit_max_pct < 2.5 {
            writeln!(
                out,
                "- **Table 6.3 {label}** ({spec}) is reconstructed: with lanes {} m apart and the path rotated {}° the \
                 three σ cells match within {:.2} %; judged at 2.5 % as a reconstruction.",
                g.spacing_m.abs(),
                g.rotation_deg,
                g.fit_max_pct
            )
        } else {
            writeln!(
                out,
                "- **Table 6.3 {label}** ({spec}) cannot be reached by the searched family with lanes at least 0.5 m \
                 apart (the robots must fit side by side; Appendix C's straight experiment used 1.5 m): the best fit \
                 misses by up to {:.1} % (geometry table). The experiment paths were driven by hand and are only drawn \
                 (Fig. 6.4), so this row is shown side by side without a tolerance.",
                g.fit_max_pct
            )
        };
    }
    out.trim_end().to_owned()
}

const DEVIATIONS: &str = "## Deviations and their evidence

- **Table 5.2, Table 6.3 straight parallel** use the geometries the text states (docs/conventions.md, items 3-6;
  Appendix C4's coordinates). Every cell is asserted.
- **Tables 5.3 and 5.4 ('S' and square) are reconstructions.** The text does not give these paths (Fig. 5.7 is a
  picture). The first-order model makes each column satisfy σ² = a·σ_d² + b·σ_α² with (a, b) fixed by the geometry,
  so the thesis' 12 cells per column pin the geometry's signature; `cargo xtask fit-geometry` grid-searches natural
  shapes (two semicircles for 'S', a closed square loop, as the centre line of a two-lane formation or the line of a
  single file) over the number of steps (10-60), the lane spacing (up to 30 m, robot 2's lane on either side) or the
  following gap, the arc length (200 m, or 100π m = 200 m of net advance
  for the 'S'), the rotation of the path (0-175° in 5° steps) and, for following, which robot moves first; then it
  refines spacing (1 cm) and rotation (0.5°) around the best grid point. It minimises the largest relative difference
  of the analytic values against the thesis' cells divided by each cell's tolerance (cells: the table's σ's and, for
  the 'S', Table 10.1's analytic column). The fitted parameters and residuals are
  in the geometry table above. Cells outside their tolerance (6 % for Tables 5.3-5.4, 1 % for Table 10.1's analytic
  column) are reported as *outside (reconstruction)*: the reconstruction, not the method, is what misses them. Table
  10.1 only constrains σ total, which a rotation does not change. Our Monte Carlo stays within 1.5 % of our
  analytic value everywhere, as the thesis' did of its own (≤ 0.79 %).
- **Table 5.3's labels.** Table 5.3 calls σ_x the advancing direction. For an 'S' advancing along +x the bearing
  errors make the *y* spread (across the net advance) dominate, as on the straight path; the thesis' values have
  σ_x ≫ σ_y when σ_α dominates (4.12 vs 1.71 m), which only an 'S' whose net advance is close to the y axis
  produces. The fit confirms it: the generator's 'S' advances along +x, and the fitted rotations are {S_ROT}. So in
  Table 5.3 σ_x is (mostly) the component *across* the net advance, whatever the header says.
- **The orientation of the reconstructed paths** is a fitted parameter (0-175° in 5° steps): the thesis does not
  give it, and rotating a path rotates the covariance (σ_x and σ_y mix, σ total does not change).
- **Table 6.3 straight following** is not specified (no gap given). With robot 2 leading and moving first
  (`following-lead-first`) and a 0.6 m closed-up gap the three σ cells match within 0.3 %. The Table 5.2 order
  (rear robot first) cannot: its across-track σ is 0.117 m for 0.6 m (thesis 0.0895 m) — the two tables used
  opposite orders.
{T63_ROWS}
- **Table 6.3's σ_θ column** is printed with a degree sign but is in radians (√(2n)·0.3° = 0.0234 rad for n = 10).
- **Fig. 5.3.** The figure's σ_d is not stated; we use 2 % (the value of sec. 5.2). On the same draws the
  difference is {FIG53_2DEG} of 200 m at σ_α = 2° (thesis: 1.5 %, read off the figure: asserted within 10 %), and
  below 0.1 % for σ_α ≤ 0.5° (asserted as the bound it is).
- **Eq. 21's example** evaluates to 4.745°, which the thesis rounds to ≈ 4.8° (via 0.083 rad); tolerance 2 %.
- **Sec. 5.2's 0.036** has two significant digits: asserted as σ/200 m ∈ [0.0355, 0.0365).
";

fn render_json(o: &Outcome) -> Result<String> {
    let rounded: Vec<Cell> = o
        .cells
        .iter()
        .map(|c| Cell {
            mc: c.mc.map(r6),
            mc_exact: c.mc_exact.map(r6),
            analytic: c.analytic.map(r6),
            rel_diff: r6(c.rel_diff),
            tolerance: r6(c.tolerance),
            ..c.clone()
        })
        .collect();
    let mut s = serde_json::to_string_pretty(&rounded)?;
    s.push('\n');
    Ok(s)
}

fn print_side_by_side(o: &Outcome) {
    println!(
        "{:<10} {:<8} {:<12} {:<22} {:<22} {:>9} {:>9} {:>9} {:>9} {:>9}  status",
        "table",
        "path",
        "advance",
        "sensors",
        "quantity",
        "thesis",
        "MC",
        "exact",
        "analytic",
        "rel.diff"
    );
    for c in &o.cells {
        println!(
            "{:<10} {:<8} {:<12} {:<22} {:<22} {:>9} {:>9} {:>9} {:>9} {:>9}  {}",
            c.table,
            c.path,
            c.advance,
            c.sensors,
            c.quantity,
            num(Some(c.thesis)),
            num(c.mc),
            num(c.mc_exact),
            num(c.analytic),
            pct(c.rel_diff),
            match c.kind {
                Kind::Reconstruction if c.status == "FAIL" => "outside (reconstruction)",
                Kind::Reconstruction => "pass (reconstruction)",
                _ => &c.status,
            }
        );
    }
}

/// Runs the reproduction. With `check`, fails on an asserted cell out of tolerance or a stale
/// committed report instead of writing it.
pub fn reproduce(root: &FsPath, check: bool) -> Result<()> {
    let t0 = std::time::Instant::now();
    let o = compute(root)?;
    print_side_by_side(&o);
    let md = render_markdown(&o);
    let json = render_json(&o)?;
    let docs = root.join("docs");
    let figs = docs.join("figures");
    let failed: Vec<&Cell> = o
        .cells
        .iter()
        .filter(|c| c.kind != Kind::Shown && c.status == "FAIL")
        .collect();
    let outside = o
        .cells
        .iter()
        .filter(|c| c.kind == Kind::Reconstruction && c.status == "FAIL")
        .count();
    eprintln!(
        "reproduce-tables: {} cells, {} asserted failures, {} reconstruction cells outside tolerance, {:.1} s",
        o.cells.len(),
        failed.len(),
        outside,
        t0.elapsed().as_secs_f64()
    );
    if check {
        for c in &failed {
            eprintln!(
                "  FAIL {} {} {} {} {}: thesis {} vs {} ({} > {})",
                c.table,
                c.path,
                c.advance,
                c.sensors,
                c.quantity,
                c.thesis,
                num(c.mc.or(c.analytic)),
                pct(c.rel_diff),
                tol(c)
            );
        }
        let mut stale = Vec::new();
        let committed = |p: &FsPath| std::fs::read_to_string(p).unwrap_or_default();
        if committed(&docs.join("reproduction.md")) != md {
            stale.push("docs/reproduction.md".to_owned());
        }
        if committed(&docs.join("reproduction.json")) != json {
            stale.push("docs/reproduction.json".to_owned());
        }
        for (name, svg) in &o.figures {
            if committed(&figs.join(name)) != *svg {
                stale.push(format!("docs/figures/{name}"));
            }
        }
        if !stale.is_empty() {
            bail!(
                "the committed report is stale ({}): run `cargo xtask reproduce-tables` and commit",
                stale.join(", ")
            );
        }
        if !failed.is_empty() {
            bail!("{} asserted cells out of tolerance", failed.len());
        }
        eprintln!(
            "reproduce-tables --check: all asserted cells within tolerance; report up to date"
        );
        return Ok(());
    }
    std::fs::create_dir_all(&figs)?;
    std::fs::write(docs.join("reproduction.md"), &md)?;
    std::fs::write(docs.join("reproduction.json"), &json)?;
    for (name, svg) in &o.figures {
        std::fs::write(figs.join(name), svg)?;
    }
    eprintln!(
        "reproduce-tables: wrote docs/reproduction.md, docs/reproduction.json, docs/figures/"
    );
    if !failed.is_empty() {
        bail!(
            "{} asserted cells out of tolerance (see docs/reproduction.md)",
            failed.len()
        );
    }
    Ok(())
}
