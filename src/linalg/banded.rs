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

/// A BW-term dot product with three independent accumulators: the
/// triangular solves are latency-bound, and one sequential chain of nine
/// dependent adds would dominate the step time.
#[inline(always)]
fn dot9(a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (&a[..BW], &b[..BW]);
    let mut s = [0.0; 3];
    for k in 0..BW / 3 {
        for l in 0..3 {
            s[l] += a[3 * k + l] * b[3 * k + l];
        }
    }
    (s[0] + s[1]) + s[2]
}

/// Compressed rows of a matrix's nonzeros: within the band the system
/// matrices are mostly zero (the bending planes and torsion decouple), so
/// products in the inner loop skip them.
#[derive(Debug, Clone)]
pub struct SparseRows {
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
}

impl SparseRows {
    pub fn from_band(a: &BandMatrix) -> SparseRows {
        let (mut ptr, mut col, mut val) = (vec![0], Vec::new(), Vec::new());
        for i in 0..a.n {
            for j in i.saturating_sub(BW)..=(i + BW).min(a.n - 1) {
                let v = a.get(i, j);
                if v != 0.0 {
                    col.push(j);
                    val.push(v);
                }
            }
            ptr.push(col.len());
        }
        SparseRows { ptr, col, val }
    }

    /// `y += A x`.
    #[inline]
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let (a, b) = (self.ptr[i], self.ptr[i + 1]);
            *yi += self.val[a..b].iter().zip(&self.col[a..b]).map(|(v, &c)| v * x[c]).sum::<f64>();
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
    #[inline]
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.data;
        // Forward: L y = b (unit diagonal).
        for i in 0..n {
            let lo = i.saturating_sub(BW);
            let row = &a[i * W..i * W + BW];
            let mut s = 0.0;
            if i >= BW {
                s = dot9(row, &b[i - BW..i]);
            } else {
                for j in lo..i {
                    s += row[j + BW - i] * b[j];
                }
            }
            b[i] -= s;
        }
        // Backward: U x = y.
        for i in (0..n).rev() {
            let hi = (i + BW).min(n - 1);
            let row = &a[i * W + BW + 1..(i + 1) * W];
            let mut s = 0.0;
            if i + BW < n {
                s = dot9(row, &b[i + 1..i + BW + 1]);
            } else {
                for j in i + 1..=hi {
                    s += row[j - i - 1] * b[j];
                }
            }
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }
}
