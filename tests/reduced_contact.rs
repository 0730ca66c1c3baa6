//! Teeth that separate in the reduced-order integrator: the same contact law
//! and active set as the full order (src/analysis/contact.rs), on the
//! projected columns. With every mode kept the basis spans the whole space
//! and the reduced run is the full-order run to round-off, flank for flank;
//! with a truncated basis it follows the full order's flanks and forces
//! through a torque reversal of the planetary 5 MW example.

use drivetrain::analysis::newmark::{BACK, DRIVE, SEPARATED};
use drivetrain::analysis::reduced::Truncation;
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{mesh_dot, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Drive, Model};
use std::sync::Arc;

fn model_file(name: &str) -> Model {
    Model::from_json(&std::fs::read_to_string(format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()).unwrap()
}

/// The forced rattle of tests/backlash.rs (the clearance oscillator, mesh
/// damping 2000 N·s/m, a 150 Hz torque ripple of 1.8 × the mean): mesh
/// force and flank per step.
fn forced_rattle(trunc: Option<Truncation>, steps: usize) -> (Vec<f64>, Vec<i8>, Simulator) {
    forced(trunc, steps, true)
}

/// The same with or without the backlash (linear: the mesh pulls too;
/// every step reports `DRIVE`).
fn forced(trunc: Option<Truncation>, steps: usize, backlash: bool) -> (Vec<f64>, Vec<i8>, Simulator) {
    let mut m = model_file("clearance_oscillator.json");
    if !backlash {
        m.meshes[0].backlash_m = None;
    }
    m.meshes[0].damping_n_s_m = 2000.0;
    for b in &mut m.bearings {
        let l = b.linear.as_mut().unwrap();
        l.cxx_n_s_m = 1e4;
        l.cyy_n_s_m = 1e4;
    }
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let t1 = 1000.0;
    let g = asm.model.generator_node.unwrap();
    let op = OperatingPoint {
        generator_torque_n_m: t1 / asm.topology.eta_of_node(g).abs(),
        ..OperatingPoint::new(10.0, t1, BearingKind::Roller)
    };
    let dt = 1e-5;
    let mut sim = Simulator::with_drive(asm.clone(), op, dt, MeshModel::Mean, InitialCondition::Static, Drive::Torque).unwrap();
    if let Some(t) = trunc {
        sim.reduce(t, &[]).unwrap();
    }
    let (mut f, mut fl) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    for n in 1..=steps {
        let t = n as f64 * dt;
        sim.set_torque_offset(1800.0 * (2.0 * std::f64::consts::PI * 150.0 * t).sin(), 0.0).unwrap();
        sim.step();
        f.push(sim.mesh_force(0));
        fl.push(sim.contact(0).unwrap_or(DRIVE));
    }
    (f, fl, sim)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

#[test]
fn with_every_mode_kept_the_reduced_rattle_is_the_full_orders() {
    let steps = 40_000;
    let (f_full, fl_full, _) = forced_rattle(None, steps);
    let n = Assembly::new(&model_file("clearance_oscillator.json")).unwrap().n_dof;
    let (f_red, fl_red, sim) = forced_rattle(Some(Truncation::Modes(n)), steps);
    let seen = |fl: &[i8], s: i8| fl.iter().filter(|&&x| x == s).count();
    let counts = [BACK, SEPARATED, DRIVE].map(|s| seen(&fl_full, s));
    assert!(counts.iter().all(|&c| c > 100), "the full-order rattle visits every flank: {counts:?}");
    let differ = fl_full.iter().zip(&fl_red).filter(|(a, b)| a != b).count();
    let err = f_full.iter().zip(&f_red).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / max_abs(&f_full);
    // The floor: the same comparison without backlash, where the reduced
    // step is the linear one the other tests accept. The full basis is an
    // exact change of variables; what is left is the rounding of the
    // modal transformation and of the reduced step's explicit r × r
    // inverse on a system whose bearings (1e13 N/m) are 5e4 times stiffer
    // than its mesh.
    let (l_full, _, _) = forced(None, steps, false);
    let (l_red, _, _) = forced(Some(Truncation::Modes(n)), steps, false);
    let floor = l_full.iter().zip(&l_red).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / max_abs(&l_full);
    let ct = sim.contacts().unwrap();
    println!(
        "reduced ({n} of {n} DOFs) vs full forced rattle: {differ} of {steps} steps on another flank, force off by {err:.2e} of its peak (linear mesh, same case: {floor:.2e}: each impact amplifies the rounding); back/separated/drive steps {counts:?}; {} unsettled",
        ct.unsettled[0]
    );
    assert_eq!(differ, 0, "every step on the full order's flank");
    assert!(err <= 10.0 * floor, "mesh force off by {err:e} of its peak, the linear mesh's rounding floor {floor:e}");
    assert_eq!(ct.unsettled[0], 0);
}

#[test]
fn the_reduced_contact_force_follows_the_law_and_never_pulls() {
    // A truncated basis (the oscillator's lowest 12 modes and the static
    // vectors): the force the reduced step reports is the law's at the
    // expanded state, on the flank it reports.
    let steps = 20_000;
    let (f, fl, mut sim) = forced_rattle(Some(Truncation::Modes(12)), steps);
    assert!([BACK, SEPARATED, DRIVE].iter().all(|s| fl.contains(s)), "every flank visited");
    for (x, s) in f.iter().zip(&fl) {
        assert!(
            match *s {
                DRIVE => *x > 0.0,
                BACK => *x < 0.0,
                _ => *x == 0.0,
            },
            "flank {s} with force {x}"
        );
    }
    // The last step's force from the expanded state.
    let core = sim.reduced_core().unwrap();
    let mut state = sim.state.clone();
    core.expand(&mut state);
    sim.state = state;
    let mt = sim.system().meshes[0].clone();
    let bl = mt.backlash.unwrap();
    let k = sim.last_mesh_stiffness()[0];
    let c = mt.damping;
    let (q, v) = (&sim.state.q, &sim.state.v);
    let (d, dv) = (mesh_dot(&mt.h, &mt.dofs, q), mesh_dot(&mt.h, &mt.dofs, v));
    let (db, dbv) = (mesh_dot(&bl.h_back, &mt.dofs, q), mesh_dot(&bl.h_back, &mt.dofs, v));
    let want = match sim.contact(0).unwrap() {
        DRIVE => (k * d + c * dv).max(0.0),
        BACK => -(k * (db - bl.backlash_m) + c * dbv).max(0.0),
        _ => 0.0,
    };
    let got = sim.mesh_force(0);
    assert!((got - want).abs() <= 1e-9 * max_abs(&f), "last force {got} vs the law at the expanded state {want}");
}

/// The torque reversal of tests/backlash.rs on the planetary 5 MW example
/// (torque drive, rated speed, the rotor torque to −20 % of rated and the
/// generator released): per step, each sun mesh's flank and force.
fn reversal(trunc: Option<Truncation>, steps: usize) -> (Vec<Vec<i8>>, Vec<Vec<f64>>, Vec<String>) {
    let m = model_file("nrel5mw_planetary.json").for_torque_drive().unwrap();
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let g = asm.model.generator_node.unwrap();
    let eta_g = asm.topology.eta_of_node(g).abs();
    let t = 4.18e6;
    let op = OperatingPoint { generator_torque_n_m: t / eta_g, ..OperatingPoint::new(1.2671, t, BearingKind::Roller) };
    let mut sim = Simulator::with_drive(asm.clone(), op, 4e-5, MeshModel::Cai, InitialCondition::Static, Drive::Torque).unwrap();
    if let Some(tr) = trunc {
        sim.reduce(tr, &[]).unwrap();
    }
    let names = asm.mesh_term_names();
    let suns: Vec<usize> = (0..names.len()).filter(|&i| names[i].ends_with("sun_mesh")).collect();
    sim.set_torque_offset(-1.2 * t, -t / eta_g).unwrap();
    let (mut fl, mut f) = (vec![Vec::new(); suns.len()], vec![Vec::new(); suns.len()]);
    for n in 0..steps {
        sim.step();
        if n % 1000 == 999 {
            sim.rebase().unwrap();
        }
        for (k, &i) in suns.iter().enumerate() {
            fl[k].push(sim.contact(i).unwrap());
            f[k].push(sim.stage_spring_force(i - asm.meshes.len()));
        }
    }
    (fl, f, suns.iter().map(|&i| names[i].clone()).collect())
}

#[test]
fn a_reduced_torque_reversal_follows_the_full_orders_flanks() {
    let steps = 25_000;
    let (fl_full, f_full, names) = reversal(None, steps);
    let (fl_red, f_red, _) = reversal(Some(Truncation::Modes(80)), steps);
    for k in 0..names.len() {
        let first = |fl: &[i8], s: i8| fl.iter().position(|&x| x == s);
        let (sep_f, sep_r) = (first(&fl_full[k], SEPARATED), first(&fl_red[k], SEPARATED));
        let (back_f, back_r) = (first(&fl_full[k], BACK), first(&fl_red[k], BACK));
        let same = fl_full[k].iter().zip(&fl_red[k]).filter(|(a, b)| a == b).count();
        let peak_back = |f: &[f64]| f.iter().fold(0.0_f64, |a, &x| a.min(x));
        println!(
            "{}: first separation at step {sep_f:?} (full) / {sep_r:?} (reduced), first back flank {back_f:?} / {back_r:?}; same flank {:.2} % of steps; largest back-flank force {:.4e} / {:.4e} N",
            names[k],
            100.0 * same as f64 / steps as f64,
            peak_back(&f_full[k]),
            peak_back(&f_red[k])
        );
        // Measured: the same steps for both instants, ≥ 99.99 % of steps on
        // the same flank, the back-flank peaks within 6e-5 of each other.
        let near = |a: Option<usize>, b: Option<usize>| matches!((a, b), (Some(x), Some(y)) if x.abs_diff(y) <= 1);
        assert!(near(sep_f, sep_r) && near(back_f, back_r), "{}: the flank changes at other steps", names[k]);
        assert!(same as f64 >= 0.999 * steps as f64, "{}: {same} of {steps} steps on the same flank", names[k]);
        let (pf, pr) = (peak_back(&f_full[k]), peak_back(&f_red[k]));
        assert!((pr - pf).abs() <= 1e-3 * pf.abs(), "{}: back-flank peak {pr} N vs {pf} N", names[k]);
        for (x, s) in f_red[k].iter().zip(&fl_red[k]) {
            assert!(
                match *s {
                    DRIVE => *x > 0.0,
                    BACK => *x < 0.0,
                    _ => *x == 0.0,
                },
                "{}: flank {s} with force {x}",
                names[k]
            );
        }
    }
}
