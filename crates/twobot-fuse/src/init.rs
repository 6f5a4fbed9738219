//! Starting values for the solve, found incrementally from the measurements (as a robot would
//! chain them online), so that the solve starts near the optimum instead of from dead
//! reckoning or zeros.
//!
//! Rules, applied in the graph's order until nothing changes: a pose with a starting value
//! keeps it; odometry from a known pose places the next one (`to = from ∘ delta`); a range and
//! bearing from a known pose place a target's position; a bearing from a pose whose position is
//! known to a known position gives that pose's heading. A pose none of these reaches starts at
//! the latest known pose of its robot (or the origin); whether it is determined at all is then
//! the information matrix's to tell.

use nalgebra::Vector2;
use twobot_geom::{Se2, wrap_angle};

use crate::{Factor, Graph, Observation};

/// How much of a pose is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Known {
    Nothing,
    Position,
    Pose,
}

/// Applies the rules once over `factors` (indices into `value` / `known`); true if anything
/// became known.
pub(crate) fn apply_rules<'a>(
    factors: impl Iterator<Item = &'a Factor>,
    value: &mut [Se2],
    known: &mut [Known],
) -> bool {
    let mut changed = false;
    for f in factors {
        match f {
            Factor::Odometry {
                from, to, delta, ..
            } => {
                if known[*from] == Known::Pose && known[*to] != Known::Pose {
                    value[*to] = value[*from].compose(delta);
                    known[*to] = Known::Pose;
                    changed = true;
                } else if known[*to] == Known::Pose && known[*from] == Known::Nothing {
                    value[*from] = value[*to].compose(&delta.inverse());
                    known[*from] = Known::Pose;
                    changed = true;
                }
            }
            Factor::Robot {
                observer,
                target,
                observation,
                ..
            } => {
                let (o, t) = (*observer, *target);
                if let Observation::RangeBearing { range, bearing } = observation
                    && known[o] == Known::Pose
                    && known[t] == Known::Nothing
                {
                    let a = value[o].theta + bearing;
                    value[t] = Se2::new(
                        value[o].x + range * a.cos(),
                        value[o].y + range * a.sin(),
                        0.0,
                    );
                    known[t] = Known::Position;
                    changed = true;
                }
                if let Some(b) = observation.bearing()
                    && known[o] == Known::Position
                    && known[t] != Known::Nothing
                {
                    let d = value[t].translation() - value[o].translation();
                    value[o].theta = wrap_angle(d.y.atan2(d.x) - b);
                    known[o] = Known::Pose;
                    changed = true;
                }
            }
            Factor::Landmark {
                observer,
                point,
                observation,
                ..
            } => {
                if let Some(b) = observation.bearing()
                    && known[*observer] == Known::Position
                {
                    let d = Vector2::new(point[0], point[1]) - value[*observer].translation();
                    value[*observer].theta = wrap_angle(d.y.atan2(d.x) - b);
                    known[*observer] = Known::Pose;
                    changed = true;
                }
            }
            Factor::Prior { pose, mean, .. } => {
                if known[*pose] != Known::Pose {
                    value[*pose] = *mean;
                    known[*pose] = Known::Pose;
                    changed = true;
                }
            }
        }
    }
    changed
}

/// Starting values of every pose of `graph`.
pub(crate) fn initial_values(graph: &Graph) -> Vec<Se2> {
    let n = graph.nodes.len();
    let mut value: Vec<Se2> = graph
        .nodes
        .iter()
        .map(|p| p.guess.unwrap_or_else(Se2::identity))
        .collect();
    let mut known: Vec<Known> = graph
        .nodes
        .iter()
        .map(|p| {
            if p.guess.is_some() {
                Known::Pose
            } else {
                Known::Nothing
            }
        })
        .collect();
    while apply_rules(
        graph.entries.iter().map(|e| &e.factor),
        &mut value,
        &mut known,
    ) {}
    // Whatever is left starts at its robot's latest known pose before it.
    for i in 0..n {
        if known[i] == Known::Nothing {
            let key = graph.nodes[i].key;
            let before = (0..i)
                .rev()
                .find(|&j| graph.nodes[j].key.robot == key.robot && known[j] != Known::Nothing);
            if let Some(j) = before {
                value[i] = value[j];
            }
        }
    }
    value
}
