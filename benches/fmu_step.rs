//! Benchmark: one 5 ms communication step of the FMU (full model, 500
//! internal Newmark steps of 1e-5 s, Cai mesh, roller bearings) through the
//! C ABI, on one core, at full order and with the reduced integrator
//! (`reduced_modes` = 40); issue 10 targets: 2.5 ms full, 0.5 ms reduced.
//! `newmark_step` is set to 1e-5 s, the paper's step, so the figures stay
//! comparable across revisions; a last case runs the FMU's default, the
//! step rule's 2.5e-6 s (docs/time_step.md), four times the steps.
//! Run: `cargo bench --bench fmu_step [-- full|reduced]`.

use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::VariableTable;
use drivetrain::model::{Drive, Model};
use std::ffi::CString;
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let guid = CString::new(VariableTable::for_model(&Model::paper_default(), Drive::Speed).guid()).unwrap();
    let table = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let modes_vr = table.variables.iter().find(|v| v.name == "reduced_modes").expect("reduced_modes").vr;
    let dt_vr = table.variables.iter().find(|v| v.name == "newmark_step").expect("newmark_step").vr;
    // `-- full` or `-- reduced` runs one case only (for profiling).
    let only = std::env::args().skip(1).find(|a| a == "full" || a == "reduced");
    for modes in [0, 40] {
        if only.as_deref().is_none_or(|o| (o == "full") == (modes == 0)) {
            step_cost(&guid, modes_vr, Some((dt_vr, 1e-5)), modes);
        }
    }
    if only.is_none() {
        // The FMU as shipped: its default step, the step rule's.
        step_cost(&guid, modes_vr, None, 0);
    }
}

/// `dt`: (value reference, step [s]) to set `newmark_step`; `None` keeps
/// the FMU's default.
fn step_cost(guid: &CString, modes_vr: u32, dt: Option<(u32, f64)>, modes: i32) {
    let name = CString::new("bench").unwrap();
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2SetInteger(c, [modes_vr].as_ptr(), 1, [modes].as_ptr()), 0);
        if let Some((vr, step)) = dt {
            assert_eq!(fmi2SetReal(c, [vr].as_ptr(), 1, [step].as_ptr()), 0);
        }
        let internal = (0.005 / dt.map_or(Model::paper_default().newmark_step_s.unwrap_or(1e-5), |d| d.1)).round();
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        // 100 N·m on the input, as in the paper's run.
        assert_eq!(fmi2SetReal(c, [1u32].as_ptr(), 1, [100.0].as_ptr()), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        let h = 0.005;
        let mut t = 0.0;
        let n = 400; // 2 s simulated
        let mut times = Vec::with_capacity(n);
        let table = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
        let real: Vec<u32> = table.variables.iter().filter(|v| v.type_name() == "Real").map(|v| v.vr).collect();
        let mut out = vec![0.0; real.len()];
        for _ in 0..n {
            let s = Instant::now();
            assert_eq!(fmi2DoStep(c, t, h, 1), 0);
            // A master reads the outputs after every step; include that.
            assert_eq!(fmi2GetReal(c, real.as_ptr(), real.len(), out.as_mut_ptr()), 0);
            times.push(s.elapsed().as_secs_f64());
            t += h;
        }
        fmi2FreeInstance(c);
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mean = times.iter().sum::<f64>() / n as f64;
        println!(
            "{}: fmi2DoStep(h = 5 ms, {internal} internal steps) + fmi2GetReal of all outputs: mean {:.3} ms, median {:.3} ms, max {:.3} ms (real-time factor {:.1} by the median)",
            match (modes, dt) {
                (0, Some(_)) => "full order".to_string(),
                (0, None) => "full order, the FMU's default step".to_string(),
                _ => format!("reduced, {modes} modes"),
            },
            mean * 1e3,
            times[n / 2] * 1e3,
            times[n - 1] * 1e3,
            h / times[n / 2]
        );
    }
}
