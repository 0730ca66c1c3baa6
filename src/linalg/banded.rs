//! Square banded matrices with equal lower and upper half-bandwidth `BW`,
//! and their LU factorisation without pivoting, for the Newmark inner loop.
//!
//! No crate offers a small, allocation-free banded LU solve, and the time
//! integration spends nearly all its time here, so this is hand-written:
//! rows are stored contiguously (`2·BW + 1` entries each, diagonal at `BW`)
//! so every row operation is a fixed-length, vectorisable dot product.
//!
//! Pivoting is omitted on purpose: the Newmark effective matrix
//! `K + 4M/Δt² + 2(C + ΩG)/Δt` is dominated by its symmetric positive
//! definite part, for which elimination without pivoting is stable; the
//! factorisation refuses a pivot that is not safely non-zero, and the tests
//! compare against a pivoted dense LU.

/// Half-bandwidth of every assembled system matrix: an element couples the
/// 5 DOFs of two consecutive nodes, so entries lie within 2·5 − 1 of the diagonal.
pub const BW: usize = 9;
const W: usize = 2 * BW + 1;

#[derive(Debug, Clone, PartialEq)]
pub struct BandMatrix {
    pub n: usize,
    /// Row i holds columns i−BW ..= i+BW at positions 0 ..= 2·BW.
    data: Vec<f64>,
}

impl BandMatrix {
    pub fn zeros(n: usize) -> BandMatrix {
        BandMatrix { n, data: vec![0.0; n * W] }
    }

    /// From a dense matrix; fails if an entry lies outside the band.
    pub fn from_dense(a: &faer::Mat<f64>) -> Result<BandMatrix, String> {
        let n = a.nrows();
        let mut b = BandMatrix::zeros(n);
        for i in 0..n {
            for j in 0..n {
                let v = a[(i, j)];
                if v != 0.0 {
                    if i.abs_diff(j) > BW {
                        return Err(format!("entry ({i}, {j}) lies outside the half-bandwidth {BW}"));
                    }
                    b.data[i * W + BW + j - i.min(j) - (i - i.min(j))] = v;
                }
            }
        }
        Ok(b)
    }

    /// From a sparse matrix; fails if an entry lies outside the band.
    pub fn from_sparse(a: &faer::sparse::SparseColMat<usize, f64>) -> Result<BandMatrix, String> {
        let mut b = BandMatrix::zeros(a.nrows());
        for t in a.triplet_iter() {
            let (i, j) = (t.row, t.col);
            if i.abs_diff(j) > BW {
                return Err(format!("entry ({i}, {j}) lies outside the half-bandwidth {BW}"));
            }
            b.data[i * W + (j + BW - i)] += *t.val;
        }
        Ok(b)
    }

    /// `self[i, j] += v`.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        assert!(i.abs_diff(j) <= BW, "({i}, {j}) outside the band");
        self.data[i * W + (j + BW - i)] += v;
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i.abs_diff(j) > BW {
            0.0
        } else {
            self.data[i * W + (j + BW - i)]
        }
    }

    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        assert!(i.abs_diff(j) <= BW, "({i}, {j}) outside the band");
        self.data[i * W + (j + BW - i)] = v;
    }

    /// `self + alpha·other`.
    pub fn add_scaled(&self, alpha: f64, other: &BandMatrix) -> BandMatrix {
        BandMatrix { n: self.n, data: self.data.iter().zip(&other.data).map(|(a, b)| a + alpha * b).collect() }
    }

    /// `y += A x`.
    #[inline]
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let row = &self.data[i * W..(i + 1) * W];
            if i >= BW && i + BW < n {
                let xs = &x[i - BW..i + BW + 1];
                let mut s = 0.0;
                for k in 0..W {
                    s += row[k] * xs[k];
                }
                y[i] += s;
            } else {
                let lo = i.saturating_sub(BW);
                let hi = (i + BW).min(n - 1);
                y[i] += (lo..=hi).map(|j| row[j + BW - i] * x[j]).sum::<f64>();
            }
        }
    }

    /// LU without pivoting, in place of a copy: L unit lower (BW
    /// subdiagonals), U upper (BW superdiagonals).
    pub fn lu(&self) -> Result<BandLu, String> {
        let n = self.n;
        let mut a = self.data.clone();
        let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for k in 0..n {
            let p = a[k * W + BW];
            if !(p.abs() > 1e-13 * scale) || !p.is_finite() {
                return Err(format!("banded LU: pivot {k} is {p:e} (matrix singular or needs pivoting)"));
            }
            let imax = (k + BW).min(n - 1);
            for i in k + 1..=imax {
                // a[i][k] sits at column offset k + BW − i in row i.
                let l = a[i * W + (k + BW - i)] / p;
                a[i * W + (k + BW - i)] = l;
                let jmax = (k + BW).min(n - 1);
                for j in k + 1..=jmax {
                    a[i * W + (j + BW - i)] -= l * a[k * W + (j + BW - k)];
                }
            }
        }
        let inv_diag = (0..n).map(|i| 1.0 / a[i * W + BW]).collect();
        Ok(BandLu { n, data: a, inv_diag })
    }
}

/// Two band matrices stored by their nonzero diagonals, for `y += A x + B z`
/// in one call. A well-filled diagonal runs for all rows at once (vector
/// instructions, no index arrays); a sparse one (the system matrices'
/// bending planes and torsion leave most diagonals a fifth full) keeps
/// only its nonzeros. Diagonals run in ascending offset, so every row
/// still adds its terms in ascending column order from −0.0, and a zero
/// entry adds an exact zero: each row's result is bit-identical to the
/// plain row sums `y[i] += Σ_j a_ij x_j; y[i] += Σ_j b_ij z_j`.
#[derive(Debug, Clone)]
pub struct DiagonalPair {
    n: usize,
    a: Vec<Diagonal>,
    b: Vec<Diagonal>,
}

/// One nonzero diagonal, offset `d = j − i`.
#[derive(Debug, Clone)]
enum Diagonal {
    /// Values at rows 0..n (zero where j lies outside 0..n).
    Dense(isize, Vec<f64>),
    /// (row, value) of the nonzeros, rows ascending.
    Sparse(isize, Vec<(u32, f64)>),
}

impl DiagonalPair {
    pub fn from_bands(a: &BandMatrix, b: &BandMatrix) -> DiagonalPair {
        assert_eq!(a.n, b.n, "a diagonal pair needs matrices of one size");
        let diagonals = |m: &BandMatrix| {
            let n = m.n;
            let mut out = Vec::new();
            for d in -(BW as isize)..=BW as isize {
                let v: Vec<f64> = (0..n).map(|i| if (i as isize + d) >= 0 { m.get(i, (i as isize + d) as usize) } else { 0.0 }).collect();
                let nz: Vec<(u32, f64)> = v.iter().enumerate().filter(|(_, x)| **x != 0.0).map(|(i, x)| (i as u32, *x)).collect();
                // Dense pays from about a third full (vector vs gathered scalar).
                if 3 * nz.len() >= n {
                    out.push(Diagonal::Dense(d, v));
                } else if !nz.is_empty() {
                    out.push(Diagonal::Sparse(d, nz));
                }
            }
            out
        };
        DiagonalPair { n: a.n, a: diagonals(a), b: diagonals(b) }
    }

    /// `y += A x + B z` (A's row sum added first); `work` holds 2n values.
    #[inline]
    pub fn mul_add2(&self, x: &[f64], z: &[f64], y: &mut [f64], work: &mut [f64]) {
        let n = self.n;
        let (sa, sb) = work[..2 * n].split_at_mut(n);
        diagonal_sums(&self.a, x, sa);
        diagonal_sums(&self.b, z, sb);
        for i in 0..n {
            y[i] += sa[i];
            y[i] += sb[i];
        }
    }
}

/// `s[i] = Σ_d diag_d[i]·x[i + d]`, d ascending, from −0.0 (the identity of
/// f64 `Sum`).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn diagonal_sums(diags: &[Diagonal], x: &[f64], s: &mut [f64]) {
    let n = s.len();
    s.fill(-0.0);
    for diag in diags {
        match diag {
            Diagonal::Dense(d, v) => {
                let (lo, hi) = if *d < 0 { ((-d) as usize, n) } else { (0, n - *d as usize) };
                let xs = &x[(lo as isize + d) as usize..(hi as isize + d) as usize];
                for ((si, vi), xi) in s[lo..hi].iter_mut().zip(&v[lo..hi]).zip(xs) {
                    *si += vi * xi;
                }
            }
            Diagonal::Sparse(d, nz) => {
                for &(i, v) in nz {
                    let i = i as usize;
                    s[i] += v * x[(i as isize + d) as usize];
                }
            }
        }
    }
}

/// Factors of a [`BandMatrix`]; solves in place without allocating.
#[derive(Debug, Clone)]
pub struct BandLu {
    n: usize,
    data: Vec<f64>,
    inv_diag: Vec<f64>,
}

impl BandLu {
    /// Solves `A x = b` in place. The triangular sweeps are latency-bound
    /// (row i needs row i−1's result), so each row first sums its six
    /// oldest terms as a short tree (independent of the rows just solved,
    /// it overlaps with them) and then subtracts the three newest values,
    /// kept in registers, newest last: the chain from one row to the next
    /// is one multiply and one subtract. No fused multiply-add, so the
    /// results do not depend on the CPU.
    #[inline]
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.data;
        #[inline(always)]
        fn tree6(r: &[f64], x: &[f64]) -> f64 {
            ((r[0] * x[0] + r[1] * x[1]) + (r[2] * x[2] + r[3] * x[3])) + (r[4] * x[4] + r[5] * x[5])
        }
        // Forward: L y = b (unit diagonal); row[k] multiplies b[i − BW + k].
        let head = BW.min(n);
        for i in 0..head {
            let row = &a[i * W..i * W + BW];
            let mut s = b[i];
            for j in 0..i {
                s -= row[j + BW - i] * b[j];
            }
            b[i] = s;
        }
        if n > BW {
            let (mut p3, mut p2, mut p1) = (b[BW - 3], b[BW - 2], b[BW - 1]);
            for i in BW..n {
                let row = &a[i * W..i * W + BW];
                let mut s = b[i] - tree6(&row[..6], &b[i - BW..i - 3]);
                s -= row[6] * p3;
                s -= row[7] * p2;
                s -= row[8] * p1;
                b[i] = s;
                (p3, p2, p1) = (p2, p1, s);
            }
        }
        // Backward: U x = y; row[k] multiplies b[i + 1 + k], newest (k = 0) last.
        let tail = n.saturating_sub(BW);
        for i in (tail..n).rev() {
            let row = &a[i * W + BW + 1..(i + 1) * W];
            let mut s = b[i];
            for j in (i + 1..n).rev() {
                s -= row[j - i - 1] * b[j];
            }
            b[i] = s * self.inv_diag[i];
        }
        if n > BW {
            let (mut p3, mut p2, mut p1) = (b[tail + 2], b[tail + 1], b[tail]);
            for i in (0..tail).rev() {
                let row = &a[i * W + BW + 1..(i + 1) * W];
                let mut s = b[i] - tree6(&row[3..], &b[i + 4..i + BW + 1]);
                s -= row[2] * p3;
                s -= row[1] * p2;
                s -= row[0] * p1;
                s *= self.inv_diag[i];
                b[i] = s;
                (p3, p2, p1) = (p2, p1, s);
            }
        }
    }
}
