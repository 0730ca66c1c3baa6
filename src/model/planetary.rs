//! Tooth counts of a planetary stage: what makes a stage assemble, its
//! ring-held ratio and its mesh phases (SPEC §12). In the model layer
//! because validation refuses a stage that does not assemble.

use super::format::PlanetaryStageSpec;

impl PlanetaryStageSpec {
    /// Planet angles at carrier angle 0 [rad]: `planet_angles_rad`, else
    /// `planets` equally spaced (validation ensures exactly one is given).
    pub fn planet_angles(&self) -> Vec<f64> {
        self.planet_angles_rad.clone().unwrap_or_else(|| equally_spaced(self.planets.unwrap_or(0)))
    }

    pub fn planet_count(&self) -> usize {
        self.planet_angles_rad.as_ref().map_or(self.planets.unwrap_or(0), |v| v.len())
    }

    /// DOFs of the stage's own: 3 per planet, 3 for a ring on supports.
    pub fn own_dof_count(&self) -> usize {
        3 * self.planet_count() + if self.ring_on_supports.is_some() { 3 } else { 0 }
    }
}

/// Planets at ψ_n = 2π(n−1)/N [rad].
pub fn equally_spaced(n: usize) -> Vec<f64> {
    (0..n).map(|k| 2.0 * std::f64::consts::PI * k as f64 / n as f64).collect()
}

/// Tooth counts of a stage: sun, planet and ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Teeth {
    pub sun: u32,
    pub planet: u32,
    pub ring: u32,
}

impl Teeth {
    /// Refuses tooth counts that do not make a stage of unshifted gears with
    /// `n_planets` equally spaced planets: the ring must have sun + 2 × planet
    /// teeth (coaxial, same module), and (z_s + z_r)/N must be an integer, or
    /// the planets cannot all mesh at equal spacing. The message names the numbers.
    pub fn check(&self, n_planets: usize) -> Result<(), String> {
        let Teeth { sun, planet, ring } = *self;
        if ring != sun + 2 * planet {
            return Err(format!("ring teeth {ring}: a coaxial stage needs sun + 2 × planet = {sun} + 2 × {planet} = {}", sun + 2 * planet));
        }
        self.assembles(n_planets)
    }

    /// The assembly rule alone, for profile-shifted teeth (whose coaxiality
    /// is equal operating centre distances, `Model::validate`).
    pub fn assembles(&self, n_planets: usize) -> Result<(), String> {
        let Teeth { sun, planet, ring } = *self;
        if sun == 0 || planet == 0 || n_planets == 0 {
            return Err(format!("teeth sun {sun}, planet {planet} and {n_planets} planets: all must be > 0"));
        }
        if (sun + ring) % n_planets as u32 != 0 {
            return Err(format!(
                "teeth sun {sun} + ring {ring} = {} is not a multiple of the {n_planets} planets: equally spaced planets do not assemble",
                sun + ring
            ));
        }
        Ok(())
    }

    /// Sun speed over carrier speed with the ring held: 1 + z_r/z_s.
    pub fn sun_over_carrier(&self) -> f64 {
        1.0 + self.ring as f64 / self.sun as f64
    }

    /// Mesh phases of planet n against planet 1 [mesh periods, in [0, 1)]
    /// (Parker & Lin 2004): sun–planet frac(z_s ψ_n/2π), ring–planet
    /// frac(−z_r ψ_n/2π).
    pub fn mesh_phases(&self, planet_angles_rad: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let frac = |x: f64| {
            let f = x - x.floor();
            // An exact integer can come out as 1 − ε: that is phase 0.
            if (1.0 - f) < 1e-9 {
                0.0
            } else {
                f
            }
        };
        let turn = |z: f64, psi: f64| frac(z * psi / (2.0 * std::f64::consts::PI));
        (
            planet_angles_rad.iter().map(|&p| turn(self.sun as f64, p)).collect(),
            planet_angles_rad.iter().map(|&p| turn(-(self.ring as f64), p)).collect(),
        )
    }
}
