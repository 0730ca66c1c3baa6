//! The time-step self-check (`Assembly::dt_check`, `simulate --check-dt`):
//! on a single oscillator its change is the closed-form period elongation
//! of average-acceleration Newmark and its Richardson estimate the run's
//! true error; on the paper case it flags the band below the split and its
//! estimate agrees with an independent run at Δt/8; bad windows and splits
//! are refused by value, by the library and by the CLI.

use drivetrain::analysis::dt_check::{band_rms, DtCheckError, DtCheckOptions, LineKind, WARNING_CHANGE};
use drivetrain::analysis::spectrum::Window;
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Probe, SimOptions, TimeResponse};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::{Bearing, LinearBearing, LumpedInertia, LumpedNode, Model, TorsionalSupport};
use std::process::{Command, Output};
use std::sync::Arc;

const TAU: f64 = 2.0 * std::f64::consts::PI;

/// A mass `m` [kg] on an undamped spring `k` [N/m] in x and y (a lumped
/// node on one linear bearing), under gravity: y is a single oscillator.
fn oscillator(m: f64, k: f64) -> Model {
    Model {
        name: "single oscillator".into(),
        gravity_m_s2: 9.81,
        input_node: 1,
        shafts: vec![],
        disks: vec![],
        gears: vec![],
        bearings: vec![Bearing {
            node: 1,
            linear: Some(LinearBearing {
                kxx_n_m: k,
                kxy_n_m: 0.0,
                kyx_n_m: 0.0,
                kyy_n_m: k,
                cxx_n_s_m: 0.0,
                cxy_n_s_m: 0.0,
                cyx_n_s_m: 0.0,
                cyy_n_s_m: 0.0,
            }),
            journal: None,
        }],
        torsional_supports: vec![TorsionalSupport { node: 1, stiffness_n_m_rad: 1e4, damping_n_m_s_rad: 0.0 }],
        meshes: vec![],
        unbalances: vec![],
        inertias: vec![LumpedInertia { node: 1, mass_kg: m, polar_inertia_kg_m2: 0.1, diametral_inertia_kg_m2: 0.1 }],
        generator_node: None,
        rated_input_speed_rad_s: None,
        newmark_step_s: None,
        lumped_nodes: vec![LumpedNode { name: "mass".into(), axis_x_m: 0.0, axis_y_m: 0.0, z_m: 0.0, tilt_stiffness_n_m_rad: 1e4 }],
        planetary_stages: vec![],
    }
}

/// Hann-weighted mean of `f(i)` over a record of `n` samples with weights
/// w_i², the weighting of the check's band powers.
fn hann2_mean(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let w = Window::Hann.coefficients(n);
    let (mut s, mut sw) = (0.0, 0.0);
    for (i, wi) in w.iter().enumerate() {
        s += wi * wi * f(i);
        sw += wi * wi;
    }
    s / sw
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// (a) Released from rest under gravity, the oscillator rings as
/// y = −(mg/k)(1 − cos ωt); average-acceleration Newmark keeps the amplitude
/// and runs at ω_h with T_h/T − 1 ≈ (ωΔt)²/12. The runs at Δt and Δt/2 then
/// drift apart in phase at δ = ω(ωΔt)²/12 · (1 − 1/4), so the change of the
/// fluctuation is |δ|·t: relative RMS δ·√⟨t²⟩ over the Hann-weighted window.
/// And the Δt run's true error (against the closed form) is δ_Δt·√⟨t²⟩,
/// 4/3 of the change: the Richardson estimate must match it.
#[test]
fn single_oscillator_change_is_the_period_elongation() {
    let (m, f_n) = (10.0, 20.0);
    let omega = TAU * f_n;
    let k = m * omega * omega;
    let asm = Arc::new(Assembly::new(&oscillator(m, k)).expect("oscillator model"));
    for dt in [1e-3, 5e-4] {
        let opts = SimOptions {
            op: OperatingPoint::new(0.0, 0.0, BearingKind::Roller),
            t_end: 1.0,
            dt,
            keep_last: 0.5,
            start: InitialCondition::Rest,
            mesh: MeshModel::Mean,
            probes: vec![Probe { node: 1, dof: 1 }],
            torques: Default::default(),
            scheme: Default::default(),
            order: Default::default(),
        };
        // At rest there is no line, so the split is stated.
        let chk = asm.dt_check(&opts, &DtCheckOptions { window_s: None, split_hz: Some(100.0) }, |_| {}).expect("check");
        let o = chk.outputs.iter().find(|o| o.name == "node1_y_m").expect("node1_y_m");
        let n = chk.samples;
        assert_eq!(n, (0.5 / dt).round() as usize);
        let t = |i: usize| chk.window_start_s + i as f64 * dt;
        let t_rms = hann2_mean(n, |i| t(i) * t(i)).sqrt();
        let wdt = omega * dt;
        let theory = omega * wdt * wdt / 12.0 * 0.75 * t_rms;
        // The Δt run against the closed form, in the same weighting.
        let r: TimeResponse = asm.simulate(&opts, |_| {}).expect("run");
        let x = &r.values[0];
        let a = m * 9.81 / k;
        let exact: Vec<f64> = (0..n).map(|i| -a * (1.0 - (omega * r.time(i)).cos())).collect();
        let (mx, me) = (mean(x), mean(&exact));
        let err = (hann2_mean(n, |i| ((x[i] - mx) - (exact[i] - me)).powi(2)) / hann2_mean(n, |i| (exact[i] - me).powi(2))).sqrt();
        println!(
            "Δt = {dt} s, ωΔt = {wdt:.4}: change below {:.4} % (theory ω(ωΔt)²/16·t_rms = {:.4} %, t_rms {t_rms:.4} s); Richardson error of the Δt run {:.4} %, against the closed form {:.4} %; rms below {:.4e} m (closed form a/√2 = {:.4e} m), above {:.3e} m",
            100.0 * o.change_below,
            100.0 * theory,
            100.0 * o.error_below_dt(),
            100.0 * err,
            o.rms_below,
            a / 2f64.sqrt(),
            o.rms_above
        );
        // Neglected: the (ωΔt)⁴ term of ω_h (0.19·(ωΔt)² relative, 0.3 % at
        // ωΔt = 0.126) and the mean over a window of 10 periods (< 0.1 %).
        assert!((o.change_below / theory - 1.0).abs() < 0.01, "change {} against theory {theory}", o.change_below);
        assert!((o.error_below_dt() / err - 1.0).abs() < 0.01, "Richardson {} against the true error {err}", o.error_below_dt());
        // The amplitude is kept (no numerical damping): the band below holds
        // it, the band above only the Hann leakage of a line 40 bins away.
        assert!((o.rms_below / (a / 2f64.sqrt()) - 1.0).abs() < 0.01, "rms below {}", o.rms_below);
        assert!(o.rms_above < 1e-4 * o.rms_below, "rms above {}", o.rms_above);
        assert!(o.flagged() == (o.change_below > WARNING_CHANGE));
    }
}

fn paper_options(t_end: f64, keep_last: f64, dt: f64) -> SimOptions {
    let nodes = [1, 3, 23, 27, 30, 34, 54, 56];
    SimOptions {
        op: OperatingPoint::new(100.0, 100.0, BearingKind::Roller),
        t_end,
        dt,
        keep_last,
        start: InitialCondition::Steady,
        mesh: MeshModel::Cai,
        probes: nodes.iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect(),
        torques: Default::default(),
        scheme: Default::default(),
        order: Default::default(),
    }
}

/// Every output column of a response with its name (as the check names them).
fn named_columns(r: &TimeResponse) -> Vec<(String, Vec<f64>)> {
    let mut out: Vec<(String, Vec<f64>)> = r.probes.iter().zip(&r.values).map(|(p, v)| (p.column(), v.clone())).collect();
    out.push(("mesh_force_n".into(), r.mesh_force.clone()));
    out.extend(r.torques.iter().cloned());
    out
}

/// (b) The paper case (100 rad/s, 100 N·m, roller bearings, steady start,
/// 0.5 s analysed after 0.5 s) at the default Δt = 1e-5 s sits on a lightly
/// damped mode crossing: the check must flag the band below the split, and
/// its Richardson estimate of the Δt run's error must agree with the error
/// against an independent run at Δt/8 (itself in error by 1/64 of the Δt
/// run's, for a second-order scheme).
#[test]
fn paper_case_is_flagged_and_its_estimate_matches_a_run_at_dt_over_8() {
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let opts = paper_options(1.0, 0.5, 1e-5);
    let t = std::time::Instant::now();
    let coarse = asm.simulate(&opts, |_| {}).expect("Δt run");
    let chk = asm.dt_check_with(&opts, &DtCheckOptions::default(), &coarse, |_| {}).expect("check");
    let check_s = t.elapsed().as_secs_f64();
    println!("{}", chk.markdown());
    assert!((chk.split_hz - 1.5 * 50.0 * 100.0 / TAU).abs() < 1e-9, "split {}", chk.split_hz);
    assert_eq!(chk.lines.iter().filter(|l| l.kind == LineKind::Mesh).count(), 1);
    assert!(chk.warnings().iter().any(|w| w.starts_with("WARNING: node30_y_m below")), "{:?}", chk.warnings());
    let t = std::time::Instant::now();
    let fine = asm.simulate(&paper_options(1.0, 0.5, 1e-5 / 8.0), |_| {}).expect("Δt/8 run");
    let ref_s = t.elapsed().as_secs_f64();
    // The Δt/8 sample at each Δt sample's time.
    let j0 = ((coarse.t0 - fine.t0) / fine.dt).round() as usize;
    assert!((fine.time(j0) - coarse.t0).abs() < 1e-9 * opts.dt);
    let (cc, fc) = (named_columns(&coarse), named_columns(&fine));
    println!("check (Δt and Δt/2 runs) {check_s:.1} s wall; Δt/8 run {ref_s:.1} s wall");
    println!("| output | change_below_% | error_dt_below_est_% | error_dt_below_vs_dt/8_% | est/actual |\n|---|---|---|---|---|");
    let mut ratios = Vec::new();
    for ((name, x), (_, y)) in cc.iter().zip(&fc) {
        let n = x.len();
        let y: Vec<f64> = (0..n).map(|i| y[j0 + 8 * i]).collect();
        let d: Vec<f64> = y.iter().zip(x).map(|(b, a)| a - b).collect();
        let actual = band_rms(&d, opts.dt, chk.split_hz).0 / band_rms(&y, opts.dt, chk.split_hz).0;
        let o = chk.outputs.iter().find(|o| &o.name == name).expect("same outputs");
        let ratio = o.error_below_dt() / actual;
        println!("| {name} | {:.2} | {:.2} | {:.2} | {ratio:.3} |", 100.0 * o.change_below, 100.0 * o.error_below_dt(), 100.0 * actual);
        if actual > 2.0 * WARNING_CHANGE {
            ratios.push((name.clone(), ratio));
        }
    }
    // On every output whose error is large enough to read (> 2 %): the
    // Δt/8 reference itself errs by 1/64 of the Δt run's, so a right
    // estimate reads 1/(1 − 1/64) = 1.016 of the measured error; measured
    // 1.013 to 1.024 (docs/time_step.md). Within 5 % of 1.
    assert!(ratios.len() >= 10, "{ratios:?}");
    for (name, r) in &ratios {
        assert!((0.95..=1.05).contains(r), "{name}: Richardson estimate / error against Δt/8 = {r}");
    }
}

/// (c) Bad windows and splits are refused before any run, naming the value.
#[test]
fn bad_windows_and_splits_are_refused_by_value() {
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let opts = paper_options(0.4, 0.2, 1e-5);
    let plan = |w: Option<f64>, s: Option<f64>| asm.dt_check_plan(&opts, &DtCheckOptions { window_s: w, split_hz: s });
    let ok = plan(None, None).expect("the stored window");
    assert_eq!(ok.samples, 20_000);
    match plan(Some(0.1), None) {
        Err(e @ DtCheckError::WindowTooShort { .. }) => {
            let msg = e.to_string();
            // The slowest line: the input shaft's 1x, 100/2π Hz; two periods 0.1257 s.
            assert!(msg.contains("0.1 s") && msg.contains("1x input") && msg.contains("15.915 Hz") && msg.contains("0.1257 s"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        matches!(plan(Some(0.3), None), Err(DtCheckError::WindowTooLong { window_s, stored_s }) if window_s == 0.3 && (stored_s - 0.2).abs() < 1e-12)
    );
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(plan(Some(w), None), Err(DtCheckError::WindowNotPositive(_))), "{w}");
    }
    assert!(matches!(plan(None, Some(0.0)), Err(DtCheckError::SplitNotPositive(_))));
    let e = plan(None, Some(6e4)).unwrap_err();
    assert!(
        matches!(e, DtCheckError::SplitAboveNyquist { .. }) && e.to_string().contains("60000 Hz") && e.to_string().contains("50000 Hz"),
        "{e}"
    );
    let still = SimOptions { op: OperatingPoint::new(0.0, 100.0, BearingKind::Roller), ..opts.clone() };
    assert!(matches!(asm.dt_check_plan(&still, &DtCheckOptions::default()), Err(DtCheckError::NoDefaultSplit { .. })));
    // A response that is not the options' own is refused, not misread.
    let short = asm.simulate(&SimOptions { t_end: 0.01, keep_last: 0.005, ..opts.clone() }, |_| {}).unwrap();
    let e = asm.dt_check_with(&opts, &DtCheckOptions::default(), &short, |_| {}).unwrap_err();
    assert!(matches!(e, DtCheckError::Mismatch(_)), "{e}");
}

// ------------------------------------------------------------------ CLI

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drivetrain")).args(args).output().expect("binary runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("drivetrain-dtcheck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The cells of the row of `output` in the `table`-th table (0: the bands, 1: the lines).
fn row<'a>(text: &'a str, output: &str, table: usize) -> Vec<&'a str> {
    let line = text
        .lines()
        .filter(|l| l.starts_with(&format!("| {output} |")))
        .nth(table)
        .unwrap_or_else(|| panic!("no row {output} in table {table} of\n{text}"));
    line.trim_matches('|').split('|').map(str::trim).collect()
}

/// `simulate --check-dt` prints the library's check, number for number,
/// with units in the headers and the WARNING lines of the flagged outputs.
#[test]
fn cli_check_dt_prints_the_library_table() {
    let csv = tmp("check.csv");
    let args = ["simulate", "--speed", "100", "--torque", "100", "--t-end", "0.3", "--keep-last", "0.15", "--nodes", "30,34"];
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--check-dt", "--out", csv.to_str().unwrap()]);
    let out = run(&full);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        text.contains("| output | unit | rms_below_unit | change_below_% | error_dt_below_est_% | rms_above_unit | change_above_% |"),
        "{text}"
    );
    assert!(text.contains("1x input 15.915 Hz amplitude_unit") && text.contains("mesh 795.775 Hz amplitude_unit"), "{text}");
    let asm = Arc::new(Assembly::new(&Model::paper_default()).unwrap());
    let mut opts = paper_options(0.3, 0.15, 1e-5);
    opts.probes = [30, 34].iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect();
    let chk = asm.dt_check(&opts, &DtCheckOptions::default(), |_| {}).unwrap();
    for o in &chk.outputs {
        let cells = row(&text, &o.name, 0);
        assert_eq!(cells[1], o.unit);
        assert_eq!(cells[2], format!("{:.4e}", o.rms_below), "{}", o.name);
        assert_eq!(cells[3], format!("{:.2}", 100.0 * o.change_below), "{}", o.name);
        assert_eq!(cells[4], format!("{:.2}", 100.0 * o.error_below_dt()), "{}", o.name);
        assert_eq!(text.contains(&format!("WARNING: {} below", o.name)), o.flagged(), "{}", o.name);
        // The lines, in the check's order: amplitude, signed amplitude change, phasor change.
        let cells = row(&text, &o.name, 1);
        assert_eq!(cells.len(), 2 + 3 * chk.lines.len());
        for (k, l) in o.lines.iter().enumerate() {
            let weak = if l.weak { " (weak)" } else { "" };
            assert_eq!(cells[2 + 3 * k], format!("{:.4e}", l.amplitude), "{} {}", o.name, l.line);
            assert_eq!(cells[3 + 3 * k], format!("{:+.2}{weak}", 100.0 * l.amplitude_change), "{} {}", o.name, l.line);
            assert_eq!(cells[4 + 3 * k], format!("{:.2}{weak}", 100.0 * l.phasor_change), "{} {}", o.name, l.line);
        }
    }
    assert!(text.contains("time-step check: 60000 steps of 0.000005 s"), "{text}");
}

/// Bad `--check-dt` input exits 2 with a message naming the flag and value.
#[test]
fn cli_check_dt_refusals_name_the_value() {
    let csv = tmp("refused.csv");
    let csv = csv.to_str().unwrap();
    let base = ["simulate", "--speed", "100", "--torque", "100", "--t-end", "0.3", "--keep-last", "0.15", "--out", csv];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["--check-dt", "0.05"], vec!["--check-dt 0.05", "0.05 s", "1x input"]),
        (vec!["--check-dt", "-1"], vec!["--check-dt -1", "must be finite and > 0"]),
        (vec!["--check-dt", "0.2"], vec!["--check-dt 0.2", "longer than the run's stored window 0.15 s"]),
        (vec!["--check-dt", "--check-split-hz", "1e6"], vec!["--check-split-hz", "1000000 Hz"]),
        (vec!["--check-dt", "--reduced"], vec!["--check-dt", "--reduced"]),
        (vec!["--check-split-hz", "500"], vec!["--check-dt"]),
    ];
    for (extra, needles) in &cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra);
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{extra:?}: {n:?} not in {err}");
        }
    }
    // The default window is the stored one: a 0.1 s record is too short.
    let out = run(&["simulate", "--speed", "100", "--t-end", "0.3", "--keep-last", "0.1", "--check-dt", "--out", csv]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--check-dt (no WINDOW") && err.contains("0.1 s") && err.contains("shorter than 2 periods"), "{err}");
}
