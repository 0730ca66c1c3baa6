//! Implicit integration of `M q'' + D q' + (K₀ + Σ k_m(t) h_m h_mᵀ) q = F(t)`:
//! Newmark's average acceleration (α = 1/4, δ = 1/2; the paper's §3.2) or the
//! generalized-α method ([`Scheme`], docs/time_step.md), which damps the
//! unresolved high modes and keeps second-order accuracy.
//!
//! The effective matrix without the meshes, `Â₀ = K₀ + a₀M + a₁D`, is banded
//! (half-bandwidth 9) and factorised once per operating point and step
//! size: by node blocks, bending and torsion apart, where it has that
//! structure (every model so far), else by the band LU
//! ([`crate::linalg::nodal`]). The meshes enter each step as a rank-r update solved by
//! Woodbury's identity with `W = Â₀⁻¹H` and `HᵀW` precomputed, so a step
//! costs two banded products, one banded solve and O(r·n) more — never a
//! refactorisation. Mesh damping `c_m h hᵀ` is carried the same way, so D
//! stays banded.
//!
//! A mesh term with [`Backlash`] is piecewise linear (tooth contact that can
//! separate): [`LinearSystem::step_contact`] keeps each such term's flank
//! (drive, separated, back) as an active set. Its back flank is one more
//! Woodbury column, so switching a flank changes only which columns enter
//! the small r×r system; the active-set iteration runs entirely in that
//! r-space and the step still costs one banded solve.

use super::contact::{flank_of, law_force, Columns};
pub use super::contact::{Contacts, BACK, CONTACT_ITERATION_CAP, DRIVE, SEPARATED};
use crate::linalg::banded::BandMatrix;
use crate::linalg::nodal::{SystemLu, SystemPair};

/// The time-integration scheme of a step.
///
/// Generalized-α (Chung & Hulbert, J. Appl. Mech. 60, 1993) takes the
/// equation of motion at `t_{n+1−α_f}` for the damping, stiffness and load and
/// at `t_{n+1−α_m}` for the inertia, with Newmark's displacement and velocity
/// updates. Its one parameter ρ∞ ∈ [0, 1] is the spectral radius at infinite
/// frequency: `α_m = (2ρ∞−1)/(ρ∞+1)`, `α_f = ρ∞/(ρ∞+1)`,
/// `γ = ½ − α_m + α_f`, `β = ¼(1 − α_m + α_f)²` (second order, unconditionally
/// stable, the high-frequency damping at its largest for the least
/// low-frequency damping). ρ∞ = 1 is Newmark's average acceleration (to
/// rounding); ρ∞ = 0 annihilates the highest modes in one step.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Newmark's average acceleration (β = ¼, γ = ½): no numerical damping,
    /// relative period error (ωΔt)²/12.
    #[default]
    Newmark,
    /// Generalized-α with spectral radius `rho_inf` at infinite frequency.
    GeneralizedAlpha { rho_inf: f64 },
}

/// ρ∞ of `generalized-alpha` written without a value.
pub const DEFAULT_RHO_INF: f64 = 0.9;

impl Scheme {
    /// Parses `newmark`, `generalized-alpha` (ρ∞ = [`DEFAULT_RHO_INF`]) or
    /// `generalized-alpha:ρ∞`.
    pub fn parse(text: &str) -> Result<Scheme, String> {
        let t = text.trim();
        let scheme = match t.split_once(':') {
            None if t == "newmark" => Scheme::Newmark,
            None if t == "generalized-alpha" => Scheme::GeneralizedAlpha { rho_inf: DEFAULT_RHO_INF },
            Some(("generalized-alpha", r)) => Scheme::GeneralizedAlpha {
                rho_inf: r.trim().parse().map_err(|_| format!("integrator `{t}`: ρ∞ `{r}` is not a number"))?,
            },
            _ => return Err(format!("integrator `{t}`: expected `newmark`, `generalized-alpha` or `generalized-alpha:RHO_INF`")),
        };
        scheme.validate()?;
        Ok(scheme)
    }

    /// Refuses ρ∞ outside [0, 1] (beyond 1 the scheme is unstable, below 0
    /// it is not defined), naming the value.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Scheme::GeneralizedAlpha { rho_inf } if !(0.0..=1.0).contains(&rho_inf) => {
                Err(format!("integrator ρ∞ = {rho_inf}: must lie in [0, 1] (1 = Newmark's average acceleration)"))
            }
            _ => Ok(()),
        }
    }

    /// ρ∞: 1 for Newmark.
    pub fn rho_inf(&self) -> f64 {
        match *self {
            Scheme::Newmark => 1.0,
            Scheme::GeneralizedAlpha { rho_inf } => rho_inf,
        }
    }

    /// (α_m, α_f, β, γ).
    pub fn parameters(&self) -> (f64, f64, f64, f64) {
        match *self {
            Scheme::Newmark => (0.0, 0.0, 0.25, 0.5),
            Scheme::GeneralizedAlpha { rho_inf: r } => {
                let (am, af) = ((2.0 * r - 1.0) / (r + 1.0), r / (r + 1.0));
                (am, af, 0.25 * (1.0 - am + af).powi(2), 0.5 - am + af)
            }
        }
    }
}

impl std::fmt::Display for Scheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Scheme::Newmark => write!(f, "newmark"),
            Scheme::GeneralizedAlpha { rho_inf } => write!(f, "generalized-alpha:{rho_inf}"),
        }
    }
}

/// The generalized-α step's constants (with α_m, α_f, β, γ of [`Scheme`]):
/// the predictors `u₁ = a₀q + p_v v + p_a a`, `u₂ = a₁q + r_v v + r_a a` with
/// `a₀ = (1−α_m)/((1−α_f)βΔt²)`, `a₁ = γ/(βΔt)`; the right-hand side
/// `F_{n+1} + ρ∞ (F_n − K₀q_n − Dq'_n − Σ f_m h_m)` (ρ∞ = α_f/(1−α_f)); and
/// Newmark's updates `a' = c₀(q' − q) − c_v v − c_a a`, `v' = v + e_a a + e_n a'`.
#[derive(Debug, Clone, Copy)]
struct Alpha {
    p_v: f64,
    p_a: f64,
    r_v: f64,
    r_a: f64,
    c0: f64,
    c_v: f64,
    c_a: f64,
    e_a: f64,
    e_n: f64,
    lag: f64,
}

impl Alpha {
    fn new(scheme: Scheme, dt: f64) -> (f64, f64, Alpha) {
        let (am, af, b, g) = scheme.parameters();
        let m = (1.0 - am) / (1.0 - af);
        let (a0, a1) = (m / (b * dt * dt), g / (b * dt));
        let al = Alpha {
            p_v: m / (b * dt),
            p_a: m * (0.5 / b - 1.0) - am / (1.0 - af),
            r_v: g / b - 1.0,
            r_a: -dt * (1.0 - 0.5 * g / b),
            c0: 1.0 / (b * dt * dt),
            c_v: 1.0 / (b * dt),
            c_a: 0.5 / b - 1.0,
            e_a: dt * (1.0 - g),
            e_n: dt * g,
            lag: af / (1.0 - af),
        };
        (a0, a1, al)
    }
}

/// A rank-one mesh coupling on ten DOFs.
#[derive(Debug, Clone)]
pub struct MeshTerm {
    pub dofs: [usize; 10],
    pub h: [f64; 10],
    /// Mesh damping along h [N·s/m].
    pub damping: f64,
    /// Tooth contact that can separate; `None`: a linear spring (it pulls too).
    pub backlash: Option<Backlash>,
}

/// The contact law of a mesh term with backlash: with δ = hᵀq (drive-flank
/// compression) and δ_b = h_bᵀq (back-flank compression, the back flank's
/// own line of action), the drive flank carries `max(0, kδ + cδ')` while
/// δ > 0, the back flank `max(0, k(δ_b − b) + cδ_b')` while δ_b > b, and
/// the teeth are free in between. The signed mesh force is the drive
/// flank's force, or minus the back flank's.
#[derive(Debug, Clone, Copy)]
pub struct Backlash {
    /// Total normal backlash b [m].
    pub backlash_m: f64,
    /// h of the back flank, over the same DOFs.
    pub h_back: [f64; 10],
}

/// The constant-coefficient part of the equation of motion.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    pub m: BandMatrix,
    /// `C + Ω[η]G` without mesh damping.
    pub d: BandMatrix,
    /// Stiffness without the meshes.
    pub k0: BandMatrix,
    pub meshes: Vec<MeshTerm>,
}

/// Factorised step of size `dt` for one [`LinearSystem`].
#[derive(Debug, Clone)]
pub struct StepFactors {
    pub dt: f64,
    pub scheme: Scheme,
    a0: f64,
    a1: f64,
    /// Generalized-α's constants and K₀ and D on their merged pattern (for
    /// the internal force at t_n); `None`: Newmark.
    alpha: Option<(Alpha, SystemPair)>,
    lu: SystemLu,
    /// M and D on their merged pattern, for the one fused product per step.
    md_rows: SystemPair,
    /// W = Â₀⁻¹H, one column per mesh term, then one per back flank.
    w: Vec<Vec<f64>>,
    /// HᵀW (R × R, row-major, R = the number of columns).
    hw: Vec<f64>,
    /// Per term: the column of its back flank, if it has backlash.
    back_col: Vec<Option<usize>>,
    /// Per column: (term, back flank?).
    cols: Vec<(usize, bool)>,
    /// Per column: W (and HᵀW's column) out of date. Only back flanks of
    /// turned stage springs: they are solved when first needed, so a stage
    /// that never reaches its back flanks pays nothing for them.
    stale: Vec<bool>,
}

/// Newmark state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub t: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

use crate::assembly::mesh_dot;

impl LinearSystem {
    pub fn n(&self) -> usize {
        self.m.n
    }

    /// Factorises Newmark's `Â₀ = K₀ + (4/Δt²) M + (2/Δt) D` and the Woodbury terms.
    pub fn factorise(&self, dt: f64) -> Result<StepFactors, String> {
        self.factorise_with(dt, Scheme::Newmark)
    }

    /// Factorises the step of `scheme` (generalized-α:
    /// `Â₀ = K₀ + a₀M + a₁D` with its own a₀, a₁; see [`Scheme`]).
    pub fn factorise_with(&self, dt: f64, scheme: Scheme) -> Result<StepFactors, String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("time step {dt} s must be finite and > 0"));
        }
        scheme.validate()?;
        let (a0, a1, alpha) = match scheme {
            Scheme::Newmark => (4.0 / (dt * dt), 2.0 / dt, None),
            Scheme::GeneralizedAlpha { .. } => {
                let (a0, a1, al) = Alpha::new(scheme, dt);
                (a0, a1, Some((al, SystemPair::new(&self.k0, &self.d))))
            }
        };
        let eff = self.k0.add_scaled(a0, &self.m).add_scaled(a1, &self.d);
        let lu = SystemLu::new(&eff)?;
        let n = self.n();
        let (back_col, cols) = self.columns();
        let w: Vec<Vec<f64>> = cols
            .iter()
            .map(|&(i, back)| {
                let mut col = vec![0.0; n];
                let h = self.column_h(i, back);
                for k in 0..10 {
                    col[self.meshes[i].dofs[k]] += h[k];
                }
                lu.solve_in_place(&mut col);
                col
            })
            .collect();
        let rr = cols.len();
        let mut hw = vec![0.0; rr * rr];
        for (a, &(i, bi)) in cols.iter().enumerate() {
            for b in 0..rr {
                hw[a * rr + b] = mesh_dot(self.column_h(i, bi), &self.meshes[i].dofs, &w[b]);
            }
        }
        Ok(StepFactors {
            dt,
            scheme,
            a0,
            a1,
            alpha,
            lu,
            md_rows: SystemPair::new(&self.m, &self.d),
            stale: vec![false; cols.len()],
            w,
            hw,
            back_col,
            cols,
        })
    }

    /// The Woodbury columns: (term, back flank?) in column order, every term
    /// first, then the back flanks in term order; and each term's back column.
    pub(super) fn columns(&self) -> (Vec<Option<usize>>, Vec<(usize, bool)>) {
        let r = self.meshes.len();
        let mut cols: Vec<(usize, bool)> = (0..r).map(|i| (i, false)).collect();
        let mut back_col = vec![None; r];
        for (i, mt) in self.meshes.iter().enumerate() {
            if mt.backlash.is_some() {
                back_col[i] = Some(cols.len());
                cols.push((i, true));
            }
        }
        (back_col, cols)
    }

    #[inline]
    fn column_h(&self, i: usize, back: bool) -> &[f64; 10] {
        match (&self.meshes[i].backlash, back) {
            (Some(bl), true) => &bl.h_back,
            _ => &self.meshes[i].h,
        }
    }

    /// True when some term has backlash (the contact step is needed).
    pub fn has_contact(&self) -> bool {
        self.meshes.iter().any(|m| m.backlash.is_some())
    }

    /// Recomputes the Woodbury columns W = Â₀⁻¹h of terms `from..` (whose h
    /// changed: a planetary stage's springs turn with the carrier) and HᵀW,
    /// in the buffers `fac` already holds: no allocation, no refactorisation.
    pub fn refresh_woodbury(&self, fac: &mut StepFactors, from: usize) {
        // Column c is out of date when its term is at or after `from`; a
        // back flank's waits until a step needs it (`refresh_column`).
        let rr = fac.w.len();
        for c in 0..rr {
            let (i, back) = fac.cols[c];
            if i < from {
                continue;
            }
            if back {
                fac.stale[c] = true;
                continue;
            }
            let h = self.column_h(i, back);
            let col = &mut fac.w[c];
            col.iter_mut().for_each(|x| *x = 0.0);
            for k in 0..10 {
                col[self.meshes[i].dofs[k]] += h[k];
            }
            fac.lu.solve_in_place(col);
        }
        for a in 0..rr {
            let (i, bi) = fac.cols[a];
            for b in 0..rr {
                if (i >= from || fac.cols[b].0 >= from) && !fac.stale[b] {
                    fac.hw[a * rr + b] = mesh_dot(self.column_h(i, bi), &self.meshes[i].dofs, &fac.w[b]);
                }
            }
        }
    }

    /// Brings column `c` of W and of HᵀW up to date (one banded solve).
    fn refresh_column(&self, fac: &mut StepFactors, c: usize) {
        let (i, back) = fac.cols[c];
        let h = *self.column_h(i, back);
        let dofs = self.meshes[i].dofs;
        let col = &mut fac.w[c];
        col.iter_mut().for_each(|x| *x = 0.0);
        for k in 0..10 {
            col[dofs[k]] += h[k];
        }
        fac.lu.solve_in_place(col);
        let rr = fac.cols.len();
        for a in 0..rr {
            let (j, bj) = fac.cols[a];
            fac.hw[a * rr + c] = mesh_dot(self.column_h(j, bj), &self.meshes[j].dofs, &fac.w[c]);
        }
        fac.stale[c] = false;
    }

    /// Acceleration consistent with the equation of motion at `q`, `v`,
    /// with mesh stiffnesses `k` and load `f`.
    pub fn initial_acceleration(&self, q: &[f64], v: &[f64], k: &[f64], f: &[f64]) -> Result<Vec<f64>, String> {
        let n = self.n();
        let mut r = f.to_vec();
        let mut kq = vec![0.0; n];
        self.k0.mul_add(q, &mut kq);
        self.d.mul_add(v, &mut kq);
        for (mt, &km) in self.meshes.iter().zip(k) {
            let s = km * mesh_dot(&mt.h, &mt.dofs, q) + mt.damping * mesh_dot(&mt.h, &mt.dofs, v);
            for j in 0..10 {
                kq[mt.dofs[j]] += s * mt.h[j];
            }
        }
        for i in 0..n {
            r[i] -= kq[i];
        }
        self.m.lu()?.solve_in_place(&mut r);
        Ok(r)
    }

    /// One step from `s` to `s.t + dt` with the load `f` and mesh
    /// stiffnesses `k` at the new time; `scratch` is the work space. Every
    /// term is linear here (a term with backlash on its drive flank, as
    /// if it never separated): [`LinearSystem::step_contact`] follows contact.
    #[inline]
    pub fn step(&self, fac: &StepFactors, s: &mut State, f: &[f64], k: &[f64], scratch: &mut Scratch) {
        let (a1, dt) = (fac.a1, fac.dt);
        let Scratch { u1, u2, rhs, lu: z_lu, work } = scratch;
        fac.predict(s, u1, u2);
        rhs.copy_from_slice(f);
        fac.md_rows.mul_add2(u1, u2, rhs, work);
        for mt in &self.meshes {
            if mt.damping != 0.0 {
                let c = mt.damping * mesh_dot(&mt.h, &mt.dofs, u2);
                for j in 0..10 {
                    rhs[mt.dofs[j]] += c * mt.h[j];
                }
            }
        }
        fac.lu.solve_in_place(rhs);
        // Woodbury: (Â₀ + H S Hᵀ)⁻¹R = y − W z, (I + S HᵀW) z = S Hᵀy,
        // S = diag(k_m + a₁c_m).
        let r = self.meshes.len();
        if r == 1 {
            let mt = &self.meshes[0];
            let sc = k[0] + a1 * mt.damping;
            let hy = mesh_dot(&mt.h, &mt.dofs, rhs);
            let coef = sc * hy / (1.0 + sc * fac.hw[0]);
            sub_scaled(coef, &fac.w[0], rhs);
        } else if r > 1 {
            let lu = scratch_lu(z_lu, r);
            // HᵀW's row stride: its back-flank columns (if any) follow the terms'.
            let rr = fac.cols.len();
            for i in 0..r {
                let sc = k[i] + a1 * self.meshes[i].damping;
                lu.x[(i, 0)] = sc * mesh_dot(&self.meshes[i].h, &self.meshes[i].dofs, rhs);
                for j in 0..r {
                    lu.a[(i, j)] = (if i == j { 1.0 } else { 0.0 }) + sc * fac.hw[i * rr + j];
                }
            }
            lu.solve();
            for j in 0..r {
                sub_scaled(lu.x[(j, 0)], &fac.w[j], rhs);
            }
        }
        // rhs now holds q_{n+1}.
        fac.correct(s, rhs);
        s.t += dt;
    }
}

impl LinearSystem {
    /// Signed force [N] of term `i` on flank `fl` at (q, v) with stiffness
    /// `k`: a contact term by its law (never pulling), a linear term
    /// `k hᵀq + c hᵀq'`.
    pub fn term_force(&self, i: usize, fl: i8, k: f64, q: &[f64], v: &[f64]) -> f64 {
        let mt = &self.meshes[i];
        let (d, dv) = (mesh_dot(&mt.h, &mt.dofs, q), mesh_dot(&mt.h, &mt.dofs, v));
        let Some(bl) = &mt.backlash else {
            return k * d + mt.damping * dv;
        };
        let (db, dbv) = (mesh_dot(&bl.h_back, &mt.dofs, q), mesh_dot(&bl.h_back, &mt.dofs, v));
        law_force(fl, k, mt.damping, bl.backlash_m, d, dv, db, dbv)
    }

    /// Sets every contact term's flank from the state (q, v) itself, and
    /// its force: a start state or one restored without its flanks.
    pub fn settle_contacts(&self, q: &[f64], v: &[f64], k: &[f64], ct: &mut Contacts) {
        for (i, mt) in self.meshes.iter().enumerate() {
            let Some(bl) = &mt.backlash else { continue };
            let (d, db) = (mesh_dot(&mt.h, &mt.dofs, q), mesh_dot(&bl.h_back, &mt.dofs, q));
            let fd = k[i] * d + mt.damping * mesh_dot(&mt.h, &mt.dofs, v);
            let fb = k[i] * (db - bl.backlash_m) + mt.damping * mesh_dot(&bl.h_back, &mt.dofs, v);
            ct.flank[i] = flank_of(d, fd, db, fb, bl.backlash_m);
            ct.force[i] = self.term_force(i, ct.flank[i], k[i], q, v);
        }
    }

    /// [`LinearSystem::initial_acceleration`] with each contact term's
    /// force from its law on its flank in `ct`.
    pub fn initial_acceleration_contact(&self, q: &[f64], v: &[f64], k: &[f64], f: &[f64], ct: &Contacts) -> Result<Vec<f64>, String> {
        let n = self.n();
        let mut r = f.to_vec();
        let mut kq = vec![0.0; n];
        self.k0.mul_add(q, &mut kq);
        self.d.mul_add(v, &mut kq);
        for (i, mt) in self.meshes.iter().enumerate() {
            match &mt.backlash {
                None => {
                    let s = self.term_force(i, DRIVE, k[i], q, v);
                    for j in 0..10 {
                        kq[mt.dofs[j]] += s * mt.h[j];
                    }
                }
                Some(bl) => {
                    // The force acts along its own flank's line of action.
                    let fsig = self.term_force(i, ct.flank[i], k[i], q, v);
                    let (h, s) = if ct.flank[i] == BACK { (&bl.h_back, -fsig) } else { (&mt.h, fsig) };
                    for j in 0..10 {
                        kq[mt.dofs[j]] += s * h[j];
                    }
                }
            }
        }
        for i in 0..n {
            r[i] -= kq[i];
        }
        self.m.lu()?.solve_in_place(&mut r);
        Ok(r)
    }

    /// [`LinearSystem::step`] for a system with contact terms: the step
    /// starts from the flanks in `ct`, and any term whose compression and
    /// trial force at the step's end disagree with its flank switches and
    /// the step is solved again (docs/contact.md), up
    /// to [`CONTACT_ITERATION_CAP`] solves; then the last solve is kept and
    /// each term that still wanted to switch counts in `ct.unsettled`.
    /// A separated term drops out of the Woodbury system; a back flank
    /// takes its own column and the constant `k b` along it. Everything
    /// after the one banded solve is in the r-space of the terms.
    pub fn step_contact(&self, fac: &mut StepFactors, s: &mut State, f: &[f64], k: &[f64], ct: &mut Contacts, scratch: &mut Scratch) {
        let (a1, dt) = (fac.a1, fac.dt);
        let Scratch { u1, u2, rhs, lu: z_lu, work } = scratch;
        fac.predict(s, u1, u2);
        rhs.copy_from_slice(f);
        fac.md_rows.mul_add2(u1, u2, rhs, work);
        for mt in &self.meshes {
            if mt.damping != 0.0 && mt.backlash.is_none() {
                let c = mt.damping * mesh_dot(&mt.h, &mt.dofs, u2);
                for j in 0..10 {
                    rhs[mt.dofs[j]] += c * mt.h[j];
                }
            }
        }
        fac.lu.solve_in_place(rhs); // y₀: no contact term's damping or shift in it
        for (c, &(i, back)) in fac.cols.iter().enumerate() {
            let h = self.column_h(i, back);
            ct.hy[c] = mesh_dot(h, &self.meshes[i].dofs, rhs);
            ct.hu2[c] = if self.meshes[i].backlash.is_some() { mesh_dot(h, &self.meshes[i].dofs, u2) } else { 0.0 };
        }
        let r = self.meshes.len();
        let lu = if r > 1 { Some(scratch_lu(z_lu, r)) } else { None };
        ct.solve(&mut FullColumns { sys: self, fac: &mut *fac }, k, a1, lu);
        // q = y₀ + Σ (g_c − z_c) w_c over the active columns.
        for (c, coef) in ct.corrections() {
            sub_scaled(coef, &fac.w[c], rhs);
        }
        fac.correct(s, rhs);
        s.t += dt;
        ct.accept();
        for i in 0..r {
            if self.meshes[i].backlash.is_some() {
                ct.force[i] = self.term_force(i, ct.flank[i], k[i], &s.q, &s.v);
            }
        }
    }
}

/// The full-order step's columns: W are n-vectors, a stage's back flank
/// is solved when it first enters.
struct FullColumns<'a> {
    sys: &'a LinearSystem,
    fac: &'a mut StepFactors,
}

impl Columns for FullColumns<'_> {
    fn terms(&self) -> &[MeshTerm] {
        &self.sys.meshes
    }
    fn back_col(&self, i: usize) -> Option<usize> {
        self.fac.back_col[i]
    }
    fn col(&self, c: usize) -> (usize, bool) {
        self.fac.cols[c]
    }
    fn n_cols(&self) -> usize {
        self.fac.cols.len()
    }
    #[inline]
    fn hw(&self, c: usize, d: usize) -> f64 {
        self.fac.hw[c * self.fac.cols.len() + d]
    }
    fn ensure(&mut self, c: usize) {
        if self.fac.stale[c] {
            self.sys.refresh_column(self.fac, c);
        }
    }
}

impl StepFactors {
    /// The predictors u₁ (inertia) and u₂ (damping) from the state at t_n.
    #[inline]
    fn predict(&self, s: &State, u1: &mut [f64], u2: &mut [f64]) {
        match &self.alpha {
            None => predictors((self.a0, self.a1, 2.0 * self.a1), s, u1, u2),
            Some((al, _)) => alpha_predictors((self.a0, self.a1, al), s, u1, u2),
        }
    }

    /// The state at t_{n+1} from its displacement `q_new`.
    #[inline]
    fn correct(&self, s: &mut State, q_new: &[f64]) {
        match &self.alpha {
            None => correctors((self.a0, 2.0 * self.a1, self.dt), s, q_new),
            Some((al, _)) => alpha_correctors(al, s, q_new),
        }
    }
}

impl LinearSystem {
    /// Generalized-α's lagged load `ρ∞ (f_n − K₀q − Dq' − Σ f_m h_m)` into
    /// `out`, from the state `s`, load `f_n`, mesh stiffnesses `k_n` and
    /// flanks `ct` at t_n (each contact term's force along its own flank's
    /// line); the step's load is then `f_{n+1} + out`. Call it before the
    /// system's terms move on to t_{n+1} (a turning stage). Returns false,
    /// and leaves `out`, for Newmark (no lagged load).
    #[allow(clippy::too_many_arguments)]
    pub fn lagged_load(
        &self,
        fac: &StepFactors,
        s: &State,
        f_n: &[f64],
        k_n: &[f64],
        ct: Option<&Contacts>,
        scratch: &mut Scratch,
        out: &mut [f64],
    ) -> bool {
        let Some((al, kd)) = &fac.alpha else { return false };
        let internal = &mut scratch.rhs;
        internal.fill(0.0);
        kd.mul_add2(&s.q, &s.v, internal, &mut scratch.work);
        for (i, mt) in self.meshes.iter().enumerate() {
            let fl = ct.map_or(DRIVE, |c| c.flank[i]);
            let f = self.term_force(i, fl, k_n[i], &s.q, &s.v);
            let (h, f) = match &mt.backlash {
                Some(bl) if fl == BACK => (&bl.h_back, -f),
                _ => (&mt.h, f),
            };
            for j in 0..10 {
                internal[mt.dofs[j]] += f * h[j];
            }
        }
        for ((o, fn_), int) in out.iter_mut().zip(f_n).zip(internal.iter()) {
            *o = al.lag * (fn_ - int);
        }
        true
    }
}

// The element-wise loops of a step, compiled for wider vectors where the CPU
// has them (no fused multiply-add: results do not depend on the CPU).

/// Generalized-α's predictors (see [`Alpha`]).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn alpha_predictors((a0, a1, al): (f64, f64, &Alpha), s: &State, u1: &mut [f64], u2: &mut [f64]) {
    for (((u1, u2), q), (v, a)) in u1.iter_mut().zip(u2.iter_mut()).zip(&s.q).zip(s.v.iter().zip(&s.a)) {
        *u1 = a0 * q + al.p_v * v + al.p_a * a;
        *u2 = a1 * q + al.r_v * v + al.r_a * a;
    }
}

/// Newmark's updates with generalized-α's β, γ (see [`Alpha`]).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn alpha_correctors(al: &Alpha, s: &mut State, q_new: &[f64]) {
    let State { q, v, a, .. } = s;
    for (((q, v), a), qn) in q.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(q_new) {
        let a_new = al.c0 * (qn - *q) - al.c_v * *v - al.c_a * *a;
        *v += al.e_a * *a + al.e_n * a_new;
        *a = a_new;
        *q = *qn;
    }
}

/// `u1 = a0 q + a2 v + a`, `u2 = a1 q + v`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn predictors((a0, a1, a2): (f64, f64, f64), s: &State, u1: &mut [f64], u2: &mut [f64]) {
    for (((u1, u2), q), (v, a)) in u1.iter_mut().zip(u2.iter_mut()).zip(&s.q).zip(s.v.iter().zip(&s.a)) {
        *u1 = a0 * q + a2 * v + a;
        *u2 = a1 * q + v;
    }
}

/// The average-acceleration update from the new displacement `q_new`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn correctors((a0, a2, dt): (f64, f64, f64), s: &mut State, q_new: &[f64]) {
    let State { q, v, a, .. } = s;
    for (((q, v), a), qn) in q.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(q_new) {
        let a_new = a0 * (qn - *q) - a2 * *v - *a;
        *v += 0.5 * dt * (*a + a_new);
        *a = a_new;
        *q = *qn;
    }
}

/// `y −= c x`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn sub_scaled(c: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y -= c * x;
    }
}

/// Work vectors of [`LinearSystem::step`].
#[derive(Debug, Clone)]
pub struct Scratch {
    u1: Vec<f64>,
    u2: Vec<f64>,
    rhs: Vec<f64>,
    /// The r×r Woodbury system when r > 1: allocated with the scratch, so a
    /// step allocates nothing (and rebuilt only for another mesh count).
    lu: Option<SmallLu>,
    work: Vec<f64>,
}

/// An r×r dense system solved with faer's partial-pivoting LU in place:
/// matrix, right-hand side, permutations and faer's work space are
/// allocated once, so the multi-mesh step allocates nothing.
pub struct SmallLu {
    pub(super) a: faer::Mat<f64>,
    pub(super) x: faer::Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: faer::dyn_stack::MemBuffer,
}

impl SmallLu {
    pub(super) fn new(r: usize) -> SmallLu {
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        let par = faer::Par::Seq;
        let req = factor::lu_in_place_scratch::<usize, f64>(r, r, par, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(r, 1, par));
        SmallLu {
            a: faer::Mat::zeros(r, r),
            x: faer::Mat::zeros(r, 1),
            perm: vec![0; r],
            perm_inv: vec![0; r],
            mem: faer::dyn_stack::MemBuffer::new(req),
        }
    }

    /// Overwrites the leading m entries of `x` with `a⁻¹x` for the leading
    /// m×m block of `a` (m ≤ its size; the work space fits every m).
    pub(super) fn solve_leading(&mut self, m: usize) {
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        let par = faer::Par::Seq;
        let stack = faer::dyn_stack::MemStack::new(&mut self.mem);
        let a = self.a.as_mut().submatrix_mut(0, 0, m, m);
        let (_, p) = factor::lu_in_place(a, &mut self.perm[..m], &mut self.perm_inv[..m], par, stack, Default::default());
        let stack = faer::dyn_stack::MemStack::new(&mut self.mem);
        let a = self.a.as_ref().submatrix(0, 0, m, m);
        solve::solve_in_place(a, a, p, self.x.as_mut().submatrix_mut(0, 0, m, 1), par, stack);
    }

    /// Overwrites `x` with `a⁻¹x` (and `a` with its factors).
    fn solve(&mut self) {
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        let par = faer::Par::Seq;
        let stack = faer::dyn_stack::MemStack::new(&mut self.mem);
        let (_, p) = factor::lu_in_place(self.a.as_mut(), &mut self.perm, &mut self.perm_inv, par, stack, Default::default());
        let stack = faer::dyn_stack::MemStack::new(&mut self.mem);
        solve::solve_in_place(self.a.as_ref(), self.a.as_ref(), p, self.x.as_mut(), par, stack);
    }
}

fn scratch_lu(lu: &mut Option<SmallLu>, r: usize) -> &mut SmallLu {
    if lu.as_ref().is_none_or(|l| l.a.nrows() != r) {
        *lu = Some(SmallLu::new(r));
    }
    lu.as_mut().expect("just set")
}

impl Clone for SmallLu {
    /// Work space only: a clone starts from fresh buffers.
    fn clone(&self) -> SmallLu {
        SmallLu::new(self.a.nrows())
    }
}

impl std::fmt::Debug for SmallLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SmallLu({}×{})", self.a.nrows(), self.a.ncols())
    }
}

impl Scratch {
    pub fn new(n: usize, meshes: usize) -> Scratch {
        Scratch {
            u1: vec![0.0; n],
            u2: vec![0.0; n],
            rhs: vec![0.0; n],
            lu: (meshes > 1).then(|| SmallLu::new(meshes)),
            work: vec![0.0; 2 * n],
        }
    }
}
