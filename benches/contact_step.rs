//! Benchmark (issue 21): the Newmark step cost with tooth contact. The 5 MW
//! planetary example (2 parallel meshes, 3 planets: 8 meshes with backlash,
//! 14 Woodbury terms + 8 back-flank columns) at rated speed and torque in
//! the torque drive, where no tooth unloads, against the same model with
//! its meshes linear; and during a rattle (the rotor torque reversed to
//! −20 % and the generator released: the teeth cross the backlash). Runs
//! alternate in one process, so the machine's drift hits all alike.
//! Run: `cargo bench --bench contact_step [-- SECONDS] [ROUNDS]` (default 2 s simulated, 5 rounds).

use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Drive, Model};
use std::sync::Arc;
use std::time::Instant;

fn simulator(m: &Model) -> Simulator {
    let asm = Arc::new(Assembly::new(m).unwrap());
    let g = asm.model.generator_node.unwrap();
    let t = 4.18e6;
    let op = OperatingPoint {
        generator_torque_n_m: t / asm.topology.eta_of_node(g).abs(),
        ..OperatingPoint::new(1.2671, t, BearingKind::Roller)
    };
    Simulator::with_drive(asm, op, 4e-5, MeshModel::Cai, InitialCondition::Static, Drive::Torque).unwrap()
}

/// µs per step over `steps` steps, and the steps with some mesh off its drive flank.
fn run(sim: &mut Simulator, steps: usize) -> (f64, usize) {
    let mut off = 0;
    let t = Instant::now();
    for n in 0..steps {
        sim.step();
        if n % 1000 == 999 {
            sim.rebase().unwrap();
        }
        if let Some(ct) = sim.contacts() {
            off += ct.flank.iter().any(|&f| f != 1) as usize;
        }
    }
    let us = t.elapsed().as_secs_f64() / steps as f64 * 1e6;
    assert!(sim.state.q.iter().all(|v| v.is_finite()));
    (us, off)
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut args = std::env::args().skip(1).filter_map(|a| a.parse::<f64>().ok());
    let simulated = args.next().unwrap_or(2.0);
    let rounds = args.next().unwrap_or(5.0) as usize;
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/nrel5mw_planetary.json")).unwrap();
    let contact = Model::from_json(&text).unwrap().for_torque_drive().unwrap();
    let mut linear = contact.clone();
    linear.meshes.iter_mut().for_each(|m| m.backlash_m = None);
    linear.planetary_stages.iter_mut().for_each(|s| s.backlash_m = None);
    let steps = (simulated / 4e-5).round() as usize;
    let (mut lin, mut con, mut rat) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds {
        let (l, _) = run(&mut simulator(&linear), steps);
        let mut s = simulator(&contact);
        let (c, off) = run(&mut s, steps);
        assert_eq!(off, 0, "no tooth unloads at rated");
        let mut r = simulator(&contact);
        r.set_torque_offset(-1.2 * 4.18e6, -4.18e6 / 97.0).unwrap();
        let (rt, roff) = run(&mut r, steps);
        let ct = r.contacts().unwrap();
        println!(
            "round {}: linear {l:.3} us/step; backlash, no separation {c:.3} us/step ({:+.1} %); rattle {rt:.3} us/step ({:+.1} %, {roff} of {steps} steps with a mesh off its drive flank, {:.3} solves per step)",
            round + 1,
            100.0 * (c / l - 1.0),
            100.0 * (rt / l - 1.0),
            ct.total_iterations as f64 / steps as f64
        );
        lin.push(l);
        con.push(c);
        rat.push(rt);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (l, c, r) = (med(&mut lin), med(&mut con), med(&mut rat));
    println!(
        "median of {rounds}: linear {l:.3}, backlash without separation {c:.3} ({:+.1} %), rattle {r:.3} ({:+.1} %) us/step",
        100.0 * (c / l - 1.0),
        100.0 * (r / l - 1.0)
    );
}
