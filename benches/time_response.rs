//! Benchmark: the paper's run on the default model — 100 rad/s, 100 N·m,
//! roller bearings, Cai mesh stiffness, Δt = 1e-5 s — timed over a stretch
//! of steps on one core and reported as µs per step and s per simulated
//! second (issue 4 target: 20 s simulated in under 20 s wall).
//! Run: `cargo bench --bench time_response [-- SECONDS]` (default 2 s simulated).

use drivetrain::analysis::reduced::DEFAULT_TRUNCATION;
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Order, Probe, SimOptions, Simulator};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::Model;
use std::sync::Arc;
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let simulated: f64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(2.0);
    let asm = Arc::new(Assembly::new(&Model::paper_default()).expect("default model"));
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let op = OperatingPoint::new(100.0, 100.0, kind);
        let mut sim = Simulator::new(asm.clone(), op, 1e-5, MeshModel::Cai, InitialCondition::Steady).unwrap();
        let steps = (simulated / 1e-5).round() as usize;
        let t = Instant::now();
        for _ in 0..steps {
            sim.step();
        }
        let wall = t.elapsed().as_secs_f64();
        assert!(sim.state.q.iter().all(|v| v.is_finite()));
        println!(
            "full order, {kind:?}: {steps} steps in {wall:.3} s: {:.3} us/step, {:.3} s wall per simulated second (20 s run: {:.1} s)",
            wall / steps as f64 * 1e6,
            wall / simulated,
            wall / simulated * 20.0
        );
        // Reduced order, the same run through the library entry point (the
        // basis construction is included; it is a one-off ~0.1 s).
        let probes: Vec<Probe> = [1, 23, 34, 56].iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect();
        let opts = SimOptions {
            op,
            t_end: simulated,
            dt: 1e-5,
            keep_last: 0.1,
            start: InitialCondition::Steady,
            mesh: MeshModel::Cai,
            probes,
            torques: Default::default(),
            scheme: Default::default(),
            order: Default::default(),
        };
        let t = Instant::now();
        let r = asm.simulate(&SimOptions { order: Order::Reduced(DEFAULT_TRUNCATION), ..opts.clone() }, |_| {}).unwrap();
        let red = r.reduced.clone().unwrap();
        let wall = t.elapsed().as_secs_f64();
        println!(
            "reduced ({} modes + {} static vectors), {kind:?}: {} steps in {wall:.3} s: {:.3} us/step, {:.3} s wall per simulated second (20 s run: {:.1} s)",
            red.modes,
            red.augmented,
            r.steps,
            wall / r.steps as f64 * 1e6,
            wall / simulated,
            wall / simulated * 20.0
        );
    }
}
