//! Tooth contact that can separate (issue 21): the mesh law with backlash
//! (drive flank, separated, back flank; damping only in contact, never
//! pulling), its active-set integration, and the time-varying torques of
//! the CLI. The reference check against an independent single-DOF
//! integration is `tests/reference/test_clearance_oscillator.py`.

use drivetrain::analysis::newmark::{BACK, DRIVE, SEPARATED};
use drivetrain::analysis::signal::{TorqueInputs, TorqueSignal};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Probe, SimOptions, Simulator};
use drivetrain::assembly::{mesh_dot, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Drive, Model};
use std::sync::Arc;

fn model_file(name: &str) -> Model {
    Model::from_json(&std::fs::read_to_string(format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()).unwrap()
}

fn without_backlash(mut m: Model) -> Model {
    m.meshes.iter_mut().for_each(|x| x.backlash_m = None);
    m.planetary_stages.iter_mut().for_each(|x| x.backlash_m = None);
    m
}

fn with_backlash(mut m: Model, b: f64) -> Model {
    m.meshes.iter_mut().for_each(|x| x.backlash_m = Some(b));
    m.planetary_stages.iter_mut().for_each(|x| x.backlash_m = Some(b));
    m
}

/// The clearance oscillator of docs/clearance_oscillator.md: a
/// 30/60 spur pair, constant stiffness, rigid shafts on stiff bearings,
/// free in torsion (torque drive), with the given mesh damping and
/// bearing damping.
fn oscillator(mesh_damping: f64, bearing_damping: f64) -> Model {
    let mut m = model_file("clearance_oscillator.json");
    m.meshes[0].damping_n_s_m = mesh_damping;
    for b in &mut m.bearings {
        let l = b.linear.as_mut().unwrap();
        l.cxx_n_s_m = bearing_damping;
        l.cyy_n_s_m = bearing_damping;
    }
    m
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

#[test]
fn a_mesh_that_never_separates_follows_the_linear_mesh() {
    // The default model at 100 N·m and the 5 MW planetary example at rated
    // torque (torque drive) never unload a tooth: with backlash their
    // response is the linear one, to rounding (the contact step carries the
    // mesh damping through its Woodbury column, a different sum).
    let cases: [(Model, f64, f64, f64, usize, Drive); 2] = [
        (Model::paper_default(), 100.0, 100.0, 1e-5, 20_000, Drive::Speed),
        (model_file("nrel5mw_planetary.json").for_torque_drive().unwrap(), 1.2671, 4.18e6, 4e-5, 5_000, Drive::Torque),
    ];
    for (m, speed, torque, dt, steps, drive) in cases {
        let run = |m: Model| {
            let asm = Arc::new(Assembly::new(&m).unwrap());
            let mut op = OperatingPoint::new(speed, torque, BearingKind::Roller);
            if drive == Drive::Torque {
                let g = asm.model.generator_node.unwrap();
                op.generator_torque_n_m = torque / asm.topology.eta_of_node(g).abs();
            }
            let mut sim = Simulator::with_drive(asm, op, dt, MeshModel::Cai, InitialCondition::Steady, drive).unwrap();
            let mut qs = Vec::new();
            let mut all_drive = true;
            for n in 0..steps {
                sim.step();
                if let Some(ct) = sim.contacts() {
                    all_drive &= (0..ct.flank.len()).all(|i| sim.contact(i).is_none_or(|f| f == DRIVE));
                }
                if n % 100 == 99 {
                    qs.push(sim.state.q.clone());
                }
            }
            (qs, all_drive, sim.contacts().map(|c| c.total_iterations))
        };
        let (lin, _, none) = run(without_backlash(m.clone()));
        assert!(none.is_none(), "{}: no contact state without backlash", m.name);
        let (con, all_drive, iters) = run(with_backlash(m.clone(), 1e-4));
        assert!(all_drive, "{}: a tooth unloaded", m.name);
        assert_eq!(iters, Some(steps as u64), "{}: one active-set solve per step when nothing switches", m.name);
        for (a, c) in lin.iter().zip(&con) {
            let scale = max_abs(a);
            let diff = a.iter().zip(c).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            // The two sums differ in rounding only; over 5 000 steps of the
            // lightly damped 5 MW train it grows to 1.1e-9 (measured).
            assert!(diff <= 1e-8 * scale, "{}: backlash without separation differs by {diff:e} of {scale:e}", m.name);
        }
    }
}

/// The oscillator's energy: kinetic, the supports' and shafts' strain and
/// each mesh's on the flank in contact (constant stiffness).
fn energy(sim: &Simulator) -> f64 {
    let sys = sim.system();
    let (q, v) = (&sim.state.q, &sim.state.v);
    let n = q.len();
    let (mut mv, mut kq) = (vec![0.0; n], vec![0.0; n]);
    sys.m.mul_add(v, &mut mv);
    sys.k0.mul_add(q, &mut kq);
    let mut e: f64 = 0.5 * (0..n).map(|i| v[i] * mv[i] + q[i] * kq[i]).sum::<f64>();
    for (i, mt) in sys.meshes.iter().enumerate() {
        let k = sim.last_mesh_stiffness()[i];
        let bl = mt.backlash.unwrap();
        let (d, db) = (mesh_dot(&mt.h, &mt.dofs, q), mesh_dot(&bl.h_back, &mt.dofs, q));
        e += 0.5 * k * (d.max(0.0).powi(2) + (db - bl.backlash_m).max(0.0).powi(2));
    }
    e
}

#[test]
fn a_free_undamped_rattle_keeps_its_energy() {
    // No damping, no load: the pinion set spinning against the wheel rattles
    // between both flanks. The average-acceleration step conserves the
    // energy of each linear piece; a flank switch at the step's end is where
    // it can drift. Reported over 1e5 steps; the bound is what this scheme
    // reaches (measured 1e-4 level), not a tolerance to pass.
    let m = oscillator(0.0, 0.0);
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let op = OperatingPoint { generator_torque_n_m: 0.0, ..OperatingPoint::new(10.0, 0.0, BearingKind::Roller) };
    let dt = 1e-5;
    let mut sim = Simulator::with_drive(asm.clone(), op, dt, MeshModel::Mean, InitialCondition::Rest, Drive::Torque).unwrap();
    // A relative speed: the pinion 0.05 rad/s ahead (0.0035 m/s along the
    // line of action, crossing the 0.1 mm backlash in ~0.03 s).
    let tz = drivetrain::assembly::dof_index(1, drivetrain::elements::dof::TZ);
    sim.state.v[tz] = 0.05;
    sim.refresh_acceleration().unwrap();
    let e0 = energy(&sim);
    let (mut impacts, mut last, mut seen) = (0, sim.contact(0).unwrap(), [false; 3]);
    let mut worst: f64 = 0.0;
    for _ in 0..100_000 {
        sim.step();
        let fl = sim.contact(0).unwrap();
        seen[(fl + 1) as usize] = true;
        if fl != SEPARATED && fl != last {
            impacts += 1;
        }
        last = fl;
        worst = worst.max((energy(&sim) - e0).abs() / e0);
    }
    let drift = (energy(&sim) - e0) / e0;
    println!(
        "free rattle: {impacts} impacts in 1e5 steps of {dt} s; energy drift at the end {drift:+.3e}, worst {worst:.3e} of E0 = {e0:.4e} J"
    );
    assert!(seen.iter().all(|&s| s), "drive, separated and back flank all visited: {seen:?}");
    assert!(impacts >= 20, "{impacts} impacts");
    assert!(worst < 1e-2, "energy drift {worst:e} of E0 in a free rattle");
}

#[test]
fn the_contact_force_follows_the_law_and_never_pulls() {
    // A damped oscillator under a large ripple: at every step the state and
    // force agree with the law of docs/contact.md, recomputed here
    // from the state and the mesh vectors.
    let m = oscillator(2000.0, 1e4);
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let t1 = 1000.0;
    let g = asm.model.generator_node.unwrap();
    let op = OperatingPoint {
        generator_torque_n_m: t1 / asm.topology.eta_of_node(g).abs(),
        ..OperatingPoint::new(10.0, t1, BearingKind::Roller)
    };
    let dt = 1e-5;
    let mut sim = Simulator::with_drive(asm.clone(), op, dt, MeshModel::Mean, InitialCondition::Static, Drive::Torque).unwrap();
    let (k, c) = (asm.meshes[0].k_mean, 2000.0);
    let mut seen = [0usize; 3];
    for n in 1..=40_000 {
        let t = n as f64 * dt;
        sim.set_torque_offset(1800.0 * (2.0 * std::f64::consts::PI * 150.0 * t).sin(), 0.0).unwrap();
        sim.step();
        let mt = &sim.system().meshes[0];
        let bl = mt.backlash.unwrap();
        let (q, v) = (&sim.state.q, &sim.state.v);
        let (d, dv) = (mesh_dot(&mt.h, &mt.dofs, q), mesh_dot(&mt.h, &mt.dofs, v));
        let (db, dbv) = (mesh_dot(&bl.h_back, &mt.dofs, q), mesh_dot(&bl.h_back, &mt.dofs, v));
        let f = sim.mesh_force(0);
        let fl = sim.contact(0).unwrap();
        seen[(fl + 1) as usize] += 1;
        let tol = 1e-6 * k * bl.backlash_m;
        match fl {
            DRIVE => {
                assert!(d > 0.0 && f > 0.0, "step {n}: drive flank with δ = {d:e}, F = {f}");
                assert!((f - (k * d + c * dv)).abs() <= tol, "step {n}: drive force {f} vs k δ + c δ' = {}", k * d + c * dv);
            }
            BACK => {
                assert!(db > bl.backlash_m && f < 0.0, "step {n}: back flank with δ_b = {db:e}, F = {f}");
                let want = -(k * (db - bl.backlash_m) + c * dbv);
                assert!((f - want).abs() <= tol, "step {n}: back force {f} vs {want}");
            }
            _ => {
                assert_eq!(f, 0.0, "step {n}: separated with a force");
                // Free play, or a flank whose damper would pull (clamped).
                let clamped_drive = d > 0.0 && k * d + c * dv <= tol;
                let clamped_back = db > bl.backlash_m && k * (db - bl.backlash_m) + c * dbv <= tol;
                assert!(
                    (d <= tol / k && db <= bl.backlash_m + tol / k) || clamped_drive || clamped_back,
                    "step {n}: separated at δ = {d:e}, δ_b = {db:e}"
                );
            }
        }
    }
    assert!(seen.iter().all(|&s| s > 100), "drive/separated/back steps: {seen:?}");
    let ct = sim.contacts().unwrap();
    println!(
        "forced rattle: {seen:?} steps back/separated/drive; {} active-set solves in 40 000 steps; {} unsettled",
        ct.total_iterations, ct.unsettled[0]
    );
    assert_eq!(ct.unsettled[0], 0, "every step settled");
}

#[test]
fn backlash_is_refused_by_field_and_value() {
    let base = model_file("nrel5mw_planetary.json");
    // Mesh 0 of the example: m_n from its gear.
    let mn = drivetrain::model::validate::normal_module(base.gears.iter().find(|g| g.node == base.meshes[0].driver_node).unwrap());
    for (b, want) in
        [(-1e-5, "must be finite and >= 0"), (f64::NAN, "must be finite and >= 0"), (0.51 * mn, "exceeds half the normal module")]
    {
        let mut m = base.clone();
        m.meshes[0].backlash_m = Some(b);
        let e = m.validate().unwrap_err();
        assert_eq!(e.field, "meshes[0].backlash_m", "{e}");
        assert!(e.reason.contains(want) && e.value == b.to_string(), "{e}");
    }
    let mn = base.planetary_stages[0].normal_module_m;
    for b in [-1e-5, f64::NAN, f64::INFINITY, 0.51 * mn] {
        let mut m = base.clone();
        m.planetary_stages[0].backlash_m = Some(b);
        let e = m.validate().unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("planetary_stages[0].backlash_m", b.to_string().as_str()), "{e}");
    }
    // Half the module is still a gear pair.
    let mut m = base.clone();
    m.meshes[0].backlash_m = Some(0.5 * mn);
    m.validate().unwrap();
}

fn short_run(torques: TorqueInputs) -> drivetrain::analysis::time_response::TimeResponse {
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let opts = SimOptions {
        op: OperatingPoint::new(100.0, 100.0, BearingKind::Roller),
        t_end: 0.02,
        dt: 1e-5,
        keep_last: 0.02,
        start: InitialCondition::Steady,
        mesh: MeshModel::Cai,
        probes: vec![Probe { node: 23, dof: 0 }, Probe { node: 34, dof: 4 }],
        torques,
        scheme: Default::default(),
        order: Default::default(),
    };
    asm.simulate(&opts, |_| {}).unwrap()
}

#[test]
fn a_torque_profile_of_the_mean_is_the_constant_torque_and_a_ripple_is_its_formula() {
    let constant = short_run(TorqueInputs::default());
    let flat = short_run(TorqueInputs {
        input: Some(TorqueSignal::Profile { time_s: vec![0.0, 1.0], torque_n_m: vec![100.0, 100.0] }),
        generator: None,
    });
    assert_eq!(constant.values, flat.values, "a constant profile changes nothing, bit for bit");
    let ripple =
        short_run(TorqueInputs { input: Some(TorqueSignal::Ripple { amplitude_n_m: 30.0, frequency_hz: 250.0 }), generator: None });
    let applied = &ripple.applied_torques[0];
    assert_eq!(applied.0, "input_torque_n_m");
    for (i, t) in applied.1.iter().enumerate() {
        let time = ripple.time(i);
        assert!((t - (100.0 + 30.0 * (2.0 * std::f64::consts::PI * 250.0 * time).sin())).abs() < 1e-9);
    }
    assert_ne!(constant.values, ripple.values);
    // Linear interpolation in a profile, end values held.
    let p = TorqueSignal::Profile { time_s: vec![0.0, 1.0, 3.0], torque_n_m: vec![10.0, 20.0, -20.0] };
    for (t, want) in [(-1.0, 10.0), (0.0, 10.0), (0.5, 15.0), (2.0, 0.0), (3.0, -20.0), (9.0, -20.0)] {
        assert_eq!(p.at(t, 0.0), want, "t = {t}");
    }
}

#[test]
fn a_torque_offset_loads_like_an_operating_point_of_that_torque() {
    // Same flank, roller bearings: an offset ΔT is the load of T₀ + ΔT.
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let op = OperatingPoint::new(100.0, 100.0, BearingKind::Roller);
    let mut a = Simulator::new(asm.clone(), op, 1e-5, MeshModel::Cai, InitialCondition::Static).unwrap();
    let mut b = a.clone();
    b.set_operating_point(OperatingPoint { torque_n_m: 160.0, ..op }).unwrap();
    // The operating point change makes q'' consistent with the new load; so
    // must the offset here (a ripple changes the load step by step instead).
    a.set_torque_offset(60.0, 0.0).unwrap();
    a.refresh_acceleration().unwrap();
    for _ in 0..500 {
        a.step();
        b.step();
    }
    let scale = max_abs(&b.state.q);
    let diff = a.state.q.iter().zip(&b.state.q).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(diff <= 1e-12 * scale, "{diff:e} of {scale:e}");
    assert!(a.set_torque_offset(f64::NAN, 0.0).is_err());
}

#[test]
fn a_torque_reversal_on_the_planetary_example_crosses_the_backlash() {
    // Torque drive at rated speed, the rotor torque reversed to −20 % of
    // rated: every sun mesh leaves its drive flank, crosses the backlash and
    // lands on its back flank; forces keep the law's signs throughout.
    let m = model_file("nrel5mw_planetary.json").for_torque_drive().unwrap();
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let g = asm.model.generator_node.unwrap();
    let eta_g = asm.topology.eta_of_node(g).abs();
    let t = 4.18e6;
    let op = OperatingPoint { generator_torque_n_m: t / eta_g, ..OperatingPoint::new(1.2671, t, BearingKind::Roller) };
    let dt = 4e-5;
    let mut sim = Simulator::with_drive(asm.clone(), op, dt, MeshModel::Cai, InitialCondition::Static, Drive::Torque).unwrap();
    let names = asm.mesh_term_names();
    let suns: Vec<usize> = (0..names.len()).filter(|&i| names[i].ends_with("sun_mesh")).collect();
    assert_eq!(suns.len(), 3);
    let mut visited = vec![[false; 3]; suns.len()];
    // −0.2 T on the rotor and the generator released: the rotor side
    // decelerates the generator side through the teeth, which reverse
    // (after the release's torsional swing).
    sim.set_torque_offset(-1.2 * t, -t / eta_g).unwrap();
    for n in 0..25_000 {
        sim.step();
        if n % 1000 == 999 {
            sim.rebase().unwrap();
        }
        for (k, &i) in suns.iter().enumerate() {
            let fl = sim.contact(i).unwrap();
            visited[k][(fl + 1) as usize] = true;
            let f = sim.stage_spring_force(i - asm.meshes.len());
            assert!(
                match fl {
                    DRIVE => f > 0.0,
                    BACK => f < 0.0,
                    _ => f == 0.0,
                },
                "{}: flank {fl} with force {f}",
                names[i]
            );
        }
    }
    for (k, v) in visited.iter().enumerate() {
        assert!(v.iter().all(|&x| x), "{}: flanks back/separated/drive visited {v:?}", names[suns[k]]);
    }
    let ct = sim.contacts().unwrap();
    println!(
        "reversal: unsettled steps per term {:?}, {} grazing, {} active-set solves in 25 000 steps",
        ct.unsettled, ct.grazing, ct.total_iterations
    );
    assert!(ct.unsettled.iter().all(|&u| u == 0));
}

/// The node-block kernels (src/linalg/nodal.rs) sum in another order than
/// the band kernels the goldens were written with, so the outputs agree to
/// round-off, not bit for bit. Measured: at most 1.9e-11 (default, roller),
/// 1.0e-11 (journal) and 2.9e-11 (planetary) of a column's largest
/// magnitude, the size of either kernel's own response to a 1-ulp change of
/// the input torque (band: 8.6e-12, 1.1e-11, 3.7e-11; node blocks up to
/// 5.3e-11); the band kernels still reproduce the goldens bit for bit.
/// 1e-10, about 3.5 times the largest, leaves room for other compilers'
/// rounding.
const LINEAR_TOLERANCE: f64 = 1e-10;

/// The largest `|got − want|` over the cells of two CSV outputs with the
/// same header and times, relative to the largest `|want|` of its column.
fn csv_relative_difference(got: &str, want: &str) -> f64 {
    let rows = |t: &str| -> (String, Vec<Vec<f64>>) {
        let mut l = t.lines();
        let head = l.next().expect("a header").to_string();
        (head, l.map(|r| r.split(',').map(|v| v.parse().expect("a number")).collect()).collect())
    };
    let ((hg, g), (hw, w)) = (rows(got), rows(want));
    assert_eq!(hg, hw, "the columns differ");
    assert_eq!(g.len(), w.len(), "the row counts differ");
    let mut worst = 0.0_f64;
    for c in 0..w[0].len() {
        let scale = w.iter().fold(0.0_f64, |m, r| m.max(r[c].abs()));
        for (rg, rw) in g.iter().zip(&w) {
            assert_eq!(rg.len(), rw.len(), "a row's length differs");
            if c == 0 {
                assert_eq!(rg[0], rw[0], "the times differ");
            }
            worst = worst.max((rg[c] - rw[c]).abs() / scale);
        }
    }
    worst
}

#[test]
fn without_backlash_the_results_are_the_previous_revisions_to_round_off() {
    // tests/data/linear_*.csv were written by the revision before tooth
    // contact (393c613) with the same commands; the planetary example is
    // taken without its backlash, as it was then. Bit for bit until the
    // node-block kernels: now to round-off (see LINEAR_TOLERANCE).
    let bin = env!("CARGO_BIN_EXE_drivetrain");
    let dir = std::env::temp_dir().join(format!("drivetrain-linear-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let linear = dir.join("nrel5mw_planetary_linear.json");
    std::fs::write(&linear, without_backlash(model_file("nrel5mw_planetary.json")).to_json_pretty()).unwrap();
    let linear = linear.to_str().unwrap().to_string();
    let cases: [(&str, Vec<&str>); 3] = [
        (
            "linear_default_speed.csv",
            vec!["simulate", "--speed", "100", "--torque", "100", "--t-end", "0.005", "--dt", "1e-5", "--nodes", "23,34"],
        ),
        (
            "linear_default_journal.csv",
            vec![
                "--bearings",
                "journal",
                "simulate",
                "--speed",
                "100",
                "--torque",
                "100",
                "--t-end",
                "0.005",
                "--dt",
                "1e-5",
                "--nodes",
                "3,23",
            ],
        ),
        (
            "linear_planetary_torque.csv",
            vec![
                "--model",
                &linear,
                "--drive",
                "torque",
                "--torque",
                "4.18e6",
                "simulate",
                "--speed",
                "1.2671",
                "--t-end",
                "0.02",
                "--dt",
                "4e-5",
                "--nodes",
                "11,15",
                "--dofs",
                "x,theta_z",
            ],
        ),
    ];
    for (golden, args) in cases {
        let out = dir.join(golden);
        let r = std::process::Command::new(bin).args(&args).arg("--out").arg(&out).output().unwrap();
        assert!(r.status.success(), "{golden}: {}", String::from_utf8_lossy(&r.stderr));
        let want = std::fs::read_to_string(format!("{}/tests/data/{golden}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let got = std::fs::read_to_string(&out).unwrap();
        let worst = csv_relative_difference(&got, &want);
        println!("{golden}: largest difference {worst:.2e} of its column's largest magnitude");
        assert!(worst <= LINEAR_TOLERANCE, "{golden}: the output differs from the previous revision's by {worst:e} of a column's scale");
    }
    std::fs::remove_dir_all(&dir).ok();
}
