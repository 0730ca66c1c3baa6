//! Short plain journal bearing (SPEC §4, Ocvirk short-bearing theory with the
//! half-Sommerfeld film): the published Friswell et al. Example 5.5.1, an
//! independent numerical integration of the short-bearing Reynolds pressure
//! (equilibrium and finite-difference coefficients, both spin directions,
//! rotated loads), the mirror and rotation rules, the eccentricity solve and
//! the refusals outside the theory.
//!
//! Run with `--nocapture` to see the measured errors.

use drivetrain::elements::bearing::journal::{
    dimensionless_coefficients, eccentricity_ratio, inverse_sommerfeld, JournalError, JournalState, MAX_ECCENTRICITY,
};
use drivetrain::model::JournalBearing;
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// Friswell et al. (2010) Example 5.5.1.
fn friswell() -> JournalBearing {
    JournalBearing { diameter_m: 0.100, length_m: 0.030, radial_clearance_m: 0.1e-3, viscosity_pa_s: 0.1 }
}

/// The paper's Table 3 bearing.
fn table3() -> JournalBearing {
    JournalBearing { diameter_m: 0.050, length_m: 0.025, radial_clearance_m: 100e-6, viscosity_pa_s: 0.070 }
}

const FRISWELL_SPEED: f64 = 1500.0 * 2.0 * PI / 60.0;
const TABLE3_SPEED: f64 = 100.0;

/// Load W·(sin a, −cos a): the −y load rotated counter-clockwise by `a`.
fn load_at(w: f64, a: f64) -> Vector2<f64> {
    Vector2::new(w * a.sin(), -w * a.cos())
}

fn rot(a: f64) -> Matrix2<f64> {
    Matrix2::new(a.cos(), -a.sin(), a.sin(), a.cos())
}

/// The load magnitude that gives eccentricity ratio `eps` at |speed|, from
/// the short-bearing load capacity written out here (not the library's):
/// W = (μ|Ω|R L³ / 4c²) · ε √(π²(1−ε²) + 16ε²) / (1−ε²)².
fn load_for(b: &JournalBearing, eps: f64, speed: f64) -> f64 {
    let r = b.diameter_m / 2.0;
    let c = b.radial_clearance_m;
    let e2 = eps * eps;
    b.viscosity_pa_s * speed.abs() * r * b.length_m.powi(3) / (4.0 * c * c) * eps * (PI * PI * (1.0 - e2) + 16.0 * e2).sqrt()
        / (1.0 - e2).powi(2)
}

fn max_abs(m: &Matrix2<f64>) -> f64 {
    m.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

/// max |a − b| / max |b| over the four entries.
fn rel_err(a: &Matrix2<f64>, b: &Matrix2<f64>) -> f64 {
    max_abs(&(a - b)) / max_abs(b)
}

// ---------------------------------------------------------------------------
// Independent film model: short-bearing Reynolds equation, half-Sommerfeld.
//
// Bearing angle θ from +X toward +Y, journal centre (x, y) relative to the
// bearing centre, velocity (vx, vy), spin Ω (signed, + counter-clockwise).
//   h(θ)   = c − x cosθ − y sinθ
//   ∂h/∂θ  = x sinθ − y cosθ,     ∂h/∂t = −vx cosθ − vy sinθ
//   ∂/∂z(h³ ∂p/∂z) = 6μ(Ω ∂h/∂θ + 2 ∂h/∂t) =: 6μ G(θ),  p(±L/2) = 0
//   ⇒ p = (3μ/h³)(z² − L²/4) G(θ),   ∫ p dz = −μL³ G / (2h³)
// Half-Sommerfeld: keep p > 0, i.e. G < 0. G is a pure sinusoid,
//   G(θ) = A sinθ + B cosθ,  A = Ωx − 2vy,  B = −Ωy − 2vx,
// so G = M sin(θ + δ) with δ = atan2(B, A), and the pressure zone is exactly
// the half circle θ + δ ∈ (π, 2π). Integrating over that interval puts the
// zeros of p at the ends (no kink inside the quadrature), so composite
// Simpson converges at its full h⁴ rate. Force on the journal:
//   F = −∫∫ p (cosθ, sinθ) R dθ dz = −(μL³R/2) ∫_zone (−G/h³)(cosθ, sinθ) dθ.
// ---------------------------------------------------------------------------

/// Simpson intervals over the half-circle pressure zone.
const N_SIMPSON: usize = 40_000;

fn film_force(b: &JournalBearing, omega: f64, q: Vector2<f64>, v: Vector2<f64>) -> Vector2<f64> {
    let c = b.radial_clearance_m;
    let (x, y) = (q.x, q.y);
    let a = omega * x - 2.0 * v.y;
    let bb = -omega * y - 2.0 * v.x;
    let delta = bb.atan2(a);
    let t0 = PI - delta;
    let step = PI / N_SIMPSON as f64;
    let mut sum = Vector2::zeros();
    for i in 0..=N_SIMPSON {
        let th = t0 + step * i as f64;
        let (s, co) = th.sin_cos();
        let h = c - x * co - y * s;
        assert!(h > 0.0, "journal touches the bearing: h = {h}");
        let g = a * s + bb * co;
        let p = (-g).max(0.0) / (h * h * h); // ∝ ∫p dz, ≥ 0 on the zone
        let wgt = if i == 0 || i == N_SIMPSON {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        sum += Vector2::new(co, s) * (wgt * p);
    }
    sum *= step / 3.0;
    -sum * (b.viscosity_pa_s * b.length_m.powi(3) * b.diameter_m / 4.0)
}

/// The same film force by brute force: a uniform periodic grid over the whole
/// circle with p clipped at zero (no knowledge of where the zone is). Only
/// O(h²)-accurate at the kinks, used to check that the zone of `film_force`
/// is the right half circle.
fn film_force_brute(b: &JournalBearing, omega: f64, q: Vector2<f64>, v: Vector2<f64>, n: usize) -> Vector2<f64> {
    let c = b.radial_clearance_m;
    let step = 2.0 * PI / n as f64;
    let mut sum = Vector2::zeros();
    for i in 0..n {
        let th = step * i as f64;
        let (s, co) = th.sin_cos();
        let h = c - q.x * co - q.y * s;
        let g = omega * (q.x * s - q.y * co) + 2.0 * (-v.x * co - v.y * s);
        let p = (-g).max(0.0) / (h * h * h);
        sum += Vector2::new(co, s) * p;
    }
    -sum * (step * b.viscosity_pa_s * b.length_m.powi(3) * b.diameter_m / 4.0)
}

/// K_ij = −∂F_i/∂q_j, C_ij = −∂F_i/∂q'_j by central differences at (e0, 0).
fn fd_coefficients(b: &JournalBearing, omega: f64, e0: Vector2<f64>) -> (Matrix2<f64>, Matrix2<f64>) {
    let c = b.radial_clearance_m;
    let dq = 1e-5 * c;
    let dv = 1e-5 * c * omega.abs();
    let mut k = Matrix2::zeros();
    let mut d = Matrix2::zeros();
    for j in 0..2 {
        let mut e = Vector2::zeros();
        e[j] = 1.0;
        let fk = (film_force(b, omega, e0 + e * dq, Vector2::zeros()) - film_force(b, omega, e0 - e * dq, Vector2::zeros())) / (2.0 * dq);
        let fc = (film_force(b, omega, e0, e * dv) - film_force(b, omega, e0, -e * dv)) / (2.0 * dv);
        for i in 0..2 {
            k[(i, j)] = -fk[i];
            d[(i, j)] = -fc[i];
        }
    }
    (k, d)
}

fn per_entry(a: &Matrix2<f64>, b: &Matrix2<f64>) -> [f64; 4] {
    let s = max_abs(b);
    [(a[(0, 0)] - b[(0, 0)]) / s, (a[(0, 1)] - b[(0, 1)]) / s, (a[(1, 0)] - b[(1, 0)]) / s, (a[(1, 1)] - b[(1, 1)]) / s]
}

// 1. Friswell et al. (2010) Example 5.5.1: D = 100 mm, L = 30 mm, c = 0.1 mm,
// μ = 0.1 Pa·s, W = 525 N along −y, 1500 rpm counter-clockwise. The book
// prints four significant digits; every entry must round to the printed value
// (this is at most 0.5 in the 4th digit, i.e. 5.7e-5 … 3.9e-4 relative, and
// catches any wrong term, sign, factor or frame convention).
#[test]
fn friswell_example_5_5_1() {
    let st = friswell().state(Vector2::new(0.0, -525.0), FRISWELL_SPEED).unwrap();
    let k = st.coefficients.k / 1e6; // MN/m
    let c = st.coefficients.c / 1e3; // kN·s/m
    eprintln!(
        "Friswell 5.5.1: eps = {:.6}, phi = {:.4} deg, S = {:.6}",
        st.eccentricity_ratio,
        st.attitude_angle_rad.to_degrees(),
        st.sommerfeld
    );
    eprintln!("  K [MN/m]   = [[{:.6}, {:.6}], [{:.6}, {:.6}]]", k[(0, 0)], k[(0, 1)], k[(1, 0)], k[(1, 1)]);
    eprintln!("  C [kN s/m] = [[{:.6}, {:.6}], [{:.6}, {:.6}]]", c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
    let round4 = |x: f64| {
        let mag = 10f64.powi(x.abs().log10().floor() as i32 - 3);
        (x / mag).round() * mag
    };
    let expect_k = Matrix2::new(12.81, 16.39, -25.06, 8.815);
    let expect_c = Matrix2::new(232.9, -81.92, -81.92, 294.9);
    for (got, want, name) in [(k, expect_k, "K"), (c, expect_c, "C")] {
        for i in 0..2 {
            for j in 0..2 {
                let r = round4(got[(i, j)]);
                assert!(
                    (r - want[(i, j)]).abs() <= 1e-9 * want[(i, j)].abs(),
                    "{name}[{i}{j}] = {} rounds to {r}, book {}",
                    got[(i, j)],
                    want[(i, j)]
                );
            }
        }
    }
    // The static state itself: S_s = DΩμL³/(8c²W) and f₀ = −load.
    let b = friswell();
    let s = b.diameter_m * FRISWELL_SPEED * b.viscosity_pa_s * b.length_m.powi(3) / (8.0 * b.radial_clearance_m.powi(2) * 525.0);
    assert!((st.sommerfeld - s).abs() <= 1e-14 * s);
    assert!((st.film_force_n - Vector2::new(0.0, 525.0)).norm() <= 1e-12 * 525.0);
}

// One case of the independent check: the library state against the
// integrated film at the library's journal centre. Returns (balance error /W,
// K error, C error), errors relative to the largest entry of each matrix.
fn reynolds_case(name: &str, b: &JournalBearing, eps: f64, speed: f64, angle: f64) -> (f64, f64, f64) {
    let w = load_for(b, eps, speed);
    let load = load_at(w, angle);
    let st: JournalState = b.state(load, speed).unwrap();
    // The load really gives the requested ε (the two load-capacity formulas agree).
    assert!((st.eccentricity_ratio - eps).abs() < 1e-12, "{name}: eps {} vs {eps}", st.eccentricity_ratio);
    let f0 = film_force(b, speed, st.journal_centre_m, Vector2::zeros());
    let bal = (f0 + load) / w;
    // The zone of film_force is the right half circle: the brute-force clipped
    // integral agrees to its O(h²) kink error (measured ≤ 1.1e-9·W; 1e-7 at n = 2e5 is above
    // that error and far below any misplaced zone, which is O(1)).
    let fb = film_force_brute(b, speed, st.journal_centre_m, Vector2::zeros(), 200_000);
    let brute = (fb - f0).norm() / w;
    assert!(brute <= 1e-7, "{name}: brute {fb:?} vs zone {f0:?}");
    let (k, c) = fd_coefficients(b, speed, st.journal_centre_m);
    let ek = rel_err(&st.coefficients.k, &k);
    let ec = rel_err(&st.coefficients.c, &c);
    let pk = per_entry(&st.coefficients.k, &k);
    let pc = per_entry(&st.coefficients.c, &c);
    eprintln!(
        "{name:9} eps={eps:.1} Ω={speed:+8.3} a={:6.1}°  W={w:10.3} N  balance/W=({:+.2e}, {:+.2e}) brute/W={:.1e}  K err [xx xy yx yy]=[{:+.1e} {:+.1e} {:+.1e} {:+.1e}]  C err=[{:+.1e} {:+.1e} {:+.1e} {:+.1e}]",
        angle.to_degrees(), bal.x, bal.y, brute, pk[0], pk[1], pk[2], pk[3], pc[0], pc[1], pc[2], pc[3]
    );
    // (a) Static balance, tolerance 1e-9·W (measured ≤ 2e-14·W). The Simpson
    // error with 40 000 intervals is ≲1e-13 even at ε = 0.9 (thinnest film
    // 0.1c, peak width ~0.5 rad ≫ step 8e-5 rad) and the library's ε is
    // bisected to machine precision; 1e-9 leaves room for a looser but still
    // correct ε solve (1e-10) yet exposes an attitude off by ~1e-9 rad. (The
    // brief's 1e-4·W would also be met; a wrong attitude side gives O(1).)
    assert!(bal.x.abs() <= 1e-9 && bal.y.abs() <= 1e-9, "{name}: F(e0) + load = {:?} W", bal * w);
    // (b) Coefficients, tolerance 1e-6 of the largest entry (measured ≤ 2.1e-8,
    // the brief asks < 1e-3). Error budget: FD truncation (δ/ℓ)² with
    // δ = 1e-5 c and ℓ ≥ (1−ε)c = 0.1c is ≲1e-8, roundoff ≲1e-9, quadrature
    // ≲1e-12. Any wrong term, sign or frame rule is O(1e-1 … 1).
    assert!(ek < 1e-6, "{name}: K lib {} vs FD {}", st.coefficients.k, k);
    assert!(ec < 1e-6, "{name}: C lib {} vs FD {}", st.coefficients.c, c);
    (bal.abs().max(), ek, ec)
}

const EPS_SET: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

// 2a/2b. Counter-clockwise spin, load along −y, both bearings: the library's
// equilibrium e₀ balances the integrated film and its K, C equal −∂F/∂q,
// −∂F/∂q' of the integrated film.
#[test]
fn reynolds_integration_ccw_load_down() {
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for (name, b, speed) in [("table3", table3(), TABLE3_SPEED), ("friswell", friswell(), FRISWELL_SPEED)] {
        for eps in EPS_SET {
            let (e1, e2, e3) = reynolds_case(name, &b, eps, speed, 0.0);
            worst = (worst.0.max(e1), worst.1.max(e2), worst.2.max(e3));
        }
    }
    eprintln!("ccw, load −y: worst balance/W {:.2e}, worst K err {:.2e}, worst C err {:.2e}", worst.0, worst.1, worst.2);
}

// 2c. Clockwise spin and rotated loads (30°, 135°, 250°, and −y), with the
// film integrated at Ω < 0 / the rotated position: independently checks the
// mirror rule (flip cross terms in the load frame, attitude on the other
// side) and the rotation rule K = R K' Rᵀ.
#[test]
fn reynolds_integration_cw_and_rotated_loads() {
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for (name, b, speed) in [("table3", table3(), TABLE3_SPEED), ("friswell", friswell(), FRISWELL_SPEED)] {
        for sign in [1.0, -1.0] {
            for deg in [0.0_f64, 30.0, 135.0, 250.0] {
                if sign > 0.0 && deg == 0.0 {
                    continue; // covered above
                }
                for eps in EPS_SET {
                    let (e1, e2, e3) = reynolds_case(name, &b, eps, sign * speed, deg.to_radians());
                    worst = (worst.0.max(e1), worst.1.max(e2), worst.2.max(e3));
                }
            }
        }
    }
    eprintln!("cw and rotated: worst balance/W {:.2e}, worst K err {:.2e}, worst C err {:.2e}", worst.0, worst.1, worst.2);
}

// 2d. Negative controls: the integrated film really discriminates the
// conventions SPEC §4 warns about. For a clockwise shaft with a load at 30°
// (Table 3, ε = 0.5 and 0.9): (i) the journal centre on the counter-clockwise
// side does not balance the load, (ii) the counter-clockwise coefficients
// (no flip) and (iii) rotating first and flipping the global cross terms
// afterwards all miss the FD coefficients by far more than the 1e-6 above
// (each must miss by > 5 %).
#[test]
fn reynolds_check_rejects_wrong_conventions() {
    let b = table3();
    let speed = -TABLE3_SPEED;
    let a = 30f64.to_radians();
    for eps in [0.5, 0.9] {
        let w = load_for(&b, eps, speed);
        let load = load_at(w, a);
        let cw = b.state(load, speed).unwrap();
        let ccw = b.state(load, -speed).unwrap();
        let (k, c) = fd_coefficients(&b, speed, cw.journal_centre_m);
        // (i) attitude on the wrong side
        let bal = (film_force(&b, speed, ccw.journal_centre_m, Vector2::zeros()) + load).norm() / w;
        // (ii) no mirror
        let e_noflip = rel_err(&ccw.coefficients.k, &k).min(rel_err(&ccw.coefficients.c, &c));
        // (iii) rotate, then flip the global cross terms
        let flip = |m: &Matrix2<f64>| Matrix2::new(m[(0, 0)], -m[(0, 1)], -m[(1, 0)], m[(1, 1)]);
        let ek_wrong = rel_err(&flip(&ccw.coefficients.k), &k);
        let ec_wrong = rel_err(&flip(&ccw.coefficients.c), &c);
        eprintln!(
            "negative controls eps={eps}: wrong side balance/W {bal:.3}, no-flip err {e_noflip:.3}, rotate-then-flip K err {ek_wrong:.3}, C err {ec_wrong:.3}"
        );
        assert!(bal > 0.05 && e_noflip > 0.05 && ek_wrong > 0.05 && ec_wrong > 0.05);
        // and the library's own state passes
        assert!(rel_err(&cw.coefficients.k, &k) < 1e-6 && rel_err(&cw.coefficients.c, &c) < 1e-6);
    }
}

// 3. Clockwise spin is the mirror image about the load line (here the y
// axis): same ε, φ, direct terms; negated cross terms; journal centre x
// negated, y unchanged. Same arithmetic on both sides, so 1e-12 relative.
#[test]
fn clockwise_spin_mirrors_cross_terms() {
    for (b, speed) in [(table3(), TABLE3_SPEED), (friswell(), FRISWELL_SPEED)] {
        for eps in EPS_SET {
            let load = Vector2::new(0.0, -load_for(&b, eps, speed));
            let p = b.state(load, speed).unwrap();
            let m = b.state(load, -speed).unwrap();
            assert_eq!(p.eccentricity_ratio, m.eccentricity_ratio);
            assert_eq!(p.attitude_angle_rad, m.attitude_angle_rad);
            assert_eq!(m.speed_rad_s, -speed);
            let flip = |a: &Matrix2<f64>| Matrix2::new(a[(0, 0)], -a[(0, 1)], -a[(1, 0)], a[(1, 1)]);
            assert!(rel_err(&m.coefficients.k, &flip(&p.coefficients.k)) < 1e-12, "eps {eps}");
            assert!(rel_err(&m.coefficients.c, &flip(&p.coefficients.c)) < 1e-12, "eps {eps}");
            let cl = b.radial_clearance_m;
            assert!((m.journal_centre_m.x + p.journal_centre_m.x).abs() < 1e-12 * cl);
            assert!((m.journal_centre_m.y - p.journal_centre_m.y).abs() < 1e-12 * cl);
            // CCW: the journal sits on the +x side of a downward load (the
            // side the Reynolds check confirms); CW on the −x side.
            assert!(p.journal_centre_m.x > 0.0 && m.journal_centre_m.x < 0.0);
            assert!((p.journal_centre_m.norm() - eps * cl).abs() < 1e-12 * cl);
        }
    }
}

// 4. A load W(sin a, −cos a) gives R K Rᵀ, R C Rᵀ and R e₀ of the −y case, R
// the rotation by a, for both spin directions. Pure rotation arithmetic:
// 1e-12 of the largest entry.
#[test]
fn rotated_load_rotates_coefficients() {
    let b = table3();
    for speed in [TABLE3_SPEED, -TABLE3_SPEED] {
        for eps in [0.2, 0.6, 0.85] {
            let w = load_for(&b, eps, speed);
            let base = b.state(load_at(w, 0.0), speed).unwrap();
            for deg in [30.0_f64, 90.0, 135.0, 200.0, -60.0] {
                let a = deg.to_radians();
                let r = rot(a);
                let st = b.state(load_at(w, a), speed).unwrap();
                let kr = r * base.coefficients.k * r.transpose();
                let cr = r * base.coefficients.c * r.transpose();
                assert!(rel_err(&st.coefficients.k, &kr) < 1e-12, "Ω {speed} eps {eps} a {deg}: {} vs {kr}", st.coefficients.k);
                assert!(rel_err(&st.coefficients.c, &cr) < 1e-12, "Ω {speed} eps {eps} a {deg}: {} vs {cr}", st.coefficients.c);
                let er = r * base.journal_centre_m;
                assert!((st.journal_centre_m - er).norm() < 1e-12 * b.radial_clearance_m);
                assert!((st.film_force_n + load_at(w, a)).norm() < 1e-12 * w);
                assert!((st.load_direction - load_at(1.0, a)).norm() < 1e-12);
                assert_eq!(st.eccentricity_ratio, base.eccentricity_ratio);
            }
        }
    }
}

// 5. The eccentricity solve inverts 1/S_s(ε) to 1e-12 relative over six
// decades of S (bisection to machine precision; the worst conditioning,
// d ln(1/S)/d ln ε ≈ 60 at S = 1e-3, still leaves ~1e-14), and the state's
// attitude angle satisfies tan φ = π√(1−ε²)/(4ε), both from the stored φ and
// from the geometry of e₀ relative to the load line.
#[test]
fn eccentricity_solve_and_attitude() {
    let mut worst = 0.0_f64;
    for i in 0..=60 {
        let s = 10f64.powf(-3.0 + 6.0 * i as f64 / 60.0);
        let eps = eccentricity_ratio(s);
        assert!(eps > 0.0 && eps < 1.0);
        let r = (inverse_sommerfeld(eps) * s - 1.0).abs();
        worst = worst.max(r);
        assert!(r < 1e-12, "S = {s}: eps = {eps}, S·(1/S(eps)) − 1 = {r:e}");
    }
    eprintln!("eccentricity solve: worst |S/S(eps) - 1| = {worst:.2e}");
    // Independent spot values of 1/S_s(ε) (hand formula).
    for eps in [0.05, 0.5, 0.9] {
        let e2: f64 = eps * eps;
        let want = eps * (PI * PI * (1.0 - e2) + 16.0 * e2).sqrt() / (1.0 - e2).powi(2);
        assert!((inverse_sommerfeld(eps) - want).abs() < 1e-14 * want);
    }
    let b = table3();
    for speed in [TABLE3_SPEED, -TABLE3_SPEED] {
        for eps in [0.05, 0.3, 0.6, 0.9, 0.94] {
            let w = load_for(&b, eps, speed);
            for deg in [0.0_f64, 75.0] {
                let a = deg.to_radians();
                let st = b.state(load_at(w, a), speed).unwrap();
                let e = st.eccentricity_ratio;
                let want = PI * (1.0 - e * e).sqrt() / (4.0 * e);
                assert!((st.attitude_angle_rad.tan() - want).abs() < 1e-12 * want);
                assert!(st.attitude_angle_rad > 0.0 && st.attitude_angle_rad < PI / 2.0);
                // Angle from the load line u to e₀, signed counter-clockwise:
                // +φ toward the spin for Ω > 0, −φ for Ω < 0.
                let u = load_at(1.0, a);
                let e0 = st.journal_centre_m;
                let ang = (u.x * e0.y - u.y * e0.x).atan2(u.dot(&e0));
                let want_ang = speed.signum() * st.attitude_angle_rad;
                assert!((ang - want_ang).abs() < 1e-12, "Ω {speed} eps {eps}: angle {ang} vs {want_ang}");
            }
        }
    }
    // Dimensionless coefficients: b symmetric (byx = bxy), as SPEC §4.
    let (_, bm) = dimensionless_coefficients(0.4);
    assert_eq!(bm[(0, 1)], bm[(1, 0)]);
}

// 6. Refusals: Ω = 0, W = 0 and a load giving ε > 0.95 return the matching
// error, with the offending value in the message; just below 0.95 is accepted.
#[test]
fn refusals_outside_the_theory() {
    let b = table3();
    let load = Vector2::new(0.0, -500.0);
    for z in [0.0, -0.0] {
        let e = b.state(load, z).unwrap_err();
        assert_eq!(e, JournalError::ZeroSpeed);
        assert!(e.to_string().contains("0 rad/s"), "{e}");
    }
    let e = b.state(Vector2::zeros(), TABLE3_SPEED).unwrap_err();
    assert_eq!(e, JournalError::NoLoad { load_n: 0.0 });
    assert!(e.to_string().contains("0 N"), "{e}");
    let e = b.state(Vector2::new(f64::NAN, -1.0), TABLE3_SPEED).unwrap_err();
    assert!(matches!(e, JournalError::NoLoad { .. }), "{e:?}");

    // ε = 0.96 at −100 rad/s (the sign must not matter).
    for speed in [TABLE3_SPEED, -TABLE3_SPEED] {
        let w = load_for(&b, 0.96, speed);
        let e = b.state(load_at(w, 0.7), speed).unwrap_err();
        match &e {
            JournalError::Overloaded { eccentricity, load_n, speed_rad_s } => {
                assert!((eccentricity - 0.96).abs() < 1e-10, "{eccentricity}");
                assert!((load_n - w).abs() < 1e-9 * w);
                assert_eq!(*speed_rad_s, speed);
            }
            other => panic!("expected Overloaded, got {other:?}"),
        }
        let msg = e.to_string();
        assert!(msg.contains("0.9600") && msg.contains(&format!("{w:.4}")) && msg.contains("0.95"), "{msg}");
        // Just inside the limit is a valid state.
        let st = b.state(load_at(load_for(&b, 0.949, speed), 0.7), speed).unwrap();
        assert!(st.eccentricity_ratio < MAX_ECCENTRICITY);
    }
    assert_eq!(MAX_ECCENTRICITY, 0.95);
}

// A speed that is not a number is named as such, not as a zero speed.
#[test]
fn non_finite_speed_is_named() {
    let b = drivetrain::model::JournalBearing { diameter_m: 0.05, length_m: 0.025, radial_clearance_m: 1e-4, viscosity_pa_s: 0.07 };
    let e = b.state(nalgebra::Vector2::new(0.0, -100.0), f64::NAN).unwrap_err();
    assert!(matches!(e, drivetrain::elements::bearing::journal::JournalError::InvalidSpeed { .. }));
    assert!(e.to_string().contains("NaN"), "{e}");
}
