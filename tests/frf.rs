//! Frequency response functions (issue 11 item 8), coherent with the modal
//! results: a mode's resonance in the FRF sits at its natural frequency
//! with its half-power bandwidth 2ζf; without gyroscopics (Ω = 0) the
//! system is symmetric, so H is reciprocal.

use drivetrain::analysis::frf::{FrfInput, FrfOutput};
use drivetrain::analysis::modal::ModalOptions;
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::dof;
use drivetrain::model::Model;

fn asm() -> Assembly {
    Assembly::new(&Model::paper_default()).unwrap()
}

// Torque at node 1 (the input) to twist at node 56 (the generator end) at
// 100 rad/s: the lowest, torsional mode (37.32 Hz, ζ = 5.6e-4) appears as
// a peak at its damped frequency with half-power bandwidth 2ζf_n. The
// fine grid puts the peak within one step of 0.0002 Hz; the bandwidth of
// a mode this isolated is 2ζf to O(ζ): 1 % holds with margin.
#[test]
fn torsional_resonance_matches_the_mode() {
    let a = asm();
    let op = OperatingPoint::roller(100.0);
    let m = a.modal_at(&op, &ModalOptions::default()).unwrap().modes.remove(0);
    let f0 = m.natural_frequency_hz;
    let freqs: Vec<f64> = (0..2001).map(|i| f0 - 0.2 + 0.4 * i as f64 / 2000.0).collect();
    let h = a.frf(&op, FrfInput::Dof { node: 1, dof: dof::TZ }, FrfOutput::Dof { node: 56, dof: dof::TZ }, &freqs).unwrap();
    let (k, top) = h.iter().enumerate().max_by(|x, y| x.1.amplitude.total_cmp(&y.1.amplitude)).unwrap();
    println!(
        "mode {f0} Hz (damped {}), ζ = {}; FRF peak {} Hz, {} rad/(N.m)",
        m.damped_frequency_hz, m.damping_ratio, top.frequency_hz, top.amplitude
    );
    assert!((top.frequency_hz - m.damped_frequency_hz).abs() <= 0.0004, "{} vs {}", top.frequency_hz, m.damped_frequency_hz);
    assert!(k > 0 && k < h.len() - 1);
    let hp = top.amplitude / 2f64.sqrt();
    let lo = h[..k].iter().rev().find(|p| p.amplitude < hp).unwrap().frequency_hz;
    let hi = h[k..].iter().find(|p| p.amplitude < hp).unwrap().frequency_hz;
    let want = 2.0 * m.damping_ratio * f0;
    println!("half-power band {} Hz, 2ζf = {want} Hz", hi - lo);
    assert!(((hi - lo) - want).abs() < 0.01 * want + 0.0004, "{} vs {want}", hi - lo);
}

// Reciprocity at Ω = 0 (M, K, C symmetric, no gyroscopic coupling): a force
// at node 1 along x read at node 56 along y equals the converse, to
// rounding; and the gear-noise path (unit transmission error of the mesh
// to the force of the first bearing) is finite and nonzero.
#[test]
fn reciprocal_at_rest_and_gear_noise_path() {
    let a = asm();
    let op = OperatingPoint::roller(0.0);
    let freqs = [5.0, 37.0, 150.0, 800.0];
    let ab = a.frf(&op, FrfInput::Dof { node: 1, dof: dof::X }, FrfOutput::Dof { node: 56, dof: dof::Y }, &freqs).unwrap();
    let ba = a.frf(&op, FrfInput::Dof { node: 56, dof: dof::Y }, FrfOutput::Dof { node: 1, dof: dof::X }, &freqs).unwrap();
    for (p, q) in ab.iter().zip(&ba) {
        let d = ((p.re - q.re).powi(2) + (p.im - q.im).powi(2)).sqrt();
        assert!(d <= 1e-9 * p.amplitude.max(1e-30), "{} Hz: {p:?} vs {q:?}", p.frequency_hz);
    }
    let noise = a
        .frf(&OperatingPoint::roller(100.0), FrfInput::Mesh { index: 0 }, FrfOutput::BearingForce { index: 0, axis: 1 }, &[795.8])
        .unwrap();
    println!("TE to bearing force at 795.8 Hz: {:?}", noise[0]);
    assert!(noise[0].amplitude.is_finite() && noise[0].amplitude > 0.0);
}
