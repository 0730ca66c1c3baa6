//! Benchmark: one 5 ms communication step of the FMU (full model, 500
//! internal Newmark steps of 1e-5 s, Cai mesh, roller bearings) through the
//! C ABI, on one core (issue 5 target: under 5 ms wall).
//! Run: `cargo bench --bench fmu_step`.

use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::VariableTable;
use drivetrain::model::{Drive, Model};
use std::ffi::CString;
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let guid = CString::new(VariableTable::for_model(&Model::paper_default(), Drive::Speed).guid()).unwrap();
    let name = CString::new("bench").unwrap();
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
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
            "fmi2DoStep(h = 5 ms, 500 internal steps) + fmi2GetReal of all outputs: mean {:.3} ms, median {:.3} ms, max {:.3} ms (target < 5 ms)",
            mean * 1e3,
            times[n / 2] * 1e3,
            times[n - 1] * 1e3
        );
    }
}
