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

/// X of (K − ω²M + iωD) X = F̂ by a dense pivoted LU: the steady start of
/// the time response and the sweep's grid points (results unchanged since
/// they were first validated).
fn harmonic_solve_dense(sys: &crate::assembly::DenseSystem, w: f64, f: &[c64]) -> Result<Vec<c64>, String> {
    let n = f.len();
    let a = Mat::<c64>::from_fn(n, n, |i, j| c64::new(sys.k[(i, j)] - w * w * sys.m[(i, j)], w * sys.d[(i, j)]));
    let mut b = Mat::<c64>::from_fn(n, 1, |i, _| f[i]);
    a.partial_piv_lu().solve_in_place(&mut b);
    let x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
    if x.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return Err("the dynamic stiffness is singular (undamped resonance)".into());
    }
    Ok(x)
}

/// The same by a sparse LU of the dynamic stiffness: a few hundred µs
/// against several ms, for the peak refinement and half-power bandwidths,
/// which take many solves (it agrees with the dense solve to ~1e-9 of the
/// response next to a resonance, rounding in a matrix of condition ~1e7).
pub fn harmonic_solve(sys: &crate::assembly::DenseSystem, w: f64, f: &[c64]) -> Result<Vec<c64>, String> {
    let n = f.len();
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (k, m, d) = (sys.k[(i, j)], sys.m[(i, j)], sys.d[(i, j)]);
            if k != 0.0 || m != 0.0 || d != 0.0 {
                t.push(faer::sparse::Triplet::new(i, j, c64::new(k - w * w * m, w * d)));
            }
        }
    }
    let singular = || "the dynamic stiffness is singular (undamped resonance)".to_string();
    let a = faer::sparse::SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &t).map_err(|e| format!("{e:?}"))?;
    let lu = a.sp_lu().map_err(|_| singular())?;
    let mut b = Mat::<c64>::from_fn(n, 1, |i, _| f[i]);
    lu.solve_in_place(&mut b);
    let x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
    if x.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return Err(singular());
    }
    Ok(x)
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

    /// The response X to shaft `s`'s unbalances alone at `op`.
    pub fn shaft_response(&self, op: &OperatingPoint, s: usize) -> Result<Vec<c64>, String> {
        let sys = self.system_at(op)?;
        let w = self.topology.speed_ratio[s] * op.speed_rad_s;
        harmonic_solve(&sys, w, &self.unbalance_amplitudes(s, w))
            .map_err(|e| format!("unbalance response at {} rad/s: {e}", op.speed_rad_s))
    }

    /// Steady-state unbalance response at `op`, one harmonic per shaft that
    /// carries unbalance (mean mesh stiffness; journal films linearised at
    /// `op`). At zero speed there is no response.
    pub fn unbalance_response(&self, op: &OperatingPoint) -> Result<Vec<Harmonic>, String> {
        let sys = self.system_at(op)?;
        let mut out = Vec::new();
        for s in 0..self.model.shafts.len() {
            if !self.model.unbalances.iter().any(|u| self.topology.shaft_of(u.node) == s && u.magnitude_kg_m != 0.0) {
                continue;
            }
            let w = self.topology.speed_ratio[s] * op.speed_rad_s;
            if w == 0.0 {
                continue;
            }
            let x = harmonic_solve_dense(&sys, w, &self.unbalance_amplitudes(s, w))
                .map_err(|e| format!("unbalance response at {} rad/s: {e}", op.speed_rad_s))?;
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
    /// Input-shaft speeds where the amplitude falls to 1/√2 of the peak,
    /// below and above it [rad/s]; absent when the sweep does not reach
    /// that far down on a side.
    pub half_power_rad_s: Option<(f64, f64)>,
    /// API 684 amplification factor ω_peak / (ω₂ − ω₁) (half-power method).
    pub amplification_factor: Option<f64>,
}

/// Relative tolerance of the refined peak speed: near √ε, where the
/// amplitude stops changing at the flat top.
const PEAK_TOL: f64 = 1e-8;
/// Relative tolerance of the half-power speeds (a sign change, resolved to
/// near ε): the bandwidth of a mode with ζ = 1e-5 is still resolved to 1e-6.
const HALF_POWER_TOL: f64 = 1e-11;

/// The maximum of a unimodal `f` on [a, b] by golden-section search, to
/// `tol·|x|`: (x, f(x)).
fn golden_max(mut a: f64, mut b: f64, tol: f64, f: &mut dyn FnMut(f64) -> Result<f64, String>) -> Result<(f64, f64), String> {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while (b - a).abs() > tol * c.abs().max(d.abs()).max(f64::MIN_POSITIVE) {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d)?;
        }
    }
    Ok(if fc > fd { (c, fc) } else { (d, fd) })
}

/// The root of `g` between `lo` and `hi` (signs differ) by bisection, to `tol·|x|`.
fn bisect(mut lo: f64, mut hi: f64, tol: f64, g: &mut dyn FnMut(f64) -> Result<f64, String>) -> Result<f64, String> {
    let glo = g(lo)?;
    while (hi - lo).abs() > tol * lo.abs().max(hi.abs()) {
        let mid = 0.5 * (lo + hi);
        if (g(mid)? > 0.0) == (glo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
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
    /// and bearing kind of `base`. Resonance peaks: each local maximum of
    /// max(|X|, |Y|) on the grid brackets one, which is then located by
    /// golden-section search (to 1e-8 of the speed) and its half-power points
    /// by bisection (to 1e-11), so neither depends on the grid.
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
        let mut peaks: Vec<UnbalancePeak> = Vec::new();
        for &n in nodes {
            for s in 0..self.model.shafts.len() {
                let series: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.node == n && p.excitation_shaft == s)
                    .map(|p| (p.speed_rad_s, p.x_amplitude_m.max(p.y_amplitude_m)))
                    .collect();
                for k in 1..series.len().saturating_sub(1) {
                    let (a, b, c) = (series[k - 1].1, series[k].1, series[k + 1].1);
                    if !(b > a && b >= c) {
                        continue;
                    }
                    let p = self.refine_peak(base, n, s, &series, k)?;
                    if !peaks.iter().any(|q| {
                        q.node == n && q.excitation_shaft == s && (q.speed_rad_s - p.speed_rad_s).abs() <= 1e-5 * p.speed_rad_s.abs()
                    }) {
                        peaks.push(p);
                    }
                }
            }
        }
        Ok(UnbalanceSweep { points, peaks, skipped })
    }

    /// The peak of node `n` under shaft `s`'s unbalance bracketed by the grid
    /// maximum `series[k]` ((speed, amplitude) pairs): the grid only brackets
    /// it (a lightly damped one is far narrower than the grid step), so it is
    /// located by golden-section search, and its half-power points by
    /// bisection from the first grid point below A/√2 on each side.
    pub fn refine_peak(&self, base: &OperatingPoint, n: usize, s: usize, series: &[(f64, f64)], k: usize) -> Result<UnbalancePeak, String> {
        let mut at = |w: f64| -> Result<f64, String> {
            let x = self.shaft_response(&OperatingPoint { speed_rad_s: w, ..*base }, s)?;
            Ok(x[dof_index(n, dof::X)].norm().max(x[dof_index(n, dof::Y)].norm()))
        };
        let (w, peak) = golden_max(series[k - 1].0, series[k + 1].0, PEAK_TOL, &mut at)?;
        let hp = peak / 2f64.sqrt();
        let side = |range: &mut dyn Iterator<Item = usize>| -> Result<Option<f64>, String> {
            for j in range {
                if series[j].1 < hp {
                    return bisect(series[j].0, w, HALF_POWER_TOL, &mut |x| Ok(at(x)? - hp)).map(Some);
                }
            }
            Ok(None)
        };
        let lo = side(&mut (0..k).rev())?;
        let hi = side(&mut (k + 1..series.len()))?;
        let half_power_rad_s = lo.zip(hi);
        let eta = self.topology.speed_ratio[s].abs();
        Ok(UnbalancePeak {
            node: n,
            excitation_shaft: s,
            speed_rad_s: w,
            frequency_hz: eta * w.abs() / (2.0 * std::f64::consts::PI),
            amplitude_m: peak,
            half_power_rad_s,
            amplification_factor: half_power_rad_s.map(|(l, h)| w.abs() / (h - l).abs()),
        })
    }

    /// The unbalance resonance of shaft `s`'s excitation nearest to speed
    /// `w` [rad/s] within ±`span` (relative), at whichever of `nodes`
    /// responds most: a 21-point local grid (one solve gives every node),
    /// then [`Assembly::refine_peak`] for that node only. `None` if no grid
    /// maximum lies inside the span.
    pub fn unbalance_peak_near(
        &self,
        base: &OperatingPoint,
        s: usize,
        w: f64,
        span: f64,
        nodes: &[usize],
    ) -> Result<Option<UnbalancePeak>, String> {
        let speeds: Vec<f64> = (0..21).map(|i| w * (1.0 - span + 2.0 * span * i as f64 / 20.0)).collect();
        let mut amps: Vec<Vec<f64>> = vec![Vec::new(); nodes.len()];
        for &v in &speeds {
            let x = self.shaft_response(&OperatingPoint { speed_rad_s: v, ..*base }, s)?;
            for (a, &n) in amps.iter_mut().zip(nodes) {
                a.push(x[dof_index(n, dof::X)].norm().max(x[dof_index(n, dof::Y)].norm()));
            }
        }
        let Some(j) = (0..nodes.len())
            .max_by(|&a, &b| amps[a].iter().cloned().fold(0.0, f64::max).total_cmp(&amps[b].iter().cloned().fold(0.0, f64::max)))
        else {
            return Ok(None);
        };
        let series: Vec<(f64, f64)> = speeds.iter().cloned().zip(amps[j].iter().cloned()).collect();
        let k = (1..series.len() - 1)
            .filter(|&k| series[k].1 > series[k - 1].1 && series[k].1 >= series[k + 1].1)
            .min_by(|&a, &b| (series[a].0 - w).abs().total_cmp(&(series[b].0 - w).abs()));
        k.map(|k| self.refine_peak(base, nodes[j], s, &series, k)).transpose()
    }
}
