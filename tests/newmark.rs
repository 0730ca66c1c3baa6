//! Newmark average-acceleration integration (SPEC §7): the banded LU kernel
//! against a pivoted dense LU, conservation of the quadratic energy of an
//! undamped linear system, the closed-form period elongation of the single
//! oscillator, the Sherman–Morrison mesh update against a fresh dense solve
//! of the time-varying effective matrix, the consistent initial
//! acceleration, and the static start as an equilibrium.

use drivetrain::analysis::newmark::{LinearSystem, Scratch, State};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{dof_index, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::elements::dof;
use drivetrain::linalg::banded::{BandMatrix, DiagonalPair, BW};
use drivetrain::model::Model;
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::sync::Arc;

// ---------------------------------------------------------------- helpers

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

fn dense(b: &BandMatrix) -> Mat<f64> {
    Mat::from_fn(b.n, b.n, |i, j| b.get(i, j))
}

fn matvec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows()).map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum()).collect()
}

/// Pivoted dense LU solve (the oracle).
fn dense_solve(a: &Mat<f64>, rhs: &[f64]) -> Vec<f64> {
    let mut b = Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
    a.partial_piv_lu().solve_in_place(&mut b);
    (0..rhs.len()).map(|i| b[(i, 0)]).collect()
}

/// `f − A x` accurate to about one rounding of the result: each product by
/// fma (TwoProduct) and the sum compensated (TwoSum), i.e. double-double.
fn residual_dd(a: &Mat<f64>, x: &[f64], f: &[f64]) -> Vec<f64> {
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

/// The solution of A x = f to about ε in every well-determined component:
/// dense LU plus iterative refinement with double-double residuals. An
/// oracle independent of the rounding of both LUs under test.
fn refined_solve(a: &Mat<f64>, f: &[f64]) -> Vec<f64> {
    let mut x = dense_solve(a, f);
    for _ in 0..5 {
        let d = dense_solve(a, &residual_dd(a, &x, f));
        for (xi, di) in x.iter_mut().zip(&d) {
            *xi += di;
        }
    }
    x
}

fn default_asm() -> Arc<Assembly> {
    Arc::new(Assembly::new(&Model::paper_default()).expect("default model"))
}

/// Adds `s · h hᵀ` of each mesh (with its own coefficient) to a dense matrix.
fn add_mesh_dense(a: &mut Mat<f64>, sys: &LinearSystem, coef: &[f64]) {
    for (mt, &s) in sys.meshes.iter().zip(coef) {
        for r in 0..10 {
            for c in 0..10 {
                a[(mt.dofs[r], mt.dofs[c])] += s * mt.h[r] * mt.h[c];
            }
        }
    }
}

/// The load the simulator applies at input-shaft angle `phi`: the constant
/// part plus the unbalance forces `U Ω_s² (cos θ, sin θ)`, `θ = φ_u + η φ`
/// (SPEC §3), written out independently of `Simulator::load_at`.
fn load_at(asm: &Assembly, f_const: &[f64], speed: f64, phi: f64) -> Vec<f64> {
    let mut f = f_const.to_vec();
    for u in &asm.model.unbalances {
        let eta = asm.topology.eta_of_node(u.node);
        let ws = eta * speed;
        let th = u.phase_rad + eta * phi;
        f[dof_index(u.node, dof::X)] += u.magnitude_kg_m * ws * ws * th.cos();
        f[dof_index(u.node, dof::Y)] += u.magnitude_kg_m * ws * ws * th.sin();
    }
    f
}

// ------------------------------------------------------ 1. banded LU kernel

/// Solves with the banded no-pivot LU, with faer's partial-pivoting dense
/// LU and with the refined dense solve; returns the relative differences
/// max|x_b − x_d| / max|x_d| and max|x_b − x_r| / max|x_r|.
fn band_vs_dense(a: &BandMatrix, rhs: &[f64]) -> (f64, f64) {
    let lu = a.lu().expect("banded LU");
    let mut xb = rhs.to_vec();
    lu.solve_in_place(&mut xb);
    let ad = dense(a);
    let xd = dense_solve(&ad, rhs);
    let xr = refined_solve(&ad, rhs);
    (max_diff(&xb, &xd) / max_abs(&xd), max_diff(&xb, &xr) / max_abs(&xr))
}

/// Both LUs are backward stable, so they agree to about cond·ε; 1e-12
/// (~5000 ε) is the bound for the comparison with faer's pivoted LU. A third
/// solution, refined with double-double residuals, tells which one carries
/// the difference: with the static load as right-hand side it is faer's
/// (up to 7.8e-13 off, journal, Δt = 1e-5) while the banded LU stays within
/// ~2e-15, so the banded LU is also held to 1e-12 against the refined one.
#[test]
fn banded_lu_matches_pivoted_dense_lu_on_newmark_matrices() {
    let asm = default_asm();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let op = OperatingPoint::new(100.0, 100.0, kind);
        let (sys, f) = asm.linear_system(&op).unwrap();
        for dt in [1e-5, 1e-3] {
            let (a0, a1) = (4.0 / (dt * dt), 2.0 / dt);
            let eff = sys.k0.add_scaled(a0, &sys.m).add_scaled(a1, &sys.d);
            // The effective matrix is banded as the kernel assumes.
            let dn = dense(&eff);
            let (k0d, md, dd) = (dense(&sys.k0), dense(&sys.m), dense(&sys.d));
            let de = Mat::from_fn(eff.n, eff.n, |i, j| k0d[(i, j)] + a0 * md[(i, j)] + a1 * dd[(i, j)]);
            let add_err =
                (0..eff.n).flat_map(|i| (0..eff.n).map(move |j| (i, j))).fold(0.0_f64, |m, (i, j)| m.max((dn[(i, j)] - de[(i, j)]).abs()));
            let scale = (0..eff.n).fold(0.0_f64, |m, i| m.max(dn[(i, i)].abs()));
            assert!(add_err <= 1e-15 * scale, "{kind:?} dt={dt}: add_scaled off by {add_err:e}");
            // A random right-hand side (all modes) and the static load.
            for (name, rhs) in [("random", rng.vec(eff.n)), ("static load", f.clone())] {
                assert_solve_is_full_band_sweep(&eff, &rhs);
                let (e, er) = band_vs_dense(&eff, &rhs);
                println!(
                    "banded LU, {kind:?}, dt = {dt:e}, {name}: rel. diff to faer partial-pivot LU {e:.2e}, to refined solution {er:.2e}"
                );
                assert!(e < 1e-12, "{kind:?} dt={dt} {name}: banded LU differs from dense LU by {e:e}");
                assert!(er < 1e-12, "{kind:?} dt={dt} {name}: banded LU differs from the refined solution by {er:e}");
            }
        }
        let x = rng.vec(sys.m.n);
        for (name, b) in [("M", &sys.m), ("D", &sys.d), ("K0", &sys.k0)] {
            // y += A x with y ≠ 0, against a dense matvec.
            let y0 = rng.vec(b.n);
            let bd = dense(b);
            let exact: Vec<f64> = matvec(&bd, &x).iter().zip(&y0).map(|(ax, y)| ax + y).collect();
            // Σ_j |a_ij x_j| + |y_i|: the scale of the rounding in row i.
            let abs_bd = Mat::from_fn(b.n, b.n, |i, j| bd[(i, j)].abs());
            let scale = max_abs(&matvec(&abs_bd, &x.iter().map(|v| v.abs()).collect::<Vec<_>>())) + max_abs(&y0);
            let mut yb = y0.clone();
            b.mul_add(&x, &mut yb);
            let ys = diagonal_pair_product(b, &x, &y0);
            let (eb, es) = (max_diff(&yb, &exact) / scale, max_diff(&ys, &exact) / scale);
            println!("{kind:?} {name}: BandMatrix::mul_add rel. err {eb:.2e}, DiagonalPair::mul_add2 {es:.2e}");
            // Sums of at most 19 products: a few ε of Σ|a_ij x_j|.
            assert!(eb < 1e-14 && es < 1e-14, "{kind:?} {name}: mul_add errors {eb:e} (band), {es:e} (diagonal pair)");
        }
    }
}

/// `y + A x + B x` with B = 2A through [`DiagonalPair::mul_add2`], checked
/// bit for bit against the plain row sums in ascending column order (the
/// order the integrator used before the products were vectorised), and
/// returned as `y + A x` recovered from that: (y + Ax + 2Ax) − 2Ax is not
/// exact, so the pair is also run with B = 0 for the value returned.
fn diagonal_pair_product(a: &BandMatrix, x: &[f64], y0: &[f64]) -> Vec<f64> {
    let n = a.n;
    let b = BandMatrix::zeros(n).add_scaled(2.0, a);
    let z: Vec<f64> = x.iter().map(|v| 0.5 * v - 0.25).collect();
    let mut work = vec![0.0; 2 * n];
    let mut got = y0.to_vec();
    DiagonalPair::from_bands(a, &b).mul_add2(x, &z, &mut got, &mut work);
    let row_sum =
        |m: &BandMatrix, v: &[f64], i: usize| (i.saturating_sub(BW)..=(i + BW).min(n - 1)).map(|j| m.get(i, j) * v[j]).sum::<f64>();
    for i in 0..n {
        let mut want = y0[i];
        want += row_sum(a, x, i);
        want += row_sum(&b, &z, i);
        assert_eq!(got[i].to_bits(), want.to_bits(), "row {i} of {n}: {} vs {want}", got[i]);
    }
    let mut y = y0.to_vec();
    DiagonalPair::from_bands(a, &BandMatrix::zeros(n)).mul_add2(x, x, &mut y, &mut work);
    y
}

/// The solve skips the factors' exact zeros (shorter dependency chains);
/// that must change no bit against the sweep over every band entry, which
/// is the kernel the integrator used before.
fn assert_solve_is_full_band_sweep(a: &BandMatrix, rhs: &[f64]) {
    let lu = a.lu().expect("factorises");
    let (mut x, mut y) = (rhs.to_vec(), rhs.to_vec());
    lu.solve_in_place(&mut x);
    lu.solve_in_place_full_band(&mut y);
    for (i, (p, q)) in x.iter().zip(&y).enumerate() {
        assert_eq!(p.to_bits(), q.to_bits(), "n = {}: entry {i}: {p:e} vs {q:e}", a.n);
    }
}

/// A random, non-symmetric, diagonally dominant band matrix covering the
/// full band and the short edge rows (n < 2·BW + 1 and n ≫ BW), so every
/// branch of the kernel is exercised, not only the default model's pattern.
#[test]
fn banded_kernel_on_random_full_band_matrices() {
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    for n in [1, 2, 5, BW, BW + 1, 2 * BW + 1, 40, 300] {
        let mut a = BandMatrix::zeros(n);
        for i in 0..n {
            for j in i.saturating_sub(BW)..=(i + BW).min(n - 1) {
                a.set(i, j, rng.next());
            }
            a.set(i, i, 2.0 * (2 * BW + 1) as f64 + rng.next());
        }
        let x = rng.vec(n);
        let (e, er) = band_vs_dense(&a, &x);
        assert_solve_is_full_band_sweep(&a, &x);
        // Well conditioned (diagonal dominance ≥ 2): a few tens of ε.
        assert!(e < 1e-13 && er < 1e-13, "n={n}: banded LU vs dense LU {e:e}, vs refined {er:e}");
        let exact = matvec(&dense(&a), &x);
        let mut yb = vec![0.0; n];
        a.mul_add(&x, &mut yb);
        let ys = diagonal_pair_product(&a, &x, &vec![0.0; n]);
        let s = max_abs(&exact);
        assert!(max_diff(&yb, &exact) < 1e-14 * s && max_diff(&ys, &exact) < 1e-14 * s, "n={n}: mul_add off");
        // Round trip through from_dense.
        assert_eq!(BandMatrix::from_dense(&dense(&a)).unwrap(), a);
    }
}

// ------------------------------------------------- 2. energy conservation

/// E = ½vᵀMv + ½qᵀ(K₀ + k h hᵀ)q.
fn energy(sys: &LinearSystem, k: &[f64], q: &[f64], v: &[f64]) -> f64 {
    let n = sys.n();
    let (mut mv, mut kq) = (vec![0.0; n], vec![0.0; n]);
    sys.m.mul_add(v, &mut mv);
    sys.k0.mul_add(q, &mut kq);
    let mut e = 0.5 * v.iter().zip(&mv).map(|(a, b)| a * b).sum::<f64>() + 0.5 * q.iter().zip(&kq).map(|(a, b)| a * b).sum::<f64>();
    for (mt, &km) in sys.meshes.iter().zip(k) {
        let d: f64 = (0..10).map(|j| mt.h[j] * q[mt.dofs[j]]).sum();
        e += 0.5 * km * d * d;
    }
    e
}

/// Undamped, non-rotating, constant stiffness, no load: the average-
/// acceleration rule is the trapezoidal rule on (q, v), which conserves the
/// quadratic energy exactly in exact arithmetic (q_{n+1} − q_n = Δt/2 ·
/// (v_n + v_{n+1}), M(v_{n+1} − v_n) = −Δt/2 · K(q_n + q_{n+1}), so
/// ΔE = ½(v_{n+1}+v_n)ᵀM(v_{n+1}−v_n) + ½(q_{n+1}+q_n)ᵀK(q_{n+1}−q_n) = 0).
/// What remains is round-off: 1e-9 after 1e5 steps is ~1e-14 per step,
/// ample for ε-level rounding random-walking, far below any real damping
/// (the default model's smallest log dec, 1e-5, loses ~1e-3 of E here).
#[test]
fn undamped_constant_stiffness_conserves_energy() {
    let mut model = Model::paper_default();
    for b in &mut model.bearings {
        let l = b.linear.as_mut().unwrap();
        (l.cxx_n_s_m, l.cxy_n_s_m, l.cyx_n_s_m, l.cyy_n_s_m) = (0.0, 0.0, 0.0, 0.0);
    }
    for t in &mut model.torsional_supports {
        t.damping_n_m_s_rad = 0.0;
    }
    for m in &mut model.meshes {
        m.damping_n_s_m = 0.0;
    }
    let asm = Assembly::new(&model).unwrap();
    let op = OperatingPoint::new(0.0, 0.0, BearingKind::Roller);
    let (sys, f_static) = asm.linear_system(&op).unwrap();
    assert!((0..sys.n()).all(|i| (0..sys.n()).all(|j| sys.d.get(i, j) == 0.0)), "D must vanish: no damping, no speed");
    let n = sys.n();
    let k: Vec<f64> = asm.meshes.iter().map(|m| m.k_mean).collect();
    let zero = vec![0.0; n];

    // Initial conditions: (a) a random displacement and velocity (every
    // mode, up to ωΔt ≫ 1), (b) release from the static deflection under
    // gravity and torque (mostly the low modes).
    let mut rng = Rng(42);
    let mut kfull = dense(&sys.k0);
    add_mesh_dense(&mut kfull, &sys, &k);
    let q_static = dense_solve(&kfull, &f_static);
    let starts: Vec<(&str, Vec<f64>, Vec<f64>)> = vec![
        ("random", rng.vec(n).iter().map(|x| 1e-5 * x).collect(), rng.vec(n).iter().map(|x| 1e-3 * x).collect()),
        ("static release", q_static.clone(), zero.clone()),
    ];
    for (name, q0, v0) in &starts {
        for (dt, steps) in [(1e-5, 100_000), (1e-3, 100_000)] {
            let fac = sys.factorise(dt).unwrap();
            let a = sys.initial_acceleration(q0, v0, &k, &zero).unwrap();
            let mut s = State { t: 0.0, q: q0.clone(), v: v0.clone(), a };
            let mut scratch = Scratch::new(n, sys.meshes.len());
            let e0 = energy(&sys, &k, &s.q, &s.v);
            let mut worst = 0.0_f64;
            for i in 1..=steps {
                sys.step(&fac, &mut s, &zero, &k, &mut scratch);
                if i % 100 == 0 {
                    worst = worst.max((energy(&sys, &k, &s.q, &s.v) - e0).abs() / e0);
                }
            }
            let end = (energy(&sys, &k, &s.q, &s.v) - e0).abs() / e0;
            // The motion must actually have happened (energy moved between
            // kinetic and potential), or conservation is vacuous.
            let ke: f64 = {
                let mut mv = vec![0.0; n];
                sys.m.mul_add(&s.v, &mut mv);
                0.5 * s.v.iter().zip(&mv).map(|(a, b)| a * b).sum::<f64>()
            };
            println!(
                "energy, {name}, dt = {dt:e}, {steps} steps: |ΔE|/E max {worst:.2e}, end {end:.2e}; kinetic share at end {:.3}",
                ke / e0
            );
            assert!(ke > 1e-3 * e0, "{name} dt={dt}: no motion (kinetic share {})", ke / e0);
            assert!(worst < 1e-9 && end < 1e-9, "{name} dt={dt}: energy drift {worst:e} (end {end:e})");
        }
    }
}

// --------------------------------------------- 3. single-DOF oscillator

fn sdof(omega: f64) -> LinearSystem {
    let mut m = BandMatrix::zeros(1);
    m.set(0, 0, 1.0);
    let mut k0 = BandMatrix::zeros(1);
    k0.set(0, 0, omega * omega);
    LinearSystem { m, d: BandMatrix::zeros(1), k0, meshes: vec![] }
}

/// Root of the cubic through four equally spaced samples y[0..4] at
/// abscissae 0, 1, 2, 3, lying in [1, 2] (where the sign changes), by Newton
/// from the linear guess. For a sampled sinusoid the linear interpolant's
/// error is O(h³) even at the zero (no curvature there); the cubic's is O(h⁵).
fn cubic_root(y: [f64; 4]) -> f64 {
    let p = |x: f64| -> (f64, f64) {
        // Lagrange basis on 0, 1, 2, 3.
        let l = [
            -(x - 1.0) * (x - 2.0) * (x - 3.0) / 6.0,
            x * (x - 2.0) * (x - 3.0) / 2.0,
            -x * (x - 1.0) * (x - 3.0) / 2.0,
            x * (x - 1.0) * (x - 2.0) / 6.0,
        ];
        let dl = [
            -((x - 2.0) * (x - 3.0) + (x - 1.0) * (x - 3.0) + (x - 1.0) * (x - 2.0)) / 6.0,
            ((x - 2.0) * (x - 3.0) + x * (x - 3.0) + x * (x - 2.0)) / 2.0,
            -((x - 1.0) * (x - 3.0) + x * (x - 3.0) + x * (x - 1.0)) / 2.0,
            ((x - 1.0) * (x - 2.0) + x * (x - 2.0) + x * (x - 1.0)) / 6.0,
        ];
        ((0..4).map(|i| l[i] * y[i]).sum(), (0..4).map(|i| dl[i] * y[i]).sum())
    };
    let mut x = 1.0 + y[1] / (y[1] - y[2]);
    for _ in 0..20 {
        let (v, d) = p(x);
        x -= v / d;
    }
    x
}

/// Average acceleration on q'' + ω²q = 0 from q = 1, q' = 0 gives exactly
/// q_n = cos(n ω̄ Δt) with tan(ω̄Δt/2) = ωΔt/2 (the amplification matrix is
/// the Cayley transform: unit modulus, phase 2 atan(ωΔt/2)), so the period
/// is elongated by T̄/T = ωΔt / (2 atan(ωΔt/2)) ≈ 1 + (ωΔt)²/12 and the
/// amplitude √(q² + (q'/ω)²) stays 1.
/// Tolerances: the period comes from the first and last zero crossing over
/// 8e3 to 1.5e5 periods, each crossing located by the cubic to better than
/// 1e-3 of a step even at 1 rad per step, so 1e-6 of T̄ is an honest bound
/// (measured 6e-15 to 2e-9). The samples follow cos(nω̄Δt) up to the phase
/// round-off, ~ε per step over 1e6 steps: 1e-8. The amplitude is conserved
/// to round-off: 1e-10.
#[test]
fn single_oscillator_period_elongation_and_no_numerical_damping() {
    let omega = 2.0 * std::f64::consts::PI * 10.0;
    let t_exact = 2.0 * std::f64::consts::PI / omega;
    for wdt in [0.05, 0.2, 0.5, 1.0] {
        let dt = wdt / omega;
        let sys = sdof(omega);
        let fac = sys.factorise(dt).unwrap();
        let a = sys.initial_acceleration(&[1.0], &[0.0], &[], &[0.0]).unwrap();
        assert!((a[0] + omega * omega).abs() < 1e-12 * omega * omega, "initial acceleration {}", a[0]);
        let mut s = State { t: 0.0, q: vec![1.0], v: vec![0.0], a };
        let mut scratch = Scratch::new(1, 0);
        let steps = 1_000_000usize;
        let mut q = Vec::with_capacity(steps + 1);
        q.push(1.0);
        let mut amp_err = 0.0_f64;
        for _ in 0..steps {
            sys.step(&fac, &mut s, &[0.0], &[], &mut scratch);
            q.push(s.q[0]);
            amp_err = amp_err.max(((s.q[0] * s.q[0] + (s.v[0] / omega).powi(2)).sqrt() - 1.0).abs());
        }
        // Zero crossings (in steps), located by the cubic through q[i-1..=i+2].
        let mut crossings = Vec::new();
        for i in 1..steps - 2 {
            if q[i] != 0.0 && q[i].signum() != q[i + 1].signum() {
                crossings.push((i - 1) as f64 + cubic_root([q[i - 1], q[i], q[i + 1], q[i + 2]]));
            }
        }
        let half_periods = (crossings.len() - 1) as f64;
        let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / half_periods * dt;
        let t_bar = t_exact * wdt / (2.0 * (wdt / 2.0).atan());
        let err = (period - t_bar).abs() / t_bar;
        // Sample by sample against the closed form q_n = cos(n ω̄Δt).
        let wbar_dt = 2.0 * (wdt / 2.0).atan();
        let closed = q.iter().enumerate().fold(0.0_f64, |m, (i, &qi)| m.max((qi - (i as f64 * wbar_dt).cos()).abs()));
        println!(
            "ωΔt = {wdt}: {} half periods, T̄/T measured {:.10}, closed form {:.10} (≈ 1 + (ωΔt)²/12 = {:.10}); rel. period error {err:.2e}, max|q_n − cos(nω̄Δt)| {closed:.2e}, amplitude error {amp_err:.2e}",
            crossings.len() - 1,
            period / t_exact,
            t_bar / t_exact,
            1.0 + wdt * wdt / 12.0
        );
        assert!(err < 1e-6, "ωΔt={wdt}: period {period} vs T̄ {t_bar}: {err:e}");
        // Phase round-off grows at most linearly, ~ε per step (and cos of an
        // argument up to 1e6 rad is itself good to ~1e-10): 1e-8 over 1e6 steps.
        assert!(closed < 1e-8, "ωΔt={wdt}: the samples leave cos(n ω̄Δt) by {closed:e}");
        // The elongation itself is resolved: measured − T agrees with T̄ − T
        // to 1e-6 T while T̄ − T is ≥ 2e-4 T, so an exact-period integrator
        // (or the wrong elongation) fails.
        let elong = period / t_exact - 1.0;
        let predicted = t_bar / t_exact - 1.0;
        assert!(predicted > 2e-4 && (elong - predicted).abs() < 1e-6 * t_bar / t_exact, "ωΔt={wdt}: elongation {elong} vs {predicted}");
        assert!(amp_err < 1e-10, "ωΔt={wdt}: amplitude drifts by {amp_err:e}");
    }
}

// ----------------------------------------- 4. Sherman–Morrison mesh update

/// Each step of the simulator solves (Â₀ + (k(t) + a₁c_m) h hᵀ) q_{n+1} = R
/// by Sherman–Morrison on the once-factorised banded Â₀. Here every step is
/// redone with a fresh pivoted dense LU of the full time-varying matrix and
/// the right-hand side rebuilt from its definition
/// R = f(t_{n+1}) + M(a₀q + a₂v + a) + D(a₁q + v) + c_m h hᵀ(a₁q + v).
/// Sherman–Morrison is exact, so the two differ by solver round-off only:
/// cond·ε with the mesh term (k ≈ 1e9 N/m against a₀M ≈ 4e10 kg/s²) barely
/// changing the conditioning; 1e-10 of max|q| leaves three or more orders.
///
/// The 5 MW example has three meshes, so its steps take the Woodbury path
/// (an r × r system per step) rather than Sherman–Morrison: the same dense
/// check covers it, at its rated point (1.267 rad/s, 4.18 MN·m).
#[test]
fn sherman_morrison_step_equals_dense_solve_of_time_varying_matrix() {
    let nrel = Model::from_json(include_str!("../models/nrel5mw_parallel.json")).expect("5 MW model");
    let cases = [
        (default_asm(), 100.0, 100.0, 1e-5, BearingKind::Roller),
        (default_asm(), 100.0, 100.0, 1e-5, BearingKind::Journal),
        (Arc::new(Assembly::new(&nrel).expect("5 MW assembly")), 1.267, 4.18e6, 4e-5, BearingKind::Roller),
    ];
    for (asm, speed, torque, dt, kind) in cases {
        let op = OperatingPoint::new(speed, torque, kind);
        let r_meshes = asm.meshes.len();
        let mut sim = Simulator::new(asm.clone(), op, dt, MeshModel::Cai, InitialCondition::Steady).unwrap();
        let (_, f_const) = asm.linear_system(&op).unwrap();
        let sys = sim.system().clone();
        let (a0, a1, a2) = (4.0 / (dt * dt), 2.0 / dt, 4.0 / dt);
        let (m, d) = (dense(&sys.m), dense(&sys.d));
        let mut a_hat0 = dense(&sys.k0);
        for i in 0..sys.n() {
            for j in 0..sys.n() {
                a_hat0[(i, j)] += a0 * m[(i, j)] + a1 * d[(i, j)];
            }
        }
        let n = sys.n();
        let (mut worst, mut q_scale) = (0.0_f64, 0.0_f64);
        let (mut k_min, mut k_max) = (f64::INFINITY, 0.0_f64);
        for _ in 0..2000 {
            let prev = sim.state.clone();
            sim.step();
            let k = sim.mesh_stiffness();
            k_min = k_min.min(k[r_meshes - 1]);
            k_max = k_max.max(k[r_meshes - 1]);
            let f = load_at(&asm, &f_const, op.speed_rad_s, sim.phase);
            let u1: Vec<f64> = (0..n).map(|i| a0 * prev.q[i] + a2 * prev.v[i] + prev.a[i]).collect();
            let u2: Vec<f64> = (0..n).map(|i| a1 * prev.q[i] + prev.v[i]).collect();
            let (mu1, du2) = (matvec(&m, &u1), matvec(&d, &u2));
            let mut r: Vec<f64> = (0..n).map(|i| f[i] + mu1[i] + du2[i]).collect();
            for mt in &sys.meshes {
                let hu: f64 = (0..10).map(|j| mt.h[j] * u2[mt.dofs[j]]).sum();
                for j in 0..10 {
                    r[mt.dofs[j]] += mt.damping * hu * mt.h[j];
                }
            }
            let mut a_full = a_hat0.clone();
            let coef: Vec<f64> = sys.meshes.iter().zip(&k).map(|(mt, &km)| km + a1 * mt.damping).collect();
            add_mesh_dense(&mut a_full, &sys, &coef);
            let q_dense = dense_solve(&a_full, &r);
            q_scale = q_scale.max(max_abs(&q_dense));
            worst = worst.max(max_diff(&q_dense, &sim.state.q));
        }
        let rel = worst / q_scale;
        println!(
            "Sherman–Morrison/Woodbury ({r_meshes} meshes) vs dense LU, {kind:?}, 2000 steps: max|Δq| / max|q| = {rel:.2e} (last mesh's k from {k_min:.4e} to {k_max:.4e} N/m)"
        );
        // The run must actually see the time-varying stiffness.
        assert!(k_max > 1.05 * k_min, "{kind:?}: mesh stiffness did not vary ({k_min} .. {k_max})");
        assert!(rel < 1e-10, "{kind:?}, {r_meshes} meshes: the rank-r step differs from the dense solve by {rel:e}");
    }
}

// ------------------------------------------------ 5. initial acceleration

/// At t₀ the steady start's q'' must satisfy M q'' + D q' + K(t₀) q = f(t₀)
/// with K(t₀) = K₀ + k_Cai(0) h hᵀ and mesh damping c_m h hᵀ q'. The residual
/// is evaluated with dense products, independently of the library's
/// `initial_acceleration`. The terms are of the size of f (K q ≈ f), so
/// round-off of one 280-DOF solve leaves ~1e-14 of max|f|: 1e-10 is safe.
/// Also checks that the time-integration matrices are the assembly's at
/// the operating point: M, D + c_m h hᵀ, K₀ + k_mean h hᵀ equal `system_at`.
#[test]
fn steady_start_acceleration_satisfies_equation_of_motion() {
    let asm = default_asm();
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let op = OperatingPoint::new(100.0, 100.0, kind);
        let sim = Simulator::new(asm.clone(), op, 1e-5, MeshModel::Cai, InitialCondition::Steady).unwrap();
        let sys = sim.system();
        let (_, f_const) = asm.linear_system(&op).unwrap();

        let full = asm.system_at(&op).unwrap();
        let mut k_mean = dense(&sys.k0);
        add_mesh_dense(&mut k_mean, sys, &asm.meshes.iter().map(|m| m.k_mean).collect::<Vec<_>>());
        let mut d_mesh = dense(&sys.d);
        add_mesh_dense(&mut d_mesh, sys, &sys.meshes.iter().map(|m| m.damping).collect::<Vec<_>>());
        let n = sys.n();
        let rel_diff = |a: &Mat<f64>, b: &Mat<f64>| {
            let s = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(0.0_f64, |m, (i, j)| m.max(b[(i, j)].abs()));
            (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(0.0_f64, |m, (i, j)| m.max((a[(i, j)] - b[(i, j)]).abs())) / s
        };
        let (em, ed, ek) = (rel_diff(&dense(&sys.m), &full.m), rel_diff(&d_mesh, &full.d), rel_diff(&k_mean, &full.k));
        println!("{kind:?}: linear_system vs system_at: M {em:.1e}, D {ed:.1e}, K {ek:.1e}");
        assert!(
            em == 0.0 && ed < 1e-14 && ek < 1e-14,
            "{kind:?}: time-integration matrices differ from the assembly's: M {em}, D {ed}, K {ek}"
        );

        let s = &sim.state;
        assert!(sim.phase == 0.0 && s.t == 0.0);
        assert!(max_abs(&s.v) > 0.0, "steady start must carry the unbalance velocity");
        let k0 = sim.mesh_stiffness();
        let mut kt = dense(&sys.k0);
        add_mesh_dense(&mut kt, sys, &k0);
        let f = load_at(&asm, &f_const, op.speed_rad_s, 0.0);
        let (ma, dv, kq) = (matvec(&dense(&sys.m), &s.a), matvec(&d_mesh, &s.v), matvec(&kt, &s.q));
        let res: Vec<f64> = (0..n).map(|i| ma[i] + dv[i] + kq[i] - f[i]).collect();
        let rel = max_abs(&res) / max_abs(&f);
        println!("{kind:?}: steady start, k(t0) = {:.4e} N/m: max|M a + D v + K q - f| / max|f| = {rel:.2e}", k0[0]);
        assert!(rel < 1e-10, "{kind:?}: initial acceleration residual {rel:e}");
        // The mesh stiffness at t₀ is Cai's, not the mean (otherwise the
        // check above would not distinguish them).
        assert!((k0[0] - asm.meshes[0].k_mean).abs() > 1e-3 * asm.meshes[0].k_mean);
    }
}

// ------------------------------------------------ 6. static start at rest

/// With the mean (constant) mesh stiffness and no unbalance the load is
/// constant and the static start solves K q₀ = f, so the exact discrete
/// solution stays at q₀. Any real error of the start (a missing load term,
/// the wrong flank, journal f₀ + K e₀ inconsistent with K₀) is far larger
/// than a 1e-8 relative error of q₀, which the test is shown to catch.
///
/// Tolerances. (a) q₀ is K q₀ = f to round-off: normwise backward error
/// |f − K q₀| / (|K||q₀| + |f|) with the residual in double-double, < 1e-14
/// (~100 ε). (b) The motion over 1000 steps: NOT the brief's 1e-12 of
/// max|q₀|. That is below this formulation's round-off floor: max|q₀| is the
/// input disk's twist, 1.07e-2 rad, and each total-displacement step
/// rounds q_{n+1} at ε|q| ≈ 1.2e-18 rad, which a₀(q_{n+1} − q_n) turns into
/// a velocity kick of 2ε|q|/Δt; over 1000 steps at Δt = 1e-5 this measured
/// 2.9e-11 (roller) even when started from the correctly rounded
/// equilibrium (refined to ε), and it falls with Δt (1.4e-11 at 3e-5,
/// 2.5e-12 at 1e-4, 1.1e-12 at 1e-3). So the bound is 1e-10 at Δt = 1e-5:
/// three times the measured floor, two orders below a 1e-8 error.
#[test]
fn static_start_is_an_equilibrium() {
    let mut model = Model::paper_default();
    for u in &mut model.unbalances {
        u.magnitude_kg_m = 0.0;
    }
    let asm = Arc::new(Assembly::new(&model).unwrap());
    for op in [OperatingPoint::new(100.0, 100.0, BearingKind::Roller), OperatingPoint::new(100.0, 100.0, BearingKind::Journal)] {
        let sim0 = Simulator::new(asm.clone(), op, 1e-5, MeshModel::Mean, InitialCondition::Static).unwrap();
        let q0 = sim0.state.q.clone();
        assert!(max_abs(&sim0.state.v) == 0.0);

        // (a) The start solves the time integration's own K q = f.
        let sys = sim0.system();
        let (_, f) = asm.linear_system(&op).unwrap();
        let mut k = dense(&sys.k0);
        add_mesh_dense(&mut k, sys, &asm.meshes.iter().map(|m| m.k_mean).collect::<Vec<_>>());
        let r = residual_dd(&k, &q0, &f);
        let abs_k = Mat::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)].abs());
        let scale = max_abs(&matvec(&abs_k, &q0.iter().map(|v| v.abs()).collect::<Vec<_>>())) + max_abs(&f);
        let backward = max_abs(&r) / scale;
        let q_exact = refined_solve(&k, &f);
        let forward = max_diff(&q0, &q_exact) / max_abs(&q_exact);

        // (b) It stays put; (c) a start off by 1e-8 does not.
        let run = |q_start: &[f64]| -> f64 {
            let mut sim = sim0.clone();
            sim.state.q = q_start.to_vec();
            sim.refresh_acceleration().unwrap();
            let mut worst = 0.0_f64;
            for _ in 0..1000 {
                sim.step();
                worst = worst.max(max_diff(&sim.state.q, q_start));
            }
            worst / max_abs(q_start)
        };
        let rel = run(&q0);
        let perturbed: Vec<f64> = q0.iter().map(|v| v * (1.0 + 1e-8)).collect();
        let rel_perturbed = run(&perturbed);
        println!(
            "{:?}: static start: backward error {backward:.2e}, forward error vs refined {forward:.2e}; max|q - q0| / max|q0| over 1000 steps = {rel:.2e} (start off by 1e-8: {rel_perturbed:.2e}; initial max|a| = {:.2e})",
            op.bearings,
            max_abs(&sim0.state.a)
        );
        assert!(backward < 1e-14, "{:?}: the static start is not K q = f: backward error {backward:e}", op.bearings);
        assert!(rel < 1e-10, "{:?}: the static start moves: {rel:e}", op.bearings);
        assert!(rel_perturbed > 1e-9, "{:?}: a 1e-8 error in the start went unnoticed ({rel_perturbed:e})", op.bearings);
    }
}
