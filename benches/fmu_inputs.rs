//! Benchmark: the cost of inputs that change every communication step
//! against constant inputs (issue 8 item 6: ≤ 1.3×), through the C ABI, one
//! core, 200 steps of 5 ms (500 internal Newmark steps each) on the default
//! model, roller and journal bearings:
//! - speed drive, constant inputs (100 rad/s, 100 N·m);
//! - speed drive, input_torque changing every step (a ±5 % ripple);
//! - speed drive, input_speed and input_torque changing every step;
//! - torque drive, balanced torques held constant (the reference speed still
//!   follows the train after every step);
//! - torque drive, rotor and generator torque changing every step.
//! Each figure is the best of three runs.
//!
//! Run: `cargo bench --bench fmu_inputs`.

use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::VariableTable;
use drivetrain::model::{Drive, Model};
use std::ffi::CString;
use std::time::Instant;

/// Mean wall time of one fmi2DoStep + fmi2GetReal of all outputs [s].
fn run(drive: Drive, journal: bool, inputs: impl Fn(usize) -> [f64; 2]) -> f64 {
    let table = VariableTable::for_model(&Model::paper_default(), drive);
    let guid = CString::new(table.guid()).unwrap();
    let name = CString::new("bench").unwrap();
    let vr = |n: &str| table.variables.iter().find(|v| v.name == n).unwrap().vr;
    let ins: [u32; 2] = match drive {
        Drive::Speed => [vr("input_speed"), vr("input_torque")],
        Drive::Torque => [vr("rotor_torque"), vr("generator_torque")],
    };
    let real: Vec<u32> = table.variables.iter().filter(|v| v.type_name() == "Real").map(|v| v.vr).collect();
    let mut out = vec![0.0; real.len()];
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        if journal {
            assert_eq!(fmi2SetInteger(c, [vr("bearing_model")].as_ptr(), 1, [2].as_ptr()), 0);
        }
        assert_eq!(fmi2SetReal(c, ins.as_ptr(), 2, inputs(0).as_ptr()), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        let (h, n) = (0.005, 200);
        let mut t = 0.0;
        let s = Instant::now();
        for k in 0..n {
            assert_eq!(fmi2SetReal(c, ins.as_ptr(), 2, inputs(k).as_ptr()), 0);
            assert_eq!(fmi2DoStep(c, t, h, 1), 0, "step {k}");
            assert_eq!(fmi2GetReal(c, real.as_ptr(), real.len(), out.as_mut_ptr()), 0);
            t += h;
        }
        let mean = s.elapsed().as_secs_f64() / n as f64;
        fmi2FreeInstance(c);
        mean
    }
}

/// The best of three runs: the machine's other load only ever adds time.
fn best(drive: Drive, journal: bool, inputs: impl Fn(usize) -> [f64; 2]) -> f64 {
    (0..3).map(|_| run(drive, journal, &inputs)).fold(f64::INFINITY, f64::min)
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    run(Drive::Speed, false, |_| [100.0, 100.0]); // warm-up
    let ripple = |k: usize| 1.0 + 0.05 * (0.7 * k as f64).sin();
    println!("200 communication steps of 5 ms (500 internal steps each), default model; mean per step, ratio to constant inputs");
    for journal in [false, true] {
        let kind = if journal { "journal" } else { "roller" };
        let base = best(Drive::Speed, journal, |_| [100.0, 100.0]);
        let torque = best(Drive::Speed, journal, |k| [100.0, 100.0 * ripple(k)]);
        let both = best(Drive::Speed, journal, |k| [100.0 * ripple(k + 3), 100.0 * ripple(k)]);
        let held = best(Drive::Torque, journal, |_| [100.0, 40.0]);
        // The generator torque follows the rotor torque's ripple: the train
        // speed wanders about 100 rad/s, as under a controller.
        let moving = best(Drive::Torque, journal, |k| [100.0 * ripple(k), 40.0 * ripple(k + 1)]);
        println!("{kind:>7} speed drive, constant inputs:          {:.3} ms", base * 1e3);
        println!("{kind:>7} speed drive, torque changing:          {:.3} ms  ({:.2}x)", torque * 1e3, torque / base);
        println!("{kind:>7} speed drive, speed and torque changing: {:.3} ms  ({:.2}x)", both * 1e3, both / base);
        println!("{kind:>7} torque drive, constant torques:        {:.3} ms  ({:.2}x)", held * 1e3, held / base);
        println!("{kind:>7} torque drive, torques changing:        {:.3} ms  ({:.2}x)", moving * 1e3, moving / base);
    }
}
