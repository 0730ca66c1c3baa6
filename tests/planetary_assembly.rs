//! Planetary stages coupled into the global model (issue 13, SPEC §12):
//! the published Lin & Parker example through the model files and the
//! assembly, the structure for N = 3…6, a spectrum independent of the
//! carrier angle, equal load sharing, the phased mesh stiffnesses in the
//! time response and a static state the turning carrier keeps.

use drivetrain::analysis::modal::{ModalOptions, Solver};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use drivetrain::assembly::{dof_index, Assembly, OperatingPoint};
use drivetrain::elements::dof;
use drivetrain::elements::planetary::{ModeKind, SpringKind, SPRINGS_PER_PLANET};
use drivetrain::model::Model;
use nalgebra::DMatrix;
use std::sync::Arc;

fn model(path: &str) -> Model {
    let text = std::fs::read_to_string(format!("{}/models/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    Model::from_json(&text).unwrap()
}

/// Lin & Parker's Table 1 example with `n` equally spaced planets (the
/// N = 3 file with another planet count: its teeth, 42 + 78, assemble for 3…6).
fn lin_parker(n: usize) -> Model {
    let mut m = model("lin_parker_1999_n3.json");
    m.planetary_stages[0].planets = Some(n);
    m
}

/// Undamped natural frequencies [Hz] and mass-normalised shapes at input
/// angle `phi` from the dense K, M (M = L Lᵀ, eigen of L⁻¹ K L⁻ᵀ).
fn undamped(asm: &Assembly, phi: f64) -> (Vec<f64>, DMatrix<f64>) {
    let sys = asm.dense_at_input_angle(0.0, phi);
    let n = asm.n_dof;
    let m = DMatrix::from_fn(n, n, |i, j| sys.m[(i, j)]);
    let k = DMatrix::from_fn(n, n, |i, j| sys.k[(i, j)]);
    let l = m.cholesky().expect("M is positive definite").l();
    let li = l.clone().try_inverse().unwrap();
    let a = &li * k * li.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let f = order.iter().map(|&i| eig.eigenvalues[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    let shapes = li.transpose() * DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])]);
    (f, shapes)
}

/// The in-plane kind of mode `phi` of a lumped-node stage model, or `None`
/// for a tilt mode of a lumped body. Central members: sun and carrier
/// nodes (x, y, θz) and the ring (x, y, θ), mass-weighted.
fn kind(asm: &Assembly, phi: &[f64]) -> Option<ModeKind> {
    let st = &asm.stages[0];
    let sys = asm.dense_at(0.0);
    let w = |i: usize| phi[i].abs() * sys.m[(i, i)].sqrt();
    let top = (0..asm.n_dof).map(w).fold(0.0, f64::max);
    let tilt = (1..=asm.topology.n_nodes).flat_map(|n| [dof_index(n, dof::TX), dof_index(n, dof::TY)]).map(w).fold(0.0, f64::max);
    if tilt > 1e-6 * top {
        return None;
    }
    let ring = |d| st.ring_dof(d).unwrap();
    let xy = [st.sun_dofs[0], st.sun_dofs[1], st.carrier_dofs[0], st.carrier_dofs[1], ring(0), ring(1)];
    let rot = [st.sun_dofs[2], st.carrier_dofs[2], ring(2)];
    let small = |ix: &[usize]| ix.iter().all(|&i| w(i) <= 1e-6 * top);
    match (small(&xy), small(&rot)) {
        (true, true) => Some(ModeKind::Planet),
        (true, false) => Some(ModeKind::Rotational),
        (false, true) => Some(ModeKind::Translational),
        _ => panic!("a mode of an equally spaced stage that is neither rotational, translational nor a planet mode"),
    }
}

/// (frequency [Hz], kind, multiplicity) of every in-plane mode above 1 Hz.
fn spectrum(asm: &Assembly) -> Vec<(f64, ModeKind, usize)> {
    let (f, shapes) = undamped(asm, 0.0);
    let mut out: Vec<(f64, ModeKind, usize)> = Vec::new();
    for (i, &fi) in f.iter().enumerate() {
        let phi: Vec<f64> = shapes.column(i).iter().copied().collect();
        let Some(k) = kind(asm, &phi) else { continue };
        if fi < 1.0 {
            continue;
        }
        match out.last_mut() {
            Some(last) if (last.0 - fi).abs() <= 1e-7 * fi => {
                assert_eq!(last.1, k, "a degenerate pair of different kinds at {fi} Hz");
                last.2 += 1;
            }
            _ => out.push((fi, k, 1)),
        }
    }
    out
}

#[test]
fn lin_parker_model_files_reproduce_table_2() {
    use ModeKind::*;
    let rot = [1475.7, 1930.3, 2658.3, 7462.8, 11775.3];
    let n3: Vec<(f64, ModeKind, usize)> = [743.2, 1102.4, 1896.0, 2276.4, 6986.3, 9647.9]
        .iter()
        .map(|&f| (f, Translational, 2))
        .chain(rot.iter().map(|&f| (f, Rotational, 1)))
        .collect();
    let n5: Vec<(f64, ModeKind, usize)> = [710.0, 1072.0, 1888.1, 2425.3, 7382.4, 11172.3]
        .iter()
        .map(|&f| (f, Translational, 2))
        .chain([1567.4, 2006.1, 2614.8, 8065.4, 14253.1].iter().map(|&f| (f, Rotational, 1)))
        .chain([1808.2, 5963.8, 6981.7].iter().map(|&f| (f, Planet, 2)))
        .collect();
    for (file, mut published) in [("lin_parker_1999_n3.json", n3), ("lin_parker_1999_n5.json", n5)] {
        let asm = Assembly::new(&model(file)).unwrap();
        published.sort_by(|a, b| a.0.total_cmp(&b.0));
        let got = spectrum(&asm);
        assert_eq!(got.len(), published.len(), "{file}: {got:?}");
        for (g, p) in got.iter().zip(&published) {
            println!("{file}: {:>8.1} Hz {:?} ×{}  computed {:.4} Hz {:?} ×{}", p.0, p.1, p.2, g.0, g.1, g.2);
            assert_eq!(((g.0 * 10.0).round() / 10.0, g.1, g.2), *p, "{file}");
        }
        // The published 0 Hz rotational mode: the train's rigid rotation (K r = 0).
        let sys = asm.dense_at(0.0);
        let r = &asm.rigid_mode;
        let kr: f64 = (0..asm.n_dof).map(|i| (0..asm.n_dof).map(|j| sys.k[(i, j)] * r[j]).sum::<f64>().powi(2)).sum::<f64>().sqrt();
        let scale = (0..asm.n_dof).map(|i| sys.k[(i, i)].abs()).fold(0.0, f64::max) * r.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(kr <= 1e-12 * scale, "{file}: |K r| = {kr:e} of {scale:e}");
        assert_eq!(kind(&asm, r), Some(Rotational));
    }
}

#[test]
fn modal_analysis_gives_the_same_frequencies() {
    // The library's own modal solver (state space, Arnoldi) on the model file.
    let asm = Assembly::new(&model("lin_parker_1999_n3.json")).unwrap();
    let res = asm.modal_at(&OperatingPoint::roller(0.0), &ModalOptions { n_modes: 40, solver: Solver::Dense }).unwrap();
    let (f, _) = undamped(&asm, 0.0);
    let f: Vec<f64> = f.into_iter().filter(|&x| x > 1.0).collect();
    assert_eq!(res.modes.len(), f.len());
    for (m, g) in res.modes.iter().zip(&f) {
        assert!((m.damped_frequency_hz - g).abs() <= 1e-7 * g, "{} vs {g}", m.damped_frequency_hz);
    }
}

#[test]
fn structure_holds_for_three_to_six_planets() {
    let mut planet_freqs: Option<Vec<f64>> = None;
    for n in 3..=6 {
        let asm = Assembly::new(&lin_parker(n)).unwrap();
        let s = spectrum(&asm);
        let count = |k: ModeKind| s.iter().filter(|m| m.1 == k).map(|m| m.2).collect::<Vec<_>>();
        assert_eq!(count(ModeKind::Rotational), vec![1; 5], "N = {n}: rotational (the sixth is 0 Hz)");
        assert_eq!(count(ModeKind::Translational), vec![2; 6], "N = {n}: translational pairs");
        let planet: Vec<f64> = s.iter().filter(|m| m.1 == ModeKind::Planet).map(|m| m.0).collect();
        if n == 3 {
            assert!(planet.is_empty());
            continue;
        }
        assert_eq!(count(ModeKind::Planet), vec![n - 3; 3], "N = {n}: planet modes");
        match &planet_freqs {
            None => planet_freqs = Some(planet),
            Some(p) => {
                for (a, b) in planet.iter().zip(p) {
                    assert!((a - b).abs() <= 1e-8 * b, "N = {n}: planet mode {a} Hz, N = 4 gave {b} Hz");
                }
            }
        }
    }
}

#[test]
fn spectrum_does_not_depend_on_the_carrier_angle() {
    let asm = Assembly::new(&lin_parker(4)).unwrap();
    let (f0, _) = undamped(&asm, 0.0);
    for phi in [0.3, 1.234, 2.0] {
        let (f, _) = undamped(&asm, phi);
        for (a, b) in f.iter().zip(&f0) {
            // (the rigid rotation's 0 Hz comes out as rounding, ~1e-4 Hz)
            assert!((a - b).abs() <= 1e-9 * b + 1e-3, "input angle {phi}: {a} vs {b} Hz");
        }
    }
    // Negative control: an anisotropic sun support breaks the invariance
    // (by 2.3e-5 here: three orders above the tolerance the isotropic stage meets).
    let mut m = lin_parker(4);
    m.bearings[1].linear.as_mut().unwrap().kxx_n_m = 3e8;
    let asm = Assembly::new(&m).unwrap();
    let (f0, _) = undamped(&asm, 0.0);
    let (f1, _) = undamped(&asm, 0.3);
    let change = f0.iter().zip(&f1).map(|(a, b)| (a - b).abs() / a.max(1.0)).fold(0.0, f64::max);
    assert!(change > 1e-6, "anisotropic support: spectrum changed by only {change:e}");
}

/// Sun-mesh forces of stage 0 at a static solution, per planet.
fn sun_mesh_forces(asm: &Assembly, torque: f64) -> Vec<f64> {
    let st = asm.statics(&OperatingPoint::new(0.0, torque, drivetrain::elements::bearing::BearingKind::Roller)).unwrap();
    st.stage_springs.iter().filter(|s| s.kind == "sun_mesh").map(|s| s.force_n).collect()
}

#[test]
fn equally_spaced_planets_share_the_load_equally() {
    // Torque on the sun (input node), carrier held (generator node), no gravity, no errors.
    let torque = 1000.0;
    for n in [3, 4, 5] {
        let asm = Assembly::new(&lin_parker(n)).unwrap();
        let f = sun_mesh_forces(&asm, torque);
        let st = &asm.stages[0];
        // Torque balance on the sun: N F r_bs cos β_b = T.
        let expected = torque / (n as f64 * st.r_sun_base * st.cos_base_helix);
        for (p, fp) in f.iter().enumerate() {
            assert!((fp - expected).abs() <= 1e-9 * expected, "N = {n}, planet {}: {fp} N, equal share {expected} N", p + 1);
        }
    }
    // Negative control: unequal spacing does not share equally.
    let mut m = lin_parker(3);
    m.planetary_stages[0].planets = None;
    // (angles where the teeth assemble: multiples of 2π/(z_s + z_r) = 2π/120)
    let step = 2.0 * std::f64::consts::PI / 120.0;
    m.planetary_stages[0].planet_angles_rad = Some(vec![0.0, 38.0 * step, 82.0 * step]);
    let f = sun_mesh_forces(&Assembly::new(&m).unwrap(), torque);
    let (lo, hi) = f.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    assert!(hi / lo > 1.01, "unequal spacing shared {f:?}");
}

#[test]
fn time_response_phases_each_mesh() {
    // The 5 MW example: z_s = 38, z_r = 100, three planets; sun mesh n lags
    // mesh 1 by frac(38 (n−1)/3) = 0, 2/3, 1/3 periods; ring mesh n by
    // frac(−100 (n−1)/3) = 0, 2/3, 1/3.
    let asm = Arc::new(Assembly::new(&model("nrel5mw_planetary.json")).unwrap());
    let st = asm.stages[0].clone();
    assert_eq!(st.sun_phase.iter().map(|p| (p * 3.0).round() as i32).collect::<Vec<_>>(), vec![0, 2, 1]);
    assert_eq!(st.ring_phase.iter().map(|p| (p * 3.0).round() as i32).collect::<Vec<_>>(), vec![0, 2, 1]);
    let w = 1.2671;
    let dt = 4e-5;
    let mut sim = Simulator::new(asm.clone(), OperatingPoint::roller(w), dt, MeshModel::Cai, InitialCondition::Rest).unwrap();
    let n_mesh = asm.meshes.len();
    let t_mesh = 1.0 / st.mesh_frequency_hz(w);
    let steps = (2.0 * t_mesh / dt) as usize;
    let (mut sun, mut ring) = (vec![vec![]; 3], vec![vec![]; 3]);
    for _ in 0..steps {
        sim.step();
        for p in 0..3 {
            let k = sim.last_mesh_stiffness();
            sun[p].push(k[n_mesh + SPRINGS_PER_PLANET * p]);
            ring[p].push(k[n_mesh + SPRINGS_PER_PLANET * p + 1]);
        }
    }
    // k_n(t) = k_1(t − λ_n T): compare with planet 1's stiffness function at the lagged time.
    for p in 1..3 {
        for (i, (&ks, &kr)) in sun[p].iter().zip(&ring[p]).enumerate() {
            let phi = (i + 1) as f64 * dt * w;
            let lag_s = st.sun_phase[p] * t_mesh * w;
            let lag_r = st.ring_phase[p] * t_mesh * w;
            let (es, er) = (st.stiffness_at(SpringKind::SunMesh, 0, phi - lag_s), st.stiffness_at(SpringKind::RingMesh, 0, phi - lag_r));
            assert!((ks - es).abs() <= 1e-9 * es, "sun mesh {}: {ks} vs {es}", p + 1);
            assert!((kr - er).abs() <= 1e-9 * er, "ring mesh {}: {kr} vs {er}", p + 1);
        }
        // …and the phase is real: the meshes differ.
        let diff = sun[p].iter().zip(&sun[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff > 1e-3 * st.k_sun_mean, "sun mesh {} is not phased", p + 1);
    }
    assert!(sun[0].iter().all(|k| k.is_finite() && *k > 0.0));
}

#[test]
fn a_static_state_stays_while_the_carrier_turns() {
    // Lin & Parker N = 4 with the carrier held torsionally (a generator
    // support) and a torque on the sun, no gravity: the equilibrium is the
    // same in the carrier's frame at every carrier angle, so a run from it
    // with constant stiffness must stay there while the springs turn
    // (hundreds of turns of STAGE_TURN_RAD).
    let mut m = lin_parker(4);
    m.torsional_supports = vec![drivetrain::model::TorsionalSupport { node: 1, stiffness_n_m_rad: 1e7, damping_n_m_s_rad: 0.0 }];
    let asm = Arc::new(Assembly::new(&m).unwrap());
    let op = OperatingPoint::new(100.0, 50.0, drivetrain::elements::bearing::BearingKind::Roller);
    let q0 = asm.statics(&op).unwrap().q;
    let mut sim = Simulator::new(asm.clone(), op, 1e-5, MeshModel::Mean, InitialCondition::Static).unwrap();
    let scale = q0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(scale > 0.0);
    let mut worst = 0.0_f64;
    for _ in 0..20_000 {
        sim.step();
        worst = worst.max(sim.state.q.iter().zip(&q0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
    }
    let carrier_turn = asm.stages[0].eta_carrier * 100.0 * 0.2;
    assert!(carrier_turn > 1.0, "the carrier turned {carrier_turn} rad");
    assert!(worst <= 1e-9 * scale, "the state left the equilibrium by {worst:e} m of {scale:e}");
}

#[test]
fn the_five_mw_planetary_example_meets_its_targets() {
    let asm = Assembly::new(&model("nrel5mw_planetary.json")).unwrap();
    let g = asm.model.generator_node.unwrap();
    let ratio = asm.topology.eta_of_node(g).abs();
    assert!((ratio / 97.0 - 1.0).abs() <= 0.005, "ratio {ratio}");
    let k = asm.torsional_stiffness_to_generator().unwrap();
    assert!((k / 8.676e8 - 1.0).abs() <= 0.10, "torsional stiffness {k:e}");
    // Torque drive: the train's rigid rotation, planets' orbit and spin included, is free (K r = 0).
    let free = Assembly::new(&asm.model.for_torque_drive().unwrap()).unwrap();
    let st0 = &free.stages[0];
    let r = &free.rigid_mode;
    assert!((r[st0.planet_dof(0, 1)] - st0.r_carrier * st0.eta_carrier).abs() < 1e-15);
    assert!((r[st0.planet_dof(0, 2)] - st0.eta_carrier * (1.0 - 100.0 / 31.0)).abs() < 1e-12);
    let sys = free.dense_at(0.0);
    let kr = (0..free.n_dof).map(|i| (0..free.n_dof).map(|j| sys.k[(i, j)] * r[j]).sum::<f64>().abs()).fold(0.0, f64::max);
    let kmax = (0..free.n_dof).map(|i| sys.k[(i, i)].abs()).fold(0.0, f64::max);
    assert!(kr <= 1e-12 * kmax, "|K r| = {kr:e}, max K_ii = {kmax:e}");
    // The weight closes with the bearings and the held ring.
    let st = asm.statics(&OperatingPoint::new(0.0, 4.18e6, drivetrain::elements::bearing::BearingKind::Roller)).unwrap();
    let stage = &asm.stages[0];
    let ring_y = asm.held_ring_reaction(&st).1;
    let bearings_y: f64 = st.bearings.iter().map(|b| b.reaction_y_n).sum();
    let weight = asm.total_mass() * asm.model.gravity_m_s2;
    assert!((bearings_y + ring_y - weight).abs() <= 1e-8 * weight, "{bearings_y} + {ring_y} vs {weight}");
    // Torque balance on the sun: Σ F r_bs cos β_b equals the torque the sun passes on.
    let f: f64 = st.stage_springs.iter().filter(|x| x.kind == "sun_mesh").map(|x| x.force_n).sum();
    let t_sun = f * stage.r_sun_base * stage.cos_base_helix;
    assert!((t_sun / (4.18e6 / stage.teeth.sun_over_carrier()) - 1.0).abs() < 1e-6, "sun torque {t_sun}");
}

#[test]
fn campbell_tracks_follow_the_stage_through_crossings() {
    // Lin & Parker N = 3: the in-plane modes do not depend on speed (no
    // carrier-speed terms), while the lumped carrier's and sun's tilt modes
    // split with their gyroscopic coupling and cross in-plane modes (the
    // carrier's 1495.7 Hz pair next to the 1475.7 Hz rotational mode).
    // MAC tracking must keep each in-plane track at its frequency through
    // the crossings and through its own degenerate pairs.
    let asm = Assembly::new(&model("lin_parker_1999_n3.json")).unwrap();
    let speeds = drivetrain::analysis::campbell::linspace(0.0, 3000.0, 31);
    let c = asm.campbell(&speeds, &ModalOptions { n_modes: 24, solver: Solver::Dense }).unwrap();
    let in_plane = [743.16, 1102.42, 1475.75, 1896.02, 1930.35, 2276.38, 2658.32, 6986.30, 7462.80, 9647.91, 11775.27];
    let mut followed = 0;
    for tr in &c.tracks {
        let f0 = tr.points[0].damped_frequency_hz;
        if !in_plane.iter().any(|f| (f - f0).abs() < 0.01) || tr.points.len() < speeds.len() {
            continue;
        }
        followed += 1;
        for p in &tr.points {
            assert!(
                (p.damped_frequency_hz - f0).abs() <= 1e-6 * f0,
                "track {} from {f0} Hz is at {} Hz at {} rad/s",
                tr.id,
                p.damped_frequency_hz,
                p.speed_rad_s
            );
        }
    }
    // Every in-plane mode over the whole sweep (pairs: two tracks each).
    assert_eq!(followed, 6 * 2 + 5, "{followed} in-plane tracks over the whole sweep");
    // The tilt modes did move (the sweep crosses something).
    let moved = c.tracks.iter().filter(|t| {
        let f: Vec<f64> = t.points.iter().map(|p| p.damped_frequency_hz).collect();
        f.iter().fold(0.0_f64, |a, &x| a.max(x)) - f.iter().fold(f64::INFINITY, |a, &x| a.min(x)) > 10.0
    });
    assert!(moved.count() >= 2);
    // The stage's lines are on the diagram.
    assert!(c.lines.iter().any(|l| l.name == "mesh stage 1"));
}

#[test]
fn stages_that_do_not_assemble_are_refused_by_field() {
    let refused = |m: &Model| m.validate().unwrap_err();
    let mut m = lin_parker(3);
    m.planetary_stages[0].ring_teeth = 79;
    let e = refused(&m);
    assert_eq!(e.field, "planetary_stages[0].ring_teeth");
    assert!(e.reason.contains("sun + 2 × planet = 42 + 2 × 18 = 78"), "{e}");
    let mut m = lin_parker(7);
    let e = refused(&m);
    assert!(e.reason.contains("is not a multiple of the 7 planets"), "{e}");
    m.planetary_stages[0].planets = None;
    m.planetary_stages[0].planet_angles_rad = Some(vec![0.0, 2.0]);
    let e = refused(&m);
    assert_eq!(e.field, "planetary_stages[0].planet_angles_rad[1]");
    assert!(e.reason.contains("not an integer"), "{e}");
    let mut m = lin_parker(3);
    m.planetary_stages[0].planet_angles_rad = Some(vec![0.0]);
    assert!(refused(&m).reason.contains("exactly one of"));
    let mut m = lin_parker(3);
    m.planetary_stages[0].carrier_node = 2;
    assert!(refused(&m).reason.contains("same shaft"));
    let mut m = lin_parker(3);
    m.lumped_nodes[0].axis_x_m = 0.1;
    assert!(refused(&m).reason.contains("coaxial"));
    let mut m = lin_parker(3);
    m.planetary_stages[0].ring_on_supports.as_mut().unwrap().support_torsion_n_m_rad = 0.0;
    assert!(refused(&m).reason.contains("held in torsion"));
    // Planets that overlap (3° apart, assemblable: 1 × 2π/120 steps) and a
    // lumped node without its mass.
    let step = 2.0 * std::f64::consts::PI / 120.0;
    let mut m = lin_parker(3);
    m.planetary_stages[0].planets = None;
    m.planetary_stages[0].planet_angles_rad = Some(vec![0.0, step, 60.0 * step]);
    assert!(refused(&m).reason.contains("overlap"), "{}", refused(&m));
    let mut m = lin_parker(3);
    m.inertias.retain(|b| b.node != 2);
    assert!(refused(&m).reason.contains("needs an `inertias` entry"));
    let mut m = lin_parker(3);
    m.inertias[0].diametral_inertia_kg_m2 = 0.0;
    assert!(refused(&m).reason.contains("its only mass"));
    let mut m = lin_parker(3);
    m.unbalances = vec![drivetrain::model::Unbalance { node: 2, magnitude_kg_m: 1e-4, phase_rad: 0.0 }];
    assert!(refused(&m).reason.contains("lumped node is not supported"));
    // A typo in a field name is refused by the format.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/lin_parker_1999_n3.json")).unwrap();
    assert!(Model::from_json(&text.replace("planet_teeth", "planet_tooth")).is_err());
}

#[test]
fn turned_springs_and_refreshed_factors_match_a_fresh_system() {
    // The 5 MW example with a fast carrier, so the springs turn many times:
    // after each stretch, the simulator's stage terms are the stage's springs
    // at the turn nearest the carrier angle, and its step (with Woodbury
    // columns refreshed in place) equals a step of a freshly factorised copy
    // of its system from the same state.
    use drivetrain::analysis::newmark::Scratch;
    use drivetrain::analysis::time_response::STAGE_TURN_RAD;
    let asm = Arc::new(Assembly::new(&model("nrel5mw_planetary.json")).unwrap());
    let st = asm.stages[0].clone();
    let (w, dt) = (20.0, 4e-5);
    let op = OperatingPoint::new(w, 4.18e6, drivetrain::elements::bearing::BearingKind::Roller);
    let mut sim = Simulator::new(asm.clone(), op, dt, MeshModel::Cai, InitialCondition::Static).unwrap();
    let n_mesh = asm.meshes.len();
    let mut checked = 0;
    for stretch in [137, 1000, 2501] {
        for _ in 0..stretch {
            sim.step();
        }
        let phi = sim.phase;
        let turn = (phi * st.eta_carrier / STAGE_TURN_RAD).round() * STAGE_TURN_RAD / st.eta_carrier;
        assert!((phi - turn).abs() * st.eta_carrier <= 0.5 * STAGE_TURN_RAD + 1e-12);
        let want = st.springs(st.eta_carrier * turn, st.flank(4.18e6));
        // The example's planet meshes have backlash: their back flank turns too.
        let back = st.springs(st.eta_carrier * turn, -st.flank(4.18e6));
        let mut backs = 0;
        for (j, sp) in want.iter().enumerate() {
            let got = &sim.system().meshes[n_mesh + j];
            assert_eq!(got.dofs, sp.dofs);
            for k in 0..10 {
                assert!((got.h[k] - sp.h[k]).abs() <= 1e-12 * (1.0 + sp.h[k].abs()), "term {j}, entry {k}");
            }
            if let Some(bl) = &got.backlash {
                backs += 1;
                for k in 0..10 {
                    assert!((bl.h_back[k] - back[j].h[k]).abs() <= 1e-12 * (1.0 + back[j].h[k].abs()), "back flank of term {j}, entry {k}");
                }
            }
        }
        assert_eq!(backs, 2 * st.n_planets(), "every planet mesh of the example has a back flank");
        // One step both ways from the same state.
        let s0 = sim.state.clone();
        let flanks = sim.contacts().expect("the example has backlash").flank.clone();
        sim.step();
        let sys = sim.system().clone();
        let mut fac = sys.factorise(dt).unwrap();
        let mut s1 = s0.clone();
        let mut scratch = Scratch::new(asm.n_dof, sys.meshes.len());
        let mut contacts = drivetrain::analysis::newmark::Contacts::new(&sys);
        contacts.flank.copy_from_slice(&flanks);
        sys.step_contact(&mut fac, &mut s1, sim.constant_load(), sim.last_mesh_stiffness(), &mut contacts, &mut scratch);
        assert_eq!(contacts.flank, sim.contacts().unwrap().flank, "stretch {stretch}: the same flanks both ways");
        let scale = s1.q.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let diff = s1.q.iter().zip(&sim.state.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff <= 1e-9 * scale, "stretch {stretch}: refreshed vs fresh step differ by {diff:e} of {scale:e}");
        checked += 1;
    }
    assert_eq!(checked, 3);
    // The carrier turned through many turns of the springs.
    assert!(sim.phase * st.eta_carrier / STAGE_TURN_RAD > 500.0);
}
