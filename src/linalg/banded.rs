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

    /// The nonzero entries (i, j, a_ij), row by row.
    pub fn nonzeros(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let n = self.n;
        self.data.iter().enumerate().filter(|(_, v)| **v != 0.0).filter_map(move |(k, &v)| {
            let (i, p) = (k / W, k % W);
            // Band positions outside 0..n hold zeros; `+ i` first keeps it unsigned.
            let j = (p + i).checked_sub(BW).filter(|&j| j < n)?;
            Some((i, j, v))
        })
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
        // Forward rows i ≥ BW: L at positions 0..BW = columns i − BW + p;
        // backward rows i + BW < n: U at columns i + 1 + p.
        let fwd = SkipRows::new(n, BW.min(n)..n, |i, p| i - BW + p, |i, p| a[i * W + p]);
        let bwd = SkipRows::new(n, 0..n.saturating_sub(BW), |i, p| i + 1 + p, |i, p| a[i * W + BW + 1 + p]);
        Ok(BandLu { n, data: a, inv_diag, fwd, bwd })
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
    /// The factors' nonzeros per row and partial sum, for the sweeps.
    fwd: SkipRows,
    bwd: SkipRows,
}

/// A triangular factor's off-diagonal nonzeros of full-band rows, split by
/// the partial sum they enter (band position mod 3, as in the three-way
/// dot product the sweeps compute), in ascending position within each.
/// Skipping an exact zero changes no bit of a sum, but removes the wait for
/// the value it multiplies: the bending and torsion DOFs decouple in the
/// factors, so a row stops waiting for its predecessor when that one
/// belongs to the other family.
#[derive(Debug, Clone)]
struct SkipRows {
    /// Per row: start of partial sums 0, 1, 2 and the end, into `entries`.
    ptr: Vec<[u32; 4]>,
    /// (column, value).
    entries: Vec<(u32, f64)>,
}

impl SkipRows {
    /// `pos_col(i, p)` gives the column of band position p (0..BW) of row i
    /// and `val(i, p)` its value; rows outside `rows` get empty lists.
    fn new(n: usize, rows: std::ops::Range<usize>, pos_col: impl Fn(usize, usize) -> usize, val: impl Fn(usize, usize) -> f64) -> SkipRows {
        let (mut ptr, mut entries) = (Vec::with_capacity(n), Vec::new());
        for i in 0..n {
            let mut p4 = [entries.len() as u32; 4];
            if rows.contains(&i) {
                for l in 0..3 {
                    p4[l] = entries.len() as u32;
                    for k in 0..BW / 3 {
                        let p = 3 * k + l;
                        let v = val(i, p);
                        if v != 0.0 {
                            entries.push((pos_col(i, p) as u32, v));
                        }
                    }
                }
            }
            p4[3] = entries.len() as u32;
            ptr.push(p4);
        }
        SkipRows { ptr, entries }
    }

    /// ((s₀ + s₁) + s₂) of row i over `b`, each s_l from 0.0 in ascending position.
    #[inline(always)]
    fn sum(&self, i: usize, b: &[f64]) -> f64 {
        let [p0, p1, p2, p3] = self.ptr[i];
        let part = |a: u32, z: u32| {
            let mut s = 0.0;
            for &(c, v) in &self.entries[a as usize..z as usize] {
                s += v * b[c as usize];
            }
            s
        };
        (part(p0, p1) + part(p1, p2)) + part(p2, p3)
    }
}

impl BandLu {
    /// Solves `A x = b` in place. Each full-band row subtracts the
    /// three-way partial sums ((s₀ + s₁) + s₂) of its band positions
    /// (position mod 3) over the factor's nonzeros only ([`SkipRows`]); the
    /// edge rows sum in ascending column. No fused multiply-add, so the
    /// results do not depend on the CPU.
    #[inline]
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.data;
        // Forward: L y = b (unit diagonal).
        for i in 0..BW.min(n) {
            let row = &a[i * W..i * W + BW];
            let mut s = 0.0;
            for j in 0..i {
                s += row[j + BW - i] * b[j];
            }
            b[i] -= s;
        }
        for i in BW.min(n)..n {
            let s = self.fwd.sum(i, b);
            b[i] -= s;
        }
        // Backward: U x = y.
        for i in (n.saturating_sub(BW)..n).rev() {
            let row = &a[i * W + BW + 1..(i + 1) * W];
            let mut s = 0.0;
            for j in i + 1..n {
                s += row[j - i - 1] * b[j];
            }
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
        for i in (0..n.saturating_sub(BW)).rev() {
            let s = self.bwd.sum(i, b);
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }

    /// The same sweeps over every band entry, zeros included: the reference
    /// [`BandLu::solve_in_place`] must match bit for bit (tests/newmark.rs).
    pub fn solve_in_place_full_band(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.data;
        let dot3 = |r: &[f64], x: &[f64]| {
            let mut s = [0.0; 3];
            for k in 0..BW / 3 {
                for l in 0..3 {
                    s[l] += r[3 * k + l] * x[3 * k + l];
                }
            }
            (s[0] + s[1]) + s[2]
        };
        for i in 0..n {
            let row = &a[i * W..i * W + BW];
            let s = if i >= BW { dot3(row, &b[i - BW..i]) } else { (0..i).map(|j| row[j + BW - i] * b[j]).fold(0.0, |s, t| s + t) };
            b[i] -= s;
        }
        for i in (0..n).rev() {
            let row = &a[i * W + BW + 1..(i + 1) * W];
            let s = if i + BW < n {
                dot3(row, &b[i + 1..i + BW + 1])
            } else {
                (i + 1..n).map(|j| row[j - i - 1] * b[j]).fold(0.0, |s, t| s + t)
            };
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }
}
