//! Gear-pair geometry (ISO 21771) and Cai's time-varying mesh stiffness
//! (paper Eqs. 12–25, SPEC §6), against hand calculations from the paper's
//! Table 1 data: z = 50/20, d = 150/60 mm, b = 25 mm, α_n = 20°, β = 30°.

use drivetrain::elements::gear::{CaiStiffness, PairGeometry};
use drivetrain::model::Model;
use std::f64::consts::PI;

fn geometry() -> PairGeometry {
    let m = Model::paper_default();
    PairGeometry::new(&m.gears[0], &m.gears[1])
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The hand calculation, from Table 1 only (not from the model file).
struct Hand {
    mn: f64,
    mt: f64,
    at: f64,
    bb: f64,
    rb1: f64,
    rb2: f64,
    ra1: f64,
    ra2: f64,
    a: f64,
    pbt: f64,
    ea: f64,
    eb: f64,
    h: f64,
    zv1: f64,
    zv2: f64,
}

fn hand() -> Hand {
    let (z1, z2) = (50.0, 20.0);
    let (d1, d2) = (0.150, 0.060);
    let b = 0.025;
    let an = 20f64.to_radians();
    let beta = 30f64.to_radians();
    let mn = d1 * beta.cos() / z1; // normal module
    let mt = d1 / z1; // transverse module
    assert!(rel(d2 * beta.cos() / z2, mn) < 1e-14, "Table 1 gears share the module");
    let at = (an.tan() / beta.cos()).atan();
    let bb = (beta.sin() * an.cos()).asin();
    let (r1, r2) = (d1 / 2.0, d2 / 2.0);
    let (rb1, rb2) = (r1 * at.cos(), r2 * at.cos());
    let (ra1, ra2) = (r1 + mn, r2 + mn); // addendum = m_n, no profile shift
    let a = r1 + r2;
    let pbt = PI * mt * at.cos();
    let ea = ((ra1 * ra1 - rb1 * rb1).sqrt() + (ra2 * ra2 - rb2 * rb2).sqrt() - a * at.sin()) / pbt;
    let eb = b * beta.sin() / (PI * mn);
    let c3 = beta.cos().powi(3);
    Hand { mn, mt, at, bb, rb1, rb2, ra1, ra2, a, pbt, ea, eb, h: 2.25 * mn, zv1: z1 / c3, zv2: z2 / c3 }
}

// ISO 21771 geometry written out by hand, compared field by field with
// PairGeometry to 1e-12 relative (the same closed forms, so only round-off may
// differ). Plausible magnitudes: m_n = 2.598 mm, α_t = 22.796°, ε_α ≈ 1.358,
// ε_β ≈ 1.531, ε_γ ≈ 2.889 (to 1e-3, from an independent calculator run).
#[test]
fn iso21771_geometry_matches_hand_calculation() {
    let g = geometry();
    let h = hand();
    let pairs = [
        ("m_n", g.normal_module, h.mn),
        ("m_t", g.transverse_module, h.mt),
        ("α_n", g.normal_pressure_angle, 20f64.to_radians()),
        ("β", g.helix_angle, 30f64.to_radians()),
        ("α_t", g.transverse_pressure_angle, h.at),
        ("β_b", g.base_helix_angle, h.bb),
        ("r1", g.pitch_radius1, 0.075),
        ("r2", g.pitch_radius2, 0.030),
        ("r_b1", g.base_radius1, h.rb1),
        ("r_b2", g.base_radius2, h.rb2),
        ("r_a1", g.tip_radius1, h.ra1),
        ("r_a2", g.tip_radius2, h.ra2),
        ("a", g.centre_distance, h.a),
        ("h", g.tooth_height, h.h),
        ("b", g.face_width, 0.025),
        ("P_bt", g.base_pitch, h.pbt),
        ("ε_α", g.contact_ratio_transverse, h.ea),
        ("ε_β", g.contact_ratio_overlap, h.eb),
        ("ε_γ", g.contact_ratio_total, h.ea + h.eb),
        ("z_v1", g.virtual_teeth1, h.zv1),
        ("z_v2", g.virtual_teeth2, h.zv2),
    ];
    for (name, got, want) in pairs {
        println!("{name}: {got:.12e} (hand {want:.12e})");
        assert!(rel(got, want) < 1e-12, "{name}: {got} vs hand {want}");
    }
    assert_eq!((g.z1, g.z2), (50, 20));
    assert!((g.normal_module * 1e3 - 2.598).abs() < 1e-3);
    assert!((g.transverse_pressure_angle.to_degrees() - 22.796).abs() < 1e-3);
    assert!((g.contact_ratio_transverse - 1.358).abs() < 1e-3, "ε_α = {}", g.contact_ratio_transverse);
    assert!((g.contact_ratio_overlap - 1.531).abs() < 1e-3, "ε_β = {}", g.contact_ratio_overlap);
    assert!((g.contact_ratio_total - 2.889).abs() < 1e-3, "ε_γ = {}", g.contact_ratio_total);
    // Base pitch = base circumference / z for both gears (same base pitch is what lets them mesh).
    assert!(rel(2.0 * PI * g.base_radius1 / 50.0, g.base_pitch) < 1e-12);
    assert!(rel(2.0 * PI * g.base_radius2 / 20.0, g.base_pitch) < 1e-12);
}

// Periodicity: k is periodic in the driver angle with the tooth-pass period
// 2π/z₁ (k(φ) = k(φ + 2π/z₁) at 500 generic angles over several turns, 1e-9
// relative: only the round-off of the mod), and in contact position with P_bt
// (r_b1·2π/z₁ = P_bt to 1e-12). P_bt is the fundamental period: shifting by
// P_bt/2 or P_bt/3 changes k by more than 1 % of the mean somewhere.
#[test]
fn stiffness_periodic_with_tooth_pass() {
    let g = geometry();
    let c = CaiStiffness::new(&g);
    let period = c.period_angle();
    assert!(rel(period, 2.0 * PI / 50.0) < 1e-15);
    assert!(rel(c.base_radius1 * period, g.base_pitch) < 1e-12);
    assert!(rel(c.base_pitch, g.base_pitch) < 1e-15);
    for i in 0..500 {
        let phi = -3.0 + 0.0371 * i as f64 + 1e-3 * 2f64.sqrt();
        let (k0, k1, k5) = (c.at_angle(phi), c.at_angle(phi + period), c.at_angle(phi + 5.0 * period));
        assert!(k0 > 0.0);
        assert!(rel(k1, k0) < 1e-9 && rel(k5, k0) < 1e-9, "φ = {phi}: {k0} {k1} {k5}");
        let s = 0.0123 * i as f64 - 1.0 + 1e-4 * 3f64.sqrt();
        assert!(rel(c.at_position(s + g.base_pitch), c.at_position(s)) < 1e-9);
        // at_angle is at_position of s = r_b1 φ.
        assert!(rel(c.at_angle(phi), c.at_position(c.base_radius1 * phi)) < 1e-15);
    }
    let mean = c.mean();
    for frac in [0.5, 1.0 / 3.0] {
        let d = (0..1000)
            .map(|i| {
                let s = g.base_pitch * (i as f64 + 0.5) / 1000.0;
                (c.at_position(s + frac * g.base_pitch) - c.at_position(s)).abs()
            })
            .fold(0.0, f64::max);
        assert!(d > 0.01 * mean, "k looks periodic with P_bt·{frac}");
    }
}

// Mesh (tooth-pass) frequency z₁Ω/2π: 795.8 Hz at 100 rad/s (SPEC §6) to
// 0.05 Hz, exactly 50·Ω/2π to 1e-12, sign-independent of Ω; and it equals
// 1/(tooth-pass period in time) = Ω/(2π/z₁) [Hz].
#[test]
fn mesh_frequency_at_100_rad_s() {
    let g = geometry();
    let c = CaiStiffness::new(&g);
    let f = g.mesh_frequency_hz(100.0);
    assert!((f - 795.8).abs() < 0.05, "mesh frequency {f}");
    assert!(rel(f, 5000.0 / (2.0 * PI)) < 1e-12);
    assert!(rel(g.mesh_frequency_hz(-100.0), f) < 1e-15);
    assert!(rel(100.0 / c.period_angle(), f) < 1e-12);
}

// Peak stiffness k_p from Eqs. 19–25 by hand (b in mm, result in N/µm, ×1e6
// for N/m; β in degrees and b/h dimensionless in Eqs. 13 and 20; y = C_y = 0):
// equals CaiStiffness::k_peak and c_a to 1e-12 relative; magnitude
// k_p ≈ 306.7 N/µm, C_a ≈ −14.23. A single pair peaks at k_p in the middle of
// its contact (X̄ = ε_γP_bt/2) and follows k_p exp(C_a|X|³) elsewhere (1e-12).
#[test]
fn peak_stiffness_matches_eqs_19_to_25() {
    let g = geometry();
    let c = CaiStiffness::new(&g);
    let h = hand();
    let b_mm = 25.0;
    let bh = 0.025 / h.h;
    let beta_deg = 30.0;
    let c0 = 2.25 / ((-0.166 * bh + 0.08) * (beta_deg - 5.0) + 44.5);
    let (c1, c3) = (-0.00854, 2.9784);
    let denom = c0 + c1 * (1.0 / h.zv1 + 1.0 / h.zv2) + c3 * (1.0 / (h.zv1 * h.zv1) + 1.0 / (h.zv2 * h.zv2));
    let kp = b_mm / denom * 1e6;
    let ca = 0.322 * (beta_deg - 5.0) + (0.23 * bh - 23.26);
    println!("k_p = {kp:.6e} N/m (lib {:.6e}), C_a = {ca:.6} (lib {:.6})", c.k_peak, c.c_a);
    assert!(rel(c.k_peak, kp) < 1e-12, "k_peak {} vs hand {kp}", c.k_peak);
    assert!(rel(c.c_a, ca) < 1e-12, "c_a {} vs hand {ca}", c.c_a);
    assert!((kp / 1e6 - 306.7).abs() < 0.1);
    assert!((ca + 14.23).abs() < 0.01);
    assert_eq!(c.pairs, 3);
    // Pair i = 1 sits at X̄ = mod(s, P) + P; put it at the centre of contact.
    let p = g.base_pitch;
    let s_mid = 0.5 * g.contact_ratio_total * p - p;
    assert!(rel(c.pair_stiffness(s_mid, 1), kp) < 1e-12);
    for &xbar in &[0.1 * p, 0.7 * p, 1.3 * p, 2.5 * p] {
        // Find s and i with X̄_i = xbar: i = 2 - floor(xbar/P), mod(s, P) = xbar - floor·P.
        let fl = (xbar / p).floor();
        let i = 2 - fl as usize;
        let s = xbar - fl * p;
        let x = (xbar - 0.5 * g.contact_ratio_total * p) / (1.125 * g.contact_ratio_transverse * p);
        let want = kp * (ca * x.abs().powi(3)).exp();
        assert!(rel(c.pair_stiffness(s, i), want) < 1e-12, "X̄ = {xbar}: {} vs {want}", c.pair_stiffness(s, i));
    }
}

// Number of tooth pairs in contact over one period: with ε_γ = 2.889 it
// alternates between 3 and 2 and never takes another value; the fraction of
// the period with 3 pairs is ε_γ − 2 = 0.889 (within 2 samples of 20 000).
// Total stiffness: min < mean < max; the mean equals (1/P_bt) ∫₀^{ε_γP_bt}
// k_pair dX̄ (each pair sweeps its contact once per period), computed here by
// composite Simpson on the smooth half-interval, to 1e-7 relative (the
// library's 20 000-sample trapezoid is limited by the contact-entry jump of
// k_p·6e-6, ~1e-10 of the mean).
#[test]
fn pairs_in_contact_alternate_and_mean_is_bracketed() {
    let g = geometry();
    let c = CaiStiffness::new(&g);
    let p = g.base_pitch;
    let n = 20_000;
    let (mut three, mut two, mut transitions) = (0usize, 0usize, 0usize);
    let mut last = 0usize;
    for i in 0..n {
        let s = p * (i as f64 + 0.5) / n as f64;
        let count = (0..c.pairs).filter(|&k| c.pair_stiffness(s, k) > 0.0).count();
        match count {
            3 => three += 1,
            2 => two += 1,
            other => panic!("{other} pairs in contact at s = {s}"),
        }
        if i > 0 && count != last {
            transitions += 1;
        }
        last = count;
    }
    println!("3 pairs: {three}, 2 pairs: {two}, transitions {transitions}");
    assert!(three > 0 && two > 0);
    assert!(transitions >= 1 && transitions <= 2, "more than one 3→2→3 cycle per period");
    let frac = three as f64 / n as f64;
    assert!((frac - (g.contact_ratio_total - 2.0)).abs() < 2.0 / n as f64, "3-pair fraction {frac}");

    let st = c.statistics(n);
    println!("k min {:.6e}, mean {:.6e}, max {:.6e}, mean() {:.6e}", st.min, st.mean, st.max, c.mean());
    assert!(st.min < st.mean && st.mean < st.max);
    assert!(st.min > 0.0);
    assert!(rel(c.mean(), st.mean) < 1e-7);
    // Independent mean: k_p w ∫_{-a}^{a} exp(C_a|x|³) dx / P_bt, w = 1.125 ε_α P_bt, a = ε_γ/(2.25 ε_α).
    let w = 1.125 * g.contact_ratio_transverse * p;
    let a = g.contact_ratio_total / (2.25 * g.contact_ratio_transverse);
    let m = 20_000;
    let hstep = a / m as f64;
    let f = |x: f64| (c.c_a * x.powi(3)).exp();
    let mut sum = f(0.0) + f(a);
    for i in 1..m {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * hstep);
    }
    let integral = 2.0 * sum * hstep / 3.0;
    let mean_exact = c.k_peak * w * integral / p;
    println!("independent mean {mean_exact:.9e}");
    assert!(rel(c.mean(), mean_exact) < 1e-7, "mean {} vs {mean_exact}", c.mean());
    // The mean lies between 2 and 3 peak stiffnesses' worth (2 to 3 pairs, each ≤ k_p).
    assert!(st.max <= 3.0 * c.k_peak && st.mean > c.k_peak);
}
