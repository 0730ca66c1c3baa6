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

// Issue 11 item 2: the onset is the root of the followed mode's log
// decrement, not an interpolation between grid points. Before, a 10 rad/s
// grid gave 295.12 rad/s and a 1 rad/s grid 294.774; now a coarse and a
// fine grid agree to 1e-9 (the root-finder stops at 1e-10 of the speed),
// and at the onset the mode's log decrement is zero to the same order.
#[test]
fn onset_does_not_depend_on_the_grid() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let base = OperatingPoint::new(0.0, 0.0, BearingKind::Journal);
    let opts = ModalOptions::default();
    let coarse = asm.campbell_at(&base, &linspace(0.0, 1000.0, 101), &opts).unwrap().instability_onset.unwrap();
    let fine = asm.campbell_at(&base, &linspace(250.0, 350.0, 101), &opts).unwrap().instability_onset.unwrap();
    println!("coarse {coarse:?}\nfine {fine:?}");
    assert!(!coarse.unstable_from_first_point && !fine.unstable_from_first_point);
    assert!((coarse.speed_rad_s - fine.speed_rad_s).abs() < 1e-9 * fine.speed_rad_s);
    // Just below and above the onset: the mode at its frequency is stable, then not.
    let mode_near = |w: f64| {
        let r = asm.modal_at(&OperatingPoint { speed_rad_s: w, ..base }, &opts).unwrap();
        r.modes
            .into_iter()
            .min_by(|a, b| (a.damped_frequency_hz - fine.frequency_hz).abs().total_cmp(&(b.damped_frequency_hz - fine.frequency_hz).abs()))
            .unwrap()
    };
    let (below, above) = (mode_near(fine.speed_rad_s * (1.0 - 1e-6)), mode_near(fine.speed_rad_s * (1.0 + 1e-6)));
    assert!(below.log_decrement > 0.0 && above.log_decrement < 0.0, "{} {}", below.log_decrement, above.log_decrement);
}

// Critical speeds are solved for: the crossings of a 101-point and a
// 201-point sweep agree to 1e-9, and the torsional mode's crossing with
// the output shaft's 1x line is where the mode's damped frequency equals
// 2.5Ω/2π.
#[test]
fn critical_speeds_do_not_depend_on_the_grid() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let opts = ModalOptions::default();
    let a = asm.campbell(&linspace(0.0, 1000.0, 101), &opts).unwrap().critical_speeds;
    let b = asm.campbell(&linspace(0.0, 1000.0, 201), &opts).unwrap().critical_speeds;
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.line, y.line);
        assert!((x.speed_rad_s - y.speed_rad_s).abs() < 1e-9 * x.speed_rad_s.max(1.0), "{} {} vs {}", x.line, x.speed_rad_s, y.speed_rad_s);
    }
    let c =
        a.iter().find(|c| c.line.contains("output") && (90.0..100.0).contains(&c.speed_rad_s)).expect("torsional crossing of 1x output");
    let m = asm.modal(c.speed_rad_s, &opts).unwrap().modes.remove(0);
    assert!(
        (m.damped_frequency_hz - 2.5 * c.speed_rad_s / (2.0 * PI)).abs() < 1e-8 * m.damped_frequency_hz,
        "{c:?} {}",
        m.damped_frequency_hz
    );
}

// The sweep's speeds and the refinements are shared out over threads; the
// diagram (skipped speeds, tracks, critical speeds, onset) is the same to
// the bit on one thread or several.
#[test]
fn campbell_does_not_depend_on_the_thread_count() {
    faer::set_global_parallelism(faer::Par::Seq);
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let base = OperatingPoint::new(0.0, 0.0, BearingKind::Journal);
    let speeds = linspace(0.0, 600.0, 13);
    let opts = ModalOptions { n_modes: 10, ..Default::default() };
    let one = asm.campbell_at_threads(&base, &speeds, &opts, 1).unwrap();
    assert!(!one.skipped_speeds.is_empty() && !one.critical_speeds.is_empty() && one.instability_onset.is_some());
    let one = serde_json::to_string(&one).unwrap();
    for threads in [2, 5] {
        let many = serde_json::to_string(&asm.campbell_at_threads(&base, &speeds, &opts, threads).unwrap()).unwrap();
        assert!(many == one, "{threads} threads give another diagram than one");
    }
}
