//! The default-step rule (`Assembly::default_time_step`, docs/time_step.md
//! "The step rule"): its closed forms, its value on the default model and
//! the 5 MW examples with the line and mode that decide it, and that a run
//! at the rule's step is within 1 % of a run at a quarter of it below the
//! split on each (the old default 1e-5 s on the paper case, the control,
//! is not).

use drivetrain::analysis::newmark::Scheme;
use drivetrain::analysis::step_rule::{
    period_error_coefficient, round_step_down, sensitivity, StepConvergence, StepLimit, StepRule, StepRuleError, DEFAULT_TOLERANCE,
};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Probe, SimOptions};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Drive, Model};
use std::sync::Arc;
use std::time::Instant;

const TAU: f64 = 2.0 * std::f64::consts::PI;
/// The 5 MW runs' end time and compared window [s]: 0.5 s after 2 s, when
/// the start's transient has died down (over 0.75 to 1.5 s the planetary
/// example's node 20 y still errs by 0.91 % at the rule's step, over 2 to
/// 6 s by 0.29 %).
const T_END_5MW: f64 = 2.5;
const WINDOW_5MW: f64 = 0.5;

fn model_file(name: &str) -> Model {
    let path = format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"));
    Model::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The assembly in `drive` and its operating point at `speed` and `torque`
/// (torque drive: the generator torque balancing it, as `simulate` takes it).
fn case(model: Model, drive: Drive, speed: f64, torque: f64) -> (Arc<Assembly>, OperatingPoint) {
    let asm = Arc::new(Assembly::new(&model.for_drive(drive).unwrap()).unwrap());
    let mut op = OperatingPoint::new(speed, torque, BearingKind::Roller);
    if drive == Drive::Torque {
        let g = asm.model.generator_node.unwrap();
        op.generator_torque_n_m = torque / asm.topology.eta_of_node(g).abs();
    }
    (asm, op)
}

fn paper() -> (Arc<Assembly>, OperatingPoint) {
    case(Model::paper_default(), Drive::Speed, 100.0, 100.0)
}
fn parallel() -> (Arc<Assembly>, OperatingPoint) {
    case(model_file("nrel5mw_parallel.json"), Drive::Torque, 1.2671, 4.18e6)
}
fn planetary() -> (Arc<Assembly>, OperatingPoint) {
    case(model_file("nrel5mw_planetary.json"), Drive::Torque, 1.2671, 4.18e6)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn closed_forms() {
    // On resonance S = √(1 + ζ²)/ζ; far above a mode the mass line, 2;
    // below it (ζ ≪ r < 1) 2r²/(1 − r²).
    for z in [1e-4, 1.6e-3, 0.05] {
        assert!(rel(sensitivity(100.0, 100.0, z), (1.0 + z * z).sqrt() / z) < 1e-12);
    }
    assert!(rel(sensitivity(1e4, 1.0, 0.01), 2.0) < 1e-6);
    assert!(rel(sensitivity(10.0, 100.0, 1e-3), 0.02 / 0.99) < 1e-3);
    assert_eq!(period_error_coefficient(&Scheme::Newmark), 1.0 / 12.0);
    assert!(rel(period_error_coefficient(&Scheme::GeneralizedAlpha { rho_inf: 0.8 }), 1.055 / 12.0) < 1e-3);
    // The ladder, as the decimal literals.
    for (x, s) in [(2.79e-6, 2.5e-6), (2.5e-6, 2.5e-6), (3.36e-5, 2.5e-5), (9.99e-6, 5e-6), (1e-5, 1e-5), (1.9e-7, 1e-7), (4.9e-4, 2.5e-4)]
    {
        assert_eq!(round_step_down(x), s, "{x}");
    }
}

#[test]
fn refusals() {
    let (asm, op) = paper();
    for t in [0.0, -0.01, 1.5, f64::NAN] {
        assert!(matches!(asm.default_time_step(&op, t), Err(StepRuleError::Tolerance(_))), "{t}");
    }
    let e = asm.default_time_step(&OperatingPoint::roller(0.0), 0.01).unwrap_err();
    assert!(matches!(e, StepRuleError::NoMeshLine { .. }) && e.to_string().contains("0 rad/s"), "{e}");
    let e = asm.default_time_step_with(&op, 0.01, &Scheme::GeneralizedAlpha { rho_inf: 1.5 }).unwrap_err();
    assert!(matches!(e, StepRuleError::Scheme(_)), "{e}");
}

fn print_rule(name: &str, r: &StepRule) {
    println!("{name}: {}", r.summary());
    for l in &r.lines {
        println!(
            "  {} {:.3} Hz: mode {} {:.3} Hz ζ {:.3e} S {:.2} bound {:.3e} s",
            l.line.name, l.line.frequency_hz, l.mode.number, l.mode.natural_frequency_hz, l.mode.damping_ratio, l.sensitivity, l.bound_s
        );
    }
}

/// The rule's value and its decider on each model (the figures of
/// docs/time_step.md's table).
#[test]
fn rule_values() {
    let t = Instant::now();
    // Default model: the mesh line (50 × 100/2π = 795.775 Hz) on mode 23
    // (795.806 Hz, forward, ζ = 1.62e-3): S = 617, bound 2.79e-6 s.
    for (name, (asm, op)) in
        [("default (FMU start, 0 N·m)", case(Model::paper_default(), Drive::Speed, 100.0, 0.0)), ("paper (100 N·m)", paper())]
    {
        let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
        print_rule(name, &r);
        let d = r.deciding();
        assert_eq!(r.step_s, 2.5e-6);
        assert_eq!(r.limit, StepLimit::Accuracy);
        assert_eq!((d.line.name.as_str(), d.mode.number), ("mesh", 23));
        assert!(rel(d.line.frequency_hz, 5000.0 / TAU) < 1e-12);
        assert!((d.mode.natural_frequency_hz - 795.806).abs() < 0.01 && rel(d.mode.damping_ratio, 1.619e-3) < 0.01, "{d:?}");
        assert!(rel(d.sensitivity, 617.4) < 0.01 && rel(r.bound_s, 2.788e-6) < 0.01, "{d:?}");
        assert!((0.0079..0.0082).contains(&r.predicted_error), "{}", r.predicted_error);
        // At the old default: 12.9 % predicted (13.9 % measured against Δt/8, docs/time_step.md).
        assert!(rel(r.predicted_error_at(1e-5), 0.1287) < 0.01, "{}", r.predicted_error_at(1e-5));
        assert_eq!(r.split_hz, 1.5 * 5000.0 / TAU);
    }
    // Torque drive (free-free train): the same mesh mode decides.
    let (asm, op) = case(Model::paper_default(), Drive::Torque, 100.0, 100.0);
    let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
    print_rule("default, torque drive", &r);
    assert_eq!(r.step_s, 2.5e-6);
    assert_eq!(r.deciding().line.name, "mesh");
    // 5 MW parallel: the HSS mesh (449.915 Hz) below mode 25 (482.4 Hz,
    // ζ = 5.3e-3): S = 13.3, bound 3.36e-5 s.
    let (asm, op) = parallel();
    let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
    print_rule("5 MW parallel", &r);
    let d = r.deciding();
    assert_eq!(r.step_s, 2.5e-5);
    assert_eq!(d.line.name, "mesh n24-n29");
    assert!((d.mode.natural_frequency_hz - 482.38).abs() < 0.05 && rel(d.sensitivity, 13.34) < 0.01, "{d:?}");
    assert!(rel(r.bound_s, 3.355e-5) < 0.01, "{}", r.bound_s);
    // 5 MW planetary: the same HSS mesh decides.
    let (asm, op) = planetary();
    let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
    print_rule("5 MW planetary", &r);
    assert_eq!(r.step_s, 2.5e-5);
    assert_eq!(r.deciding().line.name, "mesh n24-n29");
    println!("rule_values: {:.2} s wall", t.elapsed().as_secs_f64());
}

/// Options of a run: steady start, Cai meshes, the disk, gear and bearing
/// nodes' x and y (`simulate`'s default outputs; the check adds the mesh
/// forces and the shaft torques).
fn options(asm: &Assembly, op: OperatingPoint, dt: f64, t_end: f64, window: f64) -> SimOptions {
    let nodes = asm.model.output_nodes();
    SimOptions {
        op,
        t_end,
        dt,
        keep_last: window,
        start: InitialCondition::Steady,
        mesh: MeshModel::Cai,
        probes: nodes.iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect(),
        torques: Default::default(),
        scheme: Default::default(),
        order: Default::default(),
    }
}

/// The worst output below the split of a comparison, printed.
fn worst(asm: &Assembly, c: &StepConvergence, wall_s: f64) -> (f64, String) {
    let w = c.worst_below().unwrap();
    println!(
        "{}: Δt = {:e} s against Δt/{} over t = {:.4}..{:.4} s ({} outputs): worst below {:.1} Hz {} {:.3} % [{wall_s:.1} s wall]",
        asm.model.name,
        c.dt_s,
        c.refine,
        c.window_start_s,
        c.window_end_s,
        c.outputs.len(),
        c.split_hz,
        w.name,
        100.0 * w.change_below
    );
    (w.change_below, w.name.clone())
}

/// The acceptance: at the rule's step every output below the split is
/// within 1 % of the Δt/4 run, on the paper case (the FMU's default model
/// under load: at its 0 N·m start the mesh line carries nothing and every
/// step converges) and on both 5 MW examples at rated (torque drive).
/// Windows are shortened for CI time (docs/time_step.md has the long ones).
#[test]
fn rule_step_is_within_1_percent_of_a_quarter_step() {
    let t = Instant::now();
    let (asm, op) = paper();
    let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
    assert_eq!(r.step_s, 2.5e-6);
    // Three runs, 0.2 s compared after 0.2 s: the old default 1e-5 s, the
    // rule's 2.5e-6 s (a quarter of it) and 6.25e-7 s.
    let (t_end, window) = (0.4, 0.2);
    let run = |dt: f64| {
        let t = Instant::now();
        let r = asm.simulate(&options(&asm, op, dt, t_end, window), |_| {}).unwrap();
        (r, t.elapsed().as_secs_f64())
    };
    let ((old, w0), (rule, w1), (fine, w2)) = (run(1e-5), run(2.5e-6), run(6.25e-7));
    let n = |dt: f64| (window / dt).round() as usize;
    let c = asm.compare_responses(&rule, &fine, n(2.5e-6), op.speed_rad_s, None).unwrap();
    let (e, name) = worst(&asm, &c, w1 + w2);
    assert!(e < 0.01, "paper case at the rule's {} s: {name} {e}", r.step_s);
    // The control: the old default 1e-5 s misses by an order of magnitude,
    // as the rule predicts (12.9 %).
    let c = asm.compare_responses(&old, &rule, n(1e-5), op.speed_rad_s, None).unwrap();
    let (e_old, name_old) = worst(&asm, &c, w0 + w1);
    assert!(e_old > 0.05, "paper case at 1e-5 s: {name_old} {e_old}");
    let p = r.predicted_error_at(1e-5);
    assert!((0.7..1.4).contains(&(e_old / p)), "measured {e_old} against predicted {p}");
    for (name, (asm, op)) in [("parallel", parallel()), ("planetary", planetary())] {
        let r = asm.default_time_step(&op, DEFAULT_TOLERANCE).unwrap();
        let t = Instant::now();
        let c = asm.step_convergence(&options(&asm, op, r.step_s, T_END_5MW, WINDOW_5MW), 4, WINDOW_5MW, None).unwrap();
        let (e, out) = worst(&asm, &c, t.elapsed().as_secs_f64());
        assert!(e < 0.01, "5 MW {name} at the rule's {} s: {out} {e}", r.step_s);
    }
    println!("rule_step_is_within_1_percent_of_a_quarter_step: {:.1} s wall", t.elapsed().as_secs_f64());
}

/// The 5 MW examples' internal step (their FMUs' `newmark_step` start
/// value) is the step rule's at rated speed, as `drivetrain fmu` chooses it
/// for a model that gives none; the paper model keeps the paper's 1e-5 s,
/// four times the rule's 2.5e-6 s (docs/time_step.md: within 1 % only away
/// from its loaded resonance crossing; `check_dt` tells).
#[test]
fn shipped_models_carry_the_rules_step() {
    use drivetrain::fmi::package::rule_step;
    use drivetrain::model::{Drive, Model};
    for json in [include_str!("../models/nrel5mw_parallel.json"), include_str!("../models/nrel5mw_planetary.json")] {
        let m = Model::from_json(json).unwrap();
        let rule = rule_step(&m.for_drive(Drive::Torque).unwrap()).unwrap();
        assert_eq!(m.newmark_step_s, Some(rule), "{}: newmark_step_s against the rule's {rule} s", m.name);
    }
    // The default model too (the paper job keeps the paper's 1e-5 s on its
    // own: `paper --dt`).
    let paper = Model::paper_default();
    assert_eq!(rule_step(&paper).unwrap(), 2.5e-6);
    assert_eq!(paper.newmark_step_s, Some(2.5e-6));
}
