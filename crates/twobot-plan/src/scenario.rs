//! The single-step planning problem (sec. 7.1.3) and its TOML file.
//!
//! Convention: REP-103, as every file of the workspace — heading θ counter-clockwise from +x.
//! Metres, radians and seconds inside; degrees only in the file's `*_deg` fields. [`crate::plan`]
//! solves a copy in the planner's eq. 50 convention (`Scenario::planner_frame`, `frame.rs`).

use serde::{Deserialize, Serialize};

use crate::{Constraint, Infeasibility, PlanError};

/// An ellipse obstacle (eq. 60): centre, semi-axes `a`, `b`, and `rho`, the direction of `a`
/// counter-clockwise from +x (rad). In TOML files an `[[ellipse]]` table: `center = [x_m,
/// y_m]`, `semi_axes = [a_m, b_m]`, `angle_deg` (of `a`, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(from = "FileEllipse", into = "FileEllipse")]
pub struct Ellipse {
    /// Centre x, m.
    pub cx: f64,
    /// Centre y, m.
    pub cy: f64,
    /// Semi-axis along `rho`, m.
    pub a: f64,
    /// The other semi-axis, m.
    pub b: f64,
    /// Orientation, rad.
    pub rho: f64,
}

/// A rectangle obstacle (eq. 61): centre and half sizes `p` (along x) and `q` (along y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rectangle {
    /// Centre x, m.
    pub cx: f64,
    /// Centre y, m.
    pub cy: f64,
    /// Half size along x, m.
    pub p: f64,
    /// Half size along y, m.
    pub q: f64,
}

/// A validated single-step problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Start `(x, y, θ)`, θ counter-clockwise from +x (REP-103).
    pub start: [f64; 3],
    /// Largest speed, m/s.
    pub v_max: f64,
    /// Largest |ω|, rad/s.
    pub w_max: f64,
    /// Stationary robot `(x, y)`.
    pub stationary: [f64; 2],
    /// Visibility range, m.
    pub r_max: f64,
    /// Clearance margin ε, m (ring inner radius, obstacle and x-wall margin).
    pub eps: f64,
    /// Tunnel x bounds (the robot keeps ε from them), m; infinite allowed.
    pub x_bounds: [f64; 2],
    /// Tunnel y bounds (as given), m; infinite allowed.
    pub y_bounds: [f64; 2],
    /// Optional heading bounds `[lo, hi]`, rad, counter-clockwise from +x (on the continuous
    /// heading along the path, not wrapped).
    pub heading_bounds: Option<[f64; 2]>,
    /// Target position.
    pub target: [f64; 2],
    /// Ellipse obstacles.
    pub ellipses: Vec<Ellipse>,
    /// Rectangle obstacles.
    pub rectangles: Vec<Rectangle>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FileRobot {
    position: [f64; 2],
    theta_deg: f64,
    v_max: f64,
    w_max_deg_s: f64,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FilePoint {
    position: [f64; 2],
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FileVisibility {
    r_max: f64,
    eps: f64,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FileBounds {
    x: [f64; 2],
    y: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    theta_deg: Option<[f64; 2]>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FileEllipse {
    center: [f64; 2],
    semi_axes: [f64; 2],
    angle_deg: f64,
}

impl From<FileEllipse> for Ellipse {
    fn from(e: FileEllipse) -> Self {
        Self {
            cx: e.center[0],
            cy: e.center[1],
            a: e.semi_axes[0],
            b: e.semi_axes[1],
            rho: e.angle_deg.to_radians(),
        }
    }
}

impl From<Ellipse> for FileEllipse {
    fn from(e: Ellipse) -> Self {
        Self {
            center: [e.cx, e.cy],
            semi_axes: [e.a, e.b],
            angle_deg: e.rho.to_degrees(),
        }
    }
}

impl Ellipse {
    /// Checks the numbers; `field` names the ellipse in the error.
    pub(crate) fn check(&self, field: String) -> Result<(), PlanError> {
        if !(self.a > 0.0
            && self.b > 0.0
            && [self.cx, self.cy, self.rho].iter().all(|v| v.is_finite()))
        {
            return Err(PlanError::Invalid {
                field,
                reason: "needs positive finite semi-axes and a finite centre and angle".into(),
            });
        }
        Ok(())
    }
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct FileRectangle {
    center: [f64; 2],
    half_sizes: [f64; 2],
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct File {
    robot: FileRobot,
    stationary: FilePoint,
    visibility: FileVisibility,
    bounds: FileBounds,
    target: FilePoint,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    ellipse: Vec<Ellipse>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    rectangle: Vec<FileRectangle>,
}

impl Scenario {
    /// Parses and validates a scenario file (see the crate docs for the format).
    pub fn from_toml(text: &str) -> Result<Self, PlanError> {
        legacy_keys(
            text,
            &[
                (
                    "robot",
                    "start",
                    "robot.start = [x, y, heading_deg] (heading clockwise from +y) is replaced by \
                     robot.position = [x, y] and robot.theta_deg, counter-clockwise from +x \
                     (REP-103): theta_deg = 90 − heading_deg",
                ),
                (
                    "bounds",
                    "heading_deg",
                    "bounds.heading_deg = [lo, hi] (clockwise from +y) is replaced by \
                     bounds.theta_deg, counter-clockwise from +x (REP-103): [90 − hi, 90 − lo]",
                ),
            ],
        )?;
        let f: File = toml::from_str(text).map_err(|e| PlanError::Parse {
            message: e.to_string(),
        })?;
        let s = Scenario {
            start: [
                f.robot.position[0],
                f.robot.position[1],
                f.robot.theta_deg.to_radians(),
            ],
            v_max: f.robot.v_max,
            w_max: f.robot.w_max_deg_s.to_radians(),
            stationary: f.stationary.position,
            r_max: f.visibility.r_max,
            eps: f.visibility.eps,
            x_bounds: f.bounds.x,
            y_bounds: f.bounds.y,
            heading_bounds: f
                .bounds
                .theta_deg
                .map(|h| [h[0].to_radians(), h[1].to_radians()]),
            target: f.target.position,
            ellipses: f.ellipse,
            rectangles: f
                .rectangle
                .iter()
                .map(|r| Rectangle {
                    cx: r.center[0],
                    cy: r.center[1],
                    p: r.half_sizes[0],
                    q: r.half_sizes[1],
                })
                .collect(),
        };
        s.validate()?;
        Ok(s)
    }

    /// The scenario as a file [`Scenario::from_toml`] reads back (degrees in the `*_deg`
    /// fields).
    pub fn to_toml(&self) -> Result<String, PlanError> {
        let f = File {
            robot: FileRobot {
                position: [self.start[0], self.start[1]],
                theta_deg: self.start[2].to_degrees(),
                v_max: self.v_max,
                w_max_deg_s: self.w_max.to_degrees(),
            },
            stationary: FilePoint {
                position: self.stationary,
            },
            visibility: FileVisibility {
                r_max: self.r_max,
                eps: self.eps,
            },
            bounds: FileBounds {
                x: self.x_bounds,
                y: self.y_bounds,
                theta_deg: self
                    .heading_bounds
                    .map(|h| [h[0].to_degrees(), h[1].to_degrees()]),
            },
            target: FilePoint {
                position: self.target,
            },
            ellipse: self.ellipses.clone(),
            rectangle: self
                .rectangles
                .iter()
                .map(|r| FileRectangle {
                    center: [r.cx, r.cy],
                    half_sizes: [r.p, r.q],
                })
                .collect(),
        };
        toml::to_string(&f).map_err(|e| PlanError::Invalid {
            field: "scenario".into(),
            reason: format!("cannot be written as TOML: {e}"),
        })
    }

    /// This scenario with its headings in the planner's convention (eq. 50: clockwise from +y),
    /// the form the solver's modules work on.
    pub(crate) fn planner_frame(&self) -> Self {
        let mut s = self.clone();
        s.start[2] = crate::frame::swap_heading(self.start[2]);
        s.heading_bounds = self.heading_bounds.map(crate::frame::swap_bounds);
        s
    }

    /// Checks the problem is well posed: finite numbers, positive limits, a non-empty ring, and
    /// start and target satisfying every constraint (1 mm tolerance). The error names the
    /// violated constraint.
    pub fn validate(&self) -> Result<(), PlanError> {
        let finite = [
            ("robot.start", self.start.iter().all(|v| v.is_finite())),
            ("robot.v_max", self.v_max.is_finite()),
            ("robot.w_max_deg_s", self.w_max.is_finite()),
            (
                "stationary.position",
                self.stationary.iter().all(|v| v.is_finite()),
            ),
            ("visibility.r_max", self.r_max.is_finite()),
            ("visibility.eps", self.eps.is_finite()),
            ("target.position", self.target.iter().all(|v| v.is_finite())),
            ("bounds.x", self.x_bounds.iter().all(|v| !v.is_nan())),
            ("bounds.y", self.y_bounds.iter().all(|v| !v.is_nan())),
        ];
        for (what, ok) in finite {
            if !ok {
                return Err(PlanError::Invalid {
                    field: what.into(),
                    reason: "must be finite (bounds may be ±inf)".into(),
                });
            }
        }
        if self.v_max <= 0.0 || self.w_max <= 0.0 {
            return Err(PlanError::Invalid {
                field: if self.v_max <= 0.0 {
                    "robot.v_max"
                } else {
                    "robot.w_max_deg_s"
                }
                .into(),
                reason: format!(
                    "must be positive, got v_max = {} m/s, w_max = {} rad/s",
                    self.v_max, self.w_max
                ),
            });
        }
        if self.eps < 0.0 || self.r_max <= self.eps {
            return Err(PlanError::Invalid {
                field: "visibility".into(),
                reason: format!(
                    "is an empty visibility ring: need 0 ≤ eps < r_max, got eps = {}, r_max = {}",
                    self.eps, self.r_max
                ),
            });
        }
        for (i, e) in self.ellipses.iter().enumerate() {
            e.check(format!("ellipse {}", i + 1))?;
        }
        for (i, r) in self.rectangles.iter().enumerate() {
            if !(r.p > 0.0 && r.q > 0.0 && r.cx.is_finite() && r.cy.is_finite()) {
                return Err(PlanError::Invalid {
                    field: format!("rectangle {}", i + 1),
                    reason: "needs positive finite half sizes and a finite centre".into(),
                });
            }
        }
        let (c, r) = (self.stationary, self.r_max);
        let cells = crate::grid_cells(
            [
                (c[0] - r).max(self.x_bounds[0]),
                (c[0] + r).min(self.x_bounds[1]),
            ],
            [
                (c[1] - r).max(self.y_bounds[0]),
                (c[1] + r).min(self.y_bounds[1]),
            ],
        );
        crate::at_most(
            "initialisation grid cells (0.2 m over the visibility ring)",
            cells,
            crate::MAX_GRID_CELLS,
            "visibility.r_max sizes the grid",
        )?;
        if (self.start[0] - self.target[0]).hypot(self.start[1] - self.target[1]) < 1e-6 {
            return Err(PlanError::Invalid {
                field: "target.position".into(),
                reason: "equals the start".into(),
            });
        }
        for (what, p) in [
            ("start", [self.start[0], self.start[1]]),
            ("target", self.target),
        ] {
            let (m, constraint) = self.min_margin(p);
            if m < -1e-3 {
                return Err(PlanError::Infeasible(Infeasibility::Endpoint {
                    endpoint: what,
                    position: p,
                    constraint,
                    by_m: -m,
                }));
            }
        }
        if let Some([lo, hi]) = self.heading_bounds
            && !(lo <= self.start[2] && self.start[2] <= hi)
        {
            return Err(PlanError::Infeasible(Infeasibility::StartHeading {
                heading_rad: self.start[2],
                bounds_rad: [lo, hi],
            }));
        }
        Ok(())
    }

    /// Every constraint a position is checked against, in the order of [`Constraint`].
    pub fn constraints(&self) -> impl Iterator<Item = Constraint> {
        Constraint::all(self.ellipses.len(), self.rectangles.len())
    }

    /// Signed clearance (m, ≥ 0 is feasible) of a point against constraint `c`. For the ellipse
    /// and rectangle the value is the level-set value scaled by the smaller half axis, a close
    /// approximation of the distance near the boundary.
    pub fn margin(&self, c: Constraint, p: [f64; 2]) -> f64 {
        let d = || (p[0] - self.stationary[0]).hypot(p[1] - self.stationary[1]);
        match c {
            Constraint::VisibilityRange => self.r_max - d(),
            Constraint::Clearance => d() - self.eps,
            Constraint::XLower => p[0] - (self.x_bounds[0] + self.eps),
            Constraint::XUpper => (self.x_bounds[1] - self.eps) - p[0],
            Constraint::YLower => p[1] - self.y_bounds[0],
            Constraint::YUpper => self.y_bounds[1] - p[1],
            Constraint::Ellipse(i) => ellipse_margin(&self.ellipses[i], self.eps, p),
            Constraint::Rectangle(i) => {
                let r = &self.rectangles[i];
                (rectangle_level(r, self.eps, p).0 - 1.0) * (r.p.min(r.q) + self.eps)
            }
        }
    }

    /// The smallest clearance of a point and the constraint it belongs to (the first of equal
    /// ones; no allocation: this runs for every grid cell and every verification substep).
    pub fn min_margin(&self, p: [f64; 2]) -> (f64, Constraint) {
        self.constraints().map(|c| (self.margin(c, p), c)).fold(
            (f64::INFINITY, Constraint::VisibilityRange),
            |a, b| {
                if b.0 < a.0 { b } else { a }
            },
        )
    }

    /// A one-line description.
    pub fn describe(&self) -> String {
        format!(
            "start ({}, {}), target ({}, {}), stationary ({}, {}), r_max {} m, eps {} m, {} ellipse(s), {} rectangle(s)",
            self.start[0],
            self.start[1],
            self.target[0],
            self.target[1],
            self.stationary[0],
            self.stationary[1],
            self.r_max,
            self.eps,
            self.ellipses.len(),
            self.rectangles.len()
        )
    }
}

/// Signed clearance (m, approximately; ≥ 0 outside) of `p` from an ellipse with margin `eps`:
/// the level-set value of eq. 60 as a radius factor, scaled by the smaller enlarged semi-axis.
pub(crate) fn ellipse_margin(e: &Ellipse, eps: f64, p: [f64; 2]) -> f64 {
    (ellipse_level(e, eps, p).0.sqrt() - 1.0) * (e.a.min(e.b) + eps)
}

/// The ellipse's quadratic form of eq. 60 (≥ 1 outside) and its gradient.
pub(crate) fn ellipse_level(e: &Ellipse, eps: f64, p: [f64; 2]) -> (f64, [f64; 2]) {
    let (s, c) = e.rho.sin_cos();
    let (dx, dy) = (p[0] - e.cx, p[1] - e.cy);
    let u = dx * c + dy * s;
    let w = dx * s - dy * c;
    let (a2, b2) = ((e.a + eps).powi(2), (e.b + eps).powi(2));
    let q = u * u / a2 + w * w / b2;
    let g = [
        2.0 * u * c / a2 + 2.0 * w * s / b2,
        2.0 * u * s / a2 - 2.0 * w * c / b2,
    ];
    (q, g)
}

/// Eq. 61 in its equivalent form `max(|u|, |w|) ≥ 1` (`|u + w| + |u − w| = 2 max(|u|, |w|)`),
/// with `u = (x − R_x)/(p + ε)`, `w = (y − R_y)/(q + ε)`; returns the value and the gradient of the
/// active piece (the face the point is nearest to leaving through).
pub(crate) fn rectangle_level(r: &Rectangle, eps: f64, p: [f64; 2]) -> (f64, [f64; 2]) {
    let (sp, sq) = (r.p + eps, r.q + eps);
    let u = (p[0] - r.cx) / sp;
    let w = (p[1] - r.cy) / sq;
    if u.abs() >= w.abs() {
        (u.abs(), [u.signum() / sp, 0.0])
    } else {
        (w.abs(), [0.0, w.signum() / sq])
    }
}

/// Refuses a file that still uses a key of an earlier format, saying what replaces it:
/// `(table, key, message)`.
pub(crate) fn legacy_keys(text: &str, old: &[(&str, &str, &str)]) -> Result<(), PlanError> {
    let Ok(table) = text.parse::<toml::Table>() else {
        // Not TOML: the typed parse that follows reports where.
        return Ok(());
    };
    for &(t, key, message) in old {
        if table.get(t).and_then(|v| v.get(key)).is_some() {
            return Err(PlanError::Invalid {
                field: format!("{t}.{key}"),
                reason: format!("is no longer read: {message}"),
            });
        }
    }
    Ok(())
}
