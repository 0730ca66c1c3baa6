//! Steady-state unbalance response in the frequency domain: each shaft's
//! unbalances force at that shaft's own speed, `F = U Ω_s² (cos θ, sin θ)`,
//! `θ = φ + Ω_s t` (SPEC §3), on the mean-mesh-stiffness system.

use crate::assembly::{dof_index, Assembly, OperatingPoint};
use crate::elements::dof;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

/// The harmonic response to one shaft's unbalances: `q(t) = Re(X e^{iΩ_s t})`.
#[derive(Debug, Clone)]
pub struct Harmonic {
    pub shaft: usize,
    /// Ω_s [rad/s], signed.
    pub omega: f64,
    pub x: Vec<c64>,
}

impl Harmonic {
    /// Displacement and velocity at time `t`.
    pub fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let e = c64::new((self.omega * t).cos(), (self.omega * t).sin());
        let q = self.x.iter().map(|x| (x * e).re).collect();
        let v = self.x.iter().map(|x| (x * e * c64::new(0.0, self.omega)).re).collect();
        (q, v)
    }
}

impl Assembly {
    /// Complex amplitudes F̂ of shaft `s`'s unbalance forces: F = Re(F̂ e^{iΩ_s t}).
    pub fn unbalance_amplitudes(&self, s: usize, omega_s: f64) -> Vec<c64> {
        let mut f = vec![c64::new(0.0, 0.0); self.n_dof];
        for u in self.model.unbalances.iter().filter(|u| self.topology.shaft_of(u.node) == s) {
            let a = u.magnitude_kg_m * omega_s * omega_s;
            let e = c64::new(u.phase_rad.cos(), u.phase_rad.sin());
            f[dof_index(u.node, dof::X)] += e * a;
            // sin θ = Re(−i e^{iθ})
            f[dof_index(u.node, dof::Y)] += e * c64::new(0.0, -a);
        }
        f
    }

    /// Steady-state unbalance response at `op`, one harmonic per shaft that
    /// carries unbalance (mean mesh stiffness; journal films linearised at
    /// `op`). At zero speed there is no response.
    pub fn unbalance_response(&self, op: &OperatingPoint) -> Result<Vec<Harmonic>, String> {
        let sys = self.system_at(op)?;
        let n = self.n_dof;
        let mut out = Vec::new();
        for s in 0..self.model.shafts.len() {
            if !self.model.unbalances.iter().any(|u| self.topology.shaft_of(u.node) == s && u.magnitude_kg_m != 0.0) {
                continue;
            }
            let w = self.topology.speed_ratio[s] * op.speed_rad_s;
            if w == 0.0 {
                continue;
            }
            let a = Mat::<c64>::from_fn(n, n, |i, j| c64::new(sys.k[(i, j)] - w * w * sys.m[(i, j)], w * sys.d[(i, j)]));
            let f = self.unbalance_amplitudes(s, w);
            let mut b = Mat::<c64>::from_fn(n, 1, |i, _| f[i]);
            a.partial_piv_lu().solve_in_place(&mut b);
            let x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
            if x.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
                return Err(format!(
                    "unbalance response at {} rad/s: the dynamic stiffness is singular (undamped resonance)",
                    op.speed_rad_s
                ));
            }
            out.push(Harmonic { shaft: s, omega: w, x });
        }
        Ok(out)
    }
}
