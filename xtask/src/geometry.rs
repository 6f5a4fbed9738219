//! The paths behind each thesis table: the straight ones as the text states them, Appendix C's
//! experiment coordinates, and reconstructed ('S', square, unspecified experiment) geometries
//! fitted to the thesis' own numbers by `cargo xtask fit-geometry`.

use std::fmt::Write as _;
use std::path::Path as FsPath;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use twobot_geom::{Mat3, Se2};
use twobot_mc::{Advance, ErrorStats, Path, PathSpec, PathStep, Robot, Shape, analytic};

use crate::thesis::{ThesisValue, select};

/// How a table's path is built.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Geometry {
    /// Thesis table.
    pub table: String,
    /// straight, s, square.
    pub path: String,
    /// The thesis' advancing column (parallel, alternating, following).
    pub advance: String,
    /// The generator's pattern (may be `following-lead-first`), or `appendix-c` for explicit
    /// coordinates.
    pub pattern: String,
    /// Number of steps.
    pub steps: usize,
    /// Reference-curve length covered, m.
    pub length_m: f64,
    /// Lane spacing or closed-up gap, m.
    pub spacing_m: f64,
    /// Rotation of the generated path about the origin, degrees.
    pub rotation_deg: f64,
    /// `stated`, `appendix-c` or `fitted`.
    pub origin: String,
    /// RMS relative difference of the analytic values against the thesis cells used, %.
    pub fit_rms_pct: f64,
    /// Largest relative difference, %.
    pub fit_max_pct: f64,
    /// Number of thesis cells the fit used.
    pub fit_cells: usize,
}

impl Geometry {
    /// The path.
    pub fn build(&self) -> Result<Path> {
        if self.pattern == "appendix-c" {
            return appendix_c_straight_parallel();
        }
        let spec = PathSpec {
            shape: self.path.parse()?,
            advance: self.pattern.parse()?,
            steps: self.steps,
            length: self.length_m,
            spacing: self.spacing_m,
        };
        let p = spec.generate()?;
        Ok(p.transformed(&Se2::new(0.0, 0.0, self.rotation_deg.to_radians()))?)
    }

    /// A one-line description for the report.
    pub fn describe(&self) -> String {
        if self.pattern == "appendix-c" {
            return "Appendix C4 `CarRreal`/`CarLreal`: robot 1 at (0, 1.5k), robot 2 at (−1.5, 1.5k), \
                    k = 0…5, robot 2 (L) moving first — 10 steps, 7.5 m"
                .into();
        }
        let mut s = format!(
            "`{}` × `{}`, {} steps, {} m, spacing {} m",
            self.path, self.pattern, self.steps, self.length_m, self.spacing_m
        );
        if self.rotation_deg != 0.0 {
            let _ = write!(s, ", rotated {}°", self.rotation_deg);
        }
        s
    }
}

/// Appendix C4's ground truth of the straight parallel experiment: `CarRreal` (robot 1) at
/// (0, 1.5k) and `CarLreal` (robot 2) at (−1.5, 1.5k), k = 0…5; `path_to_steps(CarRreal,
/// CarLreal)` makes robot 2 move first. Headings 0 as in the listing.
pub fn appendix_c_straight_parallel() -> Result<Path> {
    let mut steps = Vec::new();
    for k in 1..=5 {
        let y = 1.5 * f64::from(k);
        steps.push(PathStep {
            mover: Robot::Two,
            pose: Se2::new(-1.5, y, 0.0),
        });
        steps.push(PathStep {
            mover: Robot::One,
            pose: Se2::new(0.0, y, 0.0),
        });
    }
    Ok(Path::new(
        [Se2::identity(), Se2::new(-1.5, 0.0, 0.0)],
        steps,
    )?)
}

/// The straight 200 m geometries, as the text states them (see docs/conventions.md).
pub fn stated_straight(advance: Advance) -> Geometry {
    let spec = PathSpec::thesis_straight(advance);
    Geometry {
        table: "Table 5.2".into(),
        path: "straight".into(),
        advance: advance.to_string(),
        pattern: advance.to_string(),
        steps: spec.steps,
        length_m: spec.length,
        spacing_m: spec.spacing,
        rotation_deg: 0.0,
        origin: "stated".into(),
        fit_rms_pct: f64::NAN,
        fit_max_pct: f64::NAN,
        fit_cells: 0,
    }
}

/// A statistic by the thesis' quantity name.
pub fn quantity(st: &ErrorStats, name: &str) -> Result<f64> {
    Ok(match name {
        "sigma_total" | "sigma_total_mc" | "sigma_total_analytic" => st.sigma_total(),
        "sigma_x" => st.sigma_x(),
        "sigma_y" => st.sigma_y(),
        "sigma_theta" => st.sigma_theta(),
        other => bail!("no statistic for quantity '{other}'"),
    })
}

/// Cells that a geometry fit uses: σ cells of the table group (and, for the 'S' path, Table
/// 10.1's analytic column).
fn fit_cells<'a>(
    all: &'a [ThesisValue],
    table: &str,
    path: &str,
    advance: &str,
) -> Vec<&'a ThesisValue> {
    let mut cells: Vec<&ThesisValue> = select(all, table, path, advance)
        .into_iter()
        .filter(|v| matches!(v.quantity.as_str(), "sigma_total" | "sigma_x" | "sigma_y"))
        .collect();
    if table == "Table 5.3" {
        cells.extend(
            select(all, "Table 10.1", path, advance)
                .into_iter()
                .filter(|v| v.quantity == "sigma_total_analytic"),
        );
    }
    cells
}

/// The tolerance a cell is judged by in the report (docs/reproduction.md).
pub fn cell_tolerance(v: &ThesisValue) -> f64 {
    match (v.table.as_str(), v.quantity.as_str()) {
        (_, "sigma_total_analytic") => 0.01,
        ("Table 6.3", _) => 0.025,
        _ => 0.06,
    }
}

/// The final step's `(A, B)` with `Σ = σ_d² A + σ_α² B`, for the path rotated by `rot` about the
/// origin: a rotation of the world frame turns the covariance's position block into `R Σ Rᵀ`.
fn rotated(a: Mat3, rot_deg: f64) -> Mat3 {
    let (s, c) = rot_deg.to_radians().sin_cos();
    let r = Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    r * a * r.transpose()
}

/// `(rms %, max %, max |rel|/tolerance)` of the analytic values against the cells.
fn score(a: &Mat3, b: &Mat3, cells: &[&ThesisValue]) -> Result<(f64, f64, f64)> {
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for v in cells {
        let sa = v.sigma_alpha_deg.to_radians();
        let st = ErrorStats::from_covariance(a * v.sigma_d.powi(2) + b * sa * sa);
        let rel = quantity(&st, &v.quantity)? / v.value - 1.0;
        sum += rel * rel;
        max = max.max(rel.abs());
        worst = worst.max(rel.abs() / cell_tolerance(v));
    }
    Ok((
        100.0 * (sum / cells.len() as f64).sqrt(),
        100.0 * max,
        worst,
    ))
}

struct Search {
    table: &'static str,
    path: &'static str,
    advance: &'static str,
    patterns: &'static [Advance],
    steps: std::ops::RangeInclusive<usize>,
    lengths: &'static [f64],
    spacings: (f64, f64, f64),
    rotations: &'static [f64],
}

/// Orientations tried for the reconstructed 200 m paths (their orientation is not given), °.
const ROTATIONS: &[f64] = &[
    0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0,
    80.0, 85.0, 90.0, 95.0, 100.0, 105.0, 110.0, 115.0, 120.0, 125.0, 130.0, 135.0, 140.0, 145.0,
    150.0, 155.0, 160.0, 165.0, 170.0, 175.0,
];

const FOLLOWING: &[Advance] = &[Advance::Following, Advance::FollowingLeadFirst];

fn searches() -> Vec<Search> {
    let mut v = Vec::new();
    for (table, path) in [("Table 5.3", "s"), ("Table 5.4", "square")] {
        for (advance, patterns) in [
            ("parallel", &[Advance::Parallel][..]),
            ("alternating", &[Advance::Alternating][..]),
            ("following", FOLLOWING),
        ] {
            v.push(Search {
                table,
                path,
                advance,
                patterns,
                steps: 10..=60,
                // 200 m of arc, or 200 m of net advance (an 'S' of two semicircles advancing
                // 200 m has 100π m of arc).
                lengths: &[200.0, 100.0 * std::f64::consts::PI],
                spacings: (-30.0, 30.0, 0.25),
                rotations: ROTATIONS,
            });
        }
    }
    v.push(Search {
        table: "Table 6.3",
        path: "straight",
        advance: "following",
        patterns: FOLLOWING,
        steps: 10..=10,
        lengths: &[7.5],
        spacings: (0.05, 3.0, 0.05),
        rotations: &[0.0],
    });
    v.push(Search {
        table: "Table 6.3",
        path: "square",
        advance: "parallel",
        patterns: &[Advance::Parallel],
        steps: 16..=16,
        lengths: &[12.0],
        // Lanes closer than 0.5 m would put the robots (and turrets) on top of each other;
        // Appendix C's straight experiment used 1.5 m.
        spacings: (0.5, 4.0, 0.05),
        rotations: ROTATIONS,
    });
    v.push(Search {
        table: "Table 6.3",
        path: "s",
        advance: "parallel",
        patterns: &[Advance::Parallel],
        steps: 8..=8,
        lengths: &[6.0],
        spacings: (0.5, 4.0, 0.05),
        rotations: ROTATIONS,
    });
    v
}

/// Grid search of every reconstructed geometry (deterministic; a few seconds).
pub fn fit(all: &[ThesisValue]) -> Result<Vec<Geometry>> {
    let mut out = Vec::new();
    for s in searches() {
        let cells = fit_cells(all, s.table, s.path, s.advance);
        if cells.is_empty() {
            bail!("no thesis cells for {} {} {}", s.table, s.path, s.advance);
        }
        let mut best: Option<(f64, f64, f64, Geometry)> = None;
        let shape: Shape = s.path.parse()?;
        for (&pattern, &length) in s
            .patterns
            .iter()
            .flat_map(|p| s.lengths.iter().map(move |l| (p, l)))
        {
            for steps in s.steps.clone() {
                let (lo, hi, dw) = s.spacings;
                let n_w = ((hi - lo) / dw).round() as usize;
                for iw in 0..=n_w {
                    let spacing = lo + dw * iw as f64;
                    let Ok(base) = (PathSpec {
                        shape,
                        advance: pattern,
                        steps,
                        length,
                        spacing,
                    })
                    .generate() else {
                        continue;
                    };
                    // The covariance is σ_d² A + σ_α² B: two propagations serve every sensor
                    // setting, and a rotation of the whole path only rotates A and B.
                    let coef = analytic::variance_coefficients(&base);
                    let (a0, b0) = coef[coef.len() - 1];
                    for &rot in s.rotations {
                        let (rms, max, worst) =
                            score(&rotated(a0, rot), &rotated(b0, rot), &cells)?;
                        if best.as_ref().is_none_or(|b| (worst, rms) < (b.2, b.0)) {
                            best = Some((
                                rms,
                                max,
                                worst,
                                Geometry {
                                    table: s.table.into(),
                                    path: s.path.into(),
                                    advance: s.advance.into(),
                                    pattern: pattern.to_string(),
                                    steps,
                                    length_m: (length * 1e6).round() / 1e6,
                                    spacing_m: (spacing * 1e6).round() / 1e6,
                                    rotation_deg: rot,
                                    origin: "fitted".into(),
                                    fit_rms_pct: rms,
                                    fit_max_pct: max,
                                    fit_cells: cells.len(),
                                },
                            ));
                        }
                    }
                }
            }
        }
        let (mut rms, mut max, mut worst, mut g) = best.context("empty search")?;
        // Local refinement around the grid optimum: spacing ±0.25 m in 1 cm steps, rotation ±5°
        // in 0.5° steps (the grid's own resolution), same steps, pattern and length.
        let spec = |spacing: f64| PathSpec {
            shape,
            advance: g.pattern.parse().unwrap_or(Advance::Parallel),
            steps: g.steps,
            length: g.length_m,
            spacing,
        };
        let (w0, r0) = (g.spacing_m, g.rotation_deg);
        for iw in -25..=25 {
            let spacing = w0 + 0.01 * f64::from(iw);
            if spacing < s.spacings.0 || spacing > s.spacings.1 {
                continue;
            }
            let Ok(base) = spec(spacing).generate() else {
                continue;
            };
            let coef = analytic::variance_coefficients(&base);
            let (a0, b0) = coef[coef.len() - 1];
            let rots: &[f64] = if s.rotations.len() > 1 {
                &[
                    -5.0, -4.5, -4.0, -3.5, -3.0, -2.5, -2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5,
                    2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0,
                ]
            } else {
                &[0.0]
            };
            for dr in rots {
                let rot = r0 + dr;
                let (r, m, w) = score(&rotated(a0, rot), &rotated(b0, rot), &cells)?;
                if (w, r) < (worst, rms) {
                    (rms, max, worst) = (r, m, w);
                    g.spacing_m = (spacing * 1e6).round() / 1e6;
                    g.rotation_deg = rot;
                }
            }
        }
        g.fit_rms_pct = rms;
        g.fit_max_pct = max;
        out.push(g);
    }
    Ok(out)
}

/// Writes `fixtures/thesis/geometry.csv`.
pub fn save(root: &FsPath, geoms: &[Geometry]) -> Result<()> {
    let file = root.join("fixtures/thesis/geometry.csv");
    let mut w = csv::Writer::from_path(&file)?;
    for g in geoms {
        let mut g = g.clone();
        g.fit_rms_pct = (g.fit_rms_pct * 1000.0).round() / 1000.0;
        g.fit_max_pct = (g.fit_max_pct * 1000.0).round() / 1000.0;
        w.serialize(g)?;
    }
    w.flush()?;
    Ok(())
}

/// Reads `fixtures/thesis/geometry.csv`.
pub fn load(root: &FsPath) -> Result<Vec<Geometry>> {
    let file = root.join("fixtures/thesis/geometry.csv");
    let mut r = csv::Reader::from_path(&file).with_context(|| {
        format!(
            "cannot read {} (run `cargo xtask fit-geometry`)",
            file.display()
        )
    })?;
    r.deserialize()
        .map(|g| g.with_context(|| format!("{}: bad row", file.display())))
        .collect()
}

/// The geometry of a table group: stated, Appendix C, or fitted (from `fitted`).
pub fn for_group(fitted: &[Geometry], table: &str, path: &str, advance: &str) -> Result<Geometry> {
    match (table, path) {
        ("Table 5.2" | "sec. 5.2" | "Fig. 5.3", "straight") => {
            Ok(stated_straight(advance.parse()?))
        }
        ("Table 6.3", "straight") if advance == "parallel" => Ok(Geometry {
            table: table.into(),
            path: path.into(),
            advance: advance.into(),
            pattern: "appendix-c".into(),
            steps: 10,
            length_m: 7.5,
            spacing_m: 1.5,
            rotation_deg: 0.0,
            origin: "appendix-c".into(),
            fit_rms_pct: f64::NAN,
            fit_max_pct: f64::NAN,
            fit_cells: 0,
        }),
        _ => {
            let t = if table == "Table 10.1" {
                "Table 5.3"
            } else {
                table
            };
            fitted
                .iter()
                .find(|g| g.table == t && g.path == path && g.advance == advance)
                .cloned()
                .with_context(|| format!("no geometry for {table} {path} {advance}"))
        }
    }
}
