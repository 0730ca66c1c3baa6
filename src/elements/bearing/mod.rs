//! Bearings: a 2×2 stiffness and damping on a node's x, y (paper Eqs. 4–6).
//! The force on the shaft is `f = -K q - C q'` (linear bearing) or
//! `f = f₀ - K (q - e₀) - C q'` about the static equilibrium (journal).

pub mod journal;
pub mod linear;

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

/// Which bearing description the analyses use, for all bearings at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BearingKind {
    /// The `linear` coefficients (paper Table 2, roller bearings).
    #[default]
    Roller,
    /// The `journal` data (paper Table 3), coefficients from the static load.
    Journal,
}

/// Bearing coefficients at one operating point, in the global frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingCoefficients {
    /// `[[kxx, kxy], [kyx, kyy]]` [N/m]
    pub k: Matrix2<f64>,
    /// `[[cxx, cxy], [cyx, cyy]]` [N·s/m]
    pub c: Matrix2<f64>,
}
