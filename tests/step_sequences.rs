//! Communication steps of any size (issue 9 item 1): over random step
//! sequences the outputs at the communication points agree with the same run
//! at uniform steps of Δt.
//!
//! Each sequence is a list of pairs (a, kΔt − a): a short step a of any size
//! from 1e-15 s to Δt, then the rest of k internal steps, so every pair ends
//! on the uniform run's grid and can be compared there. Error budget: a step
//! shorter than 1e-3·Δt is carried into the next one, so the pair is
//! integrated as k steps of Δt: bit-identical to the uniform run. A longer a
//! is integrated exactly (a, then Δt − a): the state differs from the uniform
//! run by that step pair's local Newmark error, O((ωΔt)³) of the vibration
//! at the highest excited frequency ω (the 796 Hz mesh: ωΔt = 0.05, 1e-4 of
//! the vibration amplitude) per pair; over ≤ 12 pairs 2e-3 of the vibration
//! amplitude bounds it with margin.

use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator, MIN_STEP_FRACTION};
use drivetrain::assembly::{dof_index, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::elements::dof;
use drivetrain::model::Model;
use proptest::prelude::*;
use std::sync::{Arc, OnceLock};

const DT: f64 = 1e-5;

fn sim() -> Simulator {
    static ASM: OnceLock<Arc<Assembly>> = OnceLock::new();
    let asm = ASM.get_or_init(|| Arc::new(Assembly::new(&Model::paper_default()).unwrap())).clone();
    Simulator::new(asm, OperatingPoint::new(100.0, 100.0, BearingKind::Roller), DT, MeshModel::Cai, InitialCondition::Steady).unwrap()
}

fn probes() -> Vec<usize> {
    [3, 27, 30, 54].iter().flat_map(|&n| [dof_index(n, dof::X), dof_index(n, dof::Y)]).chain([dof_index(23, dof::TZ)]).collect()
}

/// Half the peak-to-peak of each probe over 0.1 s of the uniform run (the
/// slowest line, 15.9 Hz, has a 63 ms period): the vibration amplitude.
fn amplitudes() -> Vec<f64> {
    static AMP: OnceLock<Vec<f64>> = OnceLock::new();
    AMP.get_or_init(|| {
        let mut s = sim();
        let idx = probes();
        let (mut lo, mut hi) = (vec![f64::INFINITY; idx.len()], vec![f64::NEG_INFINITY; idx.len()]);
        for _ in 0..10_000 {
            s.step();
            for (j, &i) in idx.iter().enumerate() {
                lo[j] = lo[j].min(s.state.q[i]);
                hi[j] = hi[j].max(s.state.q[i]);
            }
        }
        lo.iter().zip(&hi).map(|(l, h)| 0.5 * (h - l)).collect()
    })
    .clone()
}

/// A short step: log-uniform from 1e-15 s to 0.999 Δt.
fn short_step() -> impl Strategy<Value = f64> {
    (-15.0f64..(0.999 * DT).log10()).prop_map(|e| 10f64.powf(e))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn any_step_sequence_matches_uniform_steps(pairs in proptest::collection::vec((short_step(), 1usize..400), 1..12)) {
        let mut a = sim();
        let mut b = sim();
        let idx = probes();
        let amp = amplitudes();
        let mut worst = 0.0f64;
        let mut exact_pairs = true;
        for &(short, k) in &pairs {
            a.advance(short, |_| {}).unwrap();
            a.advance(k as f64 * DT - short, |_| {}).unwrap();
            for _ in 0..k {
                b.step();
            }
            exact_pairs &= short < MIN_STEP_FRACTION * DT;
            for (j, &i) in idx.iter().enumerate() {
                let e = (a.state.q[i] - b.state.q[i]).abs() / amp[j].max(1e-300);
                worst = worst.max(e);
            }
            prop_assert!(a.carry == 0.0, "nothing carried past a pair end");
            prop_assert!((a.phase - b.phase).abs() <= 1e-12 * b.phase.abs().max(1.0), "phase {} vs {}", a.phase, b.phase);
        }
        if exact_pairs {
            prop_assert!(worst == 0.0, "short steps below 1e-3 dt must leave the run bit-identical, got {worst:e}");
        } else {
            prop_assert!(worst < 2e-3, "worst deviation {worst:e} of the vibration amplitude for pairs {pairs:?}");
            println!("{} pairs, worst deviation {worst:.2e} of the vibration amplitude", pairs.len());
        }
    }
}

// The probe that failed before: one whole communication step of 1e-12 s
// corrupted the state (840 % at gear_n23.x 0.5 s later); now it is carried.
#[test]
fn a_1e_12_s_step_changes_nothing() {
    for tiny in [1e-14, 1e-12, 1e-11, 1e-10, 1e-9] {
        let mut a = sim();
        let mut b = sim();
        a.advance(tiny, |_| {}).unwrap();
        a.advance(0.005 - tiny, |_| {}).unwrap();
        b.advance(0.005, |_| {}).unwrap();
        for _ in 0..99 {
            a.advance(0.005, |_| {}).unwrap();
            b.advance(0.005, |_| {}).unwrap();
        }
        let i = dof_index(23, dof::X);
        println!("step {tiny:e} s: gear_n23.x after 0.5 s {} vs {}", a.state.q[i], b.state.q[i]);
        assert_eq!(a.state.q, b.state.q, "a {tiny:e} s step");
    }
}

// Steps between 1e-3 Δt and Δt are integrated exactly: measured error 0.5 s
// later, against the uniform run, relative to the vibration amplitude.
#[test]
fn sub_step_sizes_stay_accurate() {
    let i = dof_index(23, dof::X);
    for short in [1e-8, 1e-7, 1e-6, 5e-6, 9.99e-6] {
        let mut a = sim();
        let mut b = sim();
        let x0 = b.state.q[i];
        let mut amp: f64 = 0.0;
        a.advance(short, |_| {}).unwrap();
        a.advance(0.005 - short, |_| {}).unwrap();
        b.advance(0.005, |_| {}).unwrap();
        for _ in 0..99 {
            a.advance(0.005, |_| {}).unwrap();
            b.advance(0.005, |_| {}).unwrap();
            amp = amp.max((b.state.q[i] - x0).abs());
        }
        let e = (a.state.q[i] - b.state.q[i]).abs() / amp;
        println!("step {short:e} s: deviation after 0.5 s {e:.2e} of the vibration amplitude");
        assert!(e < 2e-3, "{short:e}: {e:e}");
    }
}
