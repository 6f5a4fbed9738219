//! A world in which the fusion's model holds exactly, made from a dataset's own truth: each
//! robot's true path turned into the velocity commands that reproduce it, integrated as a
//! unicycle (10 ms pieces) that also slips by the model's slip density into a new truth; its
//! odometry those commands plus the model's white noise; every camera reading (its time and
//! barcode kept) the new truth's range and bearing plus independent Gaussian noise of the
//! model's σ's ([`Sensors::reading_sigmas`]). Run through the same fusion, such worlds show
//! what a correct model's NEES looks like on these paths and this reading schedule
//! ([`crate::worlds`]).

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use twobot_eval::{Sample, Trajectory};
use twobot_fuse::odometry::Command;
use twobot_geom::{Se2, wrap_angle};

use crate::{Dataset, MrclamError, Reading, RobotLog, Sensors, Subject};

/// The integration step of the new truth, s.
const PIECE_S: f64 = 0.01;

/// One robot's new path and commands.
struct Path {
    truth: Trajectory,
    odometry: Vec<Command>,
}

/// Robot `r`'s commands that reproduce its true path (between its command times inside the
/// truth), integrated into a new truth with slip, and those commands with white noise.
fn path(r: &RobotLog, s: &Sensors, rng: &mut Xoshiro256PlusPlus) -> Result<Path, MrclamError> {
    let samples = r.truth.samples();
    let invalid = |why: &str| MrclamError::invalid("model world", format!("robot {}: {why}", r.id));
    let (first, last) = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => return Err(invalid("no ground truth")),
    };
    let poses: Vec<(f64, Se2)> = r
        .odometry
        .iter()
        .map(|c| c.t_s)
        .filter(|t| (first..=last).contains(t))
        .filter_map(|t| r.truth.at(t, f64::INFINITY).map(|(p, _)| (t, p)))
        .fold(Vec::new(), |mut v: Vec<(f64, Se2)>, (t, p)| {
            // Commands stamped together (or out of order) move nothing between them.
            if v.last().is_none_or(|&(last, _)| t > last + 1e-6) {
                v.push((t, p));
            }
            v
        });
    let Some(&(t0, p0)) = poses.first() else {
        return Err(invalid("no command inside its ground truth"));
    };
    let mut normal = || -> f64 { StandardNormal.sample(rng) };
    let v = &s.velocity;
    let (mut x, mut y, mut h) = (p0.x, p0.y, p0.theta);
    let mut truth = vec![Sample::new(t0, p0)];
    let mut odometry = Vec::with_capacity(poses.len());
    for w in poses.windows(2) {
        let ((ta, a), (tb, b)) = (w[0], w[1]);
        let dt = tb - ta;
        let dh = wrap_angle(b.theta - a.theta);
        let mid = a.theta + 0.5 * dh;
        let speed = ((b.x - a.x) * mid.cos() + (b.y - a.y) * mid.sin()) / dt;
        let turn = dh / dt;
        let n = (dt / PIECE_S).ceil().max(1.0) as usize;
        let piece = dt / n as f64;
        for k in 0..n {
            x += speed * piece * (h + 0.5 * turn * piece).cos();
            y += speed * piece * (h + 0.5 * turn * piece).sin();
            h += turn * piece;
            x += v.sigma_slip * piece.sqrt() * normal();
            y += v.sigma_slip * piece.sqrt() * normal();
            truth.push(Sample::new(
                ta + (k + 1) as f64 * piece,
                Se2::new(x, y, wrap_angle(h)),
            ));
        }
        odometry.push(Command {
            t_s: ta,
            v_m_s: speed + v.sigma_v / dt.sqrt() * normal(),
            w_rad_s: turn + v.sigma_w / dt.sqrt() * normal(),
        });
    }
    if let Some(&(t, _)) = poses.last() {
        odometry.push(Command {
            t_s: t,
            v_m_s: 0.0,
            w_rad_s: 0.0,
        });
    }
    Ok(Path {
        truth: Trajectory::new(r.id, truth).map_err(|e| invalid(&format!("its new truth: {e}")))?,
        odometry,
    })
}

/// Dataset `ds` made again as a world in which `sensors` is exact, from `seed` (the same seed
/// gives the same world). Readings of unknown subjects, of the robot itself, or at times
/// outside either robot's new truth are left out.
pub fn model_world(ds: &Dataset, sensors: &Sensors, seed: u64) -> Result<Dataset, MrclamError> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let paths: Vec<(u32, Path)> = ds
        .robots
        .iter()
        .map(|r| Ok((r.id, path(r, sensors, &mut rng)?)))
        .collect::<Result<_, MrclamError>>()?;
    let truth_of = |id: u32| paths.iter().find(|(i, _)| *i == id).map(|(_, p)| &p.truth);
    let mut robots = Vec::with_capacity(ds.robots.len());
    for (r, (_, p)) in ds.robots.iter().zip(&paths) {
        let mut readings = Vec::with_capacity(r.readings.len());
        for m in &r.readings {
            let Some((pose, _)) = p.truth.at(m.t_s, f64::INFINITY) else {
                continue;
            };
            let target = match ds.subject(m.barcode) {
                Some(Subject::Landmark(l)) => ds.landmarks.get(&l).copied(),
                Some(Subject::Robot(other)) if other != r.id => truth_of(other)
                    .and_then(|t| t.at(m.t_s, f64::INFINITY))
                    .map(|(q, _)| [q.x, q.y]),
                _ => None,
            };
            let Some([tx, ty]) = target else {
                continue;
            };
            let (dx, dy) = (tx - pose.x, ty - pose.y);
            let range = dx.hypot(dy);
            let bearing = wrap_angle(dy.atan2(dx) - pose.theta);
            let (sigma_range, sigma_bearing) = sensors.reading_sigmas(range);
            let e_range: f64 = StandardNormal.sample(&mut rng);
            let e_bearing: f64 = StandardNormal.sample(&mut rng);
            readings.push(Reading {
                range_m: range + sigma_range * e_range,
                bearing_rad: wrap_angle(bearing + sigma_bearing * e_bearing),
                ..*m
            });
        }
        robots.push(RobotLog {
            id: r.id,
            odometry: p.odometry.clone(),
            readings,
            truth: p.truth.clone(),
            truth_dropped: 0,
        });
    }
    Ok(Dataset {
        dir: ds.dir.clone(),
        robots,
        barcodes: ds.barcodes.clone(),
        landmarks: ds.landmarks.clone(),
        unknown_barcodes: Default::default(),
        warnings: Vec::new(),
    })
}
