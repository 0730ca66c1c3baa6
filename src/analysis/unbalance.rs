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
        for u in self.unbalance_loads().iter().filter(|u| self.topology.shaft_of(u.node) == s) {
            let a = u.amplitude_at_shaft_speed(omega_s);
            let e = c64::new(u.phase_rad.cos(), u.phase_rad.sin());
            f[u.x] += e * a;
            // sin θ = Re(−i e^{iθ})
            f[u.y] += e * c64::new(0.0, -a);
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

/// Amplitude and phase of one node's response to one shaft's unbalance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct UnbalancePoint {
    pub speed_rad_s: f64,
    pub node: usize,
    /// The shaft whose unbalance excites this harmonic.
    pub excitation_shaft: usize,
    pub frequency_hz: f64,
    pub x_amplitude_m: f64,
    pub x_phase_rad: f64,
    pub y_amplitude_m: f64,
    pub y_phase_rad: f64,
}

/// A resonance peak of the unbalance response over speed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct UnbalancePeak {
    pub node: usize,
    pub excitation_shaft: usize,
    pub speed_rad_s: f64,
    pub frequency_hz: f64,
    /// max(|X|, |Y|) at the peak [m].
    pub amplitude_m: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct UnbalanceSweep {
    pub points: Vec<UnbalancePoint>,
    pub peaks: Vec<UnbalancePeak>,
    /// Speeds left out (journal films outside the theory), with the reason.
    pub skipped: Vec<(f64, String)>,
}

impl Assembly {
    /// The steady unbalance response at `nodes` over `speeds`, at the torque
    /// and bearing kind of `base`; resonance peaks are the local maxima of
    /// max(|X|, |Y|) over speed, refined by a parabola through three points.
    pub fn unbalance_sweep(&self, base: &OperatingPoint, speeds: &[f64], nodes: &[usize]) -> Result<UnbalanceSweep, String> {
        for &n in nodes {
            if n == 0 || n > self.topology.n_nodes {
                return Err(format!("node {n}: no such node (the model has nodes 1..={})", self.topology.n_nodes));
            }
        }
        let mut points = Vec::new();
        let mut skipped = Vec::new();
        for &w in speeds {
            let op = OperatingPoint { speed_rad_s: w, ..*base };
            let hs = match self.unbalance_response(&op) {
                Ok(h) => h,
                Err(e) => {
                    skipped.push((w, e));
                    continue;
                }
            };
            for &n in nodes {
                for h in &hs {
                    let (x, y) = (h.x[dof_index(n, dof::X)], h.x[dof_index(n, dof::Y)]);
                    points.push(UnbalancePoint {
                        speed_rad_s: w,
                        node: n,
                        excitation_shaft: h.shaft,
                        frequency_hz: h.omega.abs() / (2.0 * std::f64::consts::PI),
                        x_amplitude_m: x.norm(),
                        x_phase_rad: x.arg(),
                        y_amplitude_m: y.norm(),
                        y_phase_rad: y.arg(),
                    });
                }
            }
        }
        let mut peaks = Vec::new();
        for &n in nodes {
            for s in 0..self.model.shafts.len() {
                let series: Vec<&UnbalancePoint> = points.iter().filter(|p| p.node == n && p.excitation_shaft == s).collect();
                let amp = |p: &UnbalancePoint| p.x_amplitude_m.max(p.y_amplitude_m);
                for k in 1..series.len().saturating_sub(1) {
                    let (a, b, c) = (amp(series[k - 1]), amp(series[k]), amp(series[k + 1]));
                    if b > a && b >= c {
                        let (w0, w1, w2) = (series[k - 1].speed_rad_s, series[k].speed_rad_s, series[k + 1].speed_rad_s);
                        // Vertex of the parabola through the three points (uniform or not).
                        let d1 = (b - a) / (w1 - w0);
                        let d2 = (c - b) / (w2 - w1);
                        let curv = (d2 - d1) / (w2 - w0);
                        let w = if curv < 0.0 { 0.5 * (w0 + w1) - d1 / (2.0 * curv) } else { w1 };
                        let w = w.clamp(w0, w2);
                        let eta = self.topology.speed_ratio[s].abs();
                        peaks.push(UnbalancePeak {
                            node: n,
                            excitation_shaft: s,
                            speed_rad_s: w,
                            frequency_hz: eta * w / (2.0 * std::f64::consts::PI),
                            amplitude_m: b,
                        });
                    }
                }
            }
        }
        Ok(UnbalanceSweep { points, peaks, skipped })
    }
}
