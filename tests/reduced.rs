//! The reduced integrator on the models wind-turbine users run: the 5 MW
//! examples (three parallel meshes; a planetary stage with three planets,
//! twelve rotating planet springs, and two parallel meshes) in the torque
//! drive (the train turns freely: its rigid rotation is a basis vector),
//! 40 modes for the parallel example, 80 for the planetary one,
//! under a broadband rotor-torque history, against the full order.
//!
//! The measure is the one the co-simulation sees: each output's part below
//! 50 Hz (the Nyquist frequency of a 10 ms communication step), its mean
//! removed, Hann-weighted ([`band_rms`]); the error is the RMS of the
//! difference reduced − full in that band over the RMS of the full order's
//! fluctuation in it. Target (issue 22, item 4): 1 % for the shaft torques
//! and the main-bearing displacements (the bearings' force is K q + C q'
//! of them). A wrong projection of the planet springs, a missing static
//! vector or a basis frozen at the wrong carrier angle each cost far more.

use drivetrain::analysis::dt_check::band_rms;
use drivetrain::analysis::reduced::Truncation;
use drivetrain::analysis::signal::{TorqueInputs, TorqueSignal};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Order, Probe, SimOptions, TimeResponse};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::Model;
use std::sync::Arc;
use std::time::Instant;

const SPLIT_HZ: f64 = 50.0;

/// A 5 MW example in the torque drive, as its torque FMU (the meshes'
/// backlash too: at rated the teeth stay on their drive flanks, through the
/// contact step of both integrators).
fn torque_drive(json: &str) -> Arc<Assembly> {
    let m = Model::from_json(json).unwrap();
    assert!(m.meshes.iter().any(|x| x.backlash_m.is_some()), "the example has backlash");
    Arc::new(Assembly::new(&m.for_torque_drive().unwrap()).unwrap())
}

/// A rotor torque of mean `t0` with ±10 % of broadband content (0.1–20 Hz,
/// twelve sines of fixed phases) as a tabulated profile.
fn rotor_torque(t0: f64, t_end: f64) -> TorqueSignal {
    let n = (t_end / 1e-3).round() as usize;
    let time_s: Vec<f64> = (0..=n).map(|k| k as f64 * 1e-3).collect();
    let torque_n_m = time_s
        .iter()
        .map(|&t| {
            t0 + (0..12)
                .map(|j| {
                    let f = 0.1 * 200f64.powf(j as f64 / 11.0);
                    0.1 / 12f64.sqrt() * t0 * (2.0 * std::f64::consts::PI * f * t + 1.7 * j as f64).sin()
                })
                .sum::<f64>()
        })
        .collect();
    TorqueSignal::Profile { time_s, torque_n_m }
}

fn run(asm: &Arc<Assembly>, order: Order, t_end: f64, main_bearings: &[usize]) -> TimeResponse {
    let m = &asm.model;
    let speed = m.rated_input_speed_rad_s.unwrap();
    // Rated: 5 MW at the rotor speed, the generator torque balancing it.
    let t_in = 5e6 / speed;
    let eta_g = asm.topology.eta_of_node(m.generator_node.unwrap()).abs();
    let op = OperatingPoint { generator_torque_n_m: t_in / eta_g, ..OperatingPoint::new(speed, t_in, BearingKind::Roller) };
    let opts = SimOptions {
        op,
        t_end,
        dt: m.newmark_step_s.unwrap(),
        keep_last: t_end,
        start: InitialCondition::Static,
        mesh: MeshModel::Cai,
        probes: main_bearings.iter().flat_map(|&node| [0, 1].map(|dof| Probe { node, dof })).collect(),
        torques: TorqueInputs { input: Some(rotor_torque(t_in, t_end)), generator: None },
        scheme: Default::default(),
        order,
    };
    let t = Instant::now();
    let r = asm.simulate(&opts, |_| {}).unwrap();
    println!("{order:?}: {} steps in {:.2} s", r.steps, t.elapsed().as_secs_f64());
    r
}

/// Per output (shaft torques, main-bearing displacements): the low-band
/// error of `red` against `full`.
fn low_band_errors(full: &TimeResponse, red: &TimeResponse) -> Vec<(String, f64, f64)> {
    let mut out = Vec::new();
    let mut pairs: Vec<(String, &[f64], &[f64])> = Vec::new();
    for ((name, a), (_, b)) in full.torques.iter().zip(&red.torques) {
        pairs.push((name.clone(), a, b));
    }
    for (k, p) in full.probes.iter().enumerate() {
        pairs.push((p.column(), &full.values[k], &red.values[k]));
    }
    for (name, a, b) in pairs {
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
        let (scale, _) = band_rms(a, full.dt, SPLIT_HZ);
        let (err, _) = band_rms(&d, full.dt, SPLIT_HZ);
        // What a master sees: instantaneous samples every 10 ms, where
        // content above 50 Hz (the mesh lines) folds into the band.
        let every = (0.01 / full.dt).round() as usize;
        let fluct = |x: &[f64]| {
            let s: Vec<f64> = x.iter().skip(every - 1).step_by(every).copied().collect();
            let mean = s.iter().sum::<f64>() / s.len() as f64;
            s.into_iter().map(|v| v - mean).collect::<Vec<f64>>()
        };
        let (fa, fd) = (fluct(a), fluct(&d));
        let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        println!("  {name}: sampled every 10 ms, reduced error {:.4} % of the samples' fluctuation", 100.0 * rms(&fd) / rms(&fa));
        out.push((name, scale, err / scale));
    }
    out
}

fn check(json: &str, what: &str, main_bearings: &[usize], modes: usize) {
    let asm = torque_drive(json);
    let t_end = 3.0;
    let full = run(&asm, Order::Full, t_end, main_bearings);
    let red = run(&asm, Order::Reduced(Truncation::Modes(modes)), t_end, main_bearings);
    let basis = red.reduced.as_ref().unwrap();
    println!(
        "{what}: {} modes (to {:.0} Hz) + {} static vectors of {} DOFs",
        basis.modes, basis.highest_mode_hz, basis.augmented, asm.n_dof
    );
    let errs = low_band_errors(&full, &red);
    let mut bad = Vec::new();
    for (name, scale, e) in &errs {
        println!("  {name}: low-band RMS {scale:.3e}, reduced error {:.4} %", 100.0 * e);
        if !(*e <= 0.01) {
            bad.push(format!("{name}: {:.3} %", 100.0 * e));
        }
    }
    assert!(errs.len() >= 4, "{errs:?}");
    assert!(bad.is_empty(), "{what}: reduced off by more than 1 % below {SPLIT_HZ} Hz: {bad:?}");
}

#[test]
fn reduced_parallel_5mw_torque_drive_matches_full_order() {
    check(include_str!("../models/nrel5mw_parallel.json"), "5 MW parallel", &[3, 7], 40);
}

#[test]
fn reduced_planetary_5mw_torque_drive_matches_full_order() {
    // 40 modes (to 605 Hz) leave the input-shaft main bearing's x 2.1 % off
    // (60 modes: 1.7 %); the modes between 1.2 and 2.2 kHz carry it.
    check(include_str!("../models/nrel5mw_planetary.json"), "5 MW planetary", &[3, 7], 80);
}
