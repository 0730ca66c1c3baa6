//! Newmark average-acceleration integration (α = 1/4, δ = 1/2; paper §3.2,
//! SPEC §7) of `M q'' + D q' + (K₀ + Σ k_m(t) h_m h_mᵀ) q = F(t)`.
//!
//! The effective matrix without the meshes, `Â₀ = K₀ + a₀M + a₁D`, is banded
//! (half-bandwidth 9) and factorised once per operating point and step
//! size. The meshes enter each step as a rank-r update solved by
//! Woodbury's identity with `W = Â₀⁻¹H` and `HᵀW` precomputed, so a step
//! costs two banded products, one banded solve and O(r·n) more — never a
//! refactorisation. Mesh damping `c_m h hᵀ` is carried the same way, so D
//! stays banded.

use crate::linalg::banded::{BandLu, BandMatrix, SparseRows};

/// A rank-one mesh coupling on ten DOFs.
#[derive(Debug, Clone)]
pub struct MeshTerm {
    pub dofs: [usize; 10],
    pub h: [f64; 10],
    /// Mesh damping along h [N·s/m].
    pub damping: f64,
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
    a0: f64,
    a1: f64,
    lu: BandLu,
    /// M and D as compressed rows for the two products of every step.
    m_rows: SparseRows,
    d_rows: SparseRows,
    /// W = Â₀⁻¹H, one column per mesh.
    w: Vec<Vec<f64>>,
    /// HᵀW (r × r, row-major).
    hw: Vec<f64>,
}

/// Newmark state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub t: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

fn dot10(h: &[f64; 10], dofs: &[usize; 10], x: &[f64]) -> f64 {
    (0..10).map(|k| h[k] * x[dofs[k]]).sum()
}

impl LinearSystem {
    pub fn n(&self) -> usize {
        self.m.n
    }

    /// Factorises `Â₀ = K₀ + (4/Δt²) M + (2/Δt) D` and the Woodbury terms.
    pub fn factorise(&self, dt: f64) -> Result<StepFactors, String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("time step {dt} s must be finite and > 0"));
        }
        let (a0, a1) = (4.0 / (dt * dt), 2.0 / dt);
        let eff = self.k0.add_scaled(a0, &self.m).add_scaled(a1, &self.d);
        let lu = eff.lu()?;
        let n = self.n();
        let w: Vec<Vec<f64>> = self
            .meshes
            .iter()
            .map(|mt| {
                let mut col = vec![0.0; n];
                for k in 0..10 {
                    col[mt.dofs[k]] += mt.h[k];
                }
                lu.solve_in_place(&mut col);
                col
            })
            .collect();
        let r = self.meshes.len();
        let mut hw = vec![0.0; r * r];
        for i in 0..r {
            for j in 0..r {
                hw[i * r + j] = dot10(&self.meshes[i].h, &self.meshes[i].dofs, &w[j]);
            }
        }
        Ok(StepFactors { dt, a0, a1, lu, m_rows: SparseRows::from_band(&self.m), d_rows: SparseRows::from_band(&self.d), w, hw })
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
            let s = km * dot10(&mt.h, &mt.dofs, q) + mt.damping * dot10(&mt.h, &mt.dofs, v);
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
    /// stiffnesses `k` at the new time; `scratch` holds two n-vectors.
    #[inline]
    pub fn step(&self, fac: &StepFactors, s: &mut State, f: &[f64], k: &[f64], scratch: &mut Scratch) {
        let n = self.n();
        let (a0, a1, dt) = (fac.a0, fac.a1, fac.dt);
        let a2 = 2.0 * a1; // 4/Δt
        let Scratch { u1, u2, rhs, z } = scratch;
        for i in 0..n {
            u1[i] = a0 * s.q[i] + a2 * s.v[i] + s.a[i];
            u2[i] = a1 * s.q[i] + s.v[i];
        }
        rhs.copy_from_slice(f);
        fac.m_rows.mul_add(u1, rhs);
        fac.d_rows.mul_add(u2, rhs);
        for mt in &self.meshes {
            if mt.damping != 0.0 {
                let c = mt.damping * dot10(&mt.h, &mt.dofs, u2);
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
            let hy = dot10(&mt.h, &mt.dofs, rhs);
            let coef = sc * hy / (1.0 + sc * fac.hw[0]);
            let w = &fac.w[0];
            for i in 0..n {
                rhs[i] -= coef * w[i];
            }
        } else if r > 1 {
            let mut sys = faer::Mat::<f64>::zeros(r, r);
            for i in 0..r {
                let sc = k[i] + a1 * self.meshes[i].damping;
                z[i] = sc * dot10(&self.meshes[i].h, &self.meshes[i].dofs, rhs);
                for j in 0..r {
                    sys[(i, j)] = (if i == j { 1.0 } else { 0.0 }) + sc * fac.hw[i * r + j];
                }
            }
            let mut zz = faer::Mat::from_fn(r, 1, |i, _| z[i]);
            faer::linalg::solvers::Solve::solve_in_place(&sys.partial_piv_lu(), &mut zz);
            for j in 0..r {
                let w = &fac.w[j];
                for i in 0..n {
                    rhs[i] -= zz[(j, 0)] * w[i];
                }
            }
        }
        // rhs now holds q_{n+1}.
        for i in 0..n {
            let a_new = a0 * (rhs[i] - s.q[i]) - a2 * s.v[i] - s.a[i];
            s.v[i] += 0.5 * dt * (s.a[i] + a_new);
            s.a[i] = a_new;
            s.q[i] = rhs[i];
        }
        s.t += dt;
    }
}

/// Work vectors of [`LinearSystem::step`].
#[derive(Debug, Clone)]
pub struct Scratch {
    u1: Vec<f64>,
    u2: Vec<f64>,
    rhs: Vec<f64>,
    z: Vec<f64>,
}

impl Scratch {
    pub fn new(n: usize, meshes: usize) -> Scratch {
        Scratch { u1: vec![0.0; n], u2: vec![0.0; n], rhs: vec![0.0; n], z: vec![0.0; meshes] }
    }
}
