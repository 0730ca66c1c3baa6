//! Short plain journal bearing (Ocvirk short-bearing theory, half-Sommerfeld
//! film; Kramer 1993, Friswell et al. 2010 §5.5), SPEC §4: the static
//! eccentricity and attitude under a given load and spin, and the eight
//! linearised stiffness and damping coefficients about that equilibrium.

use super::BearingCoefficients;
use crate::model::JournalBearing;
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;
use std::fmt;

/// Above this eccentricity ratio the film is too thin for the theory.
pub const MAX_ECCENTRICITY: f64 = 0.95;

/// Why a journal bearing state cannot be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum JournalError {
    /// Ω_s = 0: no hydrodynamic film, coefficients undefined.
    ZeroSpeed,
    /// Ω_s is NaN or infinite.
    InvalidSpeed { speed_rad_s: f64 },
    /// The load is zero or not finite.
    NoLoad { load_n: f64 },
    /// The film cannot carry the load within the theory (ε > 0.95).
    Overloaded { eccentricity: f64, load_n: f64, speed_rad_s: f64 },
}

impl fmt::Display for JournalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JournalError::ZeroSpeed => write!(f, "shaft speed is 0 rad/s: a journal bearing has no film and no coefficients at rest"),
            JournalError::InvalidSpeed { speed_rad_s } => write!(f, "shaft speed {speed_rad_s} rad/s is not a finite number"),
            JournalError::NoLoad { load_n } => write!(f, "static load {load_n} N: short-bearing coefficients need a load > 0"),
            JournalError::Overloaded { eccentricity, load_n, speed_rad_s } => write!(
                f,
                "eccentricity ratio {eccentricity:.4} > {MAX_ECCENTRICITY} under {load_n:.4} N at {speed_rad_s:.4} rad/s: the film cannot carry the load within the theory"
            ),
        }
    }
}

impl std::error::Error for JournalError {}

/// The bearing at its static equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JournalState {
    /// Shaft spin Ω_s [rad/s], signed (+ counter-clockwise about +Z).
    pub speed_rad_s: f64,
    /// Load magnitude W [N]: the force of the journal on the bearing.
    pub load_n: f64,
    /// Unit vector of that force in the XY plane.
    pub load_direction: Vector2<f64>,
    /// Short-bearing Sommerfeld number S_s = DΩμL³/(8c²W).
    pub sommerfeld: f64,
    /// ε = e/c.
    pub eccentricity_ratio: f64,
    /// Attitude angle φ from the load line toward the spin [rad].
    pub attitude_angle_rad: f64,
    /// Journal centre relative to the bearing centre, e₀ [m], global frame.
    pub journal_centre_m: Vector2<f64>,
    /// Film force on the shaft at equilibrium, f₀ = −W·u [N].
    pub film_force_n: Vector2<f64>,
    /// Linearised coefficients about the equilibrium, global frame.
    pub coefficients: BearingCoefficients,
}

/// `1/S_s` as a function of ε (SPEC §4), increasing from 0 to ∞ on (0, 1).
pub fn inverse_sommerfeld(eps: f64) -> f64 {
    let e2 = eps * eps;
    eps * (PI * PI * (1.0 - e2) + 16.0 * e2).sqrt() / (1.0 - e2).powi(2)
}

/// The unique ε ∈ (0, 1) with `inverse_sommerfeld(ε) = 1/S_s`, by bisection
/// to machine precision.
pub fn eccentricity_ratio(sommerfeld: f64) -> f64 {
    let target = 1.0 / sommerfeld;
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if inverse_sommerfeld(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Dimensionless stiffness `a` and damping `b` in the load frame (load on
/// the bearing along −y′, counter-clockwise spin), SPEC §4.
pub fn dimensionless_coefficients(eps: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let e2 = eps * eps;
    let pi2 = PI * PI;
    let s = (1.0 - e2).sqrt();
    let h0 = 1.0 / (pi2 * (1.0 - e2) + 16.0 * e2).powf(1.5);
    let axx = 4.0 * h0 * (pi2 * (2.0 - e2) + 16.0 * e2);
    let axy = PI * h0 * (pi2 * (1.0 - e2).powi(2) - 16.0 * e2 * e2) / (eps * s);
    let ayx = -PI * h0 * (pi2 * (1.0 - e2) * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2)) / (eps * s);
    let ayy = 4.0 * h0 * (pi2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2) / (1.0 - e2));
    let bxx = 2.0 * PI * h0 * s * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2) / eps;
    let bxy = -8.0 * h0 * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2);
    let byy = 2.0 * PI * h0 * (pi2 * (1.0 - e2).powi(2) + 48.0 * e2) / (eps * s);
    (Matrix2::new(axx, axy, ayx, ayy), Matrix2::new(bxx, bxy, bxy, byy))
}

impl JournalBearing {
    /// The equilibrium and coefficients under `load` [N] (the force of the
    /// journal on the bearing, any direction) at shaft spin `speed` [rad/s].
    pub fn state(&self, load: Vector2<f64>, speed: f64) -> Result<JournalState, JournalError> {
        let w = load.norm();
        if !(w.is_finite() && w > 0.0) {
            return Err(JournalError::NoLoad { load_n: w });
        }
        if !speed.is_finite() {
            return Err(JournalError::InvalidSpeed { speed_rad_s: speed });
        }
        if speed == 0.0 {
            return Err(JournalError::ZeroSpeed);
        }
        let c = self.radial_clearance_m;
        let om = speed.abs();
        let ss = self.diameter_m * om * self.viscosity_pa_s * self.length_m.powi(3) / (8.0 * c * c * w);
        let eps = eccentricity_ratio(ss);
        if eps > MAX_ECCENTRICITY {
            return Err(JournalError::Overloaded { eccentricity: eps, load_n: w, speed_rad_s: speed });
        }
        let phi = (PI * (1.0 - eps * eps).sqrt() / (4.0 * eps)).atan();
        let (a, b) = dimensionless_coefficients(eps);
        let mut k = a * (w / c);
        let mut cc = b * (w / (c * om));
        let ccw = speed > 0.0;
        if !ccw {
            // Clockwise spin: the mirror image about the load line, taken in
            // the load frame (before the rotation, SPEC §4).
            for m in [&mut k, &mut cc] {
                m[(0, 1)] = -m[(0, 1)];
                m[(1, 0)] = -m[(1, 0)];
            }
        }
        let u = load / w;
        // R rotates −y onto u: R(0, −1) = (sin θ, −cos θ) = u.
        let (sin, cos) = (u.x, -u.y);
        let r = Matrix2::new(cos, -sin, sin, cos);
        let side = if ccw { 1.0 } else { -1.0 };
        let e_local = Vector2::new(side * eps * c * phi.sin(), -eps * c * phi.cos());
        Ok(JournalState {
            speed_rad_s: speed,
            load_n: w,
            load_direction: u,
            sommerfeld: ss,
            eccentricity_ratio: eps,
            attitude_angle_rad: phi,
            journal_centre_m: r * e_local,
            film_force_n: -load,
            coefficients: BearingCoefficients { k: r * k * r.transpose(), c: r * cc * r.transpose() },
        })
    }
}
