//! Eigensolvers for the quadratic problem `(λ²M + λD + K) q = 0`, written as
//! the generalised first-order pencil of SPEC §7,
//! `[[0, I], [-K, -D]] z = λ [[I, 0], [0, M]] z`, `z = [q; λq]`.
//!
//! Both solvers work on the scaled pencil (`q = S q̃`, `S = diag(M_ii^-½)`,
//! time scaled by `ω_ref`) so that M̃ has a unit diagonal and the eigenvalues
//! are O(1): unscaled, the default model's pencil loses about 7 digits.
//!
//! - [`dense`]: all 2n eigenvalues by faer's dense real eigensolver; the test
//!   oracle.
//! - [`shift_invert_arnoldi`]: the `nev` eigenvalues nearest a real shift σ,
//!   from a Krylov space of `(A - σB)⁻¹B` with full reorthogonalisation, the
//!   space grown until every wanted Ritz pair has converged. No Rust crate
//!   offers a sparse non-symmetric eigensolver, so this small one is ours.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{c64, Mat};

/// An eigenpair in physical units: λ [rad/s] and the displacement part of
/// its eigenvector (length n, unnormalised).
#[derive(Debug, Clone)]
pub struct EigenPair {
    pub lambda: c64,
    pub shape: Vec<c64>,
}

/// The scaled pencil.
pub struct ScaledPencil {
    n: usize,
    scale: Vec<f64>,
    omega_ref: f64,
    m: Mat<f64>,
    k: Mat<f64>,
    d: Mat<f64>,
}

impl ScaledPencil {
    /// `omega_ref` [rad/s] sets the time scale; any value near the modes of
    /// interest works.
    pub fn new(m: &Mat<f64>, k: &Mat<f64>, d: &Mat<f64>, omega_ref: f64) -> ScaledPencil {
        let n = m.nrows();
        let scale: Vec<f64> = (0..n).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
        let w = omega_ref;
        let ms = Mat::from_fn(n, n, |i, j| scale[i] * m[(i, j)] * scale[j]);
        let ks = Mat::from_fn(n, n, |i, j| scale[i] * k[(i, j)] * scale[j] / (w * w));
        let ds = Mat::from_fn(n, n, |i, j| scale[i] * d[(i, j)] * scale[j] / w);
        ScaledPencil { n, scale, omega_ref, m: ms, k: ks, d: ds }
    }

    fn unscale(&self, lambda: c64, z1: impl Fn(usize) -> c64) -> EigenPair {
        EigenPair { lambda: lambda * self.omega_ref, shape: (0..self.n).map(|i| z1(i) * self.scale[i]).collect() }
    }
}

/// All eigenpairs of the pencil (dense, O(n³)).
pub fn dense(p: &ScaledPencil) -> Result<Vec<EigenPair>, String> {
    let n = p.n;
    let lu = p.m.partial_piv_lu();
    let mk = lu.solve(&p.k);
    let md = lu.solve(&p.d);
    let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => 0.0,
        (true, false) => {
            if j - n == i {
                1.0
            } else {
                0.0
            }
        }
        (false, true) => -mk[(i - n, j)],
        (false, false) => -md[(i - n, j - n)],
    });
    let evd = a.eigen().map_err(|e| format!("dense eigensolver failed: {e:?}"))?;
    let s = evd.S().column_vector();
    let u = evd.U();
    Ok((0..2 * n).map(|c| p.unscale(s[c], |i| u[(i, c)])).collect())
}

/// Outcome of the Arnoldi solve, with what it cost.
pub struct ArnoldiResult {
    pub pairs: Vec<EigenPair>,
    /// Final Krylov dimension.
    pub krylov_dim: usize,
}

/// The `nev` eigenpairs nearest the real shift `sigma` [rad/s], each with
/// relative Ritz residual below `tol`.
pub fn shift_invert_arnoldi(p: &ScaledPencil, sigma: f64, nev: usize, tol: f64) -> Result<ArnoldiResult, String> {
    let n = p.n;
    let n2 = 2 * n;
    let nev = nev.min(n2);
    let s = sigma / p.omega_ref;
    // (A - σB) z = B v  ⇔  z1 = -Q⁻¹(M v2 + (D + σM) v1), z2 = v1 + σ z1,
    // with Q = K + σD + σ²M.
    // Q is banded per shaft plus the meshes' and bearings' blocks: a sparse
    // LU factors and solves it in a fraction of the dense one's time. M and
    // D + σM are banded per shaft too: their rows' nonzeros make the two
    // matrix–vector products per step cheap. One pass gathers all three.
    let mut entries = Vec::new();
    let mut m_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut d_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for j in 0..n {
        for i in 0..n {
            let (m, d) = (p.m[(i, j)], p.d[(i, j)]);
            let q = p.k[(i, j)] + s * d + s * s * m;
            if q != 0.0 {
                entries.push(Triplet::new(i, j, q));
            }
            if m != 0.0 {
                m_rows[i].push((j, m));
            }
            let dsm = d + s * m;
            if dsm != 0.0 {
                d_rows[i].push((j, dsm));
            }
        }
    }
    let lu = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &entries)
        .map_err(|e| format!("shifted stiffness: {e:?}"))?
        .sp_lu()
        .map_err(|e| format!("shift-invert: the shifted stiffness cannot be factored ({e:?})"))?;
    let mut rhs = Mat::<f64>::zeros(n, 1);
    let mut apply = |v: &[f64], out: &mut [f64]| {
        for i in 0..n {
            rhs[(i, 0)] = m_rows[i].iter().map(|&(j, a)| a * v[n + j]).sum::<f64>() + d_rows[i].iter().map(|&(j, a)| a * v[j]).sum::<f64>();
        }
        lu.solve_in_place(rhs.as_mut());
        for i in 0..n {
            let z1 = -rhs[(i, 0)];
            out[i] = z1;
            out[n + i] = v[i] + s * z1;
        }
    };

    // One Arnoldi process, extended until the wanted Ritz pairs converge;
    // convergence is checked at 2·nev columns (enough for the default
    // model), then every `step` columns.
    let step = 20;
    let mut check_at = (2 * nev).min(n2);
    // Basis and Hessenberg matrix grow with the space: zeroing room for all
    // 2n columns up front (5 MB on the default model) took several percent
    // of a solve.
    let mut v = Mat::<f64>::zeros(n2, check_at + 1);
    let mut h = Mat::<f64>::zeros(check_at + 1, check_at);
    // Deterministic, generic start vector (no eigenvector is orthogonal to it).
    let start: Vec<f64> = (0..n2).map(|i| 1.0 + ((i * 7919 % 104729) as f64 / 104729.0)).collect();
    let norm = start.iter().map(|x| x * x).sum::<f64>().sqrt();
    for i in 0..n2 {
        v[(i, 0)] = start[i] / norm;
    }
    let mut w = vec![0.0; n2];
    let mut j = 0;
    loop {
        let mut exhausted = false;
        while j < check_at {
            let vj: Vec<f64> = v.col(j).iter().copied().collect();
            apply(&vj, &mut w);
            // Classical Gram–Schmidt, twice (CGS2): orthogonal to round-off.
            for _ in 0..2 {
                let basis = v.as_ref().subcols(0, j + 1);
                let wm = faer::MatRef::from_column_major_slice(&w, n2, 1);
                let coef = basis.transpose() * wm;
                let proj = basis * &coef;
                for i in 0..n2 {
                    w[i] -= proj[(i, 0)];
                }
                for r in 0..=j {
                    h[(r, j)] += coef[(r, 0)];
                }
            }
            let beta = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            h[(j + 1, j)] = beta;
            j += 1;
            if beta < 1e-14 {
                exhausted = true; // invariant subspace: its Ritz values are exact
                break;
            }
            for i in 0..n2 {
                v[(i, j)] = w[i] / beta;
            }
        }
        let m_used = j;
        let hm = h.as_ref().submatrix(0, 0, m_used, m_used).to_owned();
        let evd = hm.eigen().map_err(|e| format!("Hessenberg eigensolver failed: {e:?}"))?;
        let mu = evd.S().column_vector();
        let y = evd.U();
        let h_next = if exhausted { 0.0 } else { h[(m_used, m_used - 1)] };
        let mut order: Vec<usize> = (0..m_used).collect();
        order.sort_by(|&a, &b| mu[b].norm().partial_cmp(&mu[a].norm()).unwrap());
        let wanted = &order[..nev.min(m_used)];
        let converged = exhausted
            || wanted.iter().all(|&c| {
                let ynorm = (0..m_used).map(|r| y[(r, c)].norm_sqr()).sum::<f64>().sqrt();
                h_next * y[(m_used - 1, c)].norm() / ynorm <= tol * mu[c].norm()
            });
        if converged || m_used >= n2 {
            if !converged {
                return Err(format!("Arnoldi did not converge for {nev} eigenvalues at Krylov dimension {m_used}"));
            }
            // The Ritz vectors' displacement half (the first n rows of z),
            // all in one product.
            let basis = v.as_ref().submatrix(0, 0, n, m_used);
            let yr = Mat::from_fn(m_used, wanted.len(), |r, k| y[(r, wanted[k])].re);
            let yi = Mat::from_fn(m_used, wanted.len(), |r, k| y[(r, wanted[k])].im);
            let (zr, zi) = (basis * &yr, basis * &yi);
            let pairs = wanted
                .iter()
                .enumerate()
                .map(|(k, &c)| {
                    let lambda = c64::new(s, 0.0) + c64::new(1.0, 0.0) / mu[c];
                    p.unscale(lambda, |i| c64::new(zr[(i, k)], zi[(i, k)]))
                })
                .collect();
            return Ok(ArnoldiResult { pairs, krylov_dim: m_used });
        }
        check_at = (check_at + step).min(n2);
        v.resize_with(n2, check_at + 1, |_, _| 0.0);
        h.resize_with(check_at + 1, check_at, |_, _| 0.0);
    }
}
