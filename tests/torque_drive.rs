//! Torque drive and free torsion (SPEC §11): the rigid mode of a free train,
//! statics with the reference node held, the §11.2 checks (balanced torques
//! hold the speed, Ω' = ΔT/J_eq, energy closure, equivalence with the speed
//! drive at a held speed) and the shaft torques against their closed forms.

use drivetrain::analysis::modal::ModalOptions;
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{dof_index, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::elements::dof;
use drivetrain::model::{Drive, LumpedInertia, Model, RayleighDamping};
use std::f64::consts::PI;
use std::sync::Arc;

fn free_default() -> Arc<Assembly> {
    Arc::new(Assembly::new(&Model::paper_default().for_torque_drive().unwrap()).unwrap())
}

/// J_eq from the geometry, independently of the assembly: Σ η² (shaft
/// ρ·πD⁴/32·L, annulus bodies m(D² + d²)/8, lumped Ip).
fn train_inertia_by_hand(m: &Model) -> f64 {
    let topo = m.validate().unwrap();
    let mut j = 0.0;
    for (s, sh) in m.shafts.iter().enumerate() {
        let eta2 = topo.speed_ratio[s].powi(2);
        for g in &sh.elements {
            let jp = PI / 32.0 * (g.outer_diameter_m.powi(4) - g.inner_diameter_m.powi(4));
            j += eta2 * sh.material.density_kg_m3 * jp * g.length_m * g.count as f64;
        }
    }
    let annulus = |d: f64, b: f64, w: f64, rho: f64| {
        let mass = rho * PI * w * (d * d - b * b) / 4.0;
        mass * (d * d + b * b) / 8.0
    };
    for d in &m.disks {
        j += topo.eta_of_node(d.node).powi(2) * annulus(d.outer_diameter_m, d.bore_diameter_m, d.width_m, d.density_kg_m3);
    }
    for g in &m.gears {
        j += topo.eta_of_node(g.node).powi(2) * annulus(g.pitch_diameter_m, g.bore_diameter_m, g.face_width_m, g.density_kg_m3);
    }
    for b in &m.inertias {
        j += topo.eta_of_node(b.node).powi(2) * b.polar_inertia_kg_m2;
    }
    j
}

// Without a torsional support K r = 0 and hᵀr = 0, and J_eq = rᵀMr is the
// hand-computed inertia referred to the input shaft.
#[test]
fn free_train_has_a_rigid_mode() {
    let asm = free_default();
    assert!(asm.torsion_is_free());
    let r = &asm.rigid_mode;
    let k = asm.stiffness.to_dense();
    let kr: f64 = (0..asm.n_dof).map(|i| (0..asm.n_dof).map(|j| k[(i, j)] * r[j]).sum::<f64>().powi(2)).sum::<f64>().sqrt();
    let kmax = (0..asm.n_dof).map(|i| k[(i, i)].abs()).fold(0.0, f64::max);
    println!("|K r| / max K_ii = {:.2e}", kr / kmax);
    assert!(kr < 1e-12 * kmax);
    for m in &asm.meshes {
        let (d, h) = (m.dofs(), m.h10());
        let hr: f64 = (0..10).map(|i| h[i] * r[d[i]]).sum();
        let hn: f64 = h.iter().map(|x| x * x).sum::<f64>().sqrt();
        println!("h'r / |h| = {:.2e}", hr / hn);
        assert!(hr.abs() < 1e-12 * hn);
    }
    let by_hand = train_inertia_by_hand(&asm.model);
    println!("J_eq = {} kg m2, by hand {by_hand}", asm.train_inertia);
    assert!((asm.train_inertia / by_hand - 1.0).abs() < 1e-12);
    // With the generator spring the train is held.
    assert!(!Assembly::new(&Model::paper_default()).unwrap().torsion_is_free());
}

// Statics of a free train hold the generator node's θz: the lateral
// equilibrium and the mesh force equal the supported model's, and the twist
// relative to the generator node is the same.
#[test]
fn free_train_statics_match_the_supported_train() {
    let free = free_default();
    let held = Assembly::new(&Model::paper_default()).unwrap();
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        for torque in [0.0, 100.0] {
            let op = OperatingPoint::new(100.0, torque, kind);
            let (a, b) = (free.statics(&op).unwrap(), held.statics(&op).unwrap());
            let scale = b.bearings.iter().map(|x| x.reaction_x_n.hypot(x.reaction_y_n)).fold(0.0, f64::max);
            for (x, y) in a.bearings.iter().zip(&b.bearings) {
                assert!((x.reaction_x_n - y.reaction_x_n).abs() < 1e-9 * scale, "{kind:?} {torque}: node {}", x.node);
                assert!((x.reaction_y_n - y.reaction_y_n).abs() < 1e-9 * scale);
            }
            assert!((a.meshes[0].force_n - b.meshes[0].force_n).abs() < 1e-9 * b.meshes[0].force_n.abs().max(1.0));
            let g = dof_index(56, dof::TZ);
            assert_eq!(a.q[g], 0.0, "the reference node is held");
            let i = dof_index(1, dof::TZ);
            // Twist of node 1 relative to the generator node, referred to shaft 1.
            let twist = |q: &[f64]| q[i] - q[g] / -2.5;
            assert!((twist(&a.q) - twist(&b.q)).abs() < 1e-9 * twist(&b.q).abs().max(1e-12), "{} vs {}", twist(&a.q), twist(&b.q));
        }
    }
}

// Modal and Campbell of a free train: the rigid mode is dropped and the
// lowest mode is the free-free torsional one, above the supported model's
// 37.3 Hz (the support's spring removed); nothing near zero is reported.
#[test]
fn free_train_modal_and_campbell() {
    let free = free_default();
    let modes = free.modal(100.0, &ModalOptions::default()).unwrap();
    let f0 = modes.modes[0].damped_frequency_hz;
    println!("free-free lowest mode {f0:.3} Hz, torsional share {:.3}", modes.modes[0].torsional_energy_fraction);
    assert!(f0 > 37.4 && f0 < 60.0);
    assert!(modes.modes[0].torsional_energy_fraction > 0.5);
    let held = Assembly::new(&Model::paper_default()).unwrap().modal(100.0, &ModalOptions::default()).unwrap();
    assert!((held.modes[0].damped_frequency_hz - 37.3).abs() < 0.05);
    let op = OperatingPoint::new(100.0, 100.0, BearingKind::Journal);
    let c = free.campbell_at(&op, &[50.0, 100.0, 150.0], &ModalOptions { n_modes: 10, ..ModalOptions::default() }).unwrap();
    assert_eq!(c.speeds_rad_s.len(), 3);
}

fn torque_sim(asm: &Arc<Assembly>, w: f64, t_rot: f64, t_gen: f64, mesh: MeshModel, start: InitialCondition) -> Simulator {
    let op = OperatingPoint { generator_torque_n_m: t_gen, ..OperatingPoint::new(w, t_rot, BearingKind::Roller) };
    Simulator::with_drive(asm.clone(), op, 1e-5, mesh, start, Drive::Torque).unwrap()
}

// Balanced torques (T_gen = T_rotor/|η_g|, no torsional damping to ground)
// hold the train's speed: rᵀF = 0, so its angular momentum is constant to
// round-off, through 100 communication steps and rebases.
#[test]
fn balanced_torques_hold_the_speed() {
    let asm = free_default();
    let mut sim = torque_sim(&asm, 100.0, 100.0, 40.0, MeshModel::Cai, InitialCondition::Steady);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        sim.advance(0.005, |_| {}).unwrap();
        worst = worst.max((sim.train_speed() - 100.0).abs());
    }
    println!("balanced torques: worst |train speed - 100| = {worst:.2e} rad/s over 0.5 s");
    assert!(worst < 1e-10 * 100.0);
    // The rotor node itself vibrates about the held speed (unbalance, mesh).
    let w = sim.node_speed(1);
    assert!((w - 100.0).abs() < 0.5, "rotor speed {w}");
}

// ΔT = T_rotor − |η_g|T_gen gives Ω' = ΔT/J_eq: the train speed after each
// communication step against the closed form with the hand-computed J_eq.
#[test]
fn unbalanced_torque_accelerates_the_train() {
    let asm = free_default();
    let j = train_inertia_by_hand(&asm.model);
    let (t_rot, t_gen) = (100.0, 30.0);
    let dtq = t_rot - 2.5 * t_gen;
    let mut sim = torque_sim(&asm, 100.0, t_rot, t_gen, MeshModel::Cai, InitialCondition::Static);
    let mut worst: f64 = 0.0;
    for k in 1..=100 {
        sim.advance(0.005, |_| {}).unwrap();
        let expected = 100.0 + dtq / j * 0.005 * k as f64;
        worst = worst.max(((sim.train_speed() - 100.0) / (expected - 100.0) - 1.0).abs());
    }
    println!(
        "Omega' = {:.6} rad/s2 expected {:.6}; worst relative error of the speed gain {worst:.2e}",
        (sim.train_speed() - 100.0) / 0.5,
        dtq / j
    );
    assert!(worst < 1e-9);
    // The reference has followed: the relative state carries no rigid part.
    assert!(sim.rigid_speed().abs() < 1e-12 * sim.train_speed());
    assert!((sim.operating_point().speed_rad_s - sim.train_speed()).abs() < 1e-9);
}

// Energy closure (discrete, exact for average acceleration): the input work
// Σ Δt [T_rot ω̄_rot − T_gen ω̄_gen] equals the change of kinetic energy
// ½ v_absᵀ M v_abs, strain energy ½ qᵀKq and gravity potential −f_gᵀq
// plus the dissipated Σ Δt v̄ᵀ D v̄ (mean mesh stiffness: constant K;
// roller bearings; no unbalance). Shaft β damping makes dissipation real.
#[test]
fn energy_closes_in_the_torque_drive() {
    let mut model = Model::paper_default().for_torque_drive().unwrap();
    model.unbalances.clear();
    for s in &mut model.shafts {
        s.rayleigh_damping = Some(RayleighDamping { alpha_1_s: 0.0, beta_s: 2e-5 });
    }
    let asm = Arc::new(Assembly::new(&model).unwrap());
    let (t_rot, t_gen) = (150.0, 20.0);
    let mut sim = torque_sim(&asm, 100.0, t_rot, t_gen, MeshModel::Mean, InitialCondition::Rest);
    let n = asm.n_dof;
    let (i_in, i_gen) = (dof_index(1, dof::TZ), dof_index(56, dof::TZ));
    let f_g = asm.gravity_force();
    let energy = |sim: &Simulator| -> f64 {
        let w = sim.operating_point().speed_rad_s;
        let v_abs: Vec<f64> = (0..n).map(|i| sim.state.v[i] + w * asm.rigid_mode[i]).collect();
        let sys = sim.system();
        let (mut mv, mut kq) = (vec![0.0; n], vec![0.0; n]);
        sys.m.mul_add(&v_abs, &mut mv);
        sys.k0.mul_add(&sim.state.q, &mut kq);
        let q = &sim.state.q;
        let mut e: f64 = 0.5 * (0..n).map(|i| v_abs[i] * mv[i] + q[i] * kq[i]).sum::<f64>() - (0..n).map(|i| f_g[i] * q[i]).sum::<f64>();
        for (mt, k) in sys.meshes.iter().zip(sim.last_mesh_stiffness()) {
            let d: f64 = (0..10).map(|j| mt.h[j] * q[mt.dofs[j]]).sum();
            e += 0.5 * k * d * d;
        }
        e
    };
    let e0 = energy(&sim);
    let abs_v = |sim: &Simulator| -> Vec<f64> {
        let w = sim.operating_point().speed_rad_s;
        (0..n).map(|i| sim.state.v[i] + w * asm.rigid_mode[i]).collect()
    };
    let mut prev = abs_v(&sim);
    let (mut work, mut dissipated) = (0.0, 0.0);
    let dt = sim.dt();
    let gen_sense = asm.spin_sense(56);
    for _ in 0..200 {
        sim.advance(0.0025, |s| {
            let now = abs_v(s);
            let vbar: Vec<f64> = (0..n).map(|i| 0.5 * (now[i] + prev[i])).collect();
            work += dt * (t_rot * vbar[i_in] - gen_sense * t_gen * vbar[i_gen]);
            let mut dv = vec![0.0; n];
            s.system().d.mul_add(&vbar, &mut dv);
            let mut p: f64 = (0..n).map(|i| vbar[i] * dv[i]).sum();
            for mt in &s.system().meshes {
                let hv: f64 = (0..10).map(|j| mt.h[j] * vbar[mt.dofs[j]]).sum();
                p += mt.damping * hv * hv;
            }
            dissipated += dt * p;
            prev = now;
        })
        .unwrap();
        prev = abs_v(&sim); // unchanged by the rebase: v_abs is frame-independent
    }
    let de = energy(&sim) - e0;
    let residual = work - de - dissipated;
    println!("work {work:.6e} J, energy change {de:.6e} J, dissipated {dissipated:.6e} J, residual {residual:.2e} J");
    assert!(dissipated > 1e-6 * work, "the test must exercise dissipation");
    assert!(residual.abs() < 1e-9 * work, "relative residual {:.2e}", residual / work);
}

// At a held speed the torque drive's lateral response equals the speed
// drive's: the same model with a huge inertia on the generator node (1e5 ×
// the disk's Ip), which holds that node in both drives (the rig spring's
// mode falls to sqrt(k/J) = 0.7 Hz, far below the excitation).
#[test]
fn held_speed_torque_drive_equals_speed_drive() {
    let mut model = Model::paper_default();
    let disk = model.disks.iter().position(|d| d.node == 56).unwrap();
    let body = drivetrain::elements::disk::RigidDisk::annulus(0.2, 0.05, 0.04, 7850.0);
    model.disks.remove(disk);
    model.inertias.push(LumpedInertia {
        node: 56,
        mass_kg: body.mass,
        polar_inertia_kg_m2: 1e5 * body.polar_inertia,
        diametral_inertia_kg_m2: body.diametral_inertia,
    });
    let speed_asm = Arc::new(Assembly::new(&model).unwrap());
    let torque_asm = Arc::new(Assembly::new(&model.for_torque_drive().unwrap()).unwrap());
    let op = OperatingPoint::new(100.0, 100.0, BearingKind::Roller);
    let mut a = Simulator::new(speed_asm, op, 1e-5, MeshModel::Cai, InitialCondition::Steady).unwrap();
    let mut b = torque_sim(&torque_asm, 100.0, 100.0, 40.0, MeshModel::Cai, InitialCondition::Steady);
    let probes: Vec<usize> = [3, 27, 30, 54].iter().flat_map(|&n| [dof_index(n, dof::X), dof_index(n, dof::Y)]).collect();
    let (mut diff, mut scale): (f64, f64) = (0.0, 0.0);
    for _ in 0..40 {
        a.advance(0.005, |_| {}).unwrap();
        b.advance(0.005, |_| {}).unwrap();
        for &i in &probes {
            diff = diff.max((a.state.q[i] - b.state.q[i]).abs());
            scale = scale.max(a.state.q[i].abs());
        }
    }
    println!("held speed: max |speed drive - torque drive| = {diff:.3e} m of max |x| {scale:.3e} m (rel {:.2e})", diff / scale);
    assert!(diff < 1e-6 * scale);
}

// The shaft torques at the static equilibrium: the input shaft carries the
// input torque, the output shaft T·z₂/z₁ (the mesh's base radii are in the
// teeth ratio), and the rig's generator support reacts exactly that.
#[test]
fn shaft_torques_at_equilibrium() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let st = asm.statics(&OperatingPoint::new(100.0, 100.0, BearingKind::Roller)).unwrap();
    let zero = vec![0.0; asm.n_dof];
    let probes = asm.torque_probes();
    let names: Vec<&str> = probes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["input_shaft_torque", "generator_shaft_torque", "generator_torque"]);
    let expect = [100.0, 100.0 * 20.0 / 50.0, 100.0 * 20.0 / 50.0];
    for (p, e) in probes.iter().zip(expect) {
        let v = p.value(&st.q, &zero);
        println!("{}: {v} N.m (closed form {e})", p.name);
        assert!((v - e).abs() < 1e-9 * e, "{}: {v} vs {e}", p.name);
    }
}

// Refusals of the torque drive name the field.
#[test]
fn torque_drive_refusals_name_the_field() {
    let mut m = Model::paper_default();
    m.generator_node = None;
    let e = m.for_torque_drive().unwrap_err();
    assert_eq!(e.field, "generator_node");
    let mut m = Model::paper_default();
    m.torsional_supports[0].node = 28;
    let e = m.for_torque_drive().unwrap_err();
    assert_eq!((e.field.as_str(), e.value.as_str()), ("torsional_supports[0].node", "28"));
    let mut m = Model::paper_default();
    m.shafts[1].rayleigh_damping = Some(RayleighDamping { alpha_1_s: 0.5, beta_s: 0.0 });
    let e = m.for_torque_drive().unwrap_err();
    assert_eq!(e.field, "shafts[1].rayleigh_damping.alpha_1_s");
    // A simulator in torque drive refuses a held train.
    let held = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    assert!(
        Simulator::with_drive(held, OperatingPoint::roller(100.0), 1e-5, MeshModel::Cai, InitialCondition::Static, Drive::Torque).is_err()
    );
}

// A runaway train is an error naming the speed, never a silent NaN.
#[test]
fn runaway_is_an_error() {
    let asm = free_default();
    let mut sim = torque_sim(&asm, 100.0, 1000.0, 0.0, MeshModel::Mean, InitialCondition::Static);
    let mut err = None;
    for _ in 0..2000 {
        if let Err(e) = sim.advance(0.005, |_| {}) {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("a 1000 N.m imbalance on 0.48 kg m2 must run away within 10 s");
    println!("{e}");
    assert!(e.contains("runs away") && e.contains("rad/s"), "{e}");
}

// Lumped inertias: validated with the field named; they count as the node's body.
#[test]
fn lumped_inertia_validation() {
    let mut m = Model::paper_default();
    m.inertias.push(LumpedInertia { node: 1, mass_kg: 1.0, polar_inertia_kg_m2: 1.0, diametral_inertia_kg_m2: 1.0 });
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "inertias[0].node");
    let mut m = Model::paper_default();
    m.inertias.push(LumpedInertia { node: 2, mass_kg: 1.0, polar_inertia_kg_m2: -1.0, diametral_inertia_kg_m2: 1.0 });
    assert_eq!(m.validate().unwrap_err().field, "inertias[0].polar_inertia_kg_m2");
    let mut m = Model::paper_default();
    m.generator_node = Some(99);
    assert_eq!(m.validate().unwrap_err().field, "generator_node");
    let mut m = Model::paper_default();
    m.rated_input_speed_rad_s = Some(f64::NAN);
    assert_eq!(m.validate().unwrap_err().field, "rated_input_speed_rad_s");
    // A lumped inertia adds exactly its Ip·η² to J_eq.
    let mut m = Model::paper_default().for_torque_drive().unwrap();
    let j0 = Assembly::new(&m).unwrap().train_inertia;
    m.inertias.push(LumpedInertia { node: 40, mass_kg: 3.0, polar_inertia_kg_m2: 0.2, diametral_inertia_kg_m2: 0.1 });
    let j1 = Assembly::new(&m).unwrap().train_inertia;
    assert!((j1 - j0 - 0.2 * 6.25).abs() < 1e-12 * j1);
}

/// The 5 MW example (models/nrel5mw_parallel.json).
fn nrel5mw() -> Model {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/nrel5mw_parallel.json")).unwrap();
    Model::from_json(&text).unwrap()
}

// Every mesh of a three-stage train carries the drive torque in compression
// on its loaded flank (a driver turning in −Z drives with its other flank),
// with the force of each shaft's torsional equilibrium: F_i = T_i/(r_b cos β_b)
// of its driver, T_i the torque that reaches the driver's shaft.
#[test]
fn every_mesh_of_a_train_is_in_compression() {
    let m = nrel5mw();
    let asm = Assembly::new(&m.for_torque_drive().unwrap()).unwrap();
    let t = 4.18e6;
    let st = asm.statics(&OperatingPoint::new(1.2671, t, BearingKind::Roller)).unwrap();
    let mut torque = t;
    for (mesh, sm) in m.meshes.iter().zip(&st.meshes) {
        let gear = |n: usize| m.gears.iter().find(|g| g.node == n).unwrap();
        let (a, b) = (gear(mesh.driver_node), gear(mesh.driven_node));
        let at = (a.normal_pressure_angle_rad.tan() / a.helix_angle_rad.cos()).atan();
        let rb = 0.5 * a.pitch_diameter_m * at.cos();
        let beta_b = (a.helix_angle_rad.sin() * a.normal_pressure_angle_rad.cos()).asin();
        let f = torque / (rb * beta_b.cos());
        println!(
            "mesh {}-{}: deflection {:.4e} m, force {:.6e} N, closed form {:.6e} N",
            mesh.driver_node, mesh.driven_node, sm.deflection_m, sm.force_n, f
        );
        assert!(sm.deflection_m > 0.0, "mesh {}-{} in tension", mesh.driver_node, mesh.driven_node);
        assert!((sm.force_n / f - 1.0).abs() < 1e-9);
        torque *= b.teeth as f64 / a.teeth as f64;
    }
    // The torque that reaches the generator node is T/97 (ratio 97 exactly).
    let p = asm.torque_probes();
    let zero = vec![0.0; asm.n_dof];
    let gen = p.iter().find(|p| p.name == "generator_shaft_torque").unwrap().value(&st.q, &zero);
    println!("generator shaft torque {gen} N.m (T/97 = {})", t / 97.0);
    assert!((gen / (t / 97.0) - 1.0).abs() < 1e-9);
}

// SPEC §11.5: J_eq within 1 % of ROSCO's WE_Jtot and the equivalent torsional
// stiffness within 10 % of ElastoDyn's DTTorSpr, ratio 97 ± 0.5 %.
#[test]
fn nrel5mw_example_meets_its_targets() {
    let m = nrel5mw();
    let asm = Assembly::new(&m).unwrap();
    let free = Assembly::new(&m.for_torque_drive().unwrap()).unwrap();
    let ratio = asm.topology.eta_of_node(m.generator_node.unwrap()).abs();
    let k = asm.torsional_stiffness_to_generator().unwrap();
    println!("ratio {ratio}, J_eq {:.6e} kg m2, k_eq {k:.6e} N.m/rad", free.train_inertia);
    assert!((ratio / 97.0 - 1.0).abs() < 0.005);
    assert!((free.train_inertia / 43_702_538.0 - 1.0).abs() < 0.01);
    assert!((k / 8.676e8 - 1.0).abs() < 0.10);
    let modes = free.modal(1.2671, &ModalOptions { n_modes: 8, ..ModalOptions::default() }).unwrap();
    let tors = modes.modes.iter().find(|x| x.torsional_energy_fraction > 0.5).unwrap();
    println!("first free-free torsional mode {:.4} Hz, zeta {:.5}", tors.damped_frequency_hz, tors.damping_ratio);
    // ElastoDyn's equivalent: ζ = DTTorDmp / (2 sqrt(DTTorSpr J_red)) = 0.0500.
    assert!((tors.damping_ratio / 0.05003 - 1.0).abs() < 0.02);
}
