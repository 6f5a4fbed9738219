//! Deterministic synthetic turret frames with ground truth, for tests, benches and the quality
//! figures in `docs/performance.md`.
//!
//! The target is ray-traced in the camera frame (ball sphere, a thin stick, a cylindrical dark
//! body), super-sampled and shaded in linear light; backgrounds, green distractors and occluders
//! are image-space layers. Then illumination and colour cast, optical blur (linear light), sRGB
//! encoding, seeded sensor noise and optional JPEG compression. The same [`Scene`] and seed give
//! the same bytes.

use image::RgbImage;
use rand::Rng as _;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::{SplitMix64, Xoshiro256PlusPlus};

use crate::color::{hsv_to_rgb, srgb_encode, srgb_to_lin};
use crate::{Camera, Features, Target, VisionError};

/// A colour in linear light, each channel in [0, 1].
pub type Linear = [f32; 3];

/// An image-space background.
#[derive(Debug, Clone, PartialEq)]
pub enum Background {
    /// One colour.
    Plain(Linear),
    /// Vertical gradient from `top` to `bottom`.
    Gradient {
        /// Colour of row 0.
        top: Linear,
        /// Colour of the last row.
        bottom: Linear,
    },
    /// Two colours in squares of `size_px`.
    Checker {
        /// Square size, px.
        size_px: f64,
        /// First colour.
        a: Linear,
        /// Second colour.
        b: Linear,
    },
    /// Smooth two-octave value noise in non-green colours with sharp-edged patches.
    Texture {
        /// Pattern seed.
        seed: u64,
        /// Coarse cell size, px.
        scale_px: f64,
    },
}

/// A green shape on the background that is not the target.
#[derive(Debug, Clone, PartialEq)]
pub enum Distractor {
    /// Rotated rectangle.
    Rect {
        /// Centre, px.
        center: (f64, f64),
        /// Half sizes, px.
        half: (f64, f64),
        /// Rotation, rad.
        angle: f64,
        /// Colour.
        color: Linear,
    },
    /// Rotated ellipse (a disc when both semi-axes are equal).
    Ellipse {
        /// Centre, px.
        center: (f64, f64),
        /// Semi-axes, px.
        semi: (f64, f64),
        /// Rotation, rad.
        angle: f64,
        /// Colour.
        color: Linear,
    },
}

/// Something in front of the ball covering part of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occluder {
    /// Direction (image angle, rad, 0 = +u, −π/2 = up) from the ball centre towards the
    /// covered side.
    pub direction: f64,
    /// Fraction of the ball's image area covered, in [0, 0.9].
    pub fraction: f64,
    /// Colour.
    pub color: Linear,
}

/// Everything that defines one synthetic frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The target's dimensions.
    pub target: Target,
    /// Whether the target is in the scene at all.
    pub present: bool,
    /// Horizontal distance from the camera centre to the target's vertical axis, m.
    pub range_m: f64,
    /// Bearing of the target, rad, counter-clockwise (left of the image centre positive).
    pub bearing: f64,
    /// Height of the camera centre above the body's top surface, m.
    pub camera_height_m: f64,
    /// Height of the dark body below its top surface, m.
    pub body_height_m: f64,
    /// Radius of the stick holding the ball, m.
    pub stick_radius_m: f64,
    /// Background layer.
    pub background: Background,
    /// Green distractors on the background.
    pub distractors: Vec<Distractor>,
    /// Optional occluder in front of the ball.
    pub occluder: Option<Occluder>,
    /// Illumination gain (1 = nominal).
    pub gain: f32,
    /// Per-channel colour cast multipliers.
    pub cast: Linear,
    /// Gaussian optical blur, px (0 = none).
    pub blur_px: f64,
    /// Linear motion blur: the length of the camera's sweep across the image during the
    /// exposure, px (0 = none), applied after the optical blur.
    pub motion_blur_px: f64,
    /// Direction of the motion blur (image angle, rad, 0 = +u).
    pub motion_blur_direction: f64,
    /// Sensor noise, standard deviation in 8-bit sRGB units.
    pub noise: f64,
    /// JPEG quality (1-100) of a compression round trip, `None` for none.
    pub jpeg_quality: Option<u8>,
    /// Noise seed.
    pub seed: u64,
}

impl Scene {
    /// A clean frame of the thesis' camera and target at `range_m`, `bearing`: plain grey
    /// background, nominal light, no noise.
    pub fn clean(range_m: f64, bearing: f64) -> Self {
        Self {
            camera: Camera::thesis(),
            target: Target::default(),
            present: true,
            range_m,
            bearing,
            camera_height_m: 0.0,
            body_height_m: 0.2,
            stick_radius_m: 0.004,
            background: Background::Plain([0.45, 0.42, 0.40]),
            distractors: Vec::new(),
            occluder: None,
            gain: 1.0,
            cast: [1.0; 3],
            blur_px: 0.0,
            motion_blur_px: 0.0,
            motion_blur_direction: 0.0,
            noise: 0.0,
            jpeg_quality: None,
            seed: 0,
        }
    }
}

/// What the renderer knows about a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// Whether the target is in the frame.
    pub present: bool,
    /// True range, m.
    pub range_m: f64,
    /// True bearing, rad.
    pub bearing: f64,
    /// Exact image features (silhouette tangents, rim row), when the target is present.
    pub features: Option<Features>,
}

/// Exact image features of the target under the pinhole model: the columns of the two
/// vertical planes tangent to the ball, the rows of the ball's tangent rays in the vertical
/// plane through its centre, and the row of the body's top rim (far rim when the camera is
/// above it, near rim when below) at the target's depth. Independent of the detector.
pub fn ideal_features(
    camera: &Camera,
    target: &Target,
    range_m: f64,
    bearing: f64,
    camera_height_m: f64,
) -> Features {
    let r = target.ball_radius();
    let c = bearing.cos();
    let delta = (r / range_m).asin();
    let ul = camera.column_of_bearing(bearing + delta);
    let ur = camera.column_of_bearing(bearing - delta);
    let yc = camera_height_m - (target.l_m - r);
    let dist = (range_m * range_m + yc * yc).sqrt();
    let e = (yc / range_m).atan();
    let dv = (r / dist).asin();
    let row = |el: f64| camera.cy + camera.fy * el.tan() / c;
    let (vt, vb) = (row(e - dv), row(e + dv));
    let rho = target.body_radius_m;
    let depth = if camera_height_m >= 0.0 {
        range_m * c + rho
    } else {
        range_m * c - rho
    };
    Features {
        center_u: 0.5 * (ul + ur),
        center_v: 0.5 * (vt + vb),
        radius_u: 0.5 * (ur - ul),
        radius_v: 0.5 * (vb - vt),
        surface_v: camera.cy + camera.fy * camera_height_m / depth,
    }
}

/// A stateless hash of a pixel-grid key: the first output of rand_xoshiro's SplitMix64 seeded
/// with it (value noise needs a draw per grid corner, not a stream).
fn hash(x: u64) -> u64 {
    SplitMix64::seed_from_u64(x).next_u64()
}

fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// A non-green colour in linear light from a hash: hue outside 50-170°, sRGB value 0.35-0.95.
fn palette(h: u64) -> Linear {
    let hue = (170.0 + 240.0 * unit(h)) % 360.0;
    let sat = 0.5 * unit(hash(h ^ 1));
    let val = 0.35 + 0.6 * unit(hash(h ^ 2));
    let rgb = hsv_to_rgb(hue, sat, val);
    [
        srgb_to_lin(rgb[0]),
        srgb_to_lin(rgb[1]),
        srgb_to_lin(rgb[2]),
    ]
}

impl Background {
    fn at(&self, u: f64, v: f64, height: f64) -> Linear {
        match self {
            Background::Plain(c) => *c,
            Background::Gradient { top, bottom } => {
                let t = (v / height).clamp(0.0, 1.0) as f32;
                [0, 1, 2].map(|i| top[i] + (bottom[i] - top[i]) * t)
            }
            Background::Checker { size_px, a, b } => {
                let k = (u / size_px).floor() as i64 + (v / size_px).floor() as i64;
                if k.rem_euclid(2) == 0 { *a } else { *b }
            }
            Background::Texture { seed, scale_px } => {
                let noise = |scale: f64, salt: u64| -> Linear {
                    let (x, y) = (u / scale, v / scale);
                    let (ix, iy) = (x.floor() as i64, y.floor() as i64);
                    let (fx, fy) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
                    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
                    let corner = |dx: i64, dy: i64| {
                        let k = ((ix + dx) as u64).wrapping_mul(0x1000_0000_01B3)
                            ^ ((iy + dy) as u64).wrapping_mul(0x9E37_79B9)
                            ^ seed.wrapping_mul(31)
                            ^ salt;
                        palette(hash(k))
                    };
                    let (c00, c10, c01, c11) =
                        (corner(0, 0), corner(1, 0), corner(0, 1), corner(1, 1));
                    [0, 1, 2].map(|i| {
                        let top = c00[i] + (c10[i] - c00[i]) * sx;
                        let bot = c01[i] + (c11[i] - c01[i]) * sx;
                        top + (bot - top) * sy
                    })
                };
                let coarse = noise(*scale_px * 5.0, 0xA5);
                let fine = noise(*scale_px, 0x5A);
                // Sharp-edged patches: cells of the fine grid, one in five.
                let (cx, cy) = (
                    (u / (scale_px * 1.7)).floor() as i64,
                    (v / (scale_px * 1.3)).floor() as i64,
                );
                let cell =
                    hash((cx as u64).wrapping_mul(0x2545_F491_4F6C_DD1D) ^ (cy as u64) ^ seed);
                if cell.is_multiple_of(5) {
                    palette(hash(cell))
                } else {
                    [0, 1, 2].map(|i| 0.6 * coarse[i] + 0.4 * fine[i])
                }
            }
        }
    }
}

impl Distractor {
    fn bbox(&self) -> (f64, f64, f64, f64) {
        let (c, e) = match self {
            Distractor::Rect { center, half, .. } => (*center, half.0.hypot(half.1)),
            Distractor::Ellipse { center, semi, .. } => (*center, semi.0.max(semi.1)),
        };
        (c.0 - e - 1.0, c.1 - e - 1.0, c.0 + e + 1.0, c.1 + e + 1.0)
    }

    fn contains(&self, u: f64, v: f64) -> bool {
        match self {
            Distractor::Rect {
                center,
                half,
                angle,
                ..
            } => {
                let (s, c) = angle.sin_cos();
                let (du, dv) = (u - center.0, v - center.1);
                let (a, b) = (c * du + s * dv, -s * du + c * dv);
                a.abs() <= half.0 && b.abs() <= half.1
            }
            Distractor::Ellipse {
                center,
                semi,
                angle,
                ..
            } => {
                let (s, c) = angle.sin_cos();
                let (du, dv) = (u - center.0, v - center.1);
                let (a, b) = (c * du + s * dv, -s * du + c * dv);
                (a / semi.0).powi(2) + (b / semi.1).powi(2) <= 1.0
            }
        }
    }

    fn color(&self) -> Linear {
        match self {
            Distractor::Rect { color, .. } | Distractor::Ellipse { color, .. } => *color,
        }
    }
}

/// Linear-light RGB frame buffer.
struct Buffer {
    w: usize,
    h: usize,
    px: Vec<Linear>,
}

impl Buffer {
    fn blend_coverage(
        &mut self,
        bbox: (f64, f64, f64, f64),
        ss: usize,
        f: impl Fn(f64, f64) -> Option<Linear>,
    ) {
        let (u0, v0, u1, v1) = bbox;
        let clampi = |x: f64, n: usize| (x.max(0.0) as usize).min(n);
        let (iu0, iu1) = (clampi(u0.floor(), self.w), clampi(u1.ceil() + 1.0, self.w));
        let (iv0, iv1) = (clampi(v0.floor(), self.h), clampi(v1.ceil() + 1.0, self.h));
        let n = (ss * ss) as f32;
        for v in iv0..iv1 {
            for u in iu0..iu1 {
                let base = self.px[v * self.w + u];
                let mut acc = [0f32; 3];
                for j in 0..ss {
                    for i in 0..ss {
                        let su = u as f64 + (i as f64 + 0.5) / ss as f64 - 0.5;
                        let sv = v as f64 + (j as f64 + 0.5) / ss as f64 - 0.5;
                        let c = f(su, sv).unwrap_or(base);
                        for k in 0..3 {
                            acc[k] += c[k];
                        }
                    }
                }
                self.px[v * self.w + u] = acc.map(|a| a / n);
            }
        }
    }

    /// A box blur along a segment of `length` px in direction `angle`: the mean of the image
    /// sampled (bilinearly) at points every 0.25 px along the segment centred on each pixel.
    fn motion_blur(&mut self, length: f64, angle: f64) {
        let n = ((length / 0.25).ceil() as usize).max(1) + 1;
        let (du, dv) = (angle.cos(), angle.sin());
        let offsets: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let t = length * (i as f64 / (n - 1) as f64 - 0.5);
                (t * du, t * dv)
            })
            .collect();
        let (w, h) = (self.w, self.h);
        let at = |px: &[Linear], u: f64, v: f64| -> Linear {
            let u = u.clamp(0.0, (w - 1) as f64);
            let v = v.clamp(0.0, (h - 1) as f64);
            let (u0, v0) = (u.floor() as usize, v.floor() as usize);
            let (u1, v1) = ((u0 + 1).min(w - 1), (v0 + 1).min(h - 1));
            let (fu, fv) = ((u - u0 as f64) as f32, (v - v0 as f64) as f32);
            let (a, b, c, d) = (
                px[v0 * w + u0],
                px[v0 * w + u1],
                px[v1 * w + u0],
                px[v1 * w + u1],
            );
            std::array::from_fn(|k| {
                (a[k] * (1.0 - fu) + b[k] * fu) * (1.0 - fv) + (c[k] * (1.0 - fu) + d[k] * fu) * fv
            })
        };
        let src = self.px.clone();
        for v in 0..h {
            for u in 0..w {
                let mut acc = [0f32; 3];
                for &(ou, ov) in &offsets {
                    let p = at(&src, u as f64 + ou, v as f64 + ov);
                    for c in 0..3 {
                        acc[c] += p[c];
                    }
                }
                self.px[v * w + u] = acc.map(|x| x / n as f32);
            }
        }
    }

    fn blur(&mut self, sigma: f64) {
        let radius = (3.0 * sigma).ceil() as isize;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let sum: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
        let (w, h) = (self.w as isize, self.h as isize);
        let mut tmp = vec![[0f32; 3]; self.px.len()];
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0f32; 3];
                for (k, kv) in kernel.iter().enumerate() {
                    let xx = (x + k as isize - radius).clamp(0, w - 1);
                    let p = self.px[(y * w + xx) as usize];
                    for c in 0..3 {
                        acc[c] += kv * p[c];
                    }
                }
                tmp[(y * w + x) as usize] = acc;
            }
        }
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0f32; 3];
                for (k, kv) in kernel.iter().enumerate() {
                    let yy = (y + k as isize - radius).clamp(0, h - 1);
                    let p = tmp[(yy * w + x) as usize];
                    for c in 0..3 {
                        acc[c] += kv * p[c];
                    }
                }
                self.px[(y * w + x) as usize] = acc;
            }
        }
    }
}

/// First intersection of the ray `t·d` (t > 0) with the target, and the object's colour there.
struct TargetModel {
    ball_c: [f64; 3],
    ball_r: f64,
    axis: (f64, f64),
    surface_y: f64,
    body_bottom_y: f64,
    body_r: f64,
    stick_r: f64,
}

const BALL: [f64; 3] = [0.12, 0.42, 0.06];
const BODY: [f64; 3] = [0.022, 0.022, 0.026];
const STICK: [f64; 3] = [0.18, 0.18, 0.18];

impl TargetModel {
    fn new(s: &Scene) -> Self {
        let (sa, ca) = s.bearing.sin_cos();
        let axis = (-s.range_m * sa, s.range_m * ca);
        let h = s.camera_height_m;
        let r = s.target.ball_radius();
        Self {
            ball_c: [axis.0, h - (s.target.l_m - r), axis.1],
            ball_r: r,
            axis,
            surface_y: h,
            body_bottom_y: h + s.body_height_m,
            body_r: s.target.body_radius_m.max(1e-4),
            stick_r: s.stick_radius_m,
        }
    }

    fn cylinder(
        &self,
        d: [f64; 3],
        radius: f64,
        y0: f64,
        y1: f64,
        cap_y: Option<f64>,
    ) -> Option<(f64, [f64; 3])> {
        let (ax, az) = self.axis;
        let a = d[0] * d[0] + d[2] * d[2];
        let b = -2.0 * (d[0] * ax + d[2] * az);
        let c = ax * ax + az * az - radius * radius;
        let disc = b * b - 4.0 * a * c;
        let mut best: Option<(f64, [f64; 3])> = None;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let y = t * d[1];
            if t > 0.0 && y >= y0 && y <= y1 {
                let n = [(t * d[0] - ax) / radius, 0.0, (t * d[2] - az) / radius];
                best = Some((t, n));
            }
        }
        if let Some(cy) = cap_y
            && d[1].abs() > 1e-12
        {
            let t = cy / d[1];
            let (px, pz) = (t * d[0] - ax, t * d[2] - az);
            if t > 0.0 && px * px + pz * pz <= radius * radius && best.is_none_or(|(tb, _)| t < tb)
            {
                best = Some((t, [0.0, -1.0, 0.0]));
            }
        }
        best
    }

    fn hit(&self, d: [f64; 3]) -> Option<Linear> {
        let mut best: Option<(f64, [f64; 3], [f64; 3])> = None;
        // Ball.
        let c = self.ball_c;
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let dc = d[0] * c[0] + d[1] * c[1] + d[2] * c[2];
        let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let disc = dc * dc - dd * (cc - self.ball_r * self.ball_r);
        if disc >= 0.0 {
            let t = (dc - disc.sqrt()) / dd;
            if t > 0.0 {
                let n = [0, 1, 2].map(|i| (t * d[i] - c[i]) / self.ball_r);
                best = Some((t, n, BALL));
            }
        }
        let mut consider = |hit: Option<(f64, [f64; 3])>, color: [f64; 3]| {
            if let Some((t, n)) = hit
                && best.is_none_or(|(tb, _, _)| t < tb)
            {
                best = Some((t, n, color));
            }
        };
        consider(
            self.cylinder(d, self.stick_r, self.ball_c[1], self.surface_y, None),
            STICK,
        );
        let cap = (self.surface_y > 0.0).then_some(self.surface_y);
        consider(
            self.cylinder(d, self.body_r, self.surface_y, self.body_bottom_y, cap),
            BODY,
        );
        best.map(|(_, n, col)| {
            // Light from above, left and behind the camera; soft ambient.
            let l: [f64; 3] = [-0.35, -0.8, -0.48];
            let ln = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            let lambert = ((n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / ln).max(0.0);
            let shade = 0.62 + 0.38 * lambert;
            col.map(|x| (x * shade) as f32)
        })
    }

    fn bbox(&self, cam: &Camera) -> (f64, f64, f64, f64) {
        let e = self.body_r.max(self.ball_r);
        let mut b = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for x in [self.axis.0 - e, self.axis.0 + e] {
            for y in [self.ball_c[1] - self.ball_r, self.body_bottom_y] {
                for z in [self.axis.1 - e, self.axis.1 + e] {
                    if let Some((u, v)) = cam.project([x, y, z.max(1e-3)]) {
                        b = (b.0.min(u), b.1.min(v), b.2.max(u), b.3.max(v));
                    }
                }
            }
        }
        (b.0 - 2.0, b.1 - 2.0, b.2 + 2.0, b.3 + 2.0)
    }
}

/// Area fraction of a unit disc beyond the chord at signed distance `t` from the centre.
fn segment_fraction(t: f64) -> f64 {
    let t = t.clamp(-1.0, 1.0);
    (t.acos() - t * (1.0 - t * t).sqrt()) / std::f64::consts::PI
}

/// Renders a scene: the frame (sRGB, 8 bit) and its ground truth.
pub fn render(scene: &Scene) -> Result<(RgbImage, GroundTruth), VisionError> {
    let cam = &scene.camera;
    scene.target.validate()?;
    if scene.present
        && !(scene.range_m.is_finite() && scene.range_m > 0.2 && scene.bearing.abs() < 1.4)
    {
        return Err(VisionError::Config {
            field: "scene.range_m, bearing",
            reason: format!(
                "need range > 0.2 m and |bearing| < 80°, got {} m, {}°",
                scene.range_m,
                scene.bearing.to_degrees()
            ),
        });
    }
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut buf = Buffer {
        w,
        h,
        px: Vec::with_capacity(w * h),
    };
    for v in 0..h {
        for u in 0..w {
            buf.px
                .push(scene.background.at(u as f64, v as f64, h as f64));
        }
    }
    for d in &scene.distractors {
        let col = d.color();
        buf.blend_coverage(d.bbox(), 4, |u, v| d.contains(u, v).then_some(col));
    }
    let mut truth = GroundTruth {
        present: false,
        range_m: scene.range_m,
        bearing: scene.bearing,
        features: None,
    };
    if scene.present {
        let model = TargetModel::new(scene);
        let feats = ideal_features(
            cam,
            &scene.target,
            scene.range_m,
            scene.bearing,
            scene.camera_height_m,
        );
        let ss = if feats.radius_v > 30.0 { 2 } else { 4 };
        buf.blend_coverage(model.bbox(cam), ss, |u, v| {
            model.hit([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0])
        });
        if let Some(o) = scene.occluder {
            let (du, dv) = (o.direction.cos(), o.direction.sin());
            // Chord distance t (in ball radii) that leaves `fraction` of the disc covered.
            let (mut lo, mut hi) = (-1.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if segment_fraction(mid) > o.fraction {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            let t = 0.5 * (lo + hi);
            let (cu, cv, ru, rv) = (
                feats.center_u,
                feats.center_v,
                feats.radius_u,
                feats.radius_v,
            );
            let reach = 1.6 * ru.max(rv);
            let bbox = (cu - reach, cv - reach, cu + reach, cv + reach);
            buf.blend_coverage(bbox, 4, |u, v| {
                // Normalised ball coordinates, so the covered fraction is exact for the ellipse.
                let (x, y) = ((u - cu) / ru, (v - cv) / rv);
                let along = x * du + y * dv;
                let across = -x * dv + y * du;
                (along >= t && along <= 1.6 && across.abs() <= 1.3).then_some(o.color)
            });
        }
        truth.present = true;
        truth.features = Some(feats);
    }
    let gain = scene.gain;
    for p in &mut buf.px {
        for (x, cast) in p.iter_mut().zip(scene.cast) {
            *x *= gain * cast;
        }
    }
    if scene.blur_px > 0.05 {
        buf.blur(scene.blur_px);
    }
    if scene.motion_blur_px > 0.05 {
        buf.motion_blur(scene.motion_blur_px, scene.motion_blur_direction);
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(scene.seed);
    let normal =
        Normal::new(0.0f32, scene.noise.max(0.0) as f32).map_err(|e| VisionError::Config {
            field: "scene.noise",
            reason: e.to_string(),
        })?;
    let mut img = RgbImage::new(cam.width, cam.height);
    for (dst, p) in img.as_mut().chunks_exact_mut(3).zip(&buf.px) {
        for c in 0..3 {
            let mut x = srgb_encode(p[c]) * 255.0;
            if scene.noise > 0.0 {
                x += normal.sample(&mut rng);
            }
            dst[c] = x.round().clamp(0.0, 255.0) as u8;
        }
    }
    if let Some(q) = scene.jpeg_quality {
        let bytes = encode_jpeg(&img, q)?;
        img = image::load_from_memory(&bytes)
            .map_err(|e| VisionError::Encode {
                format: "jpeg",
                reason: e.to_string(),
            })?
            .to_rgb8();
    }
    Ok((img, truth))
}

/// Encodes a frame as JPEG at `quality` (1-100).
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>, VisionError> {
    let mut bytes = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100));
    img.write_with_encoder(enc)
        .map_err(|e| VisionError::Encode {
            format: "jpeg",
            reason: e.to_string(),
        })?;
    Ok(bytes)
}

/// Difficulty classes of the quality bars (`docs/vision.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Difficulty {
    /// Plain backgrounds, 0.8-4 m, level camera.
    Easy,
    /// Textured, checker or gradient backgrounds, 0.6-7 m, camera ±4 cm, mild cast, noise,
    /// blur and JPEG.
    Medium,
    /// Medium plus one hardship: green distractors, occlusion up to 30 %, ball at the frame
    /// edge, an 8-px ball at 11 m, 0.5 m, low light or blur.
    Hard,
    /// No target (some frames with green distractors, round ones included).
    NoTarget,
}

fn green(rng: &mut Xoshiro256PlusPlus) -> Linear {
    let rgb = hsv_to_rgb(
        rng.random_range(85.0..130.0),
        rng.random_range(0.35..0.7),
        rng.random_range(0.45..0.85),
    );
    rgb.map(srgb_to_lin)
}

/// A seeded random scene of a difficulty class; index `i` picks the hard frames' hardship.
pub fn random_scene(difficulty: Difficulty, i: usize, seed: u64) -> Scene {
    let class = difficulty as u64 + 1;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(hash(
        seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ hash(class),
    ));
    let mut s = Scene::clean(2.0, 0.0);
    s.seed = rng.random();
    let cam = s.camera;
    let half_fov = (cam.cx / cam.fx).atan();
    let fits = |range: f64, margin_deg: f64| {
        let e = (s.target.body_radius_m / range).atan() + margin_deg.to_radians();
        (half_fov - e).max(0.0)
    };
    let textured = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..4u32) {
        0 => Background::Gradient {
            top: palette(rng.random()),
            bottom: palette(rng.random()),
        },
        1 => Background::Checker {
            size_px: rng.random_range(20.0..120.0),
            a: palette(rng.random()),
            b: palette(rng.random()),
        },
        _ => Background::Texture {
            seed: rng.random(),
            scale_px: rng.random_range(15.0..60.0),
        },
    };
    match difficulty {
        Difficulty::Easy => {
            s.range_m = rng.random_range(0.8..4.0);
            let b = fits(s.range_m, 1.0);
            s.bearing = rng.random_range(-b..b);
            s.background = Background::Plain(palette(rng.random()));
            s.gain = rng.random_range(0.8..1.0);
            s.noise = 1.0;
        }
        Difficulty::Medium | Difficulty::Hard | Difficulty::NoTarget => {
            s.range_m = rng.random_range(0.6..7.0);
            let b = fits(s.range_m, 1.0);
            s.bearing = rng.random_range(-b..b);
            s.camera_height_m = rng.random_range(-0.04..0.04);
            s.background = textured(&mut rng);
            s.gain = rng.random_range(0.5..1.0);
            s.cast = [rng.random_range(0.9..1.1), 1.0, rng.random_range(0.9..1.1)];
            s.noise = 2.0;
            s.blur_px = rng.random_range(0.0..0.8);
            s.jpeg_quality = Some(rng.random_range(85..=95));
        }
    }
    let feats = ideal_features(&cam, &s.target, s.range_m, s.bearing, s.camera_height_m);
    let distractors = |rng: &mut Xoshiro256PlusPlus, n: usize, avoid: Option<&Features>| {
        let mut out = Vec::new();
        while out.len() < n {
            let center = (
                rng.random_range(60.0..cam.width as f64 - 60.0),
                rng.random_range(60.0..cam.height as f64 - 60.0),
            );
            let size = rng.random_range(10.0..70.0);
            if let Some(f) = avoid {
                // Keep clear of the target (ball, stick and body).
                let du = (center.0 - f.center_u).abs();
                let top = f.center_v - f.radius_v - size;
                let bottom = f.surface_v + 1.2 * (f.surface_v - f.center_v) + size;
                if du < 2.0 * f.radius_u + size
                    && center.1 > top - 1.5 * f.radius_v
                    && center.1 < bottom
                {
                    continue;
                }
            }
            let angle = rng.random_range(0.0..std::f64::consts::PI);
            let color = green(rng);
            out.push(match rng.random_range(0..3u32) {
                0 => Distractor::Rect {
                    center,
                    half: (size, size * rng.random_range(0.2..1.0)),
                    angle,
                    color,
                },
                1 => Distractor::Ellipse {
                    center,
                    semi: (size, size),
                    angle,
                    color,
                },
                _ => Distractor::Ellipse {
                    center,
                    semi: (size, size * rng.random_range(0.15..0.6)),
                    angle,
                    color,
                },
            });
        }
        out
    };
    match difficulty {
        Difficulty::Hard => match i % 7 {
            0 => {
                let n = rng.random_range(2..5);
                s.distractors = distractors(&mut rng, n, Some(&feats))
            }
            1 => {
                s.occluder = Some(Occluder {
                    direction: rng.random_range(-std::f64::consts::PI..0.0),
                    fraction: rng.random_range(0.1..0.3),
                    color: palette(rng.random()).map(|x| x * 0.7),
                })
            }
            2 => {
                // Ball centre within its radius of the left or right border.
                let r_px = feats.radius_u;
                let u = rng.random_range(0.0..r_px * 0.8);
                let u = if rng.random() {
                    u
                } else {
                    cam.width as f64 - 1.0 - u
                };
                s.bearing = cam.bearing_of_column(u);
            }
            3 => {
                // 8-px ball: 11 m.
                s.range_m = 11.0;
                let b = fits(s.range_m, 1.0);
                s.bearing = rng.random_range(-b..b);
            }
            4 => {
                s.range_m = 0.5;
                let b = fits(s.range_m, 2.0);
                s.bearing = rng.random_range(-b..b);
            }
            5 => {
                s.gain = rng.random_range(0.12..0.2);
            }
            _ => s.blur_px = rng.random_range(1.5..2.5),
        },
        Difficulty::NoTarget => {
            s.present = false;
            if i.is_multiple_of(2) {
                let n = rng.random_range(2..6);
                s.distractors = distractors(&mut rng, n, None);
            }
        }
        _ => {}
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texture hash is SplitMix64's first output: 0xE220A8397B1DCDAF for seed 0 is the
    /// value of Vigna's reference implementation (splitmix64.c), so textures stay the same
    /// pixels whichever implementation computes them.
    #[test]
    fn the_texture_hash_is_splitmix64() {
        assert_eq!(hash(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn deterministic_and_ball_where_expected() {
        let s = random_scene(Difficulty::Medium, 3, 42);
        let (a, ta) = render(&s).unwrap();
        let (b, _) = render(&s).unwrap();
        assert_eq!(a.as_raw(), b.as_raw());
        let f = ta.features.unwrap();
        let p = a.get_pixel(f.center_u.round() as u32, f.center_v.round() as u32);
        let [pr, pg, pb] = p.0;
        assert!(
            crate::ColorMask::default().contains(pr, pg, pb),
            "{p:?} at the ball centre"
        );
    }

    #[test]
    fn occluder_fraction() {
        // Half-disc fraction at t = 0, none at t = 1.
        assert!((segment_fraction(0.0) - 0.5).abs() < 1e-12);
        assert!(segment_fraction(1.0).abs() < 1e-12);
    }
}
