//! The default model on journal bearings against roller bearings (the
//! paper's Figure 15): soft films at low speed give low modes rising from
//! near 0 Hz, and the films' cross-coupling makes a mode unstable (oil whirl).

use drivetrain::analysis::campbell::linspace;
use drivetrain::analysis::modal::ModalOptions;
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::Model;
use std::f64::consts::PI;

fn lowest(asm: &Assembly, w: f64, kind: BearingKind) -> f64 {
    let r = asm.modal_at(&OperatingPoint::new(w, 0.0, kind), &ModalOptions { n_modes: 4, ..Default::default() }).unwrap();
    r.modes[0].damped_frequency_hz
}

// Roller bearings hold the shafts at 7e7 N/m whatever the speed: the lowest
// mode is the 37.3 Hz torsional one. The films are nearly free at low speed
// (stiffness ∝ Ω), so the journal model's lowest modes start near 0 Hz and
// climb with speed — the "free body modes" the paper points out.
#[test]
fn journal_low_modes_rise_from_near_zero() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    assert!(lowest(&asm, 10.0, BearingKind::Roller) > 37.0);
    let speeds = [5.0, 10.0, 20.0, 50.0, 100.0, 200.0];
    let f: Vec<f64> = speeds.iter().map(|&w| lowest(&asm, w, BearingKind::Journal)).collect();
    assert!(f[0] < 1.0, "lowest journal mode at 5 rad/s: {} Hz", f[0]);
    for p in f.windows(2) {
        assert!(p[1] > p[0], "lowest journal mode must rise with speed: {f:?}");
    }
    // Still far below the roller system's lowest mode at 200 rad/s.
    assert!(f[5] < 0.5 * lowest(&asm, 200.0, BearingKind::Roller), "{f:?}");
}

// Short journal bearings destabilise a forward mode near half the journal
// speed (oil whirl). The roller model stays stable over the whole sweep.
#[test]
fn journal_bearings_have_an_oil_whirl_onset() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let speeds = linspace(10.0, 1000.0, 34);
    let opts = ModalOptions { n_modes: 12, ..Default::default() };
    let roller = asm.campbell_at(&OperatingPoint::roller(0.0), &speeds, &opts).unwrap();
    assert!(roller.instability_onset.is_none());
    assert!(roller.tracks.iter().all(|t| t.points.iter().all(|p| !p.unstable)));
    let journal = asm.campbell_at(&OperatingPoint::new(0.0, 0.0, BearingKind::Journal), &speeds, &opts).unwrap();
    let onset = journal.instability_onset.as_ref().expect("an unstable mode");
    assert!(!onset.unstable_from_first_point);
    assert!(onset.speed_rad_s > 200.0 && onset.speed_rad_s < 400.0, "onset at {} rad/s", onset.speed_rad_s);
    // Whirl ratio against the output shaft (2.5 Ω), whose bearings carry it.
    let ratio = onset.frequency_hz / (2.5 * onset.speed_rad_s / (2.0 * PI));
    assert!(ratio > 0.4 && ratio < 0.55, "whirl ratio {ratio}");
    // The unstable points are those with negative log decrement, and above the onset.
    for t in &journal.tracks {
        for p in &t.points {
            assert_eq!(p.unstable, p.log_decrement < 0.0);
            if p.unstable {
                assert!(p.speed_rad_s >= onset.speed_rad_s);
            }
        }
    }
}

// A sweep from 0 rad/s skips the speeds the theory cannot describe and says why.
#[test]
fn journal_sweep_from_rest_skips_and_reports() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let c = asm
        .campbell_at(
            &OperatingPoint::new(0.0, 0.0, BearingKind::Journal),
            &[0.0, 1.0, 50.0, 100.0],
            &ModalOptions { n_modes: 6, ..Default::default() },
        )
        .unwrap();
    let skipped: Vec<f64> = c.skipped_speeds.iter().map(|s| s.speed_rad_s).collect();
    assert_eq!(skipped, vec![0.0, 1.0]);
    assert!(c.skipped_speeds[0].reason.contains("0 rad/s"));
    assert!(c.skipped_speeds[1].reason.contains("eccentricity ratio"));
    assert!(c.tracks.iter().all(|t| t.points.iter().all(|p| p.speed_rad_s >= 50.0)));
}

// Coefficients are recomputed at every speed of the sweep and for every torque.
#[test]
fn coefficients_follow_speed_and_torque() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let at = |w: f64, t: f64| asm.bearing_coefficients(&OperatingPoint::new(w, t, BearingKind::Journal)).unwrap();
    let (a, b, c) = (at(100.0, 0.0), at(200.0, 0.0), at(100.0, 100.0));
    for i in 0..4 {
        assert!((a[i].k - b[i].k).norm() > 1e-3 * a[i].k.norm(), "bearing {i} did not change with speed");
        assert!((a[i].k - c[i].k).norm() > 1e-3 * a[i].k.norm(), "bearing {i} did not change with torque");
    }
}
