//! Benchmark: the 5 MW torque FMUs as the ROSCO loop drives them, through
//! the C ABI: 20 s of 10 ms communication steps, every Real output read
//! after each step, the rotor torque moving as in turbulence (±5 %, five
//! sines 0.05–2 Hz) and the generator torque at rated: the train speed
//! wanders about rated, so every step's rebase moves the reference speed.
//! Full order and reduced (`reduced_modes` 40, 80), at the models' own
//! internal step. Reports the FMU's time per communication step and its
//! real-time factor alone (the Python master adds its own; `rosco --rigid`
//! runs the loop without an FMU). Best of three runs.
//!
//! Run: `cargo bench --bench turbine_loop`.

use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::VariableTable;
use drivetrain::model::{Drive, Model};
use std::ffi::CString;
use std::time::Instant;

const T_RATED: f64 = 4.18e6;
const W_RATED: f64 = 1.2671;
const ETA_G: f64 = 97.0;

/// Mean wall time [s] of one fmi2SetReal + fmi2DoStep + fmi2GetReal.
fn run(file: &str, modes: i32) -> f64 {
    let text = std::fs::read_to_string(format!("{}/models/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let model = Model::from_json(&text).unwrap();
    let table = VariableTable::for_model(&model, Drive::Torque);
    let dir = std::env::temp_dir().join(format!("turbine_loop_{}_{file}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("model.json"), &text).unwrap();
    let uri = CString::new(format!("file://{}", dir.display())).unwrap();
    let guid = CString::new(table.guid()).unwrap();
    let name = CString::new("bench").unwrap();
    let vr = |n: &str| table.variables.iter().find(|v| v.name == n).unwrap_or_else(|| panic!("{n}")).vr;
    let ins = [vr("rotor_torque"), vr("generator_torque")];
    let real: Vec<u32> = table
        .variables
        .iter()
        .filter(|v| v.type_name() == "Real" && v.causality == drivetrain::fmi::variables::Causality::Output)
        .map(|v| v.vr)
        .collect();
    let mut out = vec![0.0; real.len()];
    let torque = |t: f64| {
        let f = [0.05, 0.13, 0.31, 0.8, 2.0];
        T_RATED
            * (1.0
                + 0.05 / 5f64.sqrt()
                    * f.iter().enumerate().map(|(j, f)| (2.0 * std::f64::consts::PI * f * t + j as f64).sin()).sum::<f64>())
    };
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), uri.as_ptr(), std::ptr::null(), 0, 0);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2SetReal(c, [vr("initial_rotor_speed")].as_ptr(), 1, [W_RATED].as_ptr()), 0);
        assert_eq!(fmi2SetInteger(c, [vr("reduced_modes")].as_ptr(), 1, [modes].as_ptr()), 0);
        assert_eq!(fmi2SetReal(c, ins.as_ptr(), 2, [T_RATED, T_RATED / ETA_G].as_ptr()), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        let (h, n) = (0.01, 2000);
        let mut t = 0.0;
        let s = Instant::now();
        for k in 0..n {
            assert_eq!(fmi2SetReal(c, ins.as_ptr(), 2, [torque(t), T_RATED / ETA_G].as_ptr()), 0);
            assert_eq!(fmi2DoStep(c, t, h, 1), 0, "step {k}");
            assert_eq!(fmi2GetReal(c, real.as_ptr(), real.len(), out.as_mut_ptr()), 0);
            t += h;
        }
        let mean = s.elapsed().as_secs_f64() / n as f64;
        fmi2FreeInstance(c);
        std::fs::remove_dir_all(&dir).ok();
        mean
    }
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    println!("5 MW torque FMUs, 2000 communication steps of 10 ms (20 s), every Real output read; mean per step, FMU real-time factor");
    for file in ["nrel5mw_parallel.json", "nrel5mw_planetary.json"] {
        for modes in [0, 40, 80] {
            let best = (0..3).map(|_| run(file, modes)).fold(f64::INFINITY, f64::min);
            let what = if modes == 0 { "full order".to_string() } else { format!("reduced {modes}") };
            println!("{file:>24} {what:>11}: {:.3} ms per step, {:.1}x real time", best * 1e3, 0.01 / best);
        }
    }
}
