//! The state of one robot body (docs/model.md §1).

use nalgebra::SVector;

/// State of one robot body: axle-midpoint pose and body velocities.
///
/// `theta` is integrated unwrapped (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Axle midpoint `x`, in m.
    pub x: f64,
    /// Axle midpoint `y`, in m.
    pub y: f64,
    /// Heading `theta`, unwrapped, in rad.
    pub theta: f64,
    /// Linear velocity `v`, in m/s.
    pub v: f64,
    /// Angular velocity `w`, in rad/s.
    pub w: f64,
}

impl BodyState {
    /// The state as the vector `(x, y, theta, v, w)` that RK4 integrates.
    pub fn to_vector(&self) -> SVector<f64, 5> {
        SVector::<f64, 5>::new(self.x, self.y, self.theta, self.v, self.w)
    }

    /// The state from a vector `(x, y, theta, v, w)`.
    pub fn from_vector(s: &SVector<f64, 5>) -> Self {
        Self {
            x: s[0],
            y: s[1],
            theta: s[2],
            v: s[3],
            w: s[4],
        }
    }
}
