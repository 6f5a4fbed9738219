//! `cargo xtask mrclam [DIR]`: the relative orientation method on real robots. Reads the derived
//! MRCLAM tables (UTIAS multi-robot dataset, Leung et al., IJRR 2011; shipped beside the project
//! in `shared/data/mrclam`, not part of its source), localizes every clean single step with
//! twobot-geom, and checks the errors against the first-order covariance for several sensor
//! models. Writes `docs/mrclam.md`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use statrs::statistics::{Data, OrderStatistics};
use twobot_geom::{MeasurementNoise, PoseEstimate, Se2, StepMeasurement, propagate_covariance};

#[derive(Debug, Deserialize)]
struct Row {
    r_m: f64,
    alpha_s_deg: f64,
    alpha_t_deg: f64,
    r_avg_m: f64,
    init_x_m: f64,
    init_y_m: f64,
    init_theta_deg: f64,
    true_x_m: f64,
    true_y_m: f64,
    true_theta_deg: f64,
    est_x_m: f64,
    est_y_m: f64,
    est_theta_deg: f64,
    main: u8,
}

#[derive(Debug, Deserialize)]
struct SummaryRow {
    truth: String,
    variant: String,
    subset: String,
    sigma_set: String,
    n: usize,
    pos_err_mean_m: f64,
    pos_err_rms_m: f64,
    head_err_std_deg: f64,
    nees_pos_mean: f64,
    #[serde(rename = "d2<=2.279 (68.27%)")]
    d68: f64,
    #[serde(rename = "d2<=6.180 (95.45%)")]
    d95: f64,
    #[serde(rename = "|eth|<=1sig")]
    e1: f64,
    #[serde(rename = "|eth|<=2sig")]
    e2: f64,
}

struct Stats {
    n: usize,
    pos_mean: f64,
    pos_median: f64,
    pos_rms: f64,
    pos_p95: f64,
    head_std_deg: f64,
    nees: f64,
    d68: f64,
    d95: f64,
    e1: f64,
    e2: f64,
}

fn stats(rows: &[&Row], noise: &MeasurementNoise, use_avg: bool) -> Result<Stats> {
    let mut pos = Vec::new();
    let mut heads = Vec::new();
    let (mut nees, mut d68, mut d95, mut e1, mut e2) = (0.0, 0, 0, 0, 0);
    for r in rows {
        let st = Se2::new(r.init_x_m, r.init_y_m, r.init_theta_deg.to_radians());
        let range = if use_avg { r.r_avg_m } else { r.r_m };
        let m = StepMeasurement::new(
            range,
            r.alpha_s_deg.to_radians(),
            r.alpha_t_deg.to_radians(),
        )?;
        let est = propagate_covariance(&PoseEstimate::exact(st), &m, noise);
        let truth = Se2::new(r.true_x_m, r.true_y_m, r.true_theta_deg.to_radians());
        let e = est.pose.error_from(&truth);
        pos.push(e.x.hypot(e.y));
        heads.push(e.z);
        let c = est.covariance;
        let det = c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)];
        if det <= 0.0 {
            bail!("degenerate covariance");
        }
        let d2 =
            (c[(1, 1)] * e.x * e.x - 2.0 * c[(0, 1)] * e.x * e.y + c[(0, 0)] * e.y * e.y) / det;
        nees += d2;
        d68 += usize::from(d2 <= 2.279);
        d95 += usize::from(d2 <= 6.180);
        let sth = c[(2, 2)].sqrt();
        e1 += usize::from(e.z.abs() <= sth);
        e2 += usize::from(e.z.abs() <= 2.0 * sth);
    }
    let n = pos.len();
    let nf = n as f64;
    // Quantiles as every table of the project states them (statrs, R's type 8).
    let mut data = Data::new(pos.clone());
    let mut pct = |q: f64| data.quantile(q);
    let hm = heads.iter().sum::<f64>() / nf;
    let hs = (heads.iter().map(|h| (h - hm).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
    Ok(Stats {
        n,
        pos_mean: pos.iter().sum::<f64>() / nf,
        pos_median: pct(0.5),
        pos_rms: (pos.iter().map(|p| p * p).sum::<f64>() / nf).sqrt(),
        pos_p95: pct(0.95),
        head_std_deg: hs.to_degrees(),
        nees: nees / nf,
        d68: f64::from(d68 as u32) / nf,
        d95: f64::from(d95 as u32) / nf,
        e1: f64::from(e1 as u32) / nf,
        e2: f64::from(e2 as u32) / nf,
    })
}

/// Runs the comparison and writes `docs/mrclam.md`; with `check`, fails instead when the
/// committed file differs from what the data gives.
pub fn run(root: &Path, dir: Option<&str>, check: bool) -> Result<()> {
    let dir = dir.map_or_else(
        || root.join("../shared/data/mrclam"),
        |d| Path::new(d).to_owned(),
    );
    let steps_file = dir.join("steps_single.csv");
    let mut rdr = csv::Reader::from_path(&steps_file).with_context(|| {
        format!(
            "cannot read {} (pass the folder as an argument)",
            steps_file.display()
        )
    })?;
    let all: Vec<Row> = rdr.deserialize().collect::<Result<_, _>>()?;
    let rows: Vec<&Row> = all.iter().filter(|r| r.main == 1).collect();
    let mut summary: Vec<SummaryRow> = Vec::new();
    if let Ok(mut r) = csv::Reader::from_path(dir.join("single_step_summary.csv")) {
        for rec in r.deserialize::<SummaryRow>() {
            summary.extend(rec.ok());
        }
    }
    // Our eq. 23-24 against the dataset's own estimate columns (an independent implementation).
    let mut worst_agree: f64 = 0.0;
    for r in &rows {
        let st = Se2::new(r.init_x_m, r.init_y_m, r.init_theta_deg.to_radians());
        let m = StepMeasurement::new(
            r.r_m,
            r.alpha_s_deg.to_radians(),
            r.alpha_t_deg.to_radians(),
        )?;
        let p = twobot_geom::locate(&st, &m);
        let e = p.error_from(&Se2::new(
            r.est_x_m,
            r.est_y_m,
            r.est_theta_deg.to_radians(),
        ));
        worst_agree = worst_agree
            .max(e.x.abs())
            .max(e.y.abs())
            .max(e.z.abs().to_degrees() / 100.0);
    }
    let sets = [
        ("thesis experiment (1%, 0.3 deg)", 0.01, 0.3),
        ("thesis MC (2%, 0.5 deg)", 0.02, 0.5),
        ("MRCLAM robust (MAD)", 0.040_383_3, 0.415_814),
        ("MRCLAM std (no gross)", 0.043_030_5, 0.794_667),
    ];
    let mut md = String::new();
    let _ = writeln!(md, "# The method on real robots: MRCLAM single steps\n");
    let _ = writeln!(
        md,
        "Generated by `cargo xtask mrclam` from the derived MRCLAM tables (UTIAS Multi-Robot Cooperative \
         Localization and Mapping dataset, datasets 6-7: K. Y. K. Leung, Y. Halpern, T. D. Barfoot, H. H. T. Liu, \
         IJRR 30(8), 2011), which sit beside the project in `shared/data/mrclam` and are not part of its source. \
         Real robots measured each other's range and bearing with monocular cameras; Vicon gives the truth. \
         Each clean pair (`main = 1`: |dt| ≤ 0.05 s, good ground truth; {} steps) is one localization step: the \
         stationary robot's true pose plus the measurement `(r, α_s, α_t)` gives the mover's pose by eq. 23-24, \
         with the first-order covariance of eq. 35. The robots do not stand still in this dataset (they drive \
         continuously), so these are the method's errors under motion and time-stamp jitter.\n",
        rows.len()
    );
    let _ = writeln!(
        md,
        "**Our eq. 23-24 against the dataset's own `est_*` columns** (computed independently when the tables were \
         made): largest difference {worst_agree:.1e} m (positions; headings scaled by 1/100 m/°), i.e. agreement to \
         the CSV's rounding.\n"
    );
    let _ = writeln!(
        md,
        "| range | sensor model (σ_d, σ_α) | n | mean pos. error | median | RMS | p95 | σ heading | NEES (2-D, ideal 2) | in 68 % ellipse | in 95 % ellipse | \\|e_θ\\| ≤ 1σ | ≤ 2σ | reference (single_step_summary.csv) |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for use_avg in [false, true] {
        for (name, sd, sa) in sets {
            // The average of the two robots' independent range readings has σ_d/√2.
            let sd_eff = if use_avg { sd / 2f64.sqrt() } else { sd };
            let noise = MeasurementNoise::new(sd_eff, f64::to_radians(sa))?;
            let s = stats(&rows, &noise, use_avg)?;
            let reference = summary
                .iter()
                .find(|x| {
                    x.truth == "nominal"
                        && x.subset == "|dt|<=0.05"
                        && x.sigma_set == name
                        && (x.variant == "r_a") != use_avg
                        && (!use_avg || x.variant.starts_with("r_avg="))
                })
                .map_or("—".to_owned(), |x| {
                    format!(
                        "n {}, mean {:.4} m, RMS {:.4} m, σ_θ {:.3}°, NEES {:.3}, 68 % {:.3}, 95 % {:.3}, 1σ {:.3}, 2σ {:.3}",
                        x.n, x.pos_err_mean_m, x.pos_err_rms_m, x.head_err_std_deg, x.nees_pos_mean, x.d68, x.d95, x.e1, x.e2
                    )
                });
            let _ = writeln!(
                md,
                "| {} | {name}: {:.2} %, {:.3}° | {} | {:.4} m | {:.4} m | {:.4} m | {:.4} m | {:.3}° | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {reference} |",
                if use_avg {
                    "r_avg (both robots)"
                } else {
                    "r (observer)"
                },
                sd * 100.0,
                sa,
                s.n,
                s.pos_mean,
                s.pos_median,
                s.pos_rms,
                s.pos_p95,
                s.head_std_deg,
                s.nees,
                s.d68,
                s.d95,
                s.e1,
                s.e2
            );
        }
    }
    let _ = writeln!(
        md,
        "\n**Model.** `r (observer)` uses the observer's range reading; `r_avg` the mean of both robots' readings \
         (as the thesis did, sec. 6.1), whose error has σ_d/√2. Median and p95 are R's type-8 quantiles (statrs). Ellipse fractions use χ²₂ quantiles 2.279 (68.27 %) and \
         6.180 (95.45 %).\n\n\
         **Reading.** With the thesis' own sensor figures (1 %, 0.3°) the predicted covariance is far too small for \
         these robots (NEES ≫ 2, few errors inside the 68 % ellipse); with the σ's measured on the same readings \
         (MRCLAM std: 4.3 % of range, 0.79°) the first-order covariance is consistent (NEES ≈ 2, about 70-77 % / 95 % \
         inside the 68 % / 95 % ellipses). Averaging both robots' ranges cuts the position error by a third. The \
         heading error's spread, about 1°, is what eq. 42 predicts for one step (√2 · 0.79° = 1.12°): heading comes from \
         bearings alone, independent of range.\n\n\
         **Reference column.** The values the dataset's preparer computed (`single_step_summary.csv`), where its row \
         can be read: the rows whose `sigma_set` holds an unquoted comma (\"thesis experiment (1%, 0.3 deg)\", \
         \"thesis MC (2%, 0.5 deg)\") are malformed CSV and are skipped. Where both exist, errors, NEES and heading \
         fractions agree to the printed digits; the 68 % ellipse fractions differ by one or two of 218 steps lying at the \
         ellipse's edge.\n"
    );
    let out = root.join("docs/mrclam.md");
    if check {
        let committed = std::fs::read_to_string(&out).unwrap_or_default();
        if committed != md {
            bail!(
                "docs/mrclam.md is stale: `cargo xtask mrclam` regenerates it from {}",
                dir.display()
            );
        }
        return Ok(());
    }
    std::fs::write(out, &md)?;
    print!("{md}");
    eprintln!("mrclam: wrote docs/mrclam.md");
    Ok(())
}
