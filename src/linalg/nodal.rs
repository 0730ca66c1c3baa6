//! The system matrices by node blocks: a block-tridiagonal LU solve and a
//! block product for the Newmark inner loop, with the band kernels of
//! [`super::banded`] as the fallback for any matrix whose structure they
//! do not fit.
//!
//! The assembly numbers 5 DOFs per node `[x, y, θx, θy, θz]` and every
//! element couples at most two consecutive nodes, so a system matrix is
//! block tridiagonal in 5×5 node blocks. Moreover no element couples torsion
//! (θz) with the bending DOFs (x, y, θx, θy): each node block splits into a
//! 4×4 bending block and a 1×1 torsion entry, and the two families can be
//! eliminated separately, 4×4 blocks with fixed-size loops and scalars. The
//! scalar band LU instead runs one dependency chain through all 280 rows of
//! the default model; here, consecutive nodes that no element joins (another
//! shaft) start independent chains, and the solve runs two such chains in
//! lockstep so that their latencies overlap.
//!
//! The structure is checked when the matrices are built, not assumed:
//! entries coupling non-adjacent nodes or the two families, or off-diagonal
//! entries among the DOFs after the last full node block (a planetary
//! stage's own DOFs), make the constructors return `None`.
//!
//! No fused multiply-add (results do not depend on the CPU); the kernels
//! are compiled for wider vectors where the CPU has them.

use super::banded::{BandLu, BandMatrix, DiagonalPair, BW};

/// DOFs per node (the assembly's `DOF_PER_NODE`).
pub const NODE: usize = 5;
/// The bending family: offsets 0..4 of a node; offset 4 is torsion.
const FAM: usize = 4;

/// A 4×4 block stored by columns (`b[c][r]`), so that a product is four
/// column vectors times broadcast scalars.
type Blk = [[f64; FAM]; FAM];
type V4 = [f64; FAM];

const ZERO: Blk = [[0.0; FAM]; FAM];

/// `A x` with the columns summed pairwise: ((c₀x₀ + c₁x₁) + (c₂x₂ + c₃x₃)).
#[inline(always)]
fn mv(a: &Blk, x: &V4) -> V4 {
    let mut s = [0.0; FAM];
    for r in 0..FAM {
        s[r] = (a[0][r] * x[0] + a[1][r] * x[1]) + (a[2][r] * x[2] + a[3][r] * x[3]);
    }
    s
}

// Plain loops, not `array::from_fn`: its closure may stay out of line,
// compiled without the caller's vector features (so may any closure).
#[inline(always)]
fn sub(a: &V4, b: &V4) -> V4 {
    let mut s = [0.0; FAM];
    for r in 0..FAM {
        s[r] = a[r] - b[r];
    }
    s
}

#[inline(always)]
fn add(a: &V4, b: &V4) -> V4 {
    let mut s = [0.0; FAM];
    for r in 0..FAM {
        s[r] = a[r] + b[r];
    }
    s
}

#[inline(always)]
fn load4(x: &[f64], o: usize) -> V4 {
    [x[o], x[o + 1], x[o + 2], x[o + 3]]
}

fn mm(a: &Blk, b: &Blk) -> Blk {
    std::array::from_fn(|c| mv(a, &b[c]))
}

/// The node-block structure of a set of matrices of one size.
#[derive(Debug, Clone, Copy)]
struct Layout {
    n: usize,
    /// Full node blocks 0..groups; DOFs groups·5..n are the tail.
    groups: usize,
}

impl Layout {
    /// `None` unless every matrix couples only equal or adjacent node
    /// blocks, never bending with torsion, and the tail only diagonally.
    fn of(mats: &[&BandMatrix]) -> Option<Layout> {
        let n = mats.first()?.n;
        let groups = n / NODE;
        for m in mats {
            if m.n != n {
                return None;
            }
            for (i, j, _) in m.nonzeros() {
                let (gi, gj) = (i / NODE, j / NODE);
                let tail = gi >= groups || gj >= groups;
                if (tail && i != j) || gi.abs_diff(gj) > 1 || (i % NODE == FAM) != (j % NODE == FAM) {
                    return None;
                }
            }
        }
        Some(Layout { n, groups })
    }

    fn tail(&self) -> std::ops::Range<usize> {
        self.groups * NODE..self.n
    }
}

/// The bending block (g, h) and torsion entry (g, h) of `a`.
fn block(a: &BandMatrix, g: usize, h: usize) -> (Blk, f64) {
    let (i, j) = (g * NODE, h * NODE);
    (std::array::from_fn(|c| std::array::from_fn(|r| a.get(i + r, j + c))), a.get(i + FAM, j + FAM))
}

/// The inverse of a 4×4 block by Gauss–Jordan elimination with partial
/// pivoting; `None` for a pivot at or below `tiny`.
fn inverse(a: &Blk, tiny: f64) -> Option<Blk> {
    // Row-major working copy [a | I].
    let mut m = [[0.0; 2 * FAM]; FAM];
    for r in 0..FAM {
        for c in 0..FAM {
            m[r][c] = a[c][r];
        }
        m[r][FAM + r] = 1.0;
    }
    for k in 0..FAM {
        let p = (k..FAM).max_by(|&x, &y| m[x][k].abs().total_cmp(&m[y][k].abs())).expect("k < FAM");
        if !(m[p][k].abs() > tiny) || !m[p][k].is_finite() {
            return None;
        }
        m.swap(k, p);
        let inv = 1.0 / m[k][k];
        for c in 0..2 * FAM {
            m[k][c] *= inv;
        }
        for r in 0..FAM {
            if r != k {
                let f = m[r][k];
                for c in 0..2 * FAM {
                    m[r][c] -= f * m[k][c];
                }
            }
        }
    }
    Some(std::array::from_fn(|c| std::array::from_fn(|r| m[r][FAM + c])))
}

/// Forward data of one node block of a chain: `w = b − L w_prev` (bending)
/// and `w_t = b_t − l_t w_t,prev` (torsion), then `S⁻¹ w` into `b` (S the
/// block's Schur complement).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Fwd {
    l: Blk,
    dinv: Blk,
    lt: f64,
    dt: f64,
    /// First DOF of the node block.
    off: u32,
    /// First block of its chain: nothing to carry in.
    start: bool,
}

/// Backward data: `x = y − E x_next`, `x_t = y_t − e_t x_t,next`.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Bwd {
    e: Blk,
    et: f64,
    off: u32,
    /// Last block of its chain.
    end: bool,
}

/// Lanes the solve runs in lockstep: chains are dealt to them, so two
/// independent dependency chains overlap in the CPU.
const LANES: usize = 2;

/// Block LU (without pivoting between node blocks) of a matrix with the
/// node-block structure; solves in place without allocating.
///
/// Per chain of coupled node blocks 0..m: `S₀ = A₀₀`,
/// `L_k = A_{k,k−1} S_{k−1}⁻¹`, `S_k = A_kk − L_k A_{k−1,k}`,
/// `E_k = S_k⁻¹ A_{k,k+1}`. Like the band LU's, the elimination order needs
/// no pivoting for the Newmark matrix, whose symmetric positive definite
/// part dominates; within a 4×4 block the inverse pivots partially.
#[derive(Debug, Clone)]
pub struct NodalLu {
    n: usize,
    /// Per lane: forward data in chain order, backward data the same order.
    fwd: [Vec<Fwd>; LANES],
    bwd: [Vec<Bwd>; LANES],
    /// 1 / a_ii of the tail DOFs.
    tail_inv: Vec<f64>,
}

impl NodalLu {
    /// `None` if `a` lacks the node-block structure or a pivot is not
    /// safely non-zero (the band LU then decides).
    pub fn new(a: &BandMatrix) -> Option<NodalLu> {
        let lay = Layout::of(&[a])?;
        let scale = a.nonzeros().fold(0.0_f64, |m, (_, _, v)| m.max(v.abs()));
        let tiny = 1e-13 * scale;
        let ok = |p: f64| p.abs() > tiny && p.is_finite();
        // Chains: maximal runs of node blocks joined by a nonzero coupling.
        let joined = |g: usize| {
            let (b1, t1) = block(a, g, g + 1);
            let (b2, t2) = block(a, g + 1, g);
            t1 != 0.0 || t2 != 0.0 || b1.iter().chain(&b2).flatten().any(|&v| v != 0.0)
        };
        let mut chains: Vec<std::ops::Range<usize>> = Vec::new();
        let mut start = 0;
        for g in 0..lay.groups {
            if g + 1 == lay.groups || !joined(g) {
                chains.push(start..g + 1);
                start = g + 1;
            }
        }
        // Longest first, each to the lane with less work so far.
        chains.sort_by_key(|c| std::cmp::Reverse(c.len()));
        let mut fwd: [Vec<Fwd>; LANES] = Default::default();
        let mut bwd: [Vec<Bwd>; LANES] = Default::default();
        for ch in chains {
            let lane = (0..LANES).min_by_key(|&l| fwd[l].len()).expect("LANES > 0");
            let (mut s, mut st) = block(a, ch.start, ch.start);
            for g in ch.clone() {
                let (l, lt) = if g == ch.start {
                    (ZERO, 0.0)
                } else {
                    // S was the previous block's Schur complement, now inverted.
                    let prev = fwd[lane].last().expect("not the chain's first block");
                    let (alow, tlow) = block(a, g, g - 1);
                    let (aup, tup) = block(a, g - 1, g);
                    let (l, lt) = (mm(&alow, &prev.dinv), tlow * prev.dt);
                    let (d, dt) = block(a, g, g);
                    let lu = mm(&l, &aup);
                    s = std::array::from_fn(|c| sub(&d[c], &lu[c]));
                    st = dt - lt * tup;
                    (l, lt)
                };
                let dinv = inverse(&s, tiny)?;
                if !ok(st) {
                    return None;
                }
                let dt = 1.0 / st;
                let (e, et) = if g + 1 == ch.end {
                    (ZERO, 0.0)
                } else {
                    let (aup, tup) = block(a, g, g + 1);
                    (mm(&dinv, &aup), dt * tup)
                };
                let off = u32::try_from(g * NODE).ok()?;
                fwd[lane].push(Fwd { l, dinv, lt, dt, off, start: g == ch.start });
                bwd[lane].push(Bwd { e, et, off, end: g + 1 == ch.end });
            }
        }
        let mut tail_inv = Vec::new();
        for i in lay.tail() {
            let p = a.get(i, i);
            if !ok(p) {
                return None;
            }
            tail_inv.push(1.0 / p);
        }
        Some(NodalLu { n: lay.n, fwd, bwd, tail_inv })
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves `A x = b` in place.
    #[inline]
    pub fn solve_in_place(&self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n, "right-hand side of the wrong length");
        nodal_solve(self, b);
    }
}

/// One forward block: `w ← b − L w`, `b ← S⁻¹ w` (and torsion alike).
#[inline(always)]
fn fwd_block(f: &Fwd, b: &mut [f64], w: &mut V4, wt: &mut f64) {
    let o = f.off as usize;
    let x = &mut b[o..o + NODE];
    if f.start {
        // Nothing carried in: no wait for the previous chain either.
        *w = [0.0; FAM];
        *wt = 0.0;
    }
    let bb: V4 = [x[0], x[1], x[2], x[3]];
    *w = sub(&bb, &mv(&f.l, w));
    *wt = x[FAM] - f.lt * *wt;
    let y = mv(&f.dinv, w);
    x[..FAM].copy_from_slice(&y);
    x[FAM] = *wt * f.dt;
}

/// One backward block: `x ← y − E x`.
#[inline(always)]
fn bwd_block(e: &Bwd, b: &mut [f64], x: &mut V4, xt: &mut f64) {
    let o = e.off as usize;
    let y = &mut b[o..o + NODE];
    if e.end {
        *x = [0.0; FAM];
        *xt = 0.0;
    }
    let yy: V4 = [y[0], y[1], y[2], y[3]];
    *x = sub(&yy, &mv(&e.e, x));
    *xt = y[FAM] - e.et * *xt;
    y[..FAM].copy_from_slice(x);
    y[FAM] = *xt;
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn nodal_solve(lu: &NodalLu, b: &mut [f64]) {
    let [fa, fb] = &lu.fwd;
    let [ba, bb] = &lu.bwd;
    // Lane a is the longer (chains were dealt longest first).
    let (fa, fb, ba, bb) = if fa.len() >= fb.len() { (fa, fb, ba, bb) } else { (fb, fa, bb, ba) };
    let common = fb.len();
    let (mut wa, mut wb, mut ta, mut tb) = ([0.0; FAM], [0.0; FAM], 0.0, 0.0);
    for (f0, f1) in fa[..common].iter().zip(fb) {
        fwd_block(f0, b, &mut wa, &mut ta);
        fwd_block(f1, b, &mut wb, &mut tb);
    }
    for f0 in &fa[common..] {
        fwd_block(f0, b, &mut wa, &mut ta);
    }
    for e0 in ba[common..].iter().rev() {
        bwd_block(e0, b, &mut wa, &mut ta);
    }
    for (e0, e1) in ba[..common].iter().rev().zip(bb.iter().rev()) {
        bwd_block(e0, b, &mut wa, &mut ta);
        bwd_block(e1, b, &mut wb, &mut tb);
    }
    let tail = b.len() - lu.tail_inv.len();
    for (x, d) in b[tail..].iter_mut().zip(&lu.tail_inv) {
        *x *= d;
    }
}

// The halves of a 4×4 bending block. P: the entries within a bending plane
// (x, θy) or (y, θx); Q: those across the planes. Mass, stiffness, damping
// by Rayleigh and isotropic bearings fill only P; the gyroscopic matrix
// only Q. With the x vector permuted, each half is two vector products:
//   P x = P₁ ⊙ (x₀, x₁, x₁, x₀) + P₂ ⊙ (x₃, x₂, x₂, x₃),
//   Q x = Q₁ ⊙ (x₁, x₀, x₀, x₁) + Q₂ ⊙ (x₂, x₃, x₃, x₂),
// so a half that is zero in every node block costs neither memory nor time
// (M: P only, the gyroscopic D: Q off the diagonal).

/// Entry r of a half's first (second) vector multiplies x_{P1[r]} (x_{P2[r]}), Q alike.
const P1: [usize; FAM] = [0, 1, 1, 0];
const P2: [usize; FAM] = [3, 2, 2, 3];
const Q1: [usize; FAM] = [1, 0, 0, 1];
const Q2: [usize; FAM] = [2, 3, 3, 2];

/// The two vectors of block `b`'s half (perm₁, perm₂): row r of vector i
/// holds b[r][perm_i[r]] (so that it multiplies x_{perm_i[r]}).
fn half(b: &Blk, perm: [[usize; FAM]; 2]) -> [V4; 2] {
    perm.map(|p| std::array::from_fn(|r| b[p[r]][r]))
}

/// Bit of the half (`q`: the cross-plane one) of block slot k (0: (h−1, h),
/// 1: (h, h), 2: (h+1, h)) of matrix m (0: A, 1: B) in a [`NodalPair`] mask.
const fn bit(m: usize, k: usize, q: bool) -> u16 {
    1 << ((m * 3 + k) * 2 + q as usize)
}

/// The masks with a kernel of their own, smallest first; any other pattern
/// takes the first that covers it, with the extra halves stored as zeros.
/// A: P only; B: Q off the diagonal, P and Q on it (M and the gyroscopic D
/// with bearings: the default model).
const MASK_GYRO: u16 =
    bit(0, 0, false) | bit(0, 1, false) | bit(0, 2, false) | bit(1, 0, true) | bit(1, 1, false) | bit(1, 1, true) | bit(1, 2, true);
/// A: P only; B: everything (M and a damping with Rayleigh and gyroscopic
/// terms: the 5 MW examples).
const MASK_PLANE_A: u16 = bit(0, 0, false) | bit(0, 1, false) | bit(0, 2, false) | 0b111111 << 6;
const MASK_FULL: u16 = 0xfff;
const MASKS: [u16; 3] = [MASK_GYRO, MASK_PLANE_A, MASK_FULL];

/// Two matrices with the node-block structure, for `y += A x + B z` in one
/// pass over the node blocks (the Newmark right-hand side `M u₁ + D u₂`),
/// by node-block columns: each x_h, z_h is loaded and permuted once for
/// the three blocks (h−1, h), (h, h), (h+1, h) it multiplies.
#[derive(Debug, Clone)]
pub struct NodalPair {
    n: usize,
    /// The halves stored (a [`MASKS`] entry).
    mask: u16,
    /// Per node-block column: the halves of the mask by slot, matrix, half
    /// (P, Q), two vectors each, then the torsion entries (A's slots 0..3,
    /// B's, 0, 0).
    cols: Vec<V4>,
    /// Diagonals of A and B on the tail DOFs.
    tail: Vec<(f64, f64)>,
}

impl NodalPair {
    /// `None` unless both matrices have the node-block structure.
    pub fn new(a: &BandMatrix, b: &BandMatrix) -> Option<NodalPair> {
        let lay = Layout::of(&[a, b])?;
        let g_n = lay.groups;
        // blocks[h][m][k]: block slot k of matrix m in column h.
        let blocks: Vec<[[(Blk, f64); 3]; 2]> = (0..g_n)
            .map(|h| {
                [a, b].map(|mat| {
                    [0, 1, 2].map(|k| match (h + k).checked_sub(1).filter(|&g| g < g_n) {
                        Some(g) => block(mat, g, h),
                        None => (ZERO, 0.0),
                    })
                })
            })
            .collect();
        let mut used = 0u16;
        for col in &blocks {
            for (m, mat) in col.iter().enumerate() {
                for (k, (blk, _)) in mat.iter().enumerate() {
                    for (q, perm) in [(false, [P1, P2]), (true, [Q1, Q2])] {
                        if half(blk, perm).iter().flatten().any(|&v| v != 0.0) {
                            used |= bit(m, k, q);
                        }
                    }
                }
            }
        }
        let mask = *MASKS.iter().find(|&&m| m & used == used).expect("MASK_FULL covers all");
        let mut cols = Vec::new();
        for col in &blocks {
            // In the kernel's order: slot, then matrix, then half.
            for k in 0..3 {
                for (m, mat) in col.iter().enumerate() {
                    for (q, perm) in [(false, [P1, P2]), (true, [Q1, Q2])] {
                        if mask & bit(m, k, q) != 0 {
                            cols.extend(half(&mat[k].0, perm));
                        }
                    }
                }
            }
            let t = |m: usize, k: usize| col[m][k].1;
            cols.push([t(0, 0), t(0, 1), t(0, 2), t(1, 0)]);
            cols.push([t(1, 1), t(1, 2), 0.0, 0.0]);
        }
        let tail = lay.tail().map(|i| (a.get(i, i), b.get(i, i))).collect();
        Some(NodalPair { n: lay.n, mask, cols, tail })
    }

    /// `y += A x + B z`.
    #[inline]
    pub fn mul_add2(&self, x: &[f64], z: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.n && z.len() == self.n && y.len() == self.n, "vectors of the wrong length");
        nodal_mul_add2(self, x, z, y);
    }
}

#[inline(always)]
fn perm(x: &V4, p: [usize; FAM]) -> V4 {
    [x[p[0]], x[p[1]], x[p[2]], x[p[3]]]
}

#[inline(always)]
fn mul(a: &V4, b: &V4) -> V4 {
    let mut s = [0.0; FAM];
    for r in 0..FAM {
        s[r] = a[r] * b[r];
    }
    s
}

/// x of a node block permuted for the two halves: (P₁, P₂, Q₁, Q₂).
#[inline(always)]
fn perms(x: &V4) -> [V4; 4] {
    [perm(x, P1), perm(x, P2), perm(x, Q1), perm(x, Q2)]
}

/// `Σ` over the halves of block slot k of matrix m in MASK: each half
/// `v₁ ⊙ x₁ + v₂ ⊙ x₂`, P before Q. `at` is the next vector of the
/// column's data, advanced past what is read.
#[inline(always)]
fn slot<const MASK: u16>(m: usize, k: usize, d: &[V4], at: &mut usize, px: &[V4; 4]) -> V4 {
    let mut s = [0.0; FAM];
    let mut first = true;
    for q in [false, true] {
        if MASK & bit(m, k, q) != 0 {
            let i = 2 * q as usize;
            let h = add(&mul(&d[*at], &px[i]), &mul(&d[*at + 1], &px[i + 1]));
            s = if first { h } else { add(&s, &h) };
            first = false;
            *at += 2;
        }
    }
    s
}

#[inline(always)]
fn add_to(y: &mut [f64], g: usize, (s, st): (V4, f64)) {
    let yy: &mut [f64; NODE] = (&mut y[g * NODE..(g + 1) * NODE]).try_into().expect("a node block");
    for r in 0..FAM {
        yy[r] += s[r];
    }
    yy[FAM] += st;
}

#[inline(always)]
fn add5((a, at): (V4, f64), (b, bt): (V4, f64)) -> (V4, f64) {
    (add(&a, &b), at + bt)
}

/// Column h's contributions `A_k x_h + B_k z_h` (bending, torsion) to the
/// node blocks h − 1, h, h + 1 (k = 0, 1, 2).
#[inline(always)]
fn pair_col<const MASK: u16>(d: &[V4], x: &[f64], z: &[f64], h: usize) -> [(V4, f64); 3] {
    let xs: &[f64; NODE] = x[h * NODE..(h + 1) * NODE].try_into().expect("a node block");
    let zs: &[f64; NODE] = z[h * NODE..(h + 1) * NODE].try_into().expect("a node block");
    let (px, pz) = (perms(&load4(xs, 0)), perms(&load4(zs, 0)));
    let mut at = 0;
    let mut t = [([0.0; FAM], 0.0); 3];
    for (k, tk) in t.iter_mut().enumerate() {
        let sa = slot::<MASK>(0, k, d, &mut at, &px);
        let sb = slot::<MASK>(1, k, d, &mut at, &pz);
        tk.0 = add(&sa, &sb);
    }
    let (t0, t1) = (&d[at], &d[at + 1]);
    let (xt, zt) = (xs[FAM], zs[FAM]);
    t[0].1 = t0[0] * xt + t0[3] * zt;
    t[1].1 = t0[1] * xt + t1[0] * zt;
    t[2].1 = t0[2] * xt + t1[1] * zt;
    t
}

#[inline(always)]
fn mul_add2_masked<const MASK: u16>(p: &NodalPair, x: &[f64], z: &[f64], y: &mut [f64]) {
    let stride = 2 * MASK.count_ones() as usize + 2;
    let g_n = p.cols.len() / stride;
    if g_n > 0 {
        // Running sums of node blocks h − 1 and h from the columns so far;
        // block h − 1 is complete once column h has added to it.
        let [_, t1, t2] = pair_col::<MASK>(&p.cols[..stride], x, z, 0);
        let (mut prev, mut cur) = (t1, t2);
        for h in 1..g_n {
            let [t0, t1, t2] = pair_col::<MASK>(&p.cols[h * stride..(h + 1) * stride], x, z, h);
            add_to(y, h - 1, add5(prev, t0));
            (prev, cur) = (add5(cur, t1), t2);
        }
        add_to(y, g_n - 1, prev);
    }
    let tail = g_n * NODE;
    for (i, &(a, b)) in p.tail.iter().enumerate() {
        let i = tail + i;
        y[i] += a * x[i] + b * z[i];
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2", "x86_64+avx2"))]
fn nodal_mul_add2(p: &NodalPair, x: &[f64], z: &[f64], y: &mut [f64]) {
    match p.mask {
        MASK_GYRO => mul_add2_masked::<MASK_GYRO>(p, x, z, y),
        MASK_PLANE_A => mul_add2_masked::<MASK_PLANE_A>(p, x, z, y),
        _ => mul_add2_masked::<MASK_FULL>(p, x, z, y),
    }
}

/// The step's factorisation: node blocks where the matrix has their
/// structure, else the band LU.
#[derive(Debug, Clone)]
pub enum SystemLu {
    Nodal(NodalLu),
    Band(BandLu),
}

impl SystemLu {
    pub fn new(a: &BandMatrix) -> Result<SystemLu, String> {
        match NodalLu::new(a) {
            Some(lu) => Ok(SystemLu::Nodal(lu)),
            None => a.lu().map(SystemLu::Band),
        }
    }

    pub fn is_nodal(&self) -> bool {
        matches!(self, SystemLu::Nodal(_))
    }

    #[inline]
    pub fn solve_in_place(&self, b: &mut [f64]) {
        match self {
            SystemLu::Nodal(lu) => lu.solve_in_place(b),
            SystemLu::Band(lu) => lu.solve_in_place(b),
        }
    }
}

/// `y += A x + B z` by node blocks where both matrices have their
/// structure, else by diagonals.
#[derive(Debug, Clone)]
pub enum SystemPair {
    Nodal(NodalPair),
    Diagonal(DiagonalPair),
}

impl SystemPair {
    pub fn new(a: &BandMatrix, b: &BandMatrix) -> SystemPair {
        match NodalPair::new(a, b) {
            Some(p) => SystemPair::Nodal(p),
            None => SystemPair::Diagonal(DiagonalPair::from_bands(a, b)),
        }
    }

    pub fn is_nodal(&self) -> bool {
        matches!(self, SystemPair::Nodal(_))
    }

    /// `y += A x + B z`; `work` (2n values) serves the diagonal form only.
    #[inline]
    pub fn mul_add2(&self, x: &[f64], z: &[f64], y: &mut [f64], work: &mut [f64]) {
        match self {
            SystemPair::Nodal(p) => p.mul_add2(x, z, y),
            SystemPair::Diagonal(p) => p.mul_add2(x, z, y, work),
        }
    }
}

// The band's half-width covers two node blocks: the structure checked above
// always fits in it.
const _: () = assert!(2 * NODE - 1 <= BW);

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::Solve;

    /// Deterministic xorshift64* numbers in [-1, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
            (r >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn vec(&mut self, n: usize) -> Vec<f64> {
            (0..n).map(|_| self.next()).collect()
        }
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
    }

    fn dense(b: &BandMatrix) -> faer::Mat<f64> {
        faer::Mat::from_fn(b.n, b.n, |i, j| b.get(i, j))
    }

    /// The oracle: faer's partial-pivoting dense LU.
    fn dense_solve(a: &BandMatrix, rhs: &[f64]) -> Vec<f64> {
        let mut b = faer::Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        dense(a).partial_piv_lu().solve_in_place(&mut b);
        (0..rhs.len()).map(|i| b[(i, 0)]).collect()
    }

    /// `f − A x` to about one rounding of the result (products by fma
    /// TwoProduct, sums compensated): double-double residuals.
    fn residual_dd(a: &faer::Mat<f64>, x: &[f64], f: &[f64]) -> Vec<f64> {
        (0..a.nrows())
            .map(|i| {
                let (mut s, mut c) = (f[i], 0.0_f64);
                for j in 0..a.ncols() {
                    let p = -a[(i, j)] * x[j];
                    let pe = (-a[(i, j)]).mul_add(x[j], -p);
                    let t = s + p;
                    let bp = t - s;
                    c += ((s - (t - bp)) + (p - bp)) + pe;
                    s = t;
                }
                s + c
            })
            .collect()
    }

    /// The solution to about ε: dense LU and iterative refinement with
    /// double-double residuals, independent of either LU's rounding.
    fn refined_solve(a: &BandMatrix, f: &[f64]) -> Vec<f64> {
        let ad = dense(a);
        let mut x = dense_solve(a, f);
        for _ in 0..5 {
            let d = dense_solve(a, &residual_dd(&ad, &x, f));
            x.iter_mut().zip(&d).for_each(|(xi, di)| *xi += di);
        }
        x
    }

    fn nodal_solve_of(a: &BandMatrix, rhs: &[f64]) -> Vec<f64> {
        let lu = NodalLu::new(a).expect("node-block structure");
        let mut x = rhs.to_vec();
        lu.solve_in_place(&mut x);
        x
    }

    /// `y + A x + B z` against dense row sums: the error relative to
    /// Σ|a_ij x_j| + Σ|b_ij z_j| + |y_i|, the scale of its rounding.
    fn pair_error(a: &BandMatrix, b: &BandMatrix, x: &[f64], z: &[f64], y0: &[f64]) -> f64 {
        let n = a.n;
        let mut got = y0.to_vec();
        NodalPair::new(a, b).expect("node-block structure").mul_add2(x, z, &mut got);
        let (mut worst, mut scale) = (0.0_f64, 0.0_f64);
        for i in 0..n {
            let (mut want, mut s) = (y0[i], y0[i].abs());
            for j in 0..n {
                want += a.get(i, j) * x[j] + b.get(i, j) * z[j];
                s += (a.get(i, j) * x[j]).abs() + (b.get(i, j) * z[j]).abs();
            }
            worst = worst.max((got[i] - want).abs());
            scale = scale.max(s);
        }
        worst / scale
    }

    /// A random matrix with the node-block structure: `groups` node blocks,
    /// chains broken where `joined` says no, `tail` diagonal DOFs. Symmetric
    /// positive definite and diagonally dominant plus a skew part
    /// (gyroscopic-like), non-symmetric overall.
    fn random_nodal(rng: &mut Rng, groups: usize, tail: usize, joined: impl Fn(usize) -> bool) -> BandMatrix {
        let n = groups * NODE + tail;
        let mut a = BandMatrix::zeros(n);
        let fam = |i: usize| i % NODE == FAM;
        for i in 0..groups * NODE {
            for j in i..((i / NODE + 2) * NODE).min(groups * NODE) {
                let (gi, gj) = (i / NODE, j / NODE);
                if fam(i) != fam(j) || (gi != gj && !joined(gi)) {
                    continue;
                }
                let (s, k) = (rng.next(), 0.3 * rng.next());
                if i == j {
                    a.add(i, i, 2.0 * (2 * NODE) as f64 + s);
                } else {
                    a.add(i, j, s + k);
                    a.add(j, i, s - k);
                }
            }
        }
        for i in groups * NODE..n {
            a.add(i, i, 1.0 + 0.5 * rng.next());
        }
        a
    }

    /// `a` with the bending halves `keep(matrix slot k, cross-plane?)` says
    /// no to set to zero (torsion and tail kept).
    fn keep_halves(a: &BandMatrix, keep: impl Fn(usize, bool) -> bool) -> BandMatrix {
        let plane = |d: usize| [0, 1, 1, 0][d];
        let mut out = a.clone();
        for (i, j, _) in a.nonzeros() {
            let (ri, rj) = (i % NODE, j % NODE);
            if i < a.n / NODE * NODE && j < a.n / NODE * NODE && ri != FAM && rj != FAM {
                // Row block g = i/5 in column block h = j/5 sits in slot g − h + 1.
                if !keep(i / NODE + 1 - j / NODE, plane(ri) != plane(rj)) {
                    out.set(i, j, 0.0);
                }
            }
        }
        out
    }

    /// Each product kernel (the masks of the bending halves stored) on
    /// matrices with its pattern, and patterns that need a wider one.
    #[test]
    fn nodal_pair_picks_the_kernel_of_the_pattern() {
        let mut rng = Rng(0xfeed);
        let p_only = |_: usize, q: bool| !q;
        let gyro = |k: usize, q: bool| q || k == 1;
        let all = |_: usize, _: bool| true;
        let p_but_diagonal = |k: usize, q: bool| !q || k == 1;
        type Keep = fn(usize, bool) -> bool;
        let cases: [(Keep, Keep, u16); 5] = [
            (p_only, gyro, MASK_GYRO),
            (p_only, p_only, MASK_PLANE_A),
            (p_only, all, MASK_PLANE_A),
            (p_but_diagonal, gyro, MASK_FULL),
            (all, all, MASK_FULL),
        ];
        for (ka, kb, mask) in cases {
            for groups in [1, 2, 9] {
                let a = keep_halves(&random_nodal(&mut rng, groups, 2, |g| g != 4), ka);
                let b = keep_halves(&random_nodal(&mut rng, groups, 2, |g| g != 4), kb);
                let p = NodalPair::new(&a, &b).expect("node-block structure");
                // One node block has no neighbours: every pattern fits the first kernel.
                assert_eq!(p.mask, if groups == 1 && mask != MASK_FULL { MASK_GYRO } else { mask }, "groups {groups}");
                let (x, z, y) = (rng.vec(a.n), rng.vec(a.n), rng.vec(a.n));
                let ep = pair_error(&a, &b, &x, &z, &y);
                assert!(ep < 1e-15, "mask {mask:#x}, groups {groups}: nodal pair product off by {ep:e}");
            }
        }
    }

    #[test]
    fn nodal_lu_matches_pivoted_dense_lu_on_random_matrices() {
        let mut rng = Rng(0x5eed_0f_b10c);
        for (groups, tail) in [(1, 0), (1, 3), (2, 0), (3, 4), (7, 1), (40, 0), (56, 2)] {
            for breaks in [0usize, 3, 7] {
                // Chains of unequal lengths, so both lanes and the
                // one-lane remainder run.
                let joined = |g: usize| breaks == 0 || (g * g + 1) % breaks != 0;
                let a = random_nodal(&mut rng, groups, tail, joined);
                let rhs = rng.vec(a.n);
                let (xn, xd) = (nodal_solve_of(&a, &rhs), dense_solve(&a, &rhs));
                let e = max_diff(&xn, &xd) / max_abs(&xd);
                // Well conditioned (diagonal dominance ≥ 2): a few tens of ε.
                assert!(e < 1e-13, "groups {groups}, tail {tail}, breaks {breaks}: nodal LU vs dense LU {e:e}");
                let b = random_nodal(&mut rng, groups, tail, joined);
                let (x, z, y) = (rng.vec(a.n), rng.vec(a.n), rng.vec(a.n));
                let ep = pair_error(&a, &b, &x, &z, &y);
                assert!(ep < 1e-14, "groups {groups}, tail {tail}: nodal pair product off by {ep:e}");
            }
        }
    }

    /// Any entry outside the structure sends the matrix to the band kernels.
    #[test]
    fn structure_violations_are_refused() {
        let mut rng = Rng(7);
        let base = random_nodal(&mut rng, 6, 3, |_| true);
        assert!(NodalLu::new(&base).is_some() && NodalPair::new(&base, &base).is_some());
        for (i, j, what) in [
            (2, 4, "bending–torsion in one node"),
            (9, 0, "torsion–bending across nodes"),
            (1, 10, "non-adjacent nodes"),
            (30, 31, "tail off-diagonal"),
            (29, 30, "node to tail"),
        ] {
            let mut a = base.clone();
            a.add(i, j, 0.25);
            assert!(NodalLu::new(&a).is_none(), "{what}: the LU must refuse");
            assert!(NodalPair::new(&a, &base).is_none() && NodalPair::new(&base, &a).is_none(), "{what}: the product must refuse");
            let sl = SystemLu::new(&a).expect("the band LU takes it");
            assert!(!sl.is_nodal());
            let rhs = rng.vec(a.n);
            let mut x = rhs.clone();
            sl.solve_in_place(&mut x);
            let xd = dense_solve(&a, &rhs);
            assert!(max_diff(&x, &xd) < 1e-13 * max_abs(&xd), "{what}: fallback solve off");
        }
        // A zero row and column (torsion of node 0): refused here, and the
        // band LU reports it.
        let mut a = base.clone();
        for (i, j) in [(4, 4), (4, 9), (9, 4)] {
            a.set(i, j, 0.0);
        }
        assert!(NodalLu::new(&a).is_none());
        assert!(SystemLu::new(&a).is_err());
    }

    /// The assembled Newmark matrices of every model: all have the
    /// structure, and solve and product agree with the dense oracle.
    #[test]
    fn nodal_kernels_on_every_model() {
        use crate::assembly::{Assembly, OperatingPoint};
        use crate::elements::bearing::BearingKind;
        use crate::model::Model;
        let mut models = vec![("default".to_string(), Model::paper_default())];
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/models");
        let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        files.sort();
        for f in files {
            if f.extension().is_some_and(|x| x == "json") {
                let m = Model::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
                models.push((f.file_name().unwrap().to_string_lossy().into_owned(), m));
            }
        }
        let mut rng = Rng(99);
        let mut checked = 0;
        for (name, model) in &models {
            let asm = Assembly::new(model).unwrap();
            for kind in [BearingKind::Roller, BearingKind::Journal] {
                let speed = model.rated_input_speed_rad_s.unwrap_or(100.0);
                let Ok((sys, f)) = asm.linear_system(&OperatingPoint::new(speed, 100.0, kind)) else { continue };
                for dt in [1e-5, 1e-3] {
                    let (a0, a1) = (4.0 / (dt * dt), 2.0 / dt);
                    let eff = sys.k0.add_scaled(a0, &sys.m).add_scaled(a1, &sys.d);
                    for (what, rhs) in [("random", rng.vec(eff.n)), ("load", f.clone())] {
                        let (xn, xd, xr) = (nodal_solve_of(&eff, &rhs), dense_solve(&eff, &rhs), refined_solve(&eff, &rhs));
                        let mut xb = rhs.clone();
                        eff.lu().unwrap().solve_in_place(&mut xb);
                        let rel = |x: &[f64], y: &[f64]| max_diff(x, y) / max_abs(y);
                        let (e, er, eb) = (rel(&xn, &xd), rel(&xn, &xr), rel(&xb, &xr));
                        println!("{name} {kind:?} dt {dt:e} {what}: nodal LU vs dense LU {e:.2e}, vs refined {er:.2e} (band LU vs refined {eb:.2e})");
                        // The band LU's bound against faer (tests/newmark.rs).
                        assert!(er < 1e-12, "{name} {kind:?} dt {dt:e} {what}: nodal LU vs refined {er:e}");
                    }
                }
                // M and D: the default model's gyroscopic D without Rayleigh
                // damping, the 5 MW examples' with it.
                let md = NodalPair::new(&sys.m, &sys.d).expect("node blocks").mask;
                let want = if name.starts_with("nrel5mw") { MASK_PLANE_A } else { MASK_GYRO };
                assert_eq!(md, want, "{name} {kind:?}: M, D stored as {md:#x}");
                for (a, b) in [(&sys.m, &sys.d), (&sys.k0, &sys.d)] {
                    let (x, z, y) = (rng.vec(a.n), rng.vec(a.n), rng.vec(a.n));
                    let ep = pair_error(a, b, &x, &z, &y);
                    assert!(ep < 1e-14, "{name} {kind:?}: nodal pair product off by {ep:e}");
                }
                checked += 1;
            }
        }
        assert!(checked >= models.len(), "every model at least with roller bearings ({checked} systems)");
    }
}
