//! The decision vector of the transcription and the scaling of its variables.

/// Layout of the decision vector `z = [x_0..x_N, y, θ, v, ω, T]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Intervals N.
    pub n: usize,
}

impl Layout {
    pub fn x(&self, k: usize) -> usize {
        k
    }
    pub fn y(&self, k: usize) -> usize {
        self.n + 1 + k
    }
    pub fn th(&self, k: usize) -> usize {
        2 * (self.n + 1) + k
    }
    pub fn v(&self, k: usize) -> usize {
        3 * (self.n + 1) + k
    }
    pub fn w(&self, k: usize) -> usize {
        4 * (self.n + 1) + k
    }
    pub fn t(&self) -> usize {
        5 * (self.n + 1)
    }
    pub fn len(&self) -> usize {
        5 * (self.n + 1) + 1
    }

    /// The typical size of variable `i` (positions 1 m, heading 0.3 rad, speed 1 m/s, turn
    /// rate 0.2 rad/s, final time 0.5 s): the trust region and the Hessian work in `z_i / scale`.
    pub fn scale(&self, i: usize) -> f64 {
        match i / (self.n + 1) {
            0 | 1 => 1.0,
            2 => 0.3,
            3 => 1.0,
            4 => 0.2,
            _ => 0.5,
        }
    }

    /// The variables segment `k`'s rows depend on.
    pub fn segment_vars(&self, k: usize) -> [usize; 11] {
        [
            self.x(k),
            self.x(k + 1),
            self.y(k),
            self.y(k + 1),
            self.th(k),
            self.th(k + 1),
            self.v(k),
            self.v(k + 1),
            self.w(k),
            self.w(k + 1),
            self.t(),
        ]
    }
}
