//! Time response of the full model (paper §3.2): Newmark average
//! acceleration with the Cai time-varying mesh stiffness, the unbalance
//! forces, gravity and the input torque reacted by the generator support.
//!
//! [`Simulator`] is the stepping engine (the CLI's `simulate` and the FMU
//! both drive it): it owns the operating point's factorised system, the
//! state and the input shaft's rotation angle, which it integrates exactly
//! under piecewise-constant speed.

use super::newmark::{LinearSystem, MeshTerm, Scratch, State, StepFactors};
use crate::assembly::{dof_index, Assembly, OperatingPoint};
use crate::elements::bearing::{BearingCoefficients, BearingKind};
use crate::elements::dof;
use crate::linalg::banded::BandMatrix;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the run starts (SPEC §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    /// q = 0, q' = 0.
    Rest,
    /// Static equilibrium under gravity and torque, zero velocity.
    Static,
    /// Static plus the steady harmonic unbalance response at t₀.
    #[default]
    Steady,
}

/// Mesh stiffness in the time response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MeshModel {
    /// Cai's time-varying stiffness.
    #[default]
    Cai,
    /// The constant mean over one tooth pass.
    Mean,
}

/// One recorded DOF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Probe {
    pub node: usize,
    /// Local DOF index, 0..5 = x, y, θx, θy, θz.
    pub dof: usize,
}

impl Probe {
    /// Column name with unit, e.g. `node23_x_m`.
    pub fn column(&self) -> String {
        format!("node{}_{}_{}", self.node, dof::NAMES[self.dof], dof::UNITS[self.dof])
    }
}

/// The stepping engine at one operating point (rebuilt on a change).
#[derive(Clone)]
pub struct Simulator {
    asm: Arc<Assembly>,
    op: OperatingPoint,
    mesh_model: MeshModel,
    dt: f64,
    sys: LinearSystem,
    factors: StepFactors,
    /// Factorisation for a step of another size (the FMU's remainder step).
    other: Option<StepFactors>,
    /// Gravity, torque and (journal) the films' static terms f₀ + K e₀.
    f_const: Vec<f64>,
    /// (x DOF, y DOF, U [kg·m], phase [rad], η of its shaft).
    unbalances: Vec<(usize, usize, f64, f64, f64)>,
    pub state: State,
    /// Input-shaft rotation angle φ = ∫Ω dt [rad].
    pub phase: f64,
    /// Each bearing's coefficients and, for a journal film, its static film
    /// force f₀ and journal centre e₀ (the force on the shaft is
    /// f₀ − K(q − e₀) − Cq'; for a linear bearing f₀ = e₀ = 0).
    bearing_terms: Vec<(BearingCoefficients, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)>,
    scratch: Scratch,
    f: Vec<f64>,
    k: Vec<f64>,
}

fn band(a: &faer::Mat<f64>) -> Result<BandMatrix, String> {
    BandMatrix::from_dense(a).map_err(|e| format!("system matrix is not banded as assembled: {e}"))
}

impl Assembly {
    /// Stiffness [N/m] of mesh `i` under `model` when the input shaft has
    /// turned by `phi` [rad] (the driver turns by its shaft's η·φ).
    pub fn mesh_stiffness(&self, i: usize, model: MeshModel, phi: f64) -> f64 {
        let m = &self.meshes[i];
        match model {
            MeshModel::Mean => m.k_mean,
            MeshModel::Cai => m.stiffness_at_angle(self.topology.eta_of_node(m.driver_node) * phi),
        }
    }

    /// The banded system of the time integration at `op`: M, D = C + Ω[η]G
    /// plus bearing damping, K₀ with the bearings but without the meshes,
    /// the mesh terms on the torque's flank, and the constant load.
    pub fn linear_system(&self, op: &OperatingPoint) -> Result<(LinearSystem, Vec<f64>), String> {
        let coeffs = self.bearing_coefficients(op)?;
        let no_mesh = self.dense_without_meshes(op.speed_rad_s, &coeffs);
        let meshes =
            self.meshes.iter().map(|m| MeshTerm { dofs: m.dofs(), h: m.h10_for_torque(op.torque_n_m), damping: m.damping }).collect();
        let sys = LinearSystem { m: band(&no_mesh.m)?, d: band(&no_mesh.d)?, k0: band(&no_mesh.k)?, meshes };
        let mut f = self.static_load(op.torque_n_m);
        if op.bearings == BearingKind::Journal {
            // The film about its equilibrium: f₀ − K(q − e₀).
            let st = self.statics(op)?;
            for b in &st.bearings {
                let js = b.journal.expect("journal statics");
                let extra = js.film_force_n + js.coefficients.k * js.journal_centre_m;
                f[dof_index(b.node, dof::X)] += extra.x;
                f[dof_index(b.node, dof::Y)] += extra.y;
            }
        }
        Ok((sys, f))
    }

    fn dense_without_meshes(&self, omega: f64, coeffs: &[crate::elements::bearing::BearingCoefficients]) -> crate::assembly::DenseSystem {
        let mut bare = self.dense_with(omega, 0.0, &coeffs.iter().copied().map(Some).collect::<Vec<_>>());
        for mesh in &self.meshes {
            let (dofs, h) = (mesh.dofs(), mesh.h10());
            for r in 0..10 {
                for c in 0..10 {
                    bare.k[(dofs[r], dofs[c])] -= mesh.k_mean * h[r] * h[c];
                    bare.d[(dofs[r], dofs[c])] -= mesh.damping * h[r] * h[c];
                }
            }
        }
        // Remove round-off left where the mesh entries were subtracted, so
        // the matrices are exactly banded again.
        for mesh in &self.meshes {
            let dofs = mesh.dofs();
            for &r in &dofs {
                for &c in &dofs {
                    if r.abs_diff(c) > crate::linalg::banded::BW {
                        bare.k[(r, c)] = 0.0;
                        bare.d[(r, c)] = 0.0;
                    }
                }
            }
        }
        bare
    }
}

impl Simulator {
    /// A simulator at `op` with step `dt`, started as `start` at t = 0 with
    /// the input shaft at angle 0.
    pub fn new(asm: Arc<Assembly>, op: OperatingPoint, dt: f64, mesh_model: MeshModel, start: Start) -> Result<Simulator, String> {
        let (sys, f_const) = asm.linear_system(&op)?;
        let factors = sys.factorise(dt)?;
        let n = asm.n_dof;
        let unbalances = asm
            .model
            .unbalances
            .iter()
            .map(|u| {
                (dof_index(u.node, dof::X), dof_index(u.node, dof::Y), u.magnitude_kg_m, u.phase_rad, asm.topology.eta_of_node(u.node))
            })
            .collect();
        let r = sys.meshes.len();
        let bearing_terms = bearing_terms(&asm, &op)?;
        let mut sim = Simulator {
            bearing_terms,
            asm,
            op,
            mesh_model,
            dt,
            sys,
            factors,
            other: None,
            f_const,
            unbalances,
            state: State { t: 0.0, q: vec![0.0; n], v: vec![0.0; n], a: vec![0.0; n] },
            phase: 0.0,
            scratch: Scratch::new(n, r),
            f: vec![0.0; n],
            k: vec![0.0; r],
        };
        sim.start(start)?;
        Ok(sim)
    }

    pub fn assembly(&self) -> &Arc<Assembly> {
        &self.asm
    }
    pub fn operating_point(&self) -> OperatingPoint {
        self.op
    }
    pub fn dt(&self) -> f64 {
        self.dt
    }
    pub fn system(&self) -> &LinearSystem {
        &self.sys
    }
    /// The constant part of the load: gravity, torque and the journal films'
    /// static terms [N, N·m].
    pub fn constant_load(&self) -> &[f64] {
        &self.f_const
    }

    /// Sets the initial state at the current time and phase.
    pub fn start(&mut self, start: Start) -> Result<(), String> {
        let n = self.asm.n_dof;
        let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
        if start != Start::Rest {
            q = self.asm.statics(&self.op)?.q;
        }
        if start == Start::Steady {
            for h in self.asm.unbalance_response(&self.op)? {
                // The harmonic's phase is that of its shaft: η_s φ.
                let eta = self.asm.topology.speed_ratio[h.shaft];
                let t_equiv = if h.omega != 0.0 { eta * self.phase / h.omega } else { 0.0 };
                let (dq, dv) = h.at(t_equiv);
                for i in 0..n {
                    q[i] += dq[i];
                    v[i] += dv[i];
                }
            }
        }
        self.state.q = q;
        self.state.v = v;
        self.refresh_acceleration()
    }

    /// Recomputes q'' from the equation of motion at the current state.
    pub fn refresh_acceleration(&mut self) -> Result<(), String> {
        self.load_at(self.phase);
        self.state.a = self.sys.initial_acceleration(&self.state.q, &self.state.v, &self.k, &self.f)?;
        Ok(())
    }

    /// Mesh stiffnesses and load at input-shaft angle `phi` into `self.k`, `self.f`.
    fn load_at(&mut self, phi: f64) {
        for i in 0..self.asm.meshes.len() {
            self.k[i] = self.asm.mesh_stiffness(i, self.mesh_model, phi);
        }
        self.f.copy_from_slice(&self.f_const);
        let w = self.op.speed_rad_s;
        for &(ix, iy, u, ph, eta) in &self.unbalances {
            let ws = eta * w;
            let th = ph + eta * phi;
            let a = u * ws * ws;
            self.f[ix] += a * th.cos();
            self.f[iy] += a * th.sin();
        }
    }

    /// Mesh stiffnesses the last step used (at the current time) [N/m],
    /// without recomputing them: for per-step statistics.
    pub fn last_mesh_stiffness(&self) -> &[f64] {
        &self.k
    }

    /// Mesh stiffness of each mesh at the current phase [N/m].
    pub fn mesh_stiffness(&self) -> Vec<f64> {
        (0..self.asm.meshes.len()).map(|i| self.asm.mesh_stiffness(i, self.mesh_model, self.phase)).collect()
    }

    /// One step of the simulator's own size.
    #[inline]
    pub fn step(&mut self) {
        let phi = self.phase + self.op.speed_rad_s * self.dt;
        self.load_at(phi);
        self.sys.step(&self.factors, &mut self.state, &self.f, &self.k, &mut self.scratch);
        self.phase = phi;
    }

    /// One step of size `h` (its factorisation cached for repeated use).
    pub fn step_by(&mut self, h: f64) -> Result<(), String> {
        if (h - self.dt).abs() <= 1e-12 * self.dt {
            self.step();
            return Ok(());
        }
        if self.other.as_ref().is_none_or(|f| f.dt != h) {
            self.other = Some(self.sys.factorise(h)?);
        }
        let phi = self.phase + self.op.speed_rad_s * h;
        self.load_at(phi);
        let fac = self.other.as_ref().expect("just set");
        self.sys.step(fac, &mut self.state, &self.f, &self.k, &mut self.scratch);
        self.phase = phi;
        Ok(())
    }

    /// Moves to a new operating point, keeping the state (q, q') and phase:
    /// rebuilds and refactorises once, and makes q'' consistent.
    pub fn set_operating_point(&mut self, op: OperatingPoint) -> Result<(), String> {
        let (sys, f_const) = self.asm.linear_system(&op)?;
        let factors = sys.factorise(self.dt)?;
        self.bearing_terms = bearing_terms(&self.asm, &op)?;
        self.sys = sys;
        self.f_const = f_const;
        self.factors = factors;
        self.other = None;
        self.op = op;
        self.refresh_acceleration()
    }
}

fn bearing_terms(
    asm: &Assembly,
    op: &OperatingPoint,
) -> Result<Vec<(BearingCoefficients, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)>, String> {
    let coeffs = asm.bearing_coefficients(op)?;
    let zero = nalgebra::Vector2::zeros();
    if op.bearings == BearingKind::Journal {
        let st = asm.statics(op)?;
        Ok(coeffs
            .into_iter()
            .zip(&st.bearings)
            .map(|(c, b)| {
                let js = b.journal.expect("journal statics");
                (c, js.film_force_n, js.journal_centre_m)
            })
            .collect())
    } else {
        Ok(coeffs.into_iter().map(|c| (c, zero, zero)).collect())
    }
}

impl Simulator {
    /// Force of bearing `i` (model order) on the shaft at the current state [N].
    pub fn bearing_force(&self, i: usize) -> (f64, f64) {
        let node = self.asm.bearings[i].node;
        let (ix, iy) = (dof_index(node, dof::X), dof_index(node, dof::Y));
        let (c, f0, e0) = &self.bearing_terms[i];
        let q = nalgebra::Vector2::new(self.state.q[ix], self.state.q[iy]);
        let v = nalgebra::Vector2::new(self.state.v[ix], self.state.v[iy]);
        let f = f0 - c.k * (q - e0) - c.c * v;
        (f.x, f.y)
    }

    /// Mesh deflection hᵀq of mesh `i` [m].
    pub fn mesh_deflection(&self, i: usize) -> f64 {
        let m = &self.sys.meshes[i];
        (0..10).map(|k| m.h[k] * self.state.q[m.dofs[k]]).sum()
    }
}

/// Options of a time-response run.
#[derive(Debug, Clone)]
pub struct SimOptions {
    pub op: OperatingPoint,
    pub t_end: f64,
    pub dt: f64,
    /// Store only the last `keep_last` seconds.
    pub keep_last: f64,
    pub start: Start,
    pub mesh: MeshModel,
    pub probes: Vec<Probe>,
}

/// Stored outputs: uniformly sampled at `dt` from `t0`.
#[derive(Debug, Clone)]
pub struct TimeResponse {
    pub dt: f64,
    pub t0: f64,
    pub probes: Vec<Probe>,
    /// One series per probe.
    pub values: Vec<Vec<f64>>,
    /// Mesh force k(t)·hᵀq of the first mesh [N], if the model has a mesh.
    pub mesh_force: Vec<f64>,
    pub steps: usize,
}

impl TimeResponse {
    pub fn len(&self) -> usize {
        self.values.first().map_or(self.mesh_force.len(), |v| v.len())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn time(&self, i: usize) -> f64 {
        self.t0 + i as f64 * self.dt
    }
}

impl Assembly {
    /// Runs the full-order time integration; `progress` is called with the
    /// fraction done about a hundred times.
    pub fn simulate(self: &Arc<Self>, opts: &SimOptions, mut progress: impl FnMut(f64)) -> Result<TimeResponse, String> {
        if !(opts.t_end.is_finite() && opts.t_end > 0.0) {
            return Err(format!("end time {} s must be > 0", opts.t_end));
        }
        if !(opts.keep_last > 0.0) {
            return Err(format!("stored window {} s must be > 0", opts.keep_last));
        }
        for p in &opts.probes {
            if p.node == 0 || p.node > self.topology.n_nodes || p.dof > 4 {
                return Err(format!("output node {} DOF {}: no such node or DOF (nodes 1..={})", p.node, p.dof, self.topology.n_nodes));
            }
        }
        let mut sim = Simulator::new(self.clone(), opts.op, opts.dt, opts.mesh, opts.start)?;
        let steps = (opts.t_end / opts.dt).round() as usize;
        let keep = ((opts.keep_last.min(opts.t_end) / opts.dt).round() as usize).min(steps);
        let first = steps - keep + 1; // step index of the first stored sample
        let idx: Vec<usize> = opts.probes.iter().map(|p| dof_index(p.node, p.dof)).collect();
        let mut values: Vec<Vec<f64>> = idx.iter().map(|_| Vec::with_capacity(keep)).collect();
        let mut mesh_force = Vec::with_capacity(if self.meshes.is_empty() { 0 } else { keep });
        let mesh = self.meshes.first().map(|m| (m.dofs(), m.h10_for_torque(opts.op.torque_n_m)));
        let tick = (steps / 100).max(1);
        for n in 1..=steps {
            sim.step();
            if n >= first {
                for (col, &i) in values.iter_mut().zip(&idx) {
                    col.push(sim.state.q[i]);
                }
                if let Some((dofs, h)) = &mesh {
                    let delta: f64 = (0..10).map(|k| h[k] * sim.state.q[dofs[k]]).sum();
                    mesh_force.push(sim.k[0] * delta);
                }
            }
            if n % tick == 0 {
                progress(n as f64 / steps as f64);
            }
        }
        if sim.state.q.iter().any(|v| !v.is_finite()) {
            return Err("the time integration produced a non-finite state".into());
        }
        Ok(TimeResponse { dt: opts.dt, t0: first as f64 * opts.dt, probes: opts.probes.clone(), values, mesh_force, steps })
    }
}
