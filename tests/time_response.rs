//! Time response of the default model (SPEC §3, §7, §8): the spectrum
//! helper on synthetic signals, the paper's spectral lines (shaft 1x, mesh,
//! sidebands), journal against roller disk amplitudes from the steady
//! start, the integrated 1x amplitude against the frequency-domain
//! unbalance response, the reduced integrator against the full order, and
//! the unbalance-response resonances against the Campbell critical speeds.
//!
//! Run lengths. The full-order integrator costs ~8–10 µs per step at
//! Δt = 1e-5 s, so every full-order run here is 1–2 s simulated (four
//! runs, ~6 s simulated in all; the whole file takes ~15 s on two cores). All runs
//! start `steady`, so no start-up unbalance transient has to decay and the
//! stored window can be the whole run. The stored windows are an integer
//! number of periods of every forced line: with T = k·2π/50 s (k = 8:
//! 1.005 s, k = 16: 2.011 s) the input 1x (Ω/2π), the output 1x (2.5Ω/2π),
//! the mesh (50Ω/2π) and its sidebands at Ω = 100 rad/s all fall exactly
//! on bins (T·f = 2k, 5k, 100k, 100k ± 2k, 100k ± 5k), so the Hann
//! amplitudes are read without scalloping and the lines are as narrow as
//! the window allows. Frequency resolution is 1/T: 0.995 Hz (k = 8) or
//! 0.497 Hz (k = 16). The 2 s window is used where a transient line could
//! sit near a forced line: the lowest mode (37.3 Hz, SPEC §8) is 2.5 Hz
//! below the output 1x line, i.e. 5 bins away in a 2 s Hann window.

use drivetrain::analysis::modal::{ModalOptions, Whirl};
use drivetrain::analysis::reduced::DEFAULT_TRUNCATION;
use drivetrain::analysis::spectrum::{Peak, Spectrum, Window};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Order, Probe, SimOptions, TimeResponse};
use drivetrain::assembly::{dof_index, Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::Model;
use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

// ---------------------------------------------------------------- helpers

const OMEGA: f64 = 100.0;
const DT: f64 = 1e-5;
/// Input shaft 1x [Hz] at 100 rad/s.
const F_IN: f64 = OMEGA / (2.0 * PI);
/// Output shaft 1x [Hz] (|η₂| = 2.5).
const F_OUT: f64 = 2.5 * OMEGA / (2.0 * PI);
/// Mesh (tooth-pass) frequency [Hz], z₁ = 50.
const F_MESH: f64 = 50.0 * OMEGA / (2.0 * PI);

/// A window of k common periods of both shafts at 100 rad/s: k·2π/50 s.
fn common_periods(k: usize) -> f64 {
    k as f64 * 2.0 * PI / 50.0
}

/// The default model. faer runs single-threaded (as the CLI does): the test
/// harness already runs two tests at a time, and nested thread pools on
/// top of that only add contention.
fn asm() -> Arc<Assembly> {
    static A: OnceLock<Arc<Assembly>> = OnceLock::new();
    faer::set_global_parallelism(faer::Par::Seq);
    A.get_or_init(|| Arc::new(Assembly::new(&Model::paper_default()).expect("default model"))).clone()
}

/// x and y of the disks and gears.
fn probes() -> Vec<Probe> {
    [1, 23, 34, 56].iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect()
}

fn opts(torque: f64, bearings: BearingKind, mesh: MeshModel, t: f64) -> SimOptions {
    SimOptions {
        op: OperatingPoint::new(OMEGA, torque, bearings),
        t_end: t,
        dt: DT,
        keep_last: t,
        start: InitialCondition::Steady,
        mesh,
        probes: probes(),
        torques: Default::default(),
        scheme: Default::default(),
        order: Default::default(),
    }
}

fn run(o: &SimOptions, what: &str) -> TimeResponse {
    let t = Instant::now();
    let r = asm().simulate(o, |_| {}).expect("simulate");
    let wall = t.elapsed().as_secs_f64();
    println!("{what}: {} steps, {} stored, {wall:.2} s wall ({:.2} µs/step)", r.steps, r.len(), wall / r.steps as f64 * 1e6);
    r
}

/// The paper's run (roller, 100 N·m, Cai), 2 s stored; shared by tests 2a, 3, 5.
fn roller_100() -> &'static TimeResponse {
    static R: OnceLock<TimeResponse> = OnceLock::new();
    R.get_or_init(|| run(&opts(100.0, BearingKind::Roller, MeshModel::Cai, common_periods(16)), "roller 100 N·m Cai"))
}

fn series<'a>(r: &'a TimeResponse, node: usize, d: usize) -> &'a [f64] {
    let k = r.probes.iter().position(|p| p.node == node && p.dof == d).expect("probe recorded");
    &r.values[k]
}

fn spectrum(x: &[f64]) -> Spectrum {
    Spectrum::of(x, DT, Window::Hann).expect("spectrum")
}

/// The spectral line near `f`: a peak of `.peaks` (local maximum,
/// interpolated) within one bin of `f` that also stands clearly above the
/// local floor: at least `prominence` times the median bin amplitude in
/// ±30 bins around it (the ±4 bins of its own Hann main lobe and leakage
/// excluded). None if there is no such line.
fn line(s: &Spectrum, f: f64, prominence: f64) -> Option<Peak> {
    let p = s
        .peaks(100_000, 0.0)
        .into_iter()
        .filter(|p| (p.frequency_hz - f).abs() <= s.df)
        .min_by(|a, b| (a.frequency_hz - f).abs().partial_cmp(&(b.frequency_hz - f).abs()).unwrap())?;
    let k = (p.frequency_hz / s.df).round() as usize;
    let mut floor: Vec<f64> =
        (k.saturating_sub(30)..=(k + 30).min(s.amplitude.len() - 1)).filter(|&j| j.abs_diff(k) > 4).map(|j| s.amplitude[j]).collect();
    floor.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = floor[floor.len() / 2];
    (p.amplitude >= prominence * median).then_some(p)
}

/// Like [`line`] but the peak must exist; reports what was found.
fn must_line(s: &Spectrum, f: f64, prominence: f64, what: &str) -> Peak {
    match line(s, f, prominence) {
        Some(p) => {
            println!("  {what}: expected {f:.3} Hz, found {:.3} Hz (df {:.3} Hz), amplitude {:.4e}", p.frequency_hz, s.df, p.amplitude);
            p
        }
        None => {
            let near: Vec<_> = s.peaks(100_000, 0.0).into_iter().filter(|p| (p.frequency_hz - f).abs() < 5.0 * s.df).collect();
            panic!("{what}: no line at {f:.3} Hz within df = {:.3} Hz standing {prominence}x above the floor; peaks nearby: {near:?}", s.df)
        }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ------------------------------------------------------------------ tests

/// 1. The spectrum helper: a DC offset plus three sinusoids, one on a bin,
/// one 0.4 bin off and one 0.48 bin off (near the worst Hann scalloping,
/// −1.4 dB). The lines must be found to df/10 in frequency and 1 % in
/// amplitude (the Hann interpolation is exact for an isolated tone up to
/// O(1/N²) and the leakage between lines ≥ 290 bins apart is ~1e-8), the
/// three strongest peaks must be exactly these, and the DC offset must be
/// gone from bin 0 (mean removed). Without the interpolation the 0.48-bin
/// tone would read 14 % low, without mean removal bin 0 would read 2.5.
#[test]
fn spectrum_of_synthetic_sinusoids() {
    let dt = 1e-3;
    let n = 4000; // df = 0.25 Hz
    let tones = [(50.0, 1.0, 0.3), (123.4, 0.3, 1.1), (210.12, 0.05, -2.0)];
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            2.5 + tones.iter().map(|&(f, a, ph)| a * (2.0 * PI * f * t + ph).cos()).sum::<f64>()
        })
        .collect();
    let s = Spectrum::of(&x, dt, Window::Hann).unwrap();
    assert!((s.df - 0.25).abs() < 1e-12, "df = {}", s.df);
    // The removed mean is the plain mean; bin 0 keeps the difference
    // between the Hann-weighted and the plain mean of the off-bin tones,
    // ~a/(2πk) ≈ 1e-4 here, against 2.5 if the mean were not removed.
    assert!(s.amplitude[0] < 1e-3, "mean not removed: bin 0 reads {}", s.amplitude[0]);
    let peaks = s.peaks(3, 1e-3);
    assert_eq!(peaks.len(), 3, "{peaks:?}");
    for (&(f, a, _), p) in tones.iter().zip(&peaks) {
        println!("tone {f} Hz, amplitude {a}: found {:.5} Hz, {:.6}", p.frequency_hz, p.amplitude);
        assert!((p.frequency_hz - f).abs() <= s.df / 10.0, "frequency {} vs {f}", p.frequency_hz);
        assert!(rel(p.amplitude, a) < 0.01, "amplitude {} vs {a}", p.amplitude);
    }
    // The raw bin of the 0.48-bin tone is visibly scalloped: the
    // interpolation did the work.
    let k = (210.12 / s.df).round() as usize;
    assert!(s.amplitude[k] < 0.9 * 0.05, "raw bin {}", s.amplitude[k]);
}

/// 2a. The paper's case at 100 N·m (roller, Cai, steady start, 2.01 s
/// stored, df = 0.497 Hz): at each gear node the input 1x (15.915 Hz), the
/// output 1x (39.789 Hz) and the mesh line (795.775 Hz) are local maxima
/// within one bin of the expected frequency and at least 10x the local
/// floor (median of ±30 bins). The lines are forced: a wrong speed ratio,
/// tooth count or unbalance phase rotation would move them by many bins.
#[test]
fn paper_lines_at_100_n_m() {
    let r = roller_100();
    for node in [23, 34] {
        for (d, name) in [(0, "x"), (1, "y")] {
            let s = spectrum(series(r, node, d));
            println!("node {node} {name}:");
            for (f, what) in [(F_IN, "input 1x"), (F_OUT, "output 1x"), (F_MESH, "mesh")] {
                let p = must_line(&s, f, 10.0, what);
                assert!((p.frequency_hz - f).abs() <= s.df);
            }
        }
    }
}

/// 2b. At zero torque the static mesh deflection vanishes (SPEC §8), so
/// the mesh line is absent and the mesh stiffness variation k(t) only
/// modulates the dynamic (unbalance) mesh deflection at the two shaft
/// speeds: the four sidebands 795.775 ± 15.915 Hz and 795.775 ± 39.789 Hz
/// must appear at the output gear node 34 (x and y), each a local maximum
/// within one bin and ≥ 10x the local floor (1.005 s stored, df =
/// 0.995 Hz; the closest pair of these lines is 23.9 Hz = 24 bins apart).
/// At the input gear (node 23) the input-shaft sidebands are 3e-3 to 1e-2
/// of the output-shaft ones and sit just above the leakage of start-up transients
/// near 772 and 796 Hz (the steady start is the mean-stiffness harmonic,
/// not the Cai periodic orbit), so node 23 is only reported.
/// The mesh line itself must be at least 1000x weaker than in the 100 N·m
/// run at the same DOF: it is proportional to the static mesh deflection,
/// i.e. to the torque; what is left in its bin at zero torque is the
/// leakage of those transients (measured ~1e-5 of the 100 N·m line).
#[test]
fn sidebands_at_zero_torque() {
    let r = run(&opts(0.0, BearingKind::Roller, MeshModel::Cai, common_periods(8)), "roller 0 N·m Cai");
    let loaded = roller_100();
    let sidebands = [
        (F_MESH - F_OUT, "mesh - output 1x"),
        (F_MESH - F_IN, "mesh - input 1x"),
        (F_MESH + F_IN, "mesh + input 1x"),
        (F_MESH + F_OUT, "mesh + output 1x"),
    ];
    for (node, d, name) in [(34, 0, "x"), (34, 1, "y"), (23, 0, "x"), (23, 1, "y")] {
        let s = spectrum(series(&r, node, d));
        println!("node {node} {name} at 0 N·m:");
        for &(f, what) in &sidebands {
            if node == 34 {
                must_line(&s, f, 10.0, what);
            } else {
                match line(&s, f, 10.0) {
                    Some(p) => println!(
                        "  {what}: expected {f:.3} Hz, found {:.3} Hz, amplitude {:.3e} (not asserted)",
                        p.frequency_hz, p.amplitude
                    ),
                    None => println!("  {what}: expected {f:.3} Hz, not found (not asserted)"),
                }
            }
        }
        let k = (F_MESH / s.df).round() as usize;
        let mesh_bin = s.amplitude[k - 1..=k + 1].iter().cloned().fold(0.0, f64::max);
        let mesh_loaded = must_line(&spectrum(series(loaded, node, d)), F_MESH, 10.0, "mesh line at 100 N·m");
        println!("  mesh bin at 0 N·m: {mesh_bin:.3e} = {:.2e} of the 100 N·m line", mesh_bin / mesh_loaded.amplitude);
        assert!(
            mesh_bin < 1e-3 * mesh_loaded.amplitude,
            "node {node} {name}: mesh line at zero torque {mesh_bin:e} vs {:e} at 100 N·m",
            mesh_loaded.amplitude
        );
    }
}

/// Amplitude of the 1x lines (input at node 1, output at node 56, x and y)
/// and the RMS of the dynamic part (mean removed) at the disks.
struct DiskAmplitudes {
    line: [f64; 4],
    rms: [f64; 4],
}

const DISK_DOFS: [(usize, usize, f64, &str); 4] =
    [(1, 0, F_IN, "node 1 x @15.9"), (1, 1, F_IN, "node 1 y @15.9"), (56, 0, F_OUT, "node 56 x @39.8"), (56, 1, F_OUT, "node 56 y @39.8")];

fn disk_amplitudes(r: &TimeResponse) -> DiskAmplitudes {
    let mut line_a = [0.0; 4];
    let mut rms = [0.0; 4];
    for (i, &(node, d, f, what)) in DISK_DOFS.iter().enumerate() {
        let x = series(r, node, d);
        line_a[i] = must_line(&spectrum(x), f, 10.0, what).amplitude;
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        rms[i] = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
    }
    DiskAmplitudes { line: line_a, rms }
}

/// 3. Journal against roller at the disks (100 rad/s, 100 N·m, Cai, steady
/// start, 2.01 s stored each). SPEC §8: the Table 3 films are softer than
/// the rollers' 7e7 N/m, so from the steady start the journal case has the
/// larger disk amplitudes. Asserted on the 1x line of each disk's own
/// shaft (x and y) and on the RMS of the dynamic part; the ratios are
/// printed. No tolerance: the relation is an inequality, and a film
/// stiffer than the roller (or coefficients applied to the wrong DOFs)
/// reverses it.
#[test]
fn journal_disk_amplitudes_exceed_roller() {
    let j = run(&opts(100.0, BearingKind::Journal, MeshModel::Cai, common_periods(16)), "journal 100 N·m Cai");
    println!("roller:");
    let ra = disk_amplitudes(roller_100());
    println!("journal:");
    let ja = disk_amplitudes(&j);
    let mut bad = Vec::new();
    for (i, &(_, _, _, what)) in DISK_DOFS.iter().enumerate() {
        println!(
            "{what}: 1x line journal {:.4e} / roller {:.4e} = {:.3}; RMS journal {:.4e} / roller {:.4e} = {:.3}",
            ja.line[i],
            ra.line[i],
            ja.line[i] / ra.line[i],
            ja.rms[i],
            ra.rms[i],
            ja.rms[i] / ra.rms[i]
        );
        if !(ja.line[i] > ra.line[i]) {
            bad.push(format!("{what}: 1x line journal {:.4e} <= roller {:.4e}", ja.line[i], ra.line[i]));
        }
        if !(ja.rms[i] > ra.rms[i]) {
            bad.push(format!("{what}: RMS journal {:.4e} <= roller {:.4e}", ja.rms[i], ra.rms[i]));
        }
    }
    assert!(bad.is_empty(), "journal not larger than roller: {bad:#?}");
}

/// 4. The integrated 1x lines against the frequency-domain unbalance
/// response (roller, 100 N·m, constant mean mesh stiffness so there is no
/// parametric excitation, steady start, 1.005 s stored). At 100 rad/s the
/// input 1x line (15.9 Hz) is far below every mode, and the output 1x line
/// (39.8 Hz) is 6.6 % above the crossing of the lowest (torsional, 37.3 Hz)
/// mode with it (93.8 rad/s, test 6) — near enough that the amplitude is
/// sensitive to the system's stiffness and damping, far enough that the
/// discretisation does not matter. With the mean mesh the steady start is
/// the continuous steady state, so the record is the static part plus the
/// two harmonics and nothing has to decay. The window is 8 common periods
/// (16 input, 40 output periods), both lines on bins, so Hann reads them
/// without scalloping; the Newmark (trapezoidal) amplitude error at
/// ωΔt ≤ 2.5e-3 is O((ωΔt)²) ~ 1e-6. The tolerance is the 1 % asked; a
/// wrong unbalance force (U Ω_s² at the shaft's own signed speed, its
/// phase rotation), start state, or a different system in the two
/// domains (bearing or mesh damping, gyroscopic scaling by η) fails it.
#[test]
fn one_x_amplitude_matches_unbalance_response() {
    let o = opts(100.0, BearingKind::Roller, MeshModel::Mean, common_periods(8));
    let r = run(&o, "roller 100 N·m mean mesh");
    let asm = asm();
    let hs = asm.unbalance_response(&o.op).unwrap();
    let shaft_of = |f: f64| if f == F_IN { 0 } else { 1 };
    let mut worst: f64 = 0.0;
    for &(node, d, f, what) in &[
        (1, 0, F_IN, "node 1 x @15.9 (input unbalance)"),
        (1, 1, F_IN, "node 1 y @15.9 (input unbalance)"),
        (56, 0, F_OUT, "node 56 x @39.8 (output unbalance)"),
        (56, 1, F_OUT, "node 56 y @39.8 (output unbalance)"),
    ] {
        let h = hs.iter().find(|h| h.shaft == shaft_of(f)).expect("harmonic of the shaft");
        assert!((h.omega.abs() / (2.0 * PI) - f).abs() < 1e-9, "harmonic frequency {} vs {f}", h.omega.abs() / (2.0 * PI));
        let expected = h.x[dof_index(node, d)].norm();
        let p = must_line(&spectrum(series(&r, node, d)), f, 10.0, what);
        let e = rel(p.amplitude, expected);
        worst = worst.max(e);
        println!("  {what}: time {:.6e} m, frequency domain {:.6e} m, error {:.2e}", p.amplitude, expected, e);
        assert!(e < 0.01, "{what}: {:e} vs |X| = {expected:e} (error {e:.3e})", p.amplitude);
    }
    println!("worst 1x amplitude error {worst:.2e}");
}

/// 5. The reduced integrator (DEFAULT_TRUNCATION) against the full order
/// on the paper's run (roller, 100 N·m, Cai, steady start, 2.01 s stored):
/// the 15.9, 39.8 and 795.8 Hz lines at nodes 23 and 56 (x and y) agree in
/// amplitude to 1 %; and `reduction_error` over 0.1 s (10⁴ steps, about 80
/// mesh periods) is below 5e-3. The 1 % is the brief's target: the basis
/// keeps modes to ~3.5 kHz plus the static responses to the mesh and
/// unbalance loads, so the forced lines at ≤ 800 Hz should be nearly
/// exact; a basis without the static augmentation or a mis-projected mesh
/// misses the mesh line by far more.
#[test]
fn reduced_matches_full_order() {
    let o = opts(100.0, BearingKind::Roller, MeshModel::Cai, common_periods(16));
    let t = Instant::now();
    let red = asm().simulate(&SimOptions { order: Order::Reduced(DEFAULT_TRUNCATION), ..o.clone() }, |_| {}).unwrap();
    let model = red.reduced.clone().expect("a reduced run");
    println!(
        "reduced: {} modes + {} static vectors (highest mode {:.0} Hz), {} steps in {:.2} s",
        model.modes,
        model.augmented,
        model.highest_mode_hz,
        red.steps,
        t.elapsed().as_secs_f64()
    );
    let full = roller_100();
    assert_eq!(red.len(), full.len());
    let mut bad = Vec::new();
    let mut worst: f64 = 0.0;
    for (node, d, name) in [(23, 0, "x"), (23, 1, "y"), (56, 0, "x"), (56, 1, "y")] {
        let (sf, sr) = (spectrum(series(full, node, d)), spectrum(series(&red, node, d)));
        for (f, what) in [(F_IN, "input 1x"), (F_OUT, "output 1x"), (F_MESH, "mesh")] {
            let label = format!("node {node} {name} {what}");
            let pf = must_line(&sf, f, 10.0, &format!("{label} full"));
            let pr = must_line(&sr, f, 10.0, &format!("{label} reduced"));
            let e = rel(pr.amplitude, pf.amplitude);
            worst = worst.max(e);
            println!("  {label}: reduced/full - 1 = {:+.3e}", pr.amplitude / pf.amplitude - 1.0);
            if e >= 0.01 {
                bad.push(format!("{label}: reduced {:.4e} vs full {:.4e} ({e:.2e})", pr.amplitude, pf.amplitude));
            }
        }
    }
    println!("worst line amplitude error reduced vs full: {worst:.3e}");
    assert!(bad.is_empty(), "reduced lines off by more than 1 %: {bad:#?}");

    // The error metric, recomputed here from its definition on separate
    // full and reduced runs of the same 0.1 s: the fluctuating part's RMS
    // error of every output, the mesh force included.
    let check = 0.1;
    let t = Instant::now();
    let err = asm().reduction_error(&o, DEFAULT_TRUNCATION, check).unwrap();
    println!("reduction_error over {check} s ({:.2} s wall):\n{}", t.elapsed().as_secs_f64(), err.markdown());
    let short = SimOptions { t_end: check, keep_last: check, ..o.clone() };
    let (f_run, r_run) = (
        asm().simulate(&short, |_| {}).unwrap(),
        asm().simulate(&SimOptions { order: Order::Reduced(DEFAULT_TRUNCATION), ..short.clone() }, |_| {}).unwrap(),
    );
    let fluct_rms_err = |a: &[f64], b: &[f64]| {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let ra = (a.iter().map(|x| (x - ma).powi(2)).sum::<f64>() / n).sqrt();
        let rd = (a.iter().zip(b).map(|(x, y)| ((y - mb) - (x - ma)).powi(2)).sum::<f64>() / n).sqrt();
        rd / ra
    };
    let names: Vec<String> = err.signals.iter().map(|s| s.name.clone()).collect();
    assert!(names.contains(&"mesh_force_n".to_string()) && names.contains(&"node23_x_m".to_string()), "{names:?}");
    for (k, p) in short.probes.iter().enumerate() {
        let want = fluct_rms_err(&f_run.values[k], &r_run.values[k]);
        let got = err.signals.iter().find(|s| s.name == p.column()).unwrap().rms;
        assert!((got - want).abs() <= 1e-9 * want, "{}: metric {got:e} vs recomputed {want:e}", p.column());
    }
    let want = fluct_rms_err(&f_run.mesh_force, &r_run.mesh_force);
    let mesh = err.signals.iter().find(|s| s.name == "mesh_force_n").unwrap();
    assert!((mesh.rms - want).abs() <= 1e-9 * want, "mesh force: metric {:e} vs recomputed {want:e}", mesh.rms);
    // The reference's own error column: the full order at Δt/2, sampled at
    // the same times, against the full order.
    let fine = asm().simulate(&SimOptions { dt: short.dt / 2.0, ..short.clone() }, |_| {}).unwrap();
    let fine_force: Vec<f64> = fine.mesh_force.iter().skip(1).step_by(2).copied().collect();
    let want = fluct_rms_err(&f_run.mesh_force, &fine_force);
    assert!((mesh.full_dt_rms - want).abs() <= 1e-9 * want, "mesh force Δt/2: metric {:e} vs recomputed {want:e}", mesh.full_dt_rms);
    // The default basis stops at 2.27 kHz, below the 3x mesh line (2387 Hz):
    // the metric must flag that line of the mesh force, not hide it.
    assert!(
        err.lines_off.iter().any(|l| l.starts_with("mesh_force_n: 3x mesh")),
        "3x mesh line of the mesh force not flagged: {:?}",
        err.lines_off
    );
}

/// `line_amplitude` measures a line at its own frequency, off the DFT
/// bins: a 123.4 Hz sine of amplitude 2.5 on an offset, 0.1 s at 1e-5 s
/// (12.34 periods), is read to 1e-3 (the Hann window's leakage from the
/// negative-frequency image at 12 periods is ~1e-4), and a line where
/// there is none reads near zero.
#[test]
fn line_amplitude_reads_an_off_bin_sine() {
    use drivetrain::analysis::reduction_check::line_amplitude;
    let dt = 1e-5;
    let x: Vec<f64> = (0..10_000).map(|k| 7.0 + 2.5 * (2.0 * std::f64::consts::PI * 123.4 * k as f64 * dt + 0.3).sin()).collect();
    let a = line_amplitude(&x, dt, 123.4);
    assert!((a - 2.5).abs() < 2.5e-3, "amplitude {a}");
    let none = line_amplitude(&x, dt, 611.0);
    assert!(none < 1e-3 * 2.5, "no line at 611 Hz, read {none}");
}

/// 6. The unbalance-response resonances sit at the Campbell critical
/// speeds (roller, zero torque, 10..1000 rad/s, both from the same 400
/// geometrically spaced speeds, 1.16 % apart). A lightly damped resonance
/// peaks at its crossing of the excitation's 1x line; the sweep's
/// parabola-refined local maximum lies within about half a spacing of it
/// and the Campbell crossing is interpolated linearly between sweep
/// points, so the tolerance is 1.5 % (~1.3 spacings; the crossings of
/// neighbouring modes are ≥ 2.4 % apart, so a match is not accidental).
///
/// (a) Every resonance peak of the input-shaft excitation at node 1 and of
/// the output-shaft excitation at node 56 that reaches 1 % of that series'
/// largest value and stands ≥ 2x above the higher of the two minima
/// bounding it (a resonance, not a shoulder) must have a crossing of its
/// own shaft's line ("1x input" / "1x output") within 1.5 %, whatever the
/// mode's whirl label: the mesh couples the shafts along its line of
/// action, so the system is anisotropic and its "backward" modes
/// (whirl index < -0.5) are elliptical with a forward part that a forward
/// unbalance force excites, weakly, but with log decs ~1e-3 the resonance
/// still stands out. The whirl index at the crossing is printed.
/// (b) Conversely every crossing of a forward-whirl mode with the line
/// must show as a local maximum (any size) of the response at the node
/// within 1.5 %. Mixed, torsional and backward crossings without a peak
/// are reported only (a mode may have no motion at that disk).
#[test]
fn unbalance_peaks_at_critical_speeds() {
    const TOL: f64 = 0.015;
    let asm = asm();
    let n = 400;
    let speeds: Vec<f64> = (0..n).map(|i| 10.0 * 100f64.powf(i as f64 / (n - 1) as f64)).collect();
    let t = Instant::now();
    let sweep = asm.unbalance_sweep(&OperatingPoint::roller(0.0), &speeds, &[1, 56]).unwrap();
    println!("unbalance sweep: {} speeds in {:.2} s", speeds.len(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let camp = asm.campbell_at(&OperatingPoint::roller(0.0), &speeds, &ModalOptions::default()).unwrap();
    println!("campbell: {} speeds in {:.2} s", speeds.len(), t.elapsed().as_secs_f64());
    assert!(sweep.skipped.is_empty() && camp.skipped_speeds.is_empty());
    // Whirl index of a track at the sweep point nearest to a speed.
    let whirl_index = |track: usize, w: f64| -> f64 {
        let t = camp.tracks.iter().find(|t| t.id == track).expect("track");
        t.points.iter().min_by(|a, b| (a.speed_rad_s - w).abs().partial_cmp(&(b.speed_rad_s - w).abs()).unwrap()).unwrap().whirl_index
    };
    let mut bad = Vec::new();
    for (node, shaft, line_name) in [(1, 0, "1x input"), (56, 1, "1x output")] {
        let crossings: Vec<_> = camp.critical_speeds.iter().filter(|c| c.line == line_name).collect();
        assert!(!crossings.is_empty(), "no crossing with {line_name}");
        let amp: Vec<f64> = sweep
            .points
            .iter()
            .filter(|p| p.node == node && p.excitation_shaft == shaft)
            .map(|p| p.x_amplitude_m.max(p.y_amplitude_m))
            .collect();
        assert_eq!(amp.len(), speeds.len());
        let top = amp.iter().cloned().fold(0.0, f64::max);
        let peaks: Vec<_> = sweep.peaks.iter().filter(|p| p.node == node && p.excitation_shaft == shaft).collect();
        println!("node {node}, excitation shaft {shaft} ({line_name}): {} peaks, largest {top:.3e} m", peaks.len());
        // (a)
        let mut counted_n = 0;
        for p in &peaks {
            // The sweep point at the peak and the minima on either side.
            let k = (0..amp.len())
                .filter(|&j| (speeds[j] / p.speed_rad_s - 1.0).abs() < 0.012)
                .max_by(|&a, &b| amp[a].partial_cmp(&amp[b]).unwrap())
                .unwrap();
            let (mut l, mut r) = (k, k);
            while l > 0 && amp[l - 1] <= amp[l] {
                l -= 1;
            }
            while r + 1 < amp.len() && amp[r + 1] <= amp[r] {
                r += 1;
            }
            let prominence = amp[k] / amp[l].max(amp[r]);
            let counted = p.amplitude_m >= 0.01 * top && prominence >= 2.0;
            counted_n += counted as usize;
            let near = crossings
                .iter()
                .min_by(|a, b| (a.speed_rad_s - p.speed_rad_s).abs().partial_cmp(&(b.speed_rad_s - p.speed_rad_s).abs()).unwrap())
                .unwrap();
            let off = near.speed_rad_s / p.speed_rad_s - 1.0;
            println!(
                "  peak {:7.2} rad/s ({:6.2} Hz), {:.3e} m ({:.1e} of max), prominence {prominence:5.1}{}: crossing {:7.2} rad/s, {:?} (index {:+.2}, track {}), {:+.2} %",
                p.speed_rad_s,
                p.frequency_hz,
                p.amplitude_m,
                p.amplitude_m / top,
                if counted { "" } else { " [not counted]" },
                near.speed_rad_s,
                near.whirl,
                whirl_index(near.track, near.speed_rad_s),
                near.track,
                100.0 * off
            );
            if counted && off.abs() > TOL {
                bad.push(format!(
                    "node {node}: peak at {:.2} rad/s has no {line_name} crossing within {TOL}: nearest {:.2} rad/s",
                    p.speed_rad_s, near.speed_rad_s
                ));
            }
        }
        assert!(counted_n > 0, "node {node}: no resonance peak counted");
        // (b)
        for c in &crossings {
            let has_peak = peaks.iter().any(|p| rel(p.speed_rad_s, c.speed_rad_s) <= TOL);
            println!(
                "  crossing {:7.2} rad/s, {:?} (index {:+.2}, track {}): {}",
                c.speed_rad_s,
                c.whirl,
                whirl_index(c.track, c.speed_rad_s),
                c.track,
                if has_peak { "peak" } else { "no peak" }
            );
            if c.whirl == Whirl::Forward && !has_peak {
                bad.push(format!("node {node}: forward crossing with {line_name} at {:.2} rad/s has no response peak", c.speed_rad_s));
            }
        }
    }
    assert!(bad.is_empty(), "unbalance peaks and critical speeds disagree: {bad:#?}");
}
