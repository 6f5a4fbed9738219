//! The position constraints of a step (eq. 55-61), named and numbered once.

use std::fmt;

/// One position constraint of a [`Scenario`](crate::Scenario): every point of a path is checked
/// against each of them, in this order (the order of the transcription's rows too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    /// The visibility range `r ≤ r_max` from the stationary robot (eq. 55).
    VisibilityRange,
    /// The clearance `r ≥ ε` from the stationary robot (eq. 56).
    Clearance,
    /// The lower x bound, kept ε away (eq. 57).
    XLower,
    /// The upper x bound, kept ε away (eq. 57).
    XUpper,
    /// The lower y bound (eq. 58).
    YLower,
    /// The upper y bound (eq. 58).
    YUpper,
    /// Ellipse obstacle `i` (0-based) with the margin ε (eq. 60).
    Ellipse(usize),
    /// Rectangle obstacle `i` (0-based) with the margin ε (eq. 61).
    Rectangle(usize),
}

/// The constraints before the obstacles.
const FIXED: [Constraint; 6] = [
    Constraint::VisibilityRange,
    Constraint::Clearance,
    Constraint::XLower,
    Constraint::XUpper,
    Constraint::YLower,
    Constraint::YUpper,
];

impl Constraint {
    /// Number of constraints with `ellipses` and `rectangles` obstacles.
    pub fn count(ellipses: usize, rectangles: usize) -> usize {
        FIXED.len() + ellipses + rectangles
    }

    /// The constraint at position `j` of the order above, with `ellipses` ellipses before the
    /// rectangles.
    pub(crate) fn at(j: usize, ellipses: usize) -> Self {
        match j {
            j if j < FIXED.len() => FIXED[j],
            j if j < FIXED.len() + ellipses => Self::Ellipse(j - FIXED.len()),
            j => Self::Rectangle(j - FIXED.len() - ellipses),
        }
    }

    /// Every constraint, in order.
    pub fn all(ellipses: usize, rectangles: usize) -> impl Iterator<Item = Self> {
        (0..Self::count(ellipses, rectangles)).map(move |j| Self::at(j, ellipses))
    }

    /// Whether the constraint is a smooth function of the position (all but the rectangles,
    /// whose eq. 61 is a maximum of two faces).
    pub fn is_smooth(self) -> bool {
        !matches!(self, Self::Rectangle(_))
    }

    /// Whether the constraint is a smooth convex obstacle that an optimal path slides along in
    /// a contact arc: an ellipse or the stationary robot's clearance circle (not the ring,
    /// which the path stays inside, nor the straight walls).
    pub fn is_contact(self) -> bool {
        matches!(self, Self::Clearance | Self::Ellipse(_))
    }
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::VisibilityRange => f.write_str("the visibility range r ≤ r_max"),
            Self::Clearance => f.write_str("the clearance r ≥ eps from the stationary robot"),
            Self::XLower => f.write_str("the x lower bound (+ eps)"),
            Self::XUpper => f.write_str("the x upper bound (− eps)"),
            Self::YLower => f.write_str("the y lower bound"),
            Self::YUpper => f.write_str("the y upper bound"),
            Self::Ellipse(i) => write!(f, "ellipse {} (with margin eps)", i + 1),
            Self::Rectangle(i) => write!(f, "rectangle {} (with margin eps)", i + 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_and_constraints_correspond_one_to_one() {
        let all: Vec<Constraint> = Constraint::all(2, 1).collect();
        assert_eq!(all.len(), 9);
        assert_eq!(all[6], Constraint::Ellipse(0));
        assert_eq!(all[7], Constraint::Ellipse(1));
        assert_eq!(all[8], Constraint::Rectangle(0));
        assert_eq!(
            Constraint::Ellipse(1).to_string(),
            "ellipse 2 (with margin eps)"
        );
        assert!(Constraint::Clearance.is_contact() && !Constraint::VisibilityRange.is_contact());
        assert!(!Constraint::Rectangle(0).is_smooth() && Constraint::Ellipse(0).is_smooth());
    }
}
