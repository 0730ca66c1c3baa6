//! Unbalance response peaks that do not depend on the speed grid (issue 11
//! item 1): refined by golden-section search, with half-power bandwidths
//! and the API 684 amplification factor, coherent with the modal results.

use drivetrain::analysis::modal::ModalOptions;
use drivetrain::analysis::unbalance::UnbalancePeak;
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::model::Model;

fn grid(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
}

/// The peak of `node` under shaft `shaft`'s unbalance within 85–100 rad/s
/// (the 37.3 Hz torsional mode met by the output shaft's 1x line).
fn torsional_peak(asm: &Assembly, speeds: &[f64], node: usize) -> UnbalancePeak {
    let sw = asm.unbalance_sweep(&OperatingPoint::roller(0.0), speeds, &[node]).unwrap();
    let found: Vec<_> = sw.peaks.into_iter().filter(|p| p.excitation_shaft == 1 && (85.0..100.0).contains(&p.speed_rad_s)).collect();
    assert_eq!(found.len(), 1, "node {node}: {found:?}");
    found.into_iter().next().unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// Before the refinement, the default grid (10:1000:100) put this peak at
// 91.0 rad/s with 2.5 µm at node 56, a 1501-point grid over 85–100 rad/s
// at 93.80 rad/s with 112 µm, and the four nodes at 96.2, 95.1, 90.6 and
// 91.0 rad/s. Now both grids give the same peak to the search tolerance
// (1e-8 of the speed, half-power points 1e-11; the amplitude is flat at the top, so closer), and
// the same mode peaks at the same speed at every node: the nodes' peaks
// can differ only through the other modes' small share of the response.
#[test]
fn peaks_do_not_depend_on_the_grid() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let coarse = torsional_peak(&asm, &grid(10.0, 1000.0, 100), 56);
    let fine = torsional_peak(&asm, &grid(85.0, 100.0, 1501), 56);
    println!("coarse {coarse:?}\nfine {fine:?}");
    assert!(rel(coarse.speed_rad_s, fine.speed_rad_s) < 3e-8);
    assert!(rel(coarse.amplitude_m, fine.amplitude_m) < 1e-9);
    let (af_c, af_f) = (coarse.amplification_factor.unwrap(), fine.amplification_factor.unwrap());
    assert!(rel(af_c, af_f) < 1e-6, "AF {af_c} vs {af_f}");
    for node in [1, 23, 34] {
        let p = torsional_peak(&asm, &grid(10.0, 1000.0, 100), node);
        println!("node {node}: {:.6} rad/s, {:.4e} m, AF {:?}", p.speed_rad_s, p.amplitude_m, p.amplification_factor);
        assert!(rel(p.speed_rad_s, fine.speed_rad_s) < 1e-4, "node {node} peaks at {} rad/s", p.speed_rad_s);
    }
}

// Coherent with the modal analysis: the torsional mode at the peak speed
// has natural frequency η₂Ω/2π (the output shaft's 1x line, η₂ = 2.5) to
// O(ζ²), and for a mode this lightly damped (ζ ≈ 5.6e-4) the half-power
// amplification factor is 1/(2ζ) up to O(ζ) (the force grows as Ω² across
// the band): 0.5 % holds both with margin.
#[test]
fn amplification_factor_is_that_of_the_mode() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let p = torsional_peak(&asm, &grid(10.0, 1000.0, 100), 56);
    let modes = asm.modal(p.speed_rad_s, &ModalOptions::default()).unwrap();
    let m = &modes.modes[0];
    assert_eq!(format!("{:?}", m.whirl), "Torsional");
    let line_hz = 2.5 * p.speed_rad_s / (2.0 * std::f64::consts::PI);
    println!(
        "peak {} rad/s = {line_hz} Hz; mode {} Hz, ζ = {}; AF {:?}",
        p.speed_rad_s, m.natural_frequency_hz, m.damping_ratio, p.amplification_factor
    );
    assert!(rel(line_hz, m.natural_frequency_hz) < 1e-4);
    assert!(rel(p.frequency_hz, line_hz) < 1e-12);
    let af = p.amplification_factor.unwrap();
    assert!(rel(af, 1.0 / (2.0 * m.damping_ratio)) < 5e-3, "AF {af} vs 1/(2ζ) = {}", 1.0 / (2.0 * m.damping_ratio));
    let (lo, hi) = p.half_power_rad_s.unwrap();
    assert!(lo < p.speed_rad_s && p.speed_rad_s < hi);
}

// API 684 separation margins (API 617 §2.6.2.10): none below AF 2.5;
// 17(1 − 1/(AF − 1.5)) % at most 16 below the range; 10 + that, at most
// 26, above. AF 3.5: 8.5 % and 18.5 %; AF 100: the caps.
#[test]
fn api684_required_margins() {
    use drivetrain::analysis::api684::required_margin_pct as sm;
    assert_eq!((sm(2.4, true), sm(2.4, false)), (0.0, 0.0));
    assert!((sm(3.5, true) - 8.5).abs() < 1e-12 && (sm(3.5, false) - 18.5).abs() < 1e-12);
    assert_eq!((sm(100.0, true), sm(100.0, false)), (16.0, 26.0));
}

// The assessment of the default model against 80–120 rad/s: the torsional
// mode's crossing with the output shaft's 1x line (93.80 rad/s) lies inside
// the range with AF ≈ 895 ≫ 2.5, so it fails, 17.25 % from the range's
// lower end; its amplification factor is the unbalance peak's.
#[test]
fn api684_flags_the_critical_speed_inside_the_range() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let base = OperatingPoint::roller(0.0);
    let opts = ModalOptions::default();
    let camp = asm.campbell_at(&base, &grid(0.0, 300.0, 31), &opts).unwrap();
    let c = camp.critical_speeds.iter().find(|c| c.line == "1x output" && (90.0..100.0).contains(&c.speed_rad_s)).unwrap();
    let peak = asm.unbalance_peak_near(&base, 1, c.speed_rad_s, 0.05, &[1, 23, 34, 56]).unwrap().unwrap();
    let sweep = drivetrain::analysis::unbalance::UnbalanceSweep { points: vec![], peaks: vec![peak.clone()], skipped: vec![] };
    let a = asm.api684(&base, &camp, &sweep, (80.0, 120.0), &opts).unwrap();
    let k = a.criticals.iter().find(|k| k.track == c.track && k.line == c.line).unwrap();
    println!("{k:?}");
    assert_eq!(k.position, drivetrain::analysis::api684::Position::Inside);
    assert_eq!(k.amplification_factor, peak.amplification_factor);
    assert!(k.amplification_factor.unwrap() > 800.0);
    assert_eq!(k.pass, Some(false));
    let want = -100.0 * ((c.speed_rad_s - 80.0) / 80.0).min((120.0 - c.speed_rad_s) / 120.0);
    assert!((k.actual_margin_pct - want).abs() < 1e-12 && (want + 17.25).abs() < 0.01, "{}", k.actual_margin_pct);
    // Every other 1x critical in this sweep lies above 120 rad/s.
    assert!(a.criticals.iter().filter(|x| x.speed_rad_s > 120.0).all(|x| x.position == drivetrain::analysis::api684::Position::Above));
}
