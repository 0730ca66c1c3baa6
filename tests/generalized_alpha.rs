//! The generalized-α integrator (Chung & Hulbert, J. Appl. Mech. 60, 1993)
//! against its closed forms: the amplification matrix's characteristic
//! polynomial, the spectral radius ρ∞ at infinite frequency, the
//! low-frequency period error and numerical damping, second-order
//! convergence on a forced oscillator; ρ∞ = 1 against Newmark on the
//! default model; the contact step under generalized-α; and the refusals.

use drivetrain::analysis::newmark::{LinearSystem, Scheme, Scratch, State};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::linalg::banded::BandMatrix;
use drivetrain::model::Model;
use nalgebra::Matrix3;
use std::sync::Arc;

fn sdof(omega: f64, c: f64) -> LinearSystem {
    let mut m = BandMatrix::zeros(1);
    m.set(0, 0, 1.0);
    let mut k0 = BandMatrix::zeros(1);
    k0.set(0, 0, omega * omega);
    let mut d = BandMatrix::zeros(1);
    d.set(0, 0, c);
    LinearSystem { m, d, k0, meshes: vec![] }
}

/// One step of the library's integrator on a system without meshes, with
/// loads `f_n` at t_n and `f_next` at t_{n+1}.
fn step(sys: &LinearSystem, fac: &drivetrain::analysis::newmark::StepFactors, s: &mut State, f_n: &[f64], f_next: &[f64]) {
    let mut scratch = Scratch::new(sys.n(), 0);
    let mut load = vec![0.0; sys.n()];
    if sys.lagged_load(fac, s, f_n, &[], None, &mut scratch, &mut load) {
        for (l, f) in load.iter_mut().zip(f_next) {
            *l += f;
        }
    } else {
        load.copy_from_slice(f_next);
    }
    sys.step(fac, s, &load, &[], &mut scratch);
}

/// The one-step map (q, Δt q', Δt² q'') → next, of q'' + q = 0 with Δt = Ω,
/// built column by column from the library's step.
fn amplification(rho: f64, big_omega: f64) -> Matrix3<f64> {
    let sys = sdof(1.0, 0.0);
    let dt = big_omega;
    let fac = sys.factorise_with(dt, Scheme::GeneralizedAlpha { rho_inf: rho }).unwrap();
    let mut a = Matrix3::zeros();
    for j in 0..3 {
        let mut x = [0.0; 3];
        x[j] = 1.0;
        let mut s = State { t: 0.0, q: vec![x[0]], v: vec![x[1] / dt], a: vec![x[2] / (dt * dt)] };
        step(&sys, &fac, &mut s, &[0.0], &[0.0]);
        a[(0, j)] = s.q[0];
        a[(1, j)] = s.v[0] * dt;
        a[(2, j)] = s.a[0] * dt * dt;
    }
    a
}

/// The characteristic polynomial det(A − λI) = −(λ³ − 2A₁λ² + A₂λ − A₃) of
/// generalized-α on the undamped oscillator, its coefficients in closed form
/// from the scheme's three equations with α_m, α_f, β, γ of ρ∞ (Chung &
/// Hulbert's A₁, A₂, A₃, written out for the one-parameter family):
/// with D = Ω² − ρ³ + 3ρ + 2,
/// A₁ = −(3Ω²ρ + 4ρ³ + 3ρ² − 6ρ − 5)/(2D), A₂ = (3Ω²ρ² − 5ρ³ − 6ρ² + 3ρ + 4)/D,
/// A₃ = −(Ω²ρ³ + 2ρ³ + 3ρ² − 1)/D.
fn closed_form_invariants(rho: f64, w: f64) -> (f64, f64, f64) {
    let d = w * w - rho.powi(3) + 3.0 * rho + 2.0;
    let a1 = -(3.0 * w * w * rho + 4.0 * rho.powi(3) + 3.0 * rho * rho - 6.0 * rho - 5.0) / (2.0 * d);
    let a2 = (3.0 * w * w * rho * rho - 5.0 * rho.powi(3) - 6.0 * rho * rho + 3.0 * rho + 4.0) / d;
    let a3 = -(w * w * rho.powi(3) + 2.0 * rho.powi(3) + 3.0 * rho * rho - 1.0) / d;
    (a1, a2, a3)
}

fn invariants(a: &Matrix3<f64>) -> (f64, f64, f64) {
    let minors = (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)])
        + (a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)])
        + (a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]);
    (a.trace() / 2.0, minors, a.determinant())
}

/// Spectral radius, and the principal root's Ω̄ = |ln λ| and damping ratio
/// ξ̄ = −ln|λ|/Ω̄ (λ = e^{Ω̄(−ξ̄ ± i√(1−ξ̄²))}).
fn spectrum(a: &Matrix3<f64>) -> (f64, Option<(f64, f64)>) {
    let ev = a.complex_eigenvalues();
    let radius = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let principal = ev.iter().find(|z| z.im > 0.0).map(|z| {
        let l = z.ln();
        let wbar = l.norm();
        (wbar, -l.re / wbar)
    });
    (radius, principal)
}

/// The library's one-step map has the closed-form characteristic
/// polynomial at every ρ∞ and Ω (to rounding: the map's entries are O(1)
/// rational functions, 1e-12 leaves four orders); its spectral radius tends
/// to ρ∞ at infinite frequency (a triple root −ρ∞: −(λ + ρ∞)³ leads the
/// polynomial in Ω²), is at most 1 everywhere (unconditional stability),
/// and at ρ∞ = 1 is 1 everywhere (no numerical damping).
#[test]
fn amplification_matrix_has_the_published_characteristic_polynomial_and_spectral_radius() {
    for rho in [0.0, 0.3, 0.5, 0.8, 0.9, 1.0] {
        for w in [1e-3, 0.05, 0.3, 1.0, 3.0, 10.0, 100.0, 1e4] {
            let a = amplification(rho, w);
            let (i1, i2, i3) = invariants(&a);
            let (c1, c2, c3) = closed_form_invariants(rho, w);
            let err = (i1 - c1).abs().max((i2 - c2).abs()).max((i3 - c3).abs());
            assert!(err < 1e-12, "ρ∞ = {rho}, Ω = {w}: invariants ({i1}, {i2}, {i3}) vs ({c1}, {c2}, {c3})");
            // Beyond Ω ~ 100 the roots crowd towards a triple root, which
            // numerical eigenvalues resolve only to ε^(1/3) ~ 1e-5; the
            // invariants above carry the check there.
            if w <= 100.0 {
                let (radius, _) = spectrum(&a);
                assert!(radius <= 1.0 + 1e-9, "ρ∞ = {rho}, Ω = {w}: spectral radius {radius} > 1");
                if rho == 1.0 {
                    assert!((radius - 1.0).abs() < 1e-9, "ρ∞ = 1, Ω = {w}: spectral radius {radius}");
                }
            }
        }
        // Ω → ∞: the radius approaches ρ∞ as 1/Ω² (3e-8 off at Ω = 1e4 for ρ∞ = 0.5).
        let (radius, _) = spectrum(&amplification(rho, 1e6));
        println!("ρ∞ = {rho}: spectral radius at Ω = 1e6: {radius:.9}");
        // A triple root is sensitive: a perturbation ε of the polynomial
        // moves it by ε^(1/3); ε ~ 1/Ω² = 1e-12 gives 1e-4.
        assert!((radius - rho).abs() < 3e-4, "ρ∞ = {rho}: spectral radius at Ω = 1e6 is {radius}");
    }
}

/// Low frequency: the principal root's relative frequency error and damping
/// ratio follow the expansion of that polynomial,
/// Ω̄/Ω − 1 = −(11ρ² − 14ρ + 11)/(24(1+ρ)²) Ω² + O(Ω⁴) (at ρ∞ = 1, −Ω²/12:
/// Newmark's period elongation (ωΔt)²/12) and
/// ξ̄ = (1−ρ)³/(2(1+ρ)³) Ω³ + O(Ω⁵) — no first-order damping (second-order
/// accuracy). At Ω = 0.02 the next terms are ~Ω² = 4e-4 of the leading
/// ones: 2 % tolerances leave a factor of 50; a first-order scheme, or the
/// wrong α's, misses by orders.
#[test]
fn low_frequency_period_error_and_damping_follow_the_expansion() {
    let w = 0.02;
    for rho in [0.0, 0.5, 0.8, 0.9] {
        let (_, principal) = spectrum(&amplification(rho, w));
        let (wbar, xi) = principal.expect("an oscillatory root at low frequency");
        let freq_err = wbar / w - 1.0;
        let freq_pred = -(11.0 * rho * rho - 14.0 * rho + 11.0) / (24.0 * (1.0 + rho).powi(2)) * w * w;
        let xi_pred = (1.0 - rho).powi(3) / (2.0 * (1.0 + rho).powi(3)) * w.powi(3);
        println!("ρ∞ = {rho}, Ω = {w}: Ω̄/Ω − 1 = {freq_err:.6e} (expansion {freq_pred:.6e}), ξ̄ = {xi:.6e} (expansion {xi_pred:.6e})");
        assert!((freq_err / freq_pred - 1.0).abs() < 0.02, "ρ∞ = {rho}: frequency error {freq_err} vs {freq_pred}");
        assert!((xi / xi_pred - 1.0).abs() < 0.02, "ρ∞ = {rho}: damping ratio {xi} vs {xi_pred}");
    }
}

/// q'' + 2ζωq' + ω²q = sin(νt) from rest against its closed form: the
/// largest error over 0..1 s falls by 4 (3.9 … 4.1; measured 3.998 … 4.000) per halving of Δt at
/// ρ∞ = 0.5, 0.8 and 1 (second order); ρ∞ < 1 must keep it second order
/// with the lagged load and damping in the step (a first-order slip would
/// give 2).
#[test]
fn forced_damped_oscillator_converges_at_second_order() {
    let (omega, zeta, nu) = (2.0 * std::f64::consts::PI * 3.0, 0.02, 7.0);
    let c = 2.0 * zeta * omega;
    // Closed form from rest: particular A sin νt + B cos νt plus the homogeneous part.
    let den = (omega * omega - nu * nu).powi(2) + (c * nu).powi(2);
    let (pa, pb) = ((omega * omega - nu * nu) / den, -c * nu / den);
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let (h1, h2) = (-pb, -(pa * nu + zeta * omega * pb) / wd);
    let exact =
        |t: f64| pa * (nu * t).sin() + pb * (nu * t).cos() + (-zeta * omega * t).exp() * (h1 * (wd * t).cos() + h2 * (wd * t).sin());
    for rho in [0.5, 0.8, 1.0] {
        let mut errs = Vec::new();
        for dt in [2e-3, 1e-3, 5e-4] {
            let sys = sdof(omega, c);
            let fac = sys.factorise_with(dt, Scheme::GeneralizedAlpha { rho_inf: rho }).unwrap();
            let a0 = sys.initial_acceleration(&[0.0], &[0.0], &[], &[0.0]).unwrap();
            let mut s = State { t: 0.0, q: vec![0.0], v: vec![0.0], a: a0 };
            let n = (1.0 / dt).round() as usize;
            let mut err = 0.0_f64;
            for i in 0..n {
                let (t0, t1) = (i as f64 * dt, (i + 1) as f64 * dt);
                step(&sys, &fac, &mut s, &[(nu * t0).sin()], &[(nu * t1).sin()]);
                err = err.max((s.q[0] - exact(t1)).abs());
            }
            errs.push(err);
        }
        let (r1, r2) = (errs[0] / errs[1], errs[1] / errs[2]);
        println!("ρ∞ = {rho}: errors {errs:?}, ratios {r1:.3} {r2:.3}");
        for r in [r1, r2] {
            assert!((3.9..4.1).contains(&r), "ρ∞ = {rho}: error ratio {r} per halving ({errs:?})");
        }
    }
}

fn default_sim(scheme: Scheme) -> Simulator {
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let op = OperatingPoint::new(100.0, 100.0, BearingKind::Roller);
    let mut sim = Simulator::new(asm, op, 1e-5, MeshModel::Cai, InitialCondition::Steady).unwrap();
    sim.set_scheme(scheme).unwrap();
    sim
}

/// ρ∞ = 1 is Newmark's average acceleration: on the default model (Cai's
/// time-varying mesh, unbalance) 5000 steps of each agree to 1e-9 of the
/// largest displacement (they differ in rounding only: the α form takes the
/// equation as the mean of t_n's and t_{n+1}'s, which Newmark's state
/// satisfies at t_n to rounding). ρ∞ = 0.9 differs by more (1e-6), so the
/// comparison can tell the schemes apart.
#[test]
fn rho_one_is_newmark_on_the_default_model() {
    let mut newmark = default_sim(Scheme::Newmark);
    let mut alpha1 = default_sim(Scheme::GeneralizedAlpha { rho_inf: 1.0 });
    let mut alpha9 = default_sim(Scheme::GeneralizedAlpha { rho_inf: 0.9 });
    for _ in 0..5000 {
        newmark.step();
        alpha1.step();
        alpha9.step();
    }
    let scale = newmark.state.q.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let diff = |a: &Simulator| a.state.q.iter().zip(&newmark.state.q).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale;
    let (d1, d9) = (diff(&alpha1), diff(&alpha9));
    println!("after 5000 steps: |q(ρ∞=1) − q(Newmark)| / max|q| = {d1:.2e}, ρ∞ = 0.9: {d9:.2e}");
    assert!(d1 < 1e-9, "ρ∞ = 1 leaves Newmark by {d1:e}");
    assert!(d9 > 1e-6, "ρ∞ = 0.9 is indistinguishable from Newmark ({d9:e})");
}

#[test]
fn integrator_names_and_bad_rho_are_refused_by_value() {
    assert_eq!(Scheme::parse("newmark").unwrap(), Scheme::Newmark);
    assert_eq!(Scheme::parse("generalized-alpha:0.5").unwrap(), Scheme::GeneralizedAlpha { rho_inf: 0.5 });
    assert_eq!(Scheme::parse("generalized-alpha").unwrap(), Scheme::GeneralizedAlpha { rho_inf: 0.9 });
    for (text, needle) in [
        ("generalized-alpha:1.5", "1.5"),
        ("generalized-alpha:-0.1", "-0.1"),
        ("generalized-alpha:NaN", "NaN"),
        ("generalized-alpha:x", "`x`"),
        ("hht", "hht"),
    ] {
        let e = Scheme::parse(text).unwrap_err();
        assert!(e.contains(needle), "{text}: {e}");
    }
    let sys = sdof(1.0, 0.0);
    let e = sys.factorise_with(1e-3, Scheme::GeneralizedAlpha { rho_inf: 2.0 }).unwrap_err();
    assert!(e.contains("ρ∞ = 2"), "{e}");
    // The reduced integrator is Newmark's: a dissipative scheme is refused by name.
    let mut sim = default_sim(Scheme::GeneralizedAlpha { rho_inf: 0.8 });
    let e = sim.reduce(drivetrain::analysis::reduced::DEFAULT_TRUNCATION, &[]).err().expect("refused");
    assert!(e.contains("generalized-alpha:0.8"), "{e}");
}

/// The clearance oscillator of docs/clearance_oscillator.md (torque drive,
/// constant stiffness) under a ripple that rattles it through the backlash.
fn rattle(scheme: Scheme) -> (Simulator, f64) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/clearance_oscillator.json")).unwrap();
    let mut m = Model::from_json(&text).unwrap();
    m.meshes[0].damping_n_s_m = 2000.0;
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let g = asm.model.generator_node.unwrap();
    let t1 = 1000.0;
    let op = OperatingPoint {
        generator_torque_n_m: t1 / asm.topology.eta_of_node(g).abs(),
        ..OperatingPoint::new(10.0, t1, BearingKind::Roller)
    };
    let mut sim =
        Simulator::with_drive(asm, op, 1e-5, MeshModel::Mean, InitialCondition::Static, drivetrain::model::Drive::Torque).unwrap();
    sim.set_scheme(scheme).unwrap();
    (sim, 1e-5)
}

fn ripple(sim: &mut Simulator, n: usize, dt: f64) {
    let t = n as f64 * dt;
    sim.set_torque_offset(1800.0 * (2.0 * std::f64::consts::PI * 150.0 * t).sin(), 0.0).unwrap();
}

/// Tooth contact under generalized-α: the lagged load carries each contact
/// term's force on its own flank. ρ∞ = 1 follows Newmark's contact run to
/// 1e-9 over 3000 steps with flank changes; ρ∞ = 0.7 rattles through all
/// three states with every step settled, the force never pulling and
/// separated steps carrying none.
#[test]
fn tooth_contact_under_generalized_alpha() {
    let (mut nm, dt) = rattle(Scheme::Newmark);
    let (mut a1, _) = rattle(Scheme::GeneralizedAlpha { rho_inf: 1.0 });
    let mut switches = 0;
    let mut last = nm.contact(0).unwrap();
    let mut worst = 0.0_f64;
    for n in 1..=3000 {
        ripple(&mut nm, n, dt);
        ripple(&mut a1, n, dt);
        nm.step();
        a1.step();
        let fl = nm.contact(0).unwrap();
        assert_eq!(fl, a1.contact(0).unwrap(), "step {n}: flanks differ");
        switches += (fl != last) as usize;
        last = fl;
        let scale = nm.state.q.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        worst = worst.max(nm.state.q.iter().zip(&a1.state.q).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale);
    }
    println!("rattle, ρ∞ = 1 vs Newmark: {switches} flank changes in 3000 steps, worst |Δq|/max|q| = {worst:.2e}");
    assert!(switches >= 4, "{switches} flank changes");
    assert!(worst < 1e-9, "ρ∞ = 1 leaves Newmark's contact run by {worst:e}");

    let (mut sim, dt) = rattle(Scheme::GeneralizedAlpha { rho_inf: 0.7 });
    let mut seen = [0usize; 3];
    for n in 1..=40_000 {
        ripple(&mut sim, n, dt);
        sim.step();
        let (fl, f) = (sim.contact(0).unwrap(), sim.mesh_force(0));
        seen[(fl + 1) as usize] += 1;
        match fl {
            1 => assert!(f > 0.0, "step {n}: drive flank with force {f}"),
            -1 => assert!(f < 0.0, "step {n}: back flank with force {f}"),
            _ => assert_eq!(f, 0.0, "step {n}: separated with force {f}"),
        }
    }
    let ct = sim.contacts().unwrap();
    println!("rattle, ρ∞ = 0.7: back/separated/drive steps {seen:?}, {} unsettled", ct.unsettled[0]);
    assert!(seen.iter().all(|&s| s > 100), "back/separated/drive steps {seen:?}");
    assert_eq!(ct.unsettled[0], 0);
}
