//! The step rule's figures (docs/time_step.md, "The step rule"): for one
//! case, the rule at the case's operating point (its per-line table), then
//! the run at the rule's step and at the old default step, each against the
//! same run at Δt/4, per output below and above the split.
//!
//!     cargo run --release --example step_rule_study -- CASE [--t-end T] [--window W] [--dt DT,DT,...] [--refine K] [--bearings journal]
//!
//! CASE: `default` (the default model at the FMU's default operating point:
//! speed drive, 100 rad/s, 0 N·m), `paper` (100 rad/s, 100 N·m),
//! `default-torque` (torque drive, 100 rad/s, 100 N·m balanced),
//! `parallel`, `planetary` (the 5 MW examples in the torque drive their
//! FMUs use, at rated: 1.2671 rad/s, rotor torque 4.18 MN·m, the generator
//! torque balancing it). Roller bearings (or `--bearings journal`), Cai meshes, steady start,
//! outputs as `simulate`'s (disk, gear and bearing nodes x, y; the mesh
//! forces; the shaft torques). Defaults: t_end 1 s with the last 0.5 s
//! compared (default model), 6 s with the last 4 s (5 MW).

use drivetrain::analysis::step_rule::DEFAULT_TOLERANCE;
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Probe, SimOptions};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Drive, Model};
use std::sync::Arc;
use std::time::Instant;

fn model_file(name: &str) -> Model {
    let path = format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"));
    Model::from_json(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))).expect("a model")
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let case = args.first().map(String::as_str).unwrap_or("default");
    let flag = |name: &str| args.iter().position(|a| a == name).map(|i| args[i + 1].clone());
    let (model, drive, speed, torque) = match case {
        "default" => (Model::paper_default(), Drive::Speed, 100.0, 0.0),
        "paper" => (Model::paper_default(), Drive::Speed, 100.0, 100.0),
        "default-torque" => (Model::paper_default(), Drive::Torque, 100.0, 100.0),
        "parallel" => (model_file("nrel5mw_parallel.json"), Drive::Torque, 1.2671, 4.18e6),
        "planetary" => (model_file("nrel5mw_planetary.json"), Drive::Torque, 1.2671, 4.18e6),
        other => panic!("unknown case {other:?}: default, paper, default-torque, parallel, planetary"),
    };
    let old_dt = model.newmark_step_s.unwrap_or(1e-5);
    let five_mw = case == "parallel" || case == "planetary";
    let t_end: f64 = flag("--t-end").map_or(if five_mw { 6.0 } else { 1.0 }, |s| s.parse().unwrap());
    let window: f64 = flag("--window").map_or(if five_mw { 4.0 } else { 0.5 }, |s| s.parse().unwrap());
    let refine: usize = flag("--refine").map_or(4, |s| s.parse().unwrap());
    let asm = Arc::new(Assembly::new(&model.for_drive(drive).unwrap()).unwrap());
    let bearings = match flag("--bearings").as_deref() {
        None | Some("roller") => BearingKind::Roller,
        Some("journal") => BearingKind::Journal,
        Some(other) => panic!("--bearings {other}: roller or journal"),
    };
    let mut op = OperatingPoint::new(speed, torque, bearings);
    if drive == Drive::Torque {
        let g = asm.model.generator_node.expect("a generator node");
        op.generator_torque_n_m = torque / asm.topology.eta_of_node(g).abs();
    }
    let t = Instant::now();
    let rule = asm.default_time_step(&op, DEFAULT_TOLERANCE).expect("the rule");
    println!("## {case}: {} ({} drive, {speed} rad/s, {torque} N·m, {bearings:?} bearings)\n", asm.model.name, drive.name());
    println!("{} [{:.2} s wall]\n", rule.summary(), t.elapsed().as_secs_f64());
    println!("| line | frequency_hz | mode | natural_frequency_hz | damping_ratio | sensitivity_S | bound_s | predicted_error_at_rule_% | predicted_error_at_{old_dt:e}_% |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for l in &rule.lines {
        let at = |dt: f64| {
            let x = std::f64::consts::PI * l.line.frequency_hz * dt;
            100.0 * l.sensitivity * (x.tan() / x - 1.0)
        };
        println!(
            "| {} | {:.3} | {} | {:.3} | {:.3e} | {:.2} | {:.3e} | {:.3} | {:.3} |",
            l.line.name,
            l.line.frequency_hz,
            l.mode.number,
            l.mode.natural_frequency_hz,
            l.mode.damping_ratio,
            l.sensitivity,
            l.bound_s,
            at(rule.step_s),
            at(old_dt)
        );
    }
    if let Some(m) = &rule.resonant_mode {
        println!(
            "\nresonant bound (a line on mode {} at {:.3} Hz, ζ = {:.3e}): {:.3e} s; modes considered: {}",
            m.number, m.natural_frequency_hz, m.damping_ratio, rule.resonant_bound_s, rule.modes_considered
        );
    }
    let mut dts: Vec<f64> = match flag("--dt") {
        Some(s) => s.split(',').map(|x| x.parse().unwrap()).collect(),
        None => vec![rule.step_s, old_dt],
    };
    dts.dedup();
    let probes: Vec<Probe> = asm.model.output_nodes().iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect();
    let mut results = Vec::new();
    for &dt in &dts {
        let opts = SimOptions {
            op,
            t_end,
            dt,
            keep_last: window,
            start: InitialCondition::Steady,
            mesh: MeshModel::Cai,
            probes: probes.clone(),
            torques: Default::default(),
            scheme: Default::default(),
            order: Default::default(),
        };
        let t = Instant::now();
        let c = asm.step_convergence(&opts, refine, window, None).expect("the runs");
        let wall = t.elapsed().as_secs_f64();
        println!(
            "\nΔt = {dt:e} s against Δt/{refine} = {:e} s: window t = {:.6} to {:.6} s ({} samples), split {:.3} Hz, {wall:.1} s wall for both runs; predicted (rule) {:.3} %",
            dt / refine as f64,
            c.window_start_s,
            c.window_end_s,
            c.samples,
            c.split_hz,
            100.0 * rule.predicted_error_at(dt)
        );
        results.push(c);
    }
    print!("\n| output | unit | rms_below_unit |");
    for c in &results {
        print!(" error_below_{:e}_% | error_above_{:e}_% |", c.dt_s, c.dt_s);
    }
    println!("\n|---|---|---|{}", "---|---|".repeat(results.len()));
    for (i, o) in results[0].outputs.iter().enumerate() {
        print!("| {} | {} | {:.4e} |", o.name, o.unit, o.rms_below);
        for c in &results {
            let p = &c.outputs[i];
            print!(" {:.3} | {:.1} |", 100.0 * p.change_below, 100.0 * p.change_above);
        }
        println!();
    }
    for c in &results {
        let w = c.worst_below().expect("an output");
        println!("\nworst below at Δt = {:e} s: {} {:.3} %", c.dt_s, w.name, 100.0 * w.change_below);
    }
}
