//! Modal-reduced time integration for long runs.
//!
//! The displacement is sought in a Ritz basis Φ: the lowest undamped modes
//! of the mean-stiffness system (symmetric part, so journal films are
//! allowed) augmented by the static responses K⁻¹b to every load pattern
//! the run applies — each mesh's h, the static load and the unbalance
//! directions — so the quasi-static part of the truncated modes is kept.
//! Φ is M-orthonormal; M, D, K₀ and h are projected, and the same Newmark
//! average-acceleration scheme as the full model runs on the small dense
//! system with the mesh again as a rank-one Sherman–Morrison update.

use super::newmark::{LinearSystem, State};
use super::time_response::{Probe, SimOptions, Simulator, TimeResponse};
use crate::assembly::{dof_index, Assembly, OperatingPoint, UnbalanceLoad};
use crate::elements::dof;
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};
use std::sync::Arc;

/// How many modes the basis keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Truncation {
    /// The lowest N modes.
    Modes(usize),
    /// Every mode up to this undamped natural frequency [Hz].
    CutoffHz(f64),
}

/// The documented default: 40 modes (up to 2.27 kHz on the default model at
/// 100 rad/s) plus the static load vectors. The displacements' 1x and mesh
/// lines agree with the full order to about 1e-3 (tests/time_response.rs);
/// the 3x mesh line (2.39 kHz, above the basis) and the mesh-force
/// fluctuation do not: [`Assembly::reduction_error`] reports both.
pub const DEFAULT_TRUNCATION: Truncation = Truncation::Modes(40);

/// Column-major dense r×r matrix times vector, accumulated: y += A x.
#[inline(always)]
fn gemv_add(a: &[f64], r: usize, x: &[f64], y: &mut [f64]) {
    let y = &mut y[..r];
    for (j, &xj) in x[..r].iter().enumerate() {
        let col = &a[j * r..(j + 1) * r];
        for (yi, &aij) in y.iter_mut().zip(col) {
            *yi += aij * xj;
        }
    }
}

/// Rows per register block of [`Padded`] products (one 512-bit vector).
const BLOCK: usize = 8;
/// Blocks processed together: eight independent FMA chains keep both FMA
/// units busy; rows are padded to whole groups so the loops unroll fully.
const GROUP: usize = 8;

/// An r×r matrix stored column-major with its rows padded with zeros to a
/// multiple of [`BLOCK`], so a product runs over whole blocks of rows held
/// in registers (one vector FMA per column and block, no stores in the
/// inner loop).
#[derive(Clone)]
struct Padded {
    r: usize,
    rp: usize,
    data: Vec<f64>,
}

impl Padded {
    fn new(a: &[f64], r: usize) -> Padded {
        let rp = r.div_ceil(BLOCK * GROUP) * BLOCK * GROUP;
        let mut data = vec![0.0; rp * r];
        for j in 0..r {
            data[j * rp..j * rp + r].copy_from_slice(&a[j * r..(j + 1) * r]);
        }
        Padded { r, rp, data }
    }

    /// y += A x, a whole group of row blocks at a time.
    #[inline(always)]
    fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        const ROWS: usize = BLOCK * GROUP;
        let (r, rp) = (self.r, self.rp);
        for b0 in (0..rp).step_by(ROWS) {
            let mut acc = [0.0; ROWS];
            for (j, &xj) in x[..r].iter().enumerate() {
                let col: &[f64; ROWS] = self.data[j * rp + b0..j * rp + b0 + ROWS].try_into().expect("group");
                for l in 0..ROWS {
                    acc[l] = col[l].mul_add(xj, acc[l]);
                }
            }
            for l in 0..ROWS.min(r.saturating_sub(b0)) {
                y[b0 + l] += acc[l];
            }
        }
    }
}

#[derive(Clone, Copy)]
struct Coefficients {
    a0: f64,
    a1: f64,
    dt: f64,
}

/// One Newmark step of the dense reduced system, compiled for the widest
/// SIMD the machine has (chosen at run time) because the two r×r products
/// are the whole cost of a reduced step.
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn reduced_step(
    c: Coefficients,
    m_r: Option<&Padded>,
    d_r: &Padded,
    e: &Padded,
    mesh: Option<(&[f64], f64, &[f64], f64)>,
    k: f64,
    (q, v, a): (&mut [f64], &mut [f64], &mut [f64]),
    (u1, u2, rhs, qn): (&mut [f64], &mut [f64], &mut [f64], &mut [f64]),
) {
    let r = q.len();
    let (a0, a1) = (c.a0, c.a1);
    let a2 = 2.0 * a1;
    for i in 0..r {
        u1[i] = a0 * q[i] + a2 * v[i] + a[i];
        u2[i] = a1 * q[i] + v[i];
    }
    // rhs holds the load on entry (constant part plus the unbalances'
    // rotating forces) and becomes the effective right-hand side.
    match m_r {
        None => {
            for i in 0..r {
                rhs[i] += u1[i];
            }
        }
        Some(m) => m.mul_add(u1, rhs),
    }
    d_r.mul_add(u2, rhs);
    if let Some((h, cm, _, _)) = mesh {
        if cm != 0.0 {
            let s = cm * h.iter().zip(u2.iter()).map(|(x, y)| x * y).sum::<f64>();
            for i in 0..r {
                rhs[i] += s * h[i];
            }
        }
    }
    qn.iter_mut().for_each(|x| *x = 0.0);
    e.mul_add(rhs, qn);
    if let Some((h, cm, w, gamma)) = mesh {
        let sc = k + a1 * cm;
        let hy: f64 = h.iter().zip(qn.iter()).map(|(x, y)| x * y).sum();
        let coef = sc * hy / (1.0 + sc * gamma);
        for i in 0..r {
            qn[i] -= coef * w[i];
        }
    }
    for i in 0..r {
        let an = a0 * (qn[i] - q[i]) - a2 * v[i] - a[i];
        v[i] += 0.5 * c.dt * (a[i] + an);
        a[i] = an;
        q[i] = qn[i];
    }
}

#[derive(Clone)]
pub struct ReducedModel {
    /// Basis, n × r.
    pub basis: Mat<f64>,
    pub modes: usize,
    pub augmented: usize,
    /// Highest retained natural frequency [Hz].
    pub highest_mode_hz: f64,
}

impl Assembly {
    /// The Ritz basis at operating point `op`.
    pub fn reduced_basis(&self, op: &OperatingPoint, trunc: Truncation) -> Result<ReducedModel, String> {
        if self.torsion_is_free() {
            // Its static vectors K⁻¹b need a torsionally held train.
            return Err("the reduced integrator needs a torsional support (this train turns freely): use the full order".into());
        }
        let sys = self.system_at(op)?;
        let n = self.n_dof;
        let ks = Mat::from_fn(n, n, |i, j| 0.5 * (sys.k[(i, j)] + sys.k[(j, i)]));
        let llt = sys.m.llt(Side::Lower).map_err(|e| format!("mass matrix not positive definite: {e:?}"))?;
        // K̃ = L⁻¹ K L⁻ᵀ, symmetric.
        let l = llt.L().to_owned();
        let mut x = ks.clone();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), faer::Par::Seq);
        let mut y = x.transpose().to_owned();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), y.as_mut(), faer::Par::Seq);
        let kt = Mat::from_fn(n, n, |i, j| 0.5 * (y[(i, j)] + y[(j, i)]));
        let evd = kt.self_adjoint_eigen(Side::Lower).map_err(|e| format!("modal basis: {e:?}"))?;
        let s = evd.S().column_vector();
        let u = evd.U();
        // Rigid-body modes (ω ≈ 0) are kept: they carry real motion.
        let freqs: Vec<f64> = (0..n).map(|i| s[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
        let count = match trunc {
            Truncation::Modes(m) => m.min(n),
            Truncation::CutoffHz(f) => freqs.iter().filter(|&&x| x <= f).count(),
        };
        if count == 0 {
            return Err("the reduced basis keeps no mode: raise the number of modes or the cut-off".into());
        }
        // φ = L⁻ᵀ u is M-orthonormal.
        let mut phi = Mat::from_fn(n, count, |i, j| u[(i, j)]);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(l.transpose(), phi.as_mut(), faer::Par::Seq);
        let mut cols: Vec<Vec<f64>> = (0..count).map(|j| (0..n).map(|i| phi[(i, j)]).collect()).collect();

        // Static augmentation vectors K⁻¹b.
        let mut loads: Vec<Vec<f64>> = Vec::new();
        for m in &self.meshes {
            let mut b = vec![0.0; n];
            for (k, &d) in m.dofs().iter().enumerate() {
                b[d] += m.h10_for_torque(op.torque_n_m)[k];
            }
            loads.push(b);
        }
        loads.push(self.static_load(op.torque_n_m));
        for u in &self.model.unbalances {
            for d in [dof::X, dof::Y] {
                let mut b = vec![0.0; n];
                b[dof_index(u.node, d)] = 1.0;
                loads.push(b);
            }
        }
        let lu = sys.k.partial_piv_lu();
        let m = &sys.m;
        let m_dot = |a: &[f64], b: &[f64]| -> f64 {
            let mut s = 0.0;
            for i in 0..n {
                let mut mb = 0.0;
                for j in i.saturating_sub(9)..(i + 10).min(n) {
                    mb += m[(i, j)] * b[j];
                }
                s += a[i] * mb;
            }
            s
        };
        let mut augmented = 0;
        for b in loads {
            let mut rhs = Mat::from_fn(n, 1, |i, _| b[i]);
            lu.solve_in_place(&mut rhs);
            let mut v: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
            let norm0 = m_dot(&v, &v).sqrt();
            if !(norm0 > 0.0) || !norm0.is_finite() {
                continue;
            }
            for _ in 0..2 {
                for c in &cols {
                    let p = m_dot(c, &v);
                    for i in 0..n {
                        v[i] -= p * c[i];
                    }
                }
            }
            let norm = m_dot(&v, &v).sqrt();
            // Already in the span: nothing new.
            if norm > 1e-8 * norm0 {
                v.iter_mut().for_each(|x| *x /= norm);
                cols.push(v);
                augmented += 1;
            }
        }
        let r = cols.len();
        Ok(ReducedModel { basis: Mat::from_fn(n, r, |i, j| cols[j][i]), modes: count, augmented, highest_mode_hz: freqs[count - 1] })
    }

    /// Runs the reduced integration with the same options as [`Assembly::simulate`].
    pub fn simulate_reduced(
        self: &Arc<Self>,
        opts: &SimOptions,
        trunc: Truncation,
        mut progress: impl FnMut(f64),
    ) -> Result<(TimeResponse, ReducedModel), String> {
        if !opts.torques.is_constant() {
            return Err("a time-varying torque needs the full-order integrator (the reduced one projects a constant load)".into());
        }
        let mut sim = Simulator::new(self.clone(), opts.op, opts.dt, opts.mesh, opts.start)?;
        sim.set_scheme(opts.scheme)?;
        let info = sim.reduce(trunc, &[])?;
        let core = sim.reduced_core().expect("just reduced");
        let steps = (opts.t_end / opts.dt).round() as usize;
        let keep = ((opts.keep_last.min(opts.t_end) / opts.dt).round() as usize).min(steps);
        let first = steps - keep + 1;
        let rows: Vec<Vec<f64>> = opts.probes.iter().map(|p: &Probe| core.row(dof_index(p.node, p.dof))).collect();
        let mut values: Vec<Vec<f64>> = rows.iter().map(|_| Vec::with_capacity(keep)).collect();
        let mut mesh_force = Vec::new();
        // Shaft torques are linear in (q, q'): project their functionals on the basis.
        let probes = self.torque_probes();
        let torque_rows: Vec<(Vec<f64>, Vec<f64>)> = probes.iter().map(|p| (core.functional(&p.q), core.functional(&p.v))).collect();
        let mut torques: Vec<(String, Vec<f64>)> = probes.iter().map(|p| (p.column(), Vec::with_capacity(keep))).collect();
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let tick = (steps / 100).max(1);
        for step in 1..=steps {
            sim.step();
            if step >= first {
                let core = sim.reduced_core().expect("reduced");
                let (q, v) = (core.q(), core.v());
                for (col, row) in values.iter_mut().zip(&rows) {
                    col.push(dot(row, q));
                }
                if let Some(h) = core.mesh_vector() {
                    mesh_force.push(sim.last_mesh_stiffness()[0] * dot(h, q));
                }
                for ((_, col), (lq, lv)) in torques.iter_mut().zip(&torque_rows) {
                    col.push(dot(lq, q) + dot(lv, v));
                }
            }
            if step % tick == 0 {
                progress(step as f64 / steps as f64);
            }
        }
        if sim.reduced_core().expect("reduced").q().iter().any(|x| !x.is_finite()) {
            return Err("the reduced integration produced a non-finite state".into());
        }
        Ok((
            TimeResponse {
                dt: opts.dt,
                t0: first as f64 * opts.dt,
                probes: opts.probes.clone(),
                values,
                mesh_force,
                torques,
                contacts: Vec::new(),
                applied_torques: Vec::new(),
                steps,
                contact_unsettled_steps: 0,
                contact_iterations: 0,
            },
            info,
        ))
    }
}

/// `f += cx·x + cy·y`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn add_two_scaled(f: &mut [f64], (cx, x): (f64, &[f64]), (cy, y): (f64, &[f64])) {
    for ((fi, xi), yi) in f.iter_mut().zip(x).zip(y) {
        *fi += cx * xi + cy * yi;
    }
}

/// `y[w] = rows[w]·q` for rows stored one after another (len(q) each),
/// with four partial sums per row (short dependency chains).
fn expand_rows(rows: &[f64], q: &[f64], y: &mut [f64]) {
    let r = q.len();
    for (w, yw) in y.iter_mut().enumerate() {
        let row = &rows[w * r..(w + 1) * r];
        let mut s = [0.0; 4];
        let (head, tail) = (r / 4 * 4, r % 4);
        for k in (0..head).step_by(4) {
            for l in 0..4 {
                s[l] += row[k + l] * q[k + l];
            }
        }
        for k in head..head + tail {
            s[0] += row[k] * q[k];
        }
        *yw = (s[0] + s[1]) + (s[2] + s[3]);
    }
}

/// The factors of one reduced step size: E = (K_r + a₀M_r + a₁D_r)⁻¹, and
/// the Sherman–Morrison terms of the mesh, W = E h and γ = hᵀW.
#[derive(Clone)]
struct Effective {
    dt: f64,
    e: Padded,
    w: Vec<f64>,
    gamma: f64,
}

/// The reduced integrator's state and matrices inside a [`Simulator`]
/// ([`Simulator::reduce`]): the basis Φ (M-orthonormal), the projected
/// system at the simulator's operating point, and the reduced state
/// (q_r, q_r', q_r''), with q = Φ q_r. The basis is built once, at the
/// operating point of the reduction; an operating-point change re-projects
/// the new system on it (the Ritz subspace stays a good one while the
/// speed and loads move moderately; the mesh vector's static response is
/// for the flank loaded then).
#[derive(Clone)]
pub struct ReducedCore {
    n: usize,
    r: usize,
    /// Φ row-major, n × r: row i gives DOF i in terms of q_r.
    phi: Vec<f64>,
    m_r: Vec<f64>,
    d_r: Vec<f64>,
    k_r: Vec<f64>,
    m_identity: bool,
    pm: Padded,
    pd: Padded,
    /// The nominal step's factors, and those of the last other step size.
    nominal: Effective,
    other: Option<Effective>,
    /// Projected mesh vector and its damping (one mesh at most).
    mesh: Option<(Vec<f64>, f64)>,
    f_const_r: Vec<f64>,
    /// Each unbalance with its force directions projected: (Φᵀe_x, Φᵀe_y, load).
    unb: Vec<(Vec<f64>, Vec<f64>, UnbalanceLoad)>,
    /// Current direction (cos, sin) of each unbalance, advanced by a fixed
    /// rotation per nominal step and resynchronised from the exact phase
    /// every 1024 steps and after any other step.
    dir: Vec<(f64, f64)>,
    since_sync: usize,
    /// (cos, sin) of each unbalance's turn per step, for the (ω, Δt) given.
    rot: Vec<(f64, f64)>,
    rot_for: (f64, f64),
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    work: (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    /// Full DOFs whose displacement is expanded after every step (the
    /// rest only at [`ReducedCore::expand`]), their rows of Φ one after
    /// another, and the results.
    watched: Vec<usize>,
    watched_t: Vec<f64>,
    watched_q: Vec<f64>,
    pub info: ReducedModel,
}

impl ReducedCore {
    pub(crate) fn new(
        basis: ReducedModel,
        sys: &LinearSystem,
        f_const: &[f64],
        asm: &Assembly,
        dt: f64,
        watched: &[usize],
    ) -> Result<ReducedCore, String> {
        let (n, r) = (basis.basis.nrows(), basis.basis.ncols());
        let phi: Vec<f64> = (0..n).flat_map(|i| (0..r).map(move |j| (i, j))).map(|(i, j)| basis.basis[(i, j)]).collect();
        let unb = asm
            .unbalance_loads()
            .into_iter()
            .map(|u| {
                let row = |i: usize| phi[i * r..(i + 1) * r].to_vec();
                (row(u.x), row(u.y), u)
            })
            .collect::<Vec<_>>();
        let empty = Padded::new(&[], 0);
        let mut core = ReducedCore {
            n,
            r,
            phi,
            m_r: Vec::new(),
            d_r: Vec::new(),
            k_r: Vec::new(),
            m_identity: false,
            pm: empty.clone(),
            pd: empty.clone(),
            nominal: Effective { dt, e: empty, w: Vec::new(), gamma: 0.0 },
            other: None,
            mesh: None,
            f_const_r: vec![0.0; r],
            dir: vec![(1.0, 0.0); unb.len()],
            unb,
            since_sync: 0,
            rot: Vec::new(),
            rot_for: (f64::NAN, f64::NAN),
            q: vec![0.0; r],
            v: vec![0.0; r],
            a: vec![0.0; r],
            work: (vec![0.0; r], vec![0.0; r], vec![0.0; r], vec![0.0; r]),
            watched_t: watched.iter().flat_map(|&i| (0..r).map(move |j| (i, j))).map(|(i, j)| basis.basis[(i, j)]).collect(),
            watched_q: vec![0.0; watched.len()],
            watched: watched.to_vec(),
            info: basis,
        };
        core.project_system(sys, f_const, dt)?;
        Ok(core)
    }

    pub fn r(&self) -> usize {
        self.r
    }
    /// Row of Φ for full DOF `i`.
    pub fn row(&self, i: usize) -> Vec<f64> {
        self.phi[i * self.r..(i + 1) * self.r].to_vec()
    }
    /// A linear functional Σ c_i q_i of the full DOFs on the reduced ones.
    pub fn functional(&self, c: &[(usize, f64)]) -> Vec<f64> {
        (0..self.r).map(|j| c.iter().map(|&(i, x)| x * self.phi[i * self.r + j]).sum()).collect()
    }
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    pub fn v(&self) -> &[f64] {
        &self.v
    }
    /// The mesh deflection hᵀq = (Φᵀh)ᵀq_r of the one mesh, if any.
    pub fn mesh_deflection(&self) -> Option<f64> {
        self.mesh.as_ref().map(|(h, _)| h.iter().zip(&self.q).map(|(a, b)| a * b).sum())
    }
    pub fn mesh_vector(&self) -> Option<&[f64]> {
        self.mesh.as_ref().map(|(h, _)| h.as_slice())
    }

    /// Φᵀ x.
    fn project(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.r];
        for (i, &xi) in x.iter().enumerate() {
            if xi != 0.0 {
                for (yj, pj) in y.iter_mut().zip(&self.phi[i * self.r..(i + 1) * self.r]) {
                    *yj += pj * xi;
                }
            }
        }
        y
    }

    /// Projects the system's M, D, K₀, mesh and constant load on Φ and
    /// inverts the effective matrix of step `dt`.
    pub(crate) fn project_system(&mut self, sys: &LinearSystem, f_const: &[f64], dt: f64) -> Result<(), String> {
        let (n, r) = (self.n, self.r);
        let cols: Vec<Vec<f64>> = (0..r).map(|j| (0..n).map(|i| self.phi[i * r + j]).collect()).collect();
        let project = |apply: &dyn Fn(&[f64], &mut [f64])| -> Vec<f64> {
            // Column-major r×r: Φᵀ A Φ.
            let mut out = vec![0.0; r * r];
            let mut ax = vec![0.0; n];
            for (j, col) in cols.iter().enumerate() {
                ax.iter_mut().for_each(|x| *x = 0.0);
                apply(col, &mut ax);
                for (i, ci) in cols.iter().enumerate() {
                    out[j * r + i] = ci.iter().zip(&ax).map(|(a, b)| a * b).sum();
                }
            }
            out
        };
        self.d_r = project(&|x, y| sys.d.mul_add(x, y));
        self.k_r = project(&|x, y| sys.k0.mul_add(x, y));
        self.m_r = project(&|x, y| sys.m.mul_add(x, y));
        if sys.meshes.len() > 1 {
            return Err("the reduced integrator handles one mesh; use the full order for gear trains".into());
        }
        self.mesh = sys.meshes.first().map(|mt| {
            let mut h = vec![0.0; n];
            for k in 0..10 {
                h[mt.dofs[k]] += mt.h[k];
            }
            (self.project(&h), mt.damping)
        });
        // Φ is M-orthonormal, so M_r = I up to round-off: skip that product.
        self.m_identity = (0..r).all(|j| (0..r).all(|i| (self.m_r[j * r + i] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-10));
        self.pm = Padded::new(&self.m_r, r);
        self.pd = Padded::new(&self.d_r, r);
        self.f_const_r = self.project(f_const);
        self.nominal = self.effective(dt)?;
        self.other = None;
        Ok(())
    }

    /// Only the constant load changed.
    pub(crate) fn project_load(&mut self, f_const: &[f64]) {
        self.f_const_r = self.project(f_const);
    }

    /// E = (K_r + a₀M_r + a₁D_r)⁻¹ for step `dt`, and W = E h, γ = hᵀW.
    fn effective(&self, dt: f64) -> Result<Effective, String> {
        let r = self.r;
        let (a0, a1) = (4.0 / (dt * dt), 2.0 / dt);
        let eff = Mat::from_fn(r, r, |i, j| self.k_r[j * r + i] + a0 * self.m_r[j * r + i] + a1 * self.d_r[j * r + i]);
        let inv = eff.partial_piv_lu().inverse();
        let e: Vec<f64> = (0..r * r).map(|k| inv[(k % r, k / r)]).collect();
        if e.iter().any(|x| !x.is_finite()) {
            return Err("reduced effective matrix is singular".into());
        }
        let mut w = vec![0.0; r];
        let mut gamma = 0.0;
        if let Some((h, _)) = &self.mesh {
            gemv_add(&e, r, h, &mut w);
            gamma = h.iter().zip(&w).map(|(a, b)| a * b).sum();
        }
        Ok(Effective { dt, e: Padded::new(&e, r), w, gamma })
    }

    /// Takes the full state's projection (q_r = ΦᵀMq, likewise q'), the
    /// reduced acceleration from the reduced equation of motion at `phase`
    /// with mesh stiffness `k` and load speed `omega`, and writes the
    /// expansion back into `state` (so the full state lies in the basis).
    /// With `from_equation` false q_r'' is the projection of q'' instead.
    pub(crate) fn take_state(
        &mut self,
        state: &mut State,
        m: &crate::linalg::banded::BandMatrix,
        phase: f64,
        omega: f64,
        k: f64,
        from_equation: bool,
    ) -> Result<(), String> {
        let r = self.r;
        let mq = |core: &Self, x: &[f64]| {
            let mut y = vec![0.0; core.n];
            m.mul_add(x, &mut y);
            core.project(&y)
        };
        self.q = mq(self, &state.q);
        self.v = mq(self, &state.v);
        self.sync(phase);
        if !from_equation {
            self.a = mq(self, &state.a);
            self.expand(state);
            return Ok(());
        }
        let mut res = vec![0.0; r];
        self.load(omega, &mut res);
        let neg = |a: &[f64], x: &[f64], res: &mut [f64]| {
            let mut t = vec![0.0; r];
            gemv_add(a, r, x, &mut t);
            for i in 0..r {
                res[i] -= t[i];
            }
        };
        neg(&self.d_r, &self.v, &mut res);
        neg(&self.k_r, &self.q, &mut res);
        if let Some((h, c)) = &self.mesh {
            let s = k * h.iter().zip(&self.q).map(|(x, y)| x * y).sum::<f64>() + c * h.iter().zip(&self.v).map(|(x, y)| x * y).sum::<f64>();
            for i in 0..r {
                res[i] -= s * h[i];
            }
        }
        let mm = Mat::from_fn(r, r, |i, j| self.m_r[j * r + i]);
        let mut b = Mat::from_fn(r, 1, |i, _| res[i]);
        mm.partial_piv_lu().solve_in_place(&mut b);
        self.a = (0..r).map(|i| b[(i, 0)]).collect();
        if self.q.iter().chain(&self.v).chain(&self.a).any(|x| !x.is_finite()) {
            return Err("the reduced start state is not finite".into());
        }
        self.expand(state);
        Ok(())
    }

    /// The load f_r at the current unbalance directions.
    fn load(&self, omega: f64, f: &mut [f64]) {
        f.copy_from_slice(&self.f_const_r);
        for ((rx, ry, u), d) in self.unb.iter().zip(&self.dir) {
            let a = u.amplitude(omega);
            add_two_scaled(f, (a * d.0, rx), (a * d.1, ry));
        }
    }

    fn sync(&mut self, phase: f64) {
        for (d, (_, _, u)) in self.dir.iter_mut().zip(&self.unb) {
            let th = u.angle(phase);
            *d = (th.cos(), th.sin());
        }
        self.since_sync = 0;
    }

    /// One step of size `dt` to input angle `phase` (load speed `omega`,
    /// mesh stiffness `k` at the new time); updates the watched DOFs of
    /// `full_q`.
    pub(crate) fn step(&mut self, dt: f64, phase: f64, omega: f64, k: f64, full_q: &mut [f64]) -> Result<(), String> {
        let nominal = dt == self.nominal.dt;
        if nominal && self.since_sync < 1023 {
            if self.rot_for != (omega, dt) {
                self.rot = self.unb.iter().map(|(_, _, u)| ((u.eta * omega * dt).cos(), (u.eta * omega * dt).sin())).collect();
                self.rot_for = (omega, dt);
            }
            for (d, &(c, s)) in self.dir.iter_mut().zip(&self.rot) {
                *d = (d.0 * c - d.1 * s, d.1 * c + d.0 * s);
            }
            self.since_sync += 1;
        } else {
            self.sync(phase);
        }
        if !nominal && self.other.as_ref().is_none_or(|o| o.dt != dt) {
            self.other = Some(self.effective(dt)?);
        }
        let eff = if nominal { &self.nominal } else { self.other.as_ref().expect("just set") };
        let mut f = std::mem::take(&mut self.work.2);
        self.load(omega, &mut f);
        let (u1, u2, qn) = (&mut self.work.0, &mut self.work.1, &mut self.work.3);
        reduced_step(
            Coefficients { a0: 4.0 / (dt * dt), a1: 2.0 / dt, dt },
            if self.m_identity { None } else { Some(&self.pm) },
            &self.pd,
            &eff.e,
            self.mesh.as_ref().map(|(h, c)| (h.as_slice(), *c, eff.w.as_slice(), eff.gamma)),
            k,
            (&mut self.q, &mut self.v, &mut self.a),
            (u1, u2, &mut f, qn),
        );
        self.work.2 = f;
        if !self.watched.is_empty() {
            expand_rows(&self.watched_t, &self.q, &mut self.watched_q);
            for (&i, &x) in self.watched.iter().zip(&self.watched_q) {
                full_q[i] = x;
            }
        }
        Ok(())
    }

    /// Writes q = Φq_r, q' = Φq_r', q'' = Φq_r'' into `state`.
    pub(crate) fn expand(&self, state: &mut State) {
        let r = self.r;
        for i in 0..self.n {
            let row = &self.phi[i * r..(i + 1) * r];
            let dot = |x: &[f64]| row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
            state.q[i] = dot(&self.q);
            state.v[i] = dot(&self.v);
            state.a[i] = dot(&self.a);
        }
    }
}

/// Error of the reduced integration against the full order over a check
/// run, on the part that vibrates: each signal minus its mean over the
/// window. (Against max|full| the static offset would hide it: a mesh-force
/// fluctuation off by 100 % can read as 5e-4.)
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReductionError {
    pub check_time_s: f64,
    /// Every output: the probes, each mesh's force, the shaft torques.
    pub signals: Vec<SignalError>,
    /// Largest relative RMS error of the fluctuating part over the signals.
    pub worst_rms: f64,
    /// Largest relative line-amplitude error over the listed lines that
    /// count (see [`LINE_FLOOR`]).
    pub worst_line: f64,
    /// Lines off by more than [`LINE_TOLERANCE`]: "signal: line".
    pub lines_off: Vec<String>,
}

/// A listed line is flagged when its reduced amplitude is off by more than this.
pub const LINE_TOLERANCE: f64 = 0.01;
/// Lines weaker than this fraction of the signal's strongest listed line
/// are listed but not flagged (their relative error is noise).
pub const LINE_FLOOR: f64 = 0.01;

#[derive(Debug, Clone, serde::Serialize)]
pub struct SignalError {
    pub name: String,
    /// RMS of the full order's fluctuating part (the scale) [signal unit].
    pub rms_full: f64,
    /// RMS of the difference of the fluctuating parts / `rms_full`.
    pub rms: f64,
    /// max |difference of the fluctuating parts| / max |full fluctuation|.
    pub max: f64,
    /// The reference's own error: the full order at Δt against Δt/2, RMS
    /// of the difference of the fluctuating parts / `rms_full`. A reduced
    /// error below it is below what the full order itself resolves.
    pub full_dt_rms: f64,
    pub lines: Vec<LineError>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct LineError {
    pub line: String,
    pub frequency_hz: f64,
    /// Amplitudes (Hann-windowed DFT at the line's exact frequency).
    pub full: f64,
    pub reduced: f64,
    /// |reduced − full| / full.
    pub rel: f64,
    /// |full at Δt/2 − full| / full: the reference's own error at the line.
    pub full_dt_rel: f64,
    /// Whether the line is strong enough to be flagged ([`LINE_FLOOR`]).
    pub counts: bool,
}

/// Amplitude of the component at `f` [Hz] of `x` sampled at `dt`: a
/// Hann-windowed DFT evaluated at f itself (not at the nearest bin), so a
/// line is measured where it is; 2|Σ w x e^{−iωt}| / Σ w.
pub fn line_amplitude(x: &[f64], dt: f64, f: f64) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let (mut re, mut im, mut sw) = (0.0, 0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
        let ph = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
        re += w * (v - mean) * ph.cos();
        im -= w * (v - mean) * ph.sin();
        sw += w;
    }
    2.0 * (re * re + im * im).sqrt() / sw
}

impl Assembly {
    /// The lines a reduced run is checked at, at input speed `speed` [rad/s]:
    /// 1x of every shaft and the first three harmonics of every mesh.
    pub fn check_lines(&self, speed: f64) -> Vec<(String, f64)> {
        let mut lines = Vec::new();
        for (s, eta) in self.topology.speed_ratio.iter().enumerate() {
            lines.push((format!("1x shaft {}", s + 1), (eta * speed).abs() / (2.0 * std::f64::consts::PI)));
        }
        for (i, m) in self.meshes.iter().enumerate() {
            let fm = m.geometry.mesh_frequency_hz(speed);
            for h in 1..=3 {
                let name = if self.meshes.len() == 1 { format!("{h}x mesh") } else { format!("{h}x mesh {}", i + 1) };
                lines.push((name, h as f64 * fm));
            }
        }
        lines
    }

    /// Runs the full and the reduced model side by side for `check_time`
    /// seconds (same options otherwise) and compares every output's
    /// fluctuating part and its lines ([`Assembly::check_lines`]; lines with
    /// fewer than four periods in the window are left out).
    pub fn reduction_error(self: &Arc<Self>, opts: &SimOptions, trunc: Truncation, check_time: f64) -> Result<ReductionError, String> {
        let short = SimOptions { t_end: check_time, keep_last: check_time, ..opts.clone() };
        let full = self.simulate(&short, |_| {})?;
        let (red, _) = self.simulate_reduced(&short, trunc, |_| {})?;
        // The full order at Δt/2, sampled at the same times (every second step).
        let fine = self.simulate(&SimOptions { dt: opts.dt / 2.0, ..short.clone() }, |_| {})?;
        let every2 = |x: &[f64]| -> Vec<f64> { x.iter().skip(1).step_by(2).copied().collect() };
        let mut fine_cols: Vec<Vec<f64>> = fine.values.iter().map(|v| every2(v)).collect();
        if !full.mesh_force.is_empty() {
            fine_cols.push(every2(&fine.mesh_force));
        }
        for (_, t) in &fine.torques {
            fine_cols.push(every2(t));
        }
        let lines: Vec<(String, f64)> = self.check_lines(opts.op.speed_rad_s).into_iter().filter(|(_, f)| *f * check_time >= 4.0).collect();
        let mut pairs: Vec<(String, &[f64], &[f64])> = Vec::new();
        for (k, p) in short.probes.iter().enumerate() {
            pairs.push((p.column(), &full.values[k], &red.values[k]));
        }
        if !full.mesh_force.is_empty() {
            pairs.push(("mesh_force_n".into(), &full.mesh_force, &red.mesh_force));
        }
        for ((name, a), (_, b)) in full.torques.iter().zip(&red.torques) {
            pairs.push((name.clone(), a, b));
        }
        let mut signals = Vec::new();
        let (mut worst_rms, mut worst_line, mut lines_off) = (0.0_f64, 0.0_f64, Vec::new());
        for ((name, a, b), c) in pairs.into_iter().zip(&fine_cols) {
            let n = a.len().min(b.len()).min(c.len());
            let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
            let (ma, mb) = (a.iter().sum::<f64>() / n as f64, b.iter().sum::<f64>() / n as f64);
            let (mut ss_a, mut ss_d, mut max_a, mut max_d) = (0.0, 0.0, 0.0_f64, 0.0_f64);
            for (x, y) in a.iter().zip(b) {
                let (fa, d) = (x - ma, (y - mb) - (x - ma));
                ss_a += fa * fa;
                ss_d += d * d;
                max_a = max_a.max(fa.abs());
                max_d = max_d.max(d.abs());
            }
            let rms_full = (ss_a / n as f64).sqrt();
            let rel = |num: f64, den: f64| if den > 0.0 { num / den } else { num };
            let rms = rel((ss_d / n as f64).sqrt(), rms_full);
            let max = rel(max_d, max_a);
            let mc = c.iter().sum::<f64>() / n as f64;
            let ss_c: f64 = a.iter().zip(c).map(|(x, y)| ((y - mc) - (x - ma)).powi(2)).sum();
            let full_dt_rms = rel((ss_c / n as f64).sqrt(), rms_full);
            let mut le: Vec<LineError> = lines
                .iter()
                .map(|(line, f)| {
                    let (fa, fr, fc) = (line_amplitude(a, full.dt, *f), line_amplitude(b, red.dt, *f), line_amplitude(c, full.dt, *f));
                    LineError {
                        line: line.clone(),
                        frequency_hz: *f,
                        full: fa,
                        reduced: fr,
                        rel: rel((fr - fa).abs(), fa),
                        full_dt_rel: rel((fc - fa).abs(), fa),
                        counts: false,
                    }
                })
                .collect();
            let strongest = le.iter().fold(0.0_f64, |m, l| m.max(l.full));
            for l in &mut le {
                l.counts = strongest > 0.0 && l.full >= LINE_FLOOR * strongest;
                if l.counts {
                    worst_line = worst_line.max(l.rel);
                    if l.rel > LINE_TOLERANCE {
                        lines_off.push(format!("{name}: {} ({:.1} Hz) off by {:.1} %", l.line, l.frequency_hz, 100.0 * l.rel));
                    }
                }
            }
            worst_rms = worst_rms.max(rms);
            signals.push(SignalError { name, rms_full, rms, max, full_dt_rms, lines: le });
        }
        Ok(ReductionError { check_time_s: check_time, signals, worst_rms, worst_line, lines_off })
    }
}

impl ReductionError {
    /// The error table as Markdown: per output, the fluctuating part's RMS
    /// and max error, and each line's amplitudes and error.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Reduced against full order over {} s, on the fluctuating part (signal minus its mean); \"full Δt/2\": the full order at half the step against the full order, the reference's own error:\n\n| output | RMS of fluctuation | RMS error | max error | full Δt/2: RMS | lines: full → reduced (error; full Δt/2) |\n|---|---|---|---|---|---|\n",
            self.check_time_s
        );
        for sig in &self.signals {
            let lines: Vec<String> = sig
                .lines
                .iter()
                .map(|l| {
                    format!(
                        "{} {:.3e} → {:.3e} ({:.2} %; {:.2} %{})",
                        l.line,
                        l.full,
                        l.reduced,
                        100.0 * l.rel,
                        100.0 * l.full_dt_rel,
                        if l.counts { "" } else { ", weak" }
                    )
                })
                .collect();
            s += &format!(
                "| {} | {:.3e} | {:.2} % | {:.2} % | {:.2} % | {} |\n",
                sig.name,
                sig.rms_full,
                100.0 * sig.rms,
                100.0 * sig.max,
                100.0 * sig.full_dt_rms,
                lines.join("; ")
            );
        }
        s += &format!(
            "\nWorst: RMS error {:.2} % of the fluctuation; line error {:.2} % (lines at least {} % of the signal's strongest; tolerance {} %).\n",
            100.0 * self.worst_rms,
            100.0 * self.worst_line,
            100.0 * LINE_FLOOR,
            100.0 * LINE_TOLERANCE
        );
        if let Some(w) = self.warning() {
            s += &format!("\n{w}");
        }
        s
    }

    /// The warning for the lines off by more than [`LINE_TOLERANCE`], one
    /// per line, if any.
    pub fn warning(&self) -> Option<String> {
        if self.lines_off.is_empty() {
            return None;
        }
        let mut s = format!("WARNING: {} listed line(s) off by more than {} %:\n", self.lines_off.len(), 100.0 * LINE_TOLERANCE);
        for l in &self.lines_off {
            s += &format!("- {l}\n");
        }
        Some(s)
    }
}
