//! Modal-reduced time integration for long runs.
//!
//! The displacement is sought in a Ritz basis Φ: the lowest undamped modes
//! of the mean-stiffness system (symmetric part, so journal films are
//! allowed; a free train's rigid rotation among them) augmented by the
//! static responses K⁻¹b to every load pattern the run applies — each mesh
//! term's h (external meshes, planet meshes and planet bearings), the static
//! load and the unbalance directions — so the quasi-static part of the
//! truncated modes is kept. Φ is M-orthonormal; M, D, K₀ and every term's h
//! are projected, and the same Newmark average-acceleration scheme as the
//! full model runs on the small dense system, the time-varying terms again
//! as a Woodbury update of rank p (p mesh terms) of the factorised
//! effective matrix.
//!
//! Teeth that separate (meshes with backlash) are followed as in the full
//! order: each back flank is one more projected column, its static response
//! is in the basis, and the active set of [`crate::analysis::contact`] runs
//! on the reduced columns.
//!
//! [`ReducedCore`] is the integrator alone: it knows the assembly and the
//! linear system, not the simulator that drives it
//! ([`crate::analysis::time_response::Simulator`] holds one as its
//! reduced-order integrator).

use super::contact::{law_force, Columns, Contacts};
use super::newmark::{LinearSystem, MeshTerm, SmallLu, State};
use crate::assembly::{dof_index, Assembly, OperatingPoint, UnbalanceLoad};
use crate::elements::dof;
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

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

/// The mesh terms of one step: each term's projected h (p vectors of r,
/// one after another), damping c_j and stiffness k_j at the new time, and
/// the step's W = E H (p columns of r) and G = HᵀW (p × p, row-major).
struct StepTerms<'a> {
    h: &'a [f64],
    damping: &'a [f64],
    k: &'a [f64],
    w: &'a [f64],
    g: &'a [f64],
}

/// Solves (I + S G) z = S t in place of `t` for the p × p Woodbury system
/// (S = diag(s)), Gaussian elimination with partial pivoting in `a`
/// (p × p scratch). p is the number of mesh terms: small.
fn woodbury_solve(s: &[f64], g: &[f64], t: &mut [f64], a: &mut [f64]) {
    let p = s.len();
    for i in 0..p {
        for j in 0..p {
            a[i * p + j] = s[i] * g[i * p + j] + if i == j { 1.0 } else { 0.0 };
        }
        t[i] *= s[i];
    }
    for c in 0..p {
        let piv = (c..p).max_by(|&x, &y| a[x * p + c].abs().total_cmp(&a[y * p + c].abs())).expect("c < p");
        if piv != c {
            for j in 0..p {
                a.swap(c * p + j, piv * p + j);
            }
            t.swap(c, piv);
        }
        let d = a[c * p + c];
        for i in c + 1..p {
            let f = a[i * p + c] / d;
            if f != 0.0 {
                for j in c..p {
                    a[i * p + j] -= f * a[c * p + j];
                }
                t[i] -= f * t[c];
            }
        }
    }
    for c in (0..p).rev() {
        let mut x = t[c];
        for j in c + 1..p {
            x -= a[c * p + j] * t[j];
        }
        t[c] = x / a[c * p + c];
    }
}

/// The first half of a Newmark step of the dense reduced system: the
/// predictors u₁, u₂ and `qn = E rhs`, the step without the mesh terms'
/// stiffness (their damping along h is in, for the terms of nonzero
/// `damping`). Compiled for the widest SIMD the machine has (chosen at run
/// time) because the two r×r products are the whole cost of a reduced step.
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn reduced_predict(
    c: Coefficients,
    m_r: Option<&Padded>,
    d_r: &Padded,
    e: &Padded,
    (h, damping): (&[f64], &[f64]),
    (q, v, a): (&[f64], &[f64], &[f64]),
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
    for (j, &cm) in damping.iter().enumerate() {
        if cm != 0.0 {
            let h = &h[j * r..(j + 1) * r];
            let s = cm * dot8(h, u2);
            for i in 0..r {
                rhs[i] += s * h[i];
            }
        }
    }
    qn.iter_mut().for_each(|x| *x = 0.0);
    e.mul_add(rhs, qn);
}

/// The linear mesh terms' Woodbury update of `qn = y`:
/// (Ê + H S Hᵀ)⁻¹ rhs = y − W (I + S G)⁻¹ S Hᵀy, s_j = k_j + a₁c_j.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn reduced_woodbury(a1: f64, terms: StepTerms, qn: &mut [f64], (ht, sj, lu): (&mut [f64], &mut [f64], &mut [f64])) {
    let r = qn.len();
    let p = terms.damping.len();
    if p == 0 {
        return;
    }
    for j in 0..p {
        ht[j] = dot8(&terms.h[j * r..(j + 1) * r], qn);
        sj[j] = terms.k[j] + a1 * terms.damping[j];
    }
    if p == 1 {
        // Sherman–Morrison.
        ht[0] = sj[0] * ht[0] / (1.0 + sj[0] * terms.g[0]);
    } else {
        woodbury_solve(&sj[..p], terms.g, &mut ht[..p], lu);
    }
    for j in 0..p {
        let (z, w) = (ht[j], &terms.w[j * r..(j + 1) * r]);
        for i in 0..r {
            qn[i] -= z * w[i];
        }
    }
}

/// Newmark's updates from the step's displacement `qn`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn reduced_correct(c: Coefficients, (q, v, a): (&mut [f64], &mut [f64], &mut [f64]), qn: &[f64]) {
    let (a0, a2) = (c.a0, 4.0 / c.dt);
    for i in 0..q.len() {
        let an = a0 * (qn[i] - q[i]) - a2 * v[i] - a[i];
        v[i] += 0.5 * c.dt * (a[i] + an);
        a[i] = an;
        q[i] = qn[i];
    }
}

/// xᵀy with eight partial sums: a plain `sum()` is one dependency chain
/// (a floating-point add's latency per element, no SIMD); eight chains fill
/// two AVX registers. Inlined into the SIMD-compiled kernels.
#[inline(always)]
fn dot8(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0f64; 8];
    let (cx, cy) = (x.chunks_exact(8), y.chunks_exact(8));
    let (rx, ry) = (cx.remainder(), cy.remainder());
    for (a, b) in cx.zip(cy) {
        for l in 0..8 {
            acc[l] += a[l] * b[l];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (a, b) in rx.iter().zip(ry) {
        s += a * b;
    }
    s
}

/// [`dot8`] compiled for the widest SIMD the machine has.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    dot8(x, y)
}

/// What the reduced integrator keeps of the contact terms: the terms (their
/// damping and backlash), the column map of the full order's
/// (one column per term, then one per back flank; `term_h` and W hold them
/// in that order), the damping of the linear terms alone (a contact term's
/// goes through its law), and the active set's small system.
#[derive(Clone)]
struct ReducedContact {
    terms: Vec<MeshTerm>,
    back_col: Vec<Option<usize>>,
    cols: Vec<(usize, bool)>,
    linear_damping: Vec<f64>,
    lu: Option<SmallLu>,
}

/// The reduced step's columns for the active set: G = HᵀW is r-space already.
struct ReducedColumns<'a> {
    contact: &'a ReducedContact,
    g: &'a [f64],
}

impl Columns for ReducedColumns<'_> {
    fn terms(&self) -> &[MeshTerm] {
        &self.contact.terms
    }
    fn back_col(&self, i: usize) -> Option<usize> {
        self.contact.back_col[i]
    }
    fn col(&self, c: usize) -> (usize, bool) {
        self.contact.cols[c]
    }
    fn n_cols(&self) -> usize {
        self.contact.cols.len()
    }
    #[inline]
    fn hw(&self, c: usize, d: usize) -> f64 {
        self.g[c * self.contact.cols.len() + d]
    }
}

#[derive(Debug, Clone)]
pub struct ReducedModel {
    /// Basis, n × r.
    pub basis: Mat<f64>,
    pub modes: usize,
    pub augmented: usize,
    /// Highest retained natural frequency [Hz].
    pub highest_mode_hz: f64,
}

impl Assembly {
    /// The Ritz basis at operating point `op` for a system whose mesh terms
    /// are `terms` (the simulator's, planetary springs at its carrier angle).
    /// A free train (the torque drive) keeps its rigid rotation as the
    /// lowest mode; a basis that cannot represent it is refused.
    pub fn reduced_basis(&self, op: &OperatingPoint, trunc: Truncation, terms: &[MeshTerm]) -> Result<ReducedModel, String> {
        let free = self.torsion_is_free();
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
        // A back flank loads along its own line of action.
        for (t, h) in terms.iter().flat_map(|t| std::iter::once((t, &t.h)).chain(t.backlash.as_ref().map(|bl| (t, &bl.h_back)))) {
            let mut b = vec![0.0; n];
            for (k, &d) in t.dofs.iter().enumerate() {
                b[d] += h[k];
            }
            loads.push(b);
        }
        // Gravity, and the torques each on its own: a rotor torque that varies
        // loads the meshes and bearings apart from the weight.
        loads.push(self.gravity_force());
        let unit = |i: usize| {
            let mut b = vec![0.0; n];
            b[i] = 1.0;
            b
        };
        loads.push(unit(dof_index(self.model.input_node, dof::TZ)));
        if let Some(g) = self.model.generator_node {
            loads.push(unit(dof_index(g, dof::TZ)));
        }
        // A stage's planet springs turn with the carrier: on the fixed-frame
        // DOFs (sun, carrier, ring translations) their h at angle θ is a
        // combination of cos θ and sin θ patterns, so unit loads there span
        // every angle's static vectors, not only those at the basis's angle.
        for st in &self.stages {
            let mut dofs = vec![st.sun_dofs[0], st.sun_dofs[1], st.carrier_dofs[0], st.carrier_dofs[1]];
            dofs.extend([0, 1].into_iter().filter_map(|d| st.ring_dof(d)));
            loads.extend(dofs.into_iter().map(unit));
        }
        for u in &self.model.unbalances {
            for d in [dof::X, dof::Y] {
                let mut b = vec![0.0; n];
                b[dof_index(u.node, d)] = 1.0;
                loads.push(b);
            }
        }
        // A free train's K is singular along its rigid rotation: solve with
        // K + σM, σ a hundredth of the first flexible eigenvalue. The
        // M-orthogonalisation below removes the solution's part along the
        // kept modes (the rigid one among them); what is left, the truncated
        // modes' static part, is off by σ/λ_i (< 1e-2·(f₁/f_cut)²).
        let lu = if free && n > 1 {
            let sigma = 0.01 * s[1].max(0.0);
            Mat::from_fn(n, n, |i, j| sys.k[(i, j)] + sigma * sys.m[(i, j)]).partial_piv_lu()
        } else {
            sys.k.partial_piv_lu()
        };
        let band_m = &self.bands.m;
        let mut mb = vec![0.0; n];
        let mut m_dot = |a: &[f64], b: &[f64]| -> f64 {
            mb.iter_mut().for_each(|x| *x = 0.0);
            band_m.mul_add(b, &mut mb);
            a.iter().zip(&mb).map(|(x, y)| x * y).sum()
        };
        let mut augmented = 0;
        let mut loads = loads;
        // The damping-driven levels pay in the torque drive only (measured:
        // docs/reduced_order.md): there the 5 MW examples' main-bearing
        // displacements are 4 % off below 50 Hz with the static vectors
        // alone, 0.5 % with three levels; in the speed drive one level
        // leaves the default model's outputs as close (worst 0.96 % against
        // 1.01 %) at a 48- instead of 62-DOF step.
        let levels = if free { KRYLOV_LEVELS } else { 1 };
        for level in 0..levels {
            let mut next = Vec::new();
            for mut b in std::mem::take(&mut loads) {
                if free {
                    // Inertia relief: the load less what accelerates the rigid
                    // rotation, b − M r (rᵀb)/(rᵀM r), deforms the train alone.
                    let c = self.rigid_mode.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / self.train_inertia;
                    for (bi, mr) in b.iter_mut().zip(&self.mass_rigid) {
                        *bi -= c * mr;
                    }
                }
                let mut rhs = Mat::from_fn(n, 1, |i, _| b[i]);
                lu.solve_in_place(&mut rhs);
                let mut v: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
                let norm0 = m_dot(&v, &v).sqrt();
                if !(norm0 > 0.0) || !norm0.is_finite() {
                    continue;
                }
                if level + 1 < levels {
                    // The damping force of that static shape, D x: the next
                    // level's load (the shape's motion through stiff,
                    // damped elements, which the undamped modes miss).
                    next.push((0..n).map(|i| (0..n).map(|j| sys.d[(i, j)] * v[j]).sum()).collect());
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
            loads = next;
        }
        if free {
            // The rigid rotation r must lie in the span: its residual after
            // the M-projection on Φ, relative to its M-norm.
            let r = &self.rigid_mode;
            let mut res = r.clone();
            for c in &cols {
                let p = m_dot(c, r);
                for i in 0..n {
                    res[i] -= p * c[i];
                }
            }
            let rel = (m_dot(&res, &res) / m_dot(r, r)).sqrt();
            if !(rel <= 1e-6) {
                return Err(format!(
                    "the reduced basis ({count} modes, {augmented} static vectors) cannot represent the train's rigid rotation (residual {rel:.2e} of its M-norm): keep more modes"
                ));
            }
        }
        let r = cols.len();
        Ok(ReducedModel { basis: Mat::from_fn(n, r, |i, j| cols[j][i]), modes: count, augmented, highest_mode_hz: freqs[count - 1] })
    }
}

/// `f += cx·x + cy·y`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn add_two_scaled(f: &mut [f64], (cx, x): (f64, &[f64]), (cy, y): (f64, &[f64])) {
    for ((fi, xi), yi) in f.iter_mut().zip(x).zip(y) {
        *fi += cx * xi + cy * yi;
    }
}

/// `y[w] = rows[w]·q` for rows stored one after another (len(q) each).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn expand_rows(rows: &[f64], q: &[f64], y: &mut [f64]) {
    let r = q.len();
    for (w, yw) in y.iter_mut().enumerate() {
        *yw = dot8(&rows[w * r..(w + 1) * r], q);
    }
}

/// [`gemv_add`] compiled for the widest SIMD the machine has (a turned
/// stage's W columns).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn gemv_add_simd(a: &[f64], r: usize, x: &[f64], y: &mut [f64]) {
    gemv_add(a, r, x, y)
}

/// Levels of load-dependent Ritz vectors of a free train (the torque
/// drive): 1 the static responses K⁻¹b alone, 2 also K⁻¹D K⁻¹b, …
const KRYLOV_LEVELS: usize = 3;

/// The relative speed change below which [`ReducedCore::set_speed`] keeps
/// D_r = D₀_r + Ω G_r at its last speed: the gyroscopic term then lags the
/// speed by at most 1e-4 of itself (the phase and the unbalance loads use
/// the exact speed).
pub const SPEED_STEP: f64 = 1e-4;

/// The factors of one reduced step size: E = (K_r + a₀M_r + a₁D_r)⁻¹, and
/// the Woodbury terms of the mesh terms, W = E H (p columns of r) and
/// G = HᵀW (p × p, row-major).
#[derive(Clone)]
struct Effective {
    dt: f64,
    e: Padded,
    /// E column-major (r × r), for W's columns when a term turns.
    e_dense: Vec<f64>,
    w: Vec<f64>,
    g: Vec<f64>,
}

impl Effective {
    /// W's columns `j` with `stale(j)` and all of G, for the columns'
    /// current h (terms, then back flanks).
    fn refresh(&mut self, h: &[f64], r: usize, stale: impl Fn(usize) -> bool) {
        let p = if r == 0 { 0 } else { h.len() / r };
        self.w.resize(p * r, 0.0);
        for j in (0..p).filter(|&j| stale(j)) {
            let w = &mut self.w[j * r..(j + 1) * r];
            w.iter_mut().for_each(|x| *x = 0.0);
            gemv_add_simd(&self.e_dense, r, &h[j * r..(j + 1) * r], w);
        }
        self.g.resize(p * p, 0.0);
        for i in 0..p {
            for j in 0..p {
                self.g[i * p + j] = dot(&h[i * r..(i + 1) * r], &self.w[j * r..(j + 1) * r]);
            }
        }
    }
}

/// The reduced-order integrator: the basis Φ (M-orthonormal), the
/// projected system at the operating point it was last given, and the
/// reduced state (q_r, q_r', q_r''), with q = Φ q_r. The basis is built
/// once, at the operating point of the reduction; an operating-point change
/// re-projects the new system on it (the Ritz subspace stays a good one
/// while the speed and loads move moderately), a speed change alone only
/// updates D_r = D₀_r + Ω G_r and the step's factors.
#[derive(Clone)]
pub struct ReducedCore {
    n: usize,
    r: usize,
    /// Φ row-major, n × r: row i gives DOF i in terms of q_r.
    phi: Vec<f64>,
    m_r: Vec<f64>,
    d_r: Vec<f64>,
    /// Φᵀ[η]GΦ, the gyroscopic part per rad/s of input speed, and the
    /// speed D_r is at.
    g_r: Vec<f64>,
    speed: f64,
    k_r: Vec<f64>,
    m_identity: bool,
    pm: Padded,
    pd: Padded,
    /// The nominal step's factors, and those of the last other step size.
    nominal: Effective,
    other: Option<Effective>,
    /// Every mesh term's projected h (p vectors of r, one after another;
    /// then each back flank's, with contact) and damping along it.
    term_h: Vec<f64>,
    term_c: Vec<f64>,
    /// The contact terms, when some mesh has backlash.
    contact: Option<ReducedContact>,
    f_const_r: Vec<f64>,
    /// A load on top of the constant one, projected (the simulator's
    /// torque offsets).
    f_extra_r: Vec<f64>,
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
    /// Woodbury scratch: Hᵀy (p), s (p), the p × p system.
    wb: (Vec<f64>, Vec<f64>, Vec<f64>),
    /// Full DOFs whose displacement and velocity are expanded after every
    /// step (the rest only at [`ReducedCore::expand`]), their rows of Φ one
    /// after another, and the results.
    watched: Vec<usize>,
    watched_t: Vec<f64>,
    watched_q: Vec<f64>,
    watched_v: Vec<f64>,
    pub info: ReducedModel,
}

impl ReducedCore {
    /// The integrator on `basis` for system `sys` at input speed `speed`
    /// [rad/s] (its D holds Ω[η]G at that speed) with constant load
    /// `f_const`, nominal step `dt`.
    pub fn new(
        basis: ReducedModel,
        sys: &LinearSystem,
        f_const: &[f64],
        asm: &Assembly,
        speed: f64,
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
        let p = sys.meshes.len();
        let empty = Padded::new(&[], 0);
        let mut core = ReducedCore {
            n,
            r,
            phi,
            m_r: Vec::new(),
            d_r: Vec::new(),
            g_r: Vec::new(),
            speed,
            k_r: Vec::new(),
            m_identity: false,
            pm: empty.clone(),
            pd: empty.clone(),
            nominal: Effective { dt, e: empty, e_dense: Vec::new(), w: Vec::new(), g: Vec::new() },
            other: None,
            term_h: vec![0.0; sys.columns().1.len() * r],
            term_c: vec![0.0; p],
            contact: sys.has_contact().then(|| {
                let (back_col, cols) = sys.columns();
                ReducedContact {
                    terms: sys.meshes.clone(),
                    back_col,
                    cols,
                    linear_damping: sys.meshes.iter().map(|m| if m.backlash.is_some() { 0.0 } else { m.damping }).collect(),
                    lu: (p > 1).then(|| SmallLu::new(p)),
                }
            }),
            f_const_r: vec![0.0; r],
            f_extra_r: vec![0.0; r],
            dir: vec![(1.0, 0.0); unb.len()],
            unb,
            since_sync: 0,
            rot: Vec::new(),
            rot_for: (f64::NAN, f64::NAN),
            q: vec![0.0; r],
            v: vec![0.0; r],
            a: vec![0.0; r],
            work: (vec![0.0; r], vec![0.0; r], vec![0.0; r], vec![0.0; r]),
            wb: (vec![0.0; p], vec![0.0; p], vec![0.0; p * p]),
            watched_t: watched.iter().flat_map(|&i| (0..r).map(move |j| (i, j))).map(|(i, j)| basis.basis[(i, j)]).collect(),
            watched_q: vec![0.0; watched.len()],
            watched_v: vec![0.0; watched.len()],
            watched: watched.to_vec(),
            info: basis,
        };
        core.g_r = core.project_matrix(&|x, y| asm.bands.g.mul_add(x, y));
        core.project_system(sys, f_const, speed, dt)?;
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
    /// Deflection hᵀq = (Φᵀh)ᵀq_r of mesh term `j` (its h as last given).
    pub fn term_deflection(&self, j: usize) -> f64 {
        dot(&self.term_h[j * self.r..(j + 1) * self.r], &self.q)
    }

    /// Its rate hᵀq' of mesh term `j`.
    pub fn term_velocity(&self, j: usize) -> f64 {
        dot(&self.term_h[j * self.r..(j + 1) * self.r], &self.v)
    }

    /// A load of (full DOF, value) pairs on top of the constant load from
    /// the next step on (replacing the last one).
    pub fn set_extra_load(&mut self, load: &[(usize, f64)]) {
        self.f_extra_r = self.functional(load);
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

    /// Φᵀ A Φ (column-major r × r) of the operator `apply` (y += A x).
    fn project_matrix(&self, apply: &dyn Fn(&[f64], &mut [f64])) -> Vec<f64> {
        let (n, r) = (self.n, self.r);
        let cols: Vec<Vec<f64>> = (0..r).map(|j| (0..n).map(|i| self.phi[i * r + j]).collect()).collect();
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
    }

    /// Φᵀh of a 10-DOF term vector.
    fn project_term(&self, dofs: &[usize; 10], h: &[f64; 10], out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (&d, &hk) in dofs.iter().zip(h) {
            if hk != 0.0 {
                for (o, pj) in out.iter_mut().zip(&self.phi[d * self.r..(d + 1) * self.r]) {
                    *o += pj * hk;
                }
            }
        }
    }

    /// Projects the system's M, D, K₀, mesh terms and constant load on Φ
    /// (D at input speed `speed`) and inverts the effective matrix of step
    /// `dt`. Nothing changes if that fails.
    pub fn project_system(&mut self, sys: &LinearSystem, f_const: &[f64], speed: f64, dt: f64) -> Result<(), String> {
        if sys.meshes.len() != self.term_c.len() {
            return Err(format!("the system has {} mesh terms, the reduced basis was built for {}", sys.meshes.len(), self.term_c.len()));
        }
        let mut next = self.clone_shallow();
        next.d_r = next.project_matrix(&|x, y| sys.d.mul_add(x, y));
        next.k_r = next.project_matrix(&|x, y| sys.k0.mul_add(x, y));
        next.m_r = next.project_matrix(&|x, y| sys.m.mul_add(x, y));
        next.speed = speed;
        next.set_terms(&sys.meshes);
        let r = next.r;
        // Φ is M-orthonormal, so M_r = I up to round-off: skip that product.
        next.m_identity = (0..r).all(|j| (0..r).all(|i| (next.m_r[j * r + i] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-10));
        next.pm = Padded::new(&next.m_r, r);
        next.pd = Padded::new(&next.d_r, r);
        next.nominal = next.effective(dt)?;
        next.other = None;
        next.f_const_r = next.project(f_const);
        self.m_r = next.m_r;
        self.d_r = next.d_r;
        self.k_r = next.k_r;
        self.speed = speed;
        self.term_h = next.term_h;
        self.term_c = next.term_c;
        self.m_identity = next.m_identity;
        self.pm = next.pm;
        self.pd = next.pd;
        self.nominal = next.nominal;
        self.other = None;
        self.f_const_r = next.f_const_r;
        Ok(())
    }

    /// The matrices and terms without the state and watch lists (a scratch
    /// copy for an all-or-nothing update).
    fn clone_shallow(&self) -> ReducedCore {
        ReducedCore {
            n: self.n,
            r: self.r,
            phi: self.phi.clone(),
            m_r: Vec::new(),
            d_r: Vec::new(),
            g_r: self.g_r.clone(),
            speed: self.speed,
            k_r: self.k_r.clone(),
            m_identity: self.m_identity,
            pm: self.pm.clone(),
            pd: self.pd.clone(),
            nominal: self.nominal.clone(),
            other: None,
            term_h: self.term_h.clone(),
            term_c: self.term_c.clone(),
            contact: self.contact.clone(),
            f_const_r: Vec::new(),
            f_extra_r: Vec::new(),
            unb: Vec::new(),
            dir: Vec::new(),
            since_sync: 0,
            rot: Vec::new(),
            rot_for: (f64::NAN, f64::NAN),
            q: Vec::new(),
            v: Vec::new(),
            a: Vec::new(),
            work: Default::default(),
            wb: Default::default(),
            watched: Vec::new(),
            watched_t: Vec::new(),
            watched_q: Vec::new(),
            watched_v: Vec::new(),
            info: self.info.clone(),
        }
    }

    /// A new input speed [rad/s] with everything else unchanged (roller
    /// bearings, same flanks): D_r moves by (Ω − Ω_old)·G_r, and the step's
    /// factors are recomputed (one r × r inversion, no projection). Nothing
    /// changes if that fails.
    pub fn set_speed(&mut self, speed: f64) -> Result<(), String> {
        // A torque-drive rebase moves the speed a little at every
        // communication point; an r × r inversion each time would cost more
        // than the steps between. D_r follows in steps of SPEED_STEP.
        if (speed - self.speed).abs() <= SPEED_STEP * speed.abs().max(self.speed.abs()) {
            return Ok(());
        }
        let dw = speed - self.speed;
        let old = std::mem::take(&mut self.d_r);
        self.d_r = old.iter().zip(&self.g_r).map(|(d, g)| d + dw * g).collect();
        match self.effective(self.nominal.dt) {
            Ok(e) => {
                self.nominal = e;
                self.other = None;
                self.pd = Padded::new(&self.d_r, self.r);
                self.speed = speed;
                Ok(())
            }
            Err(e) => {
                self.d_r = old;
                Err(e)
            }
        }
    }

    /// The mesh terms' h (dofs, h, damping) as given: re-projects them and
    /// the Woodbury terms of both step sizes (planetary springs turned with
    /// the carrier: from term `from` on).
    pub fn refresh_terms(&mut self, terms: &[MeshTerm], from: usize) {
        let r = self.r;
        let mut h = std::mem::take(&mut self.term_h);
        self.project_columns(terms, from, &mut h);
        let cols = self.contact.as_ref().map(|rc| rc.cols.as_slice());
        let term_of = |c: usize| cols.map_or(c, |cs| cs[c].0);
        self.nominal.refresh(&h, r, |c| term_of(c) >= from);
        if let Some(o) = self.other.as_mut() {
            o.refresh(&h, r, |c| term_of(c) >= from);
        }
        self.term_h = h;
    }

    /// Column `c` of `term_h`: (term, back flank?).
    fn column(&self, c: usize) -> (usize, bool) {
        match &self.contact {
            Some(ct) => ct.cols[c],
            None => (c, false),
        }
    }

    /// Projects the columns of terms `from..` into `h` (and their damping).
    fn project_columns(&mut self, terms: &[MeshTerm], from: usize, h: &mut [f64]) {
        let r = self.r;
        let cols = h.len() / r.max(1);
        for c in 0..cols {
            let (j, back) = self.column(c);
            if j < from {
                continue;
            }
            let t = &terms[j];
            let hv = match (&t.backlash, back) {
                (Some(bl), true) => &bl.h_back,
                _ => &t.h,
            };
            self.project_term(&t.dofs, hv, &mut h[c * r..(c + 1) * r]);
            self.term_c[j] = t.damping;
        }
    }

    fn set_terms(&mut self, terms: &[MeshTerm]) {
        let mut h = vec![0.0; self.term_h.len()];
        self.project_columns(terms, 0, &mut h);
        self.term_h = h;
    }

    /// Only the constant load changed.
    pub fn project_load(&mut self, f_const: &[f64]) {
        self.f_const_r = self.project(f_const);
    }

    /// E = (K_r + a₀M_r + a₁D_r)⁻¹ for step `dt`, and W = E H, G = HᵀW.
    fn effective(&self, dt: f64) -> Result<Effective, String> {
        let r = self.r;
        let (a0, a1) = (4.0 / (dt * dt), 2.0 / dt);
        let eff = Mat::from_fn(r, r, |i, j| self.k_r[j * r + i] + a0 * self.m_r[j * r + i] + a1 * self.d_r[j * r + i]);
        let inv = eff.partial_piv_lu().inverse();
        let e: Vec<f64> = (0..r * r).map(|k| inv[(k % r, k / r)]).collect();
        if e.iter().any(|x| !x.is_finite()) {
            return Err(format!("the reduced effective matrix of step {dt} s is singular"));
        }
        let mut eff = Effective { dt, e: Padded::new(&e, r), e_dense: e, w: Vec::new(), g: Vec::new() };
        eff.refresh(&self.term_h, r, |_| true);
        Ok(eff)
    }

    /// Takes the full state's projection (q_r = ΦᵀMq, likewise q'), the
    /// reduced acceleration from the reduced equation of motion at `phase`
    /// with mesh stiffnesses `k` (one per term) and load speed `omega`, and
    /// writes the expansion back into `state` (so the full state lies in
    /// the basis). With `from_equation` false q_r'' is the projection of
    /// q'' instead. `ct`: the contact terms' flanks (their forces by their law).
    #[allow(clippy::too_many_arguments)]
    pub fn take_state(
        &mut self,
        state: &mut State,
        m: &crate::linalg::banded::BandMatrix,
        phase: f64,
        omega: f64,
        k: &[f64],
        ct: Option<&Contacts>,
        from_equation: bool,
    ) -> Result<(), String> {
        let r = self.r;
        let mq = |core: &Self, x: &[f64]| {
            let mut y = vec![0.0; core.n];
            m.mul_add(x, &mut y);
            core.project(&y)
        };
        let (q, v) = (mq(self, &state.q), mq(self, &state.v));
        let a = if from_equation {
            let mut res = vec![0.0; r];
            self.load_into(omega, &mut res, phase);
            let neg = |a: &[f64], x: &[f64], res: &mut [f64]| {
                let mut t = vec![0.0; r];
                gemv_add(a, r, x, &mut t);
                for i in 0..r {
                    res[i] -= t[i];
                }
            };
            neg(&self.d_r, &v, &mut res);
            neg(&self.k_r, &q, &mut res);
            for j in 0..k.len() {
                let (c, s) = self.term_load(j, k[j], ct.map(|ct| ct.flank[j]), &q, &v);
                let h = &self.term_h[c * r..(c + 1) * r];
                for i in 0..r {
                    res[i] -= s * h[i];
                }
            }
            if self.m_identity {
                res
            } else {
                let mm = Mat::from_fn(r, r, |i, j| self.m_r[j * r + i]);
                let mut b = Mat::from_fn(r, 1, |i, _| res[i]);
                mm.partial_piv_lu().solve_in_place(&mut b);
                (0..r).map(|i| b[(i, 0)]).collect()
            }
        } else {
            mq(self, &state.a)
        };
        if q.iter().chain(&v).chain(&a).any(|x: &f64| !x.is_finite()) {
            return Err("the reduced start state is not finite".into());
        }
        (self.q, self.v, self.a) = (q, v, a);
        self.sync(phase);
        self.expand(state);
        Ok(())
    }

    /// Term `j`'s force at (q_r, q_r') as (column, value along it): a
    /// linear term's `k hᵀq + c hᵀq'` on its column, a contact term's law
    /// on flank `flank` along that flank's column.
    fn term_load(&self, j: usize, k: f64, flank: Option<i8>, q: &[f64], v: &[f64]) -> (usize, f64) {
        match (&self.contact, flank) {
            (Some(rc), Some(fl)) if rc.terms[j].backlash.is_some() => {
                let f = self.contact_force(j, k, fl, q, v);
                match fl {
                    super::contact::BACK => (rc.back_col[j].expect("a contact term has a back column"), -f),
                    _ => (j, f),
                }
            }
            _ => {
                let h = &self.term_h[j * self.r..(j + 1) * self.r];
                (j, k * dot(h, q) + self.term_c[j] * dot(h, v))
            }
        }
    }

    /// Contact term `j`'s signed force [N] on flank `fl` by its law (as
    /// [`LinearSystem::term_force`]) at (q_r, q_r').
    fn contact_force(&self, j: usize, k: f64, fl: i8, q: &[f64], v: &[f64]) -> f64 {
        let rc = self.contact.as_ref().expect("a contact term");
        let bl = rc.terms[j].backlash.as_ref().expect("a contact term");
        let cb = rc.back_col[j].expect("a contact term has a back column");
        let r = self.r;
        let col = |c: usize| &self.term_h[c * r..(c + 1) * r];
        law_force(fl, k, self.term_c[j], bl.backlash_m, dot(col(j), q), dot(col(j), v), dot(col(cb), q), dot(col(cb), v))
    }

    /// The load f_r at the unbalance directions of `phase`, without
    /// touching the running directions.
    fn load_into(&self, omega: f64, f: &mut [f64], phase: f64) {
        for ((fi, c), e) in f.iter_mut().zip(&self.f_const_r).zip(&self.f_extra_r) {
            *fi = c + e;
        }
        for (rx, ry, u) in &self.unb {
            let (a, th) = (u.amplitude(omega), u.angle(phase));
            add_two_scaled(f, (a * th.cos(), rx), (a * th.sin(), ry));
        }
    }

    /// The load f_r at the current unbalance directions.
    fn load(&self, omega: f64, f: &mut [f64]) {
        for ((fi, c), e) in f.iter_mut().zip(&self.f_const_r).zip(&self.f_extra_r) {
            *fi = c + e;
        }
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

    /// The nominal step's size [s].
    pub fn dt(&self) -> f64 {
        self.nominal.dt
    }

    /// One step of the nominal size to input angle `phase` (load speed
    /// `omega`, mesh-term stiffnesses `k` at the new time); updates the
    /// watched DOFs of `full` (q and q') and its time. Its factors exist:
    /// it cannot fail.
    /// `ct`: the contact states, when some mesh has backlash.
    pub fn step(&mut self, phase: f64, omega: f64, k: &[f64], full: &mut State, ct: Option<&mut Contacts>) {
        self.step_with(false, phase, omega, k, full, ct);
    }

    /// [`ReducedCore::step`] of size `dt` (its factors made once per size,
    /// the only part that can fail).
    pub fn step_by(
        &mut self,
        dt: f64,
        phase: f64,
        omega: f64,
        k: &[f64],
        full: &mut State,
        ct: Option<&mut Contacts>,
    ) -> Result<(), String> {
        if dt == self.nominal.dt {
            self.step(phase, omega, k, full, ct);
            return Ok(());
        }
        if self.other.as_ref().is_none_or(|o| o.dt != dt) {
            self.other = Some(self.effective(dt)?);
        }
        self.step_with(true, phase, omega, k, full, ct);
        Ok(())
    }

    fn step_with(&mut self, other: bool, phase: f64, omega: f64, k: &[f64], full: &mut State, ct: Option<&mut Contacts>) {
        let eff = match (other, &self.other) {
            (true, Some(o)) => o,
            _ => &self.nominal,
        };
        let dt = eff.dt;
        if !other && self.since_sync < 1023 {
            if self.rot_for != (omega, dt) {
                self.rot = self.unb.iter().map(|(_, _, u)| ((u.eta * omega * dt).cos(), (u.eta * omega * dt).sin())).collect();
                self.rot_for = (omega, dt);
            }
            for (d, &(c, s)) in self.dir.iter_mut().zip(&self.rot) {
                *d = (d.0 * c - d.1 * s, d.1 * c + d.0 * s);
            }
            self.since_sync += 1;
        } else {
            for (d, (_, _, u)) in self.dir.iter_mut().zip(&self.unb) {
                let th = u.angle(phase);
                *d = (th.cos(), th.sin());
            }
            self.since_sync = 0;
        }
        let mut f = std::mem::take(&mut self.work.2);
        self.load(omega, &mut f);
        let (u1, u2, qn) = (&mut self.work.0, &mut self.work.1, &mut self.work.3);
        let c = Coefficients { a0: 4.0 / (dt * dt), a1: 2.0 / dt, dt };
        let m_r = if self.m_identity { None } else { Some(&self.pm) };
        let (q, v, a) = (&mut self.q, &mut self.v, &mut self.a);
        let r = q.len();
        let mut ct = ct;
        match (&mut self.contact, ct.as_deref_mut()) {
            (Some(rc), Some(ct)) => {
                // y₀ without the contact terms' damping (it follows their law).
                reduced_predict(c, m_r, &self.pd, &eff.e, (&self.term_h, &rc.linear_damping), (q, v, a), (u1, u2, &mut f, qn));
                for (col, &(i, _)) in rc.cols.iter().enumerate() {
                    let h = &self.term_h[col * r..(col + 1) * r];
                    ct.hy[col] = dot(h, qn);
                    ct.hu2[col] = if rc.terms[i].backlash.is_some() { dot(h, u2) } else { 0.0 };
                }
                let mut lu = rc.lu.take();
                ct.solve(&mut ReducedColumns { contact: rc, g: &eff.g }, k, c.a1, lu.as_mut());
                rc.lu = lu;
                for (col, coef) in ct.corrections() {
                    for (x, w) in qn.iter_mut().zip(&eff.w[col * r..(col + 1) * r]) {
                        *x -= coef * w;
                    }
                }
                reduced_correct(c, (q, v, a), qn);
                ct.accept();
            }
            _ => {
                reduced_predict(c, m_r, &self.pd, &eff.e, (&self.term_h, &self.term_c), (q, v, a), (u1, u2, &mut f, qn));
                let (ht, sj, lu) = (&mut self.wb.0, &mut self.wb.1, &mut self.wb.2);
                reduced_woodbury(c.a1, StepTerms { h: &self.term_h, damping: &self.term_c, k, w: &eff.w, g: &eff.g }, qn, (ht, sj, lu));
                reduced_correct(c, (q, v, a), qn);
            }
        }
        self.work.2 = f;
        if let (Some(rc), Some(ct)) = (&self.contact, ct) {
            for i in 0..k.len() {
                if rc.terms[i].backlash.is_some() {
                    ct.force[i] = self.contact_force(i, k[i], ct.flank[i], &self.q, &self.v);
                }
            }
        }
        if !self.watched.is_empty() {
            expand_rows(&self.watched_t, &self.q, &mut self.watched_q);
            expand_rows(&self.watched_t, &self.v, &mut self.watched_v);
            for ((&i, &x), &y) in self.watched.iter().zip(&self.watched_q).zip(&self.watched_v) {
                full.q[i] = x;
                full.v[i] = y;
            }
        }
        full.t += dt;
    }

    /// Writes q = Φq_r, q' = Φq_r', q'' = Φq_r'' into `state`.
    pub fn expand(&self, state: &mut State) {
        let r = self.r;
        for i in 0..self.n {
            let row = &self.phi[i * r..(i + 1) * r];
            state.q[i] = dot(row, &self.q);
            state.v[i] = dot(row, &self.v);
            state.a[i] = dot(row, &self.a);
        }
    }
}
