//! Bearings: a 2×2 stiffness and damping on a node's x, y (paper Eqs. 4–6).
//! The force on the shaft is `f = -K q - C q'`.

pub mod linear;

use nalgebra::Matrix2;

/// Bearing coefficients at one operating point, in the global frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingCoefficients {
    /// `[[kxx, kxy], [kyx, kyy]]` [N/m]
    pub k: Matrix2<f64>,
    /// `[[cxx, cxy], [cyx, cyy]]` [N·s/m]
    pub c: Matrix2<f64>,
}
