//! `drivetrain paper`: the main job. Regenerates the paper's results on the
//! default (or given) model for both bearing kinds: time responses and
//! spectra at nodes 1, 23, 34 and 56 (Figures 7–14), the mesh stiffness
//! (Figure 6), the two Campbell diagrams (Figure 15) and a Markdown report.

use super::campbell;
use super::simulate::{progress_bar, time_charts, to_series};
use super::spectrum::{charts as spectrum_charts, spectra, ColumnSpectrum};
use super::timeseries::{write_csv, Series as TimeSeries};
use super::{load, speed_or, speeds_or, RPM_PER_RAD_S};
use crate::plot;
use crate::Common;
use drivetrain::analysis::campbell::Campbell;
use drivetrain::analysis::dt_check::{DtCheck, DtCheckOptions, WARNING_CHANGE};
use drivetrain::analysis::modal::ModalOptions;
use drivetrain::analysis::reduced::DEFAULT_TRUNCATION;
use drivetrain::analysis::reduction_check::ReductionError;
use drivetrain::analysis::spectrum::{LineReading, Peak, Window};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Order, Probe, SimOptions};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

#[derive(clap::Args, Clone)]
pub struct PaperArgs {
    /// Output folder.
    #[arg(long, default_value = "paper")]
    pub out: PathBuf,
    /// Input-shaft speed [default: 100 rad/s, whatever the unit].
    #[arg(long, allow_hyphen_values = true)]
    pub speed: Option<f64>,
    /// End time of each run [s].
    #[arg(long, allow_hyphen_values = true, default_value_t = 20.0)]
    pub t_end: f64,
    /// Stored (analysed) window at the end of the run [s].
    #[arg(long, allow_hyphen_values = true, default_value_t = 10.0)]
    pub keep_last: f64,
    /// Newmark step [s].
    #[arg(long, allow_hyphen_values = true, default_value_t = 1e-5)]
    pub dt: f64,
    /// Initial state (the paper ran from rest; steady removes the start-up transient).
    #[arg(long, value_enum, default_value = "steady")]
    pub start: super::simulate::StartArg,
    /// Use the modal-reduced integrator (about 10x faster).
    #[arg(long)]
    pub reduced: bool,
    /// Campbell sweep A:B:N [default: 0:1000:101 in rad/s, whatever the unit].
    #[arg(long)]
    pub speeds: Option<String>,
}

const NODES: [usize; 4] = [1, 23, 34, 56];

/// Length of the time-step check's runs [s] (at most the paper's): the
/// issue's measurement, 0.5 s analysed after 0.5 s from the steady start.
/// A separate run, as the reduced order's check is: the paper's 20 s at
/// Δt/2 would cost twice the paper's own run.
const CHECK_RUN_S: f64 = 1.0;

struct Run {
    kind: BearingKind,
    series: TimeSeries,
    spectra: Vec<ColumnSpectrum>,
    wall_s: f64,
    steps: usize,
    /// `--reduced`: its error against the full order (Markdown).
    reduction: Option<ReductionError>,
    /// The time-step check of the case (or why it was not made), its wall time [s].
    dt_check: Result<DtCheck, String>,
    check_wall_s: f64,
}

fn kind_name(k: BearingKind) -> &'static str {
    match k {
        BearingKind::Roller => "roller",
        BearingKind::Journal => "journal",
    }
}

/// Names a spectral line by the nearest low-order combination of the shaft
/// and mesh frequencies, within `tol` Hz. The mesh harmonics go up to the
/// line itself (at least 5x), so no listed peak on a harmonic, however
/// high, falls to "other".
fn identify(f: f64, f1: f64, f2: f64, fm: f64, tol: f64) -> String {
    let mut cands: Vec<(f64, String)> =
        vec![(f1, "1x input".into()), (f2, "1x output".into()), (2.0 * f1, "2x input".into()), (2.0 * f2, "2x output".into())];
    let n_max = if fm > 0.0 { (((f + f1.max(f2) + tol) / fm).ceil() as usize).max(5) } else { 0 };
    for n in 1..=n_max {
        let fmn = n as f64 * fm;
        let m = if n == 1 { "mesh".to_string() } else { format!("{n}x mesh") };
        cands.push((fmn, m.clone()));
        for (fs, s) in [(f1, "1x input"), (f2, "1x output")] {
            cands.push((fmn - fs, format!("{m} - {s}")));
            cands.push((fmn + fs, format!("{m} + {s}")));
        }
    }
    cands
        .into_iter()
        .filter(|(c, _)| (c - f).abs() <= tol)
        .min_by(|a, b| (a.0 - f).abs().partial_cmp(&(b.0 - f).abs()).unwrap())
        .map(|(_, s)| s)
        .unwrap_or_else(|| "(free vibration / other)".into())
}

pub fn run(c: &Common, a: &PaperArgs) -> Result<String, String> {
    let speed = speed_or(c, "speed", a.speed, 100.0)?;
    // The helpers below read the resolved speed [rad/s].
    let resolved = PaperArgs { speed: Some(speed), ..a.clone() };
    let a = &resolved;
    let asm = Arc::new(load(c)?);
    // The paper states no load; SPEC §8 runs 100 N·m (at 0 the mesh line vanishes).
    let torque = c.torque.unwrap_or(100.0);
    for &n in &NODES {
        if n > asm.topology.n_nodes {
            return Err(format!("the paper's figures use nodes {NODES:?}; this model has only {} nodes", asm.topology.n_nodes));
        }
    }
    super::simulate::window_args(a.t_end, a.dt, Some(a.keep_last))?;
    for w in super::simulate::misuse_warnings(&asm, speed, a.t_end, a.dt, Some(a.keep_last)) {
        eprintln!("{w}");
    }
    std::fs::create_dir_all(&a.out).map_err(|e| format!("cannot create {}: {e}", a.out.display()))?;
    let out = |name: &str| a.out.join(name);
    let probes: Vec<Probe> = NODES.iter().flat_map(|&n| [0, 1].map(|d| Probe { node: n, dof: d })).collect();
    let start = match a.start {
        super::simulate::StartArg::Rest => InitialCondition::Rest,
        super::simulate::StartArg::Static => InitialCondition::Static,
        super::simulate::StartArg::Steady => InitialCondition::Steady,
    };
    let mut runs = Vec::new();
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let opts = SimOptions {
            op: OperatingPoint::new(speed, torque, kind),
            t_end: a.t_end,
            dt: a.dt,
            keep_last: a.keep_last,
            start,
            mesh: MeshModel::Cai,
            probes: probes.clone(),
            torques: Default::default(),
            scheme: Default::default(),
            order: Default::default(),
        };
        let pb = progress_bar(&format!("paper: {} bearings", kind_name(kind)));
        let t = Instant::now();
        let r = if a.reduced {
            let reduced = SimOptions { order: Order::Reduced(DEFAULT_TRUNCATION), ..opts.clone() };
            asm.simulate(&reduced, |f| pb.set_position((f * 1000.0) as u64))?
        } else {
            asm.simulate(&opts, |f| pb.set_position((f * 1000.0) as u64))?
        };
        pb.finish_and_clear();
        let wall_s = t.elapsed().as_secs_f64();
        // The reduced run's lines are only as good as its check against
        // the full order: 0.3 s holds four periods of the slowest 1x line
        // (outside the run's wall time above).
        let reduction = if a.reduced { Some(asm.reduction_error(&opts, DEFAULT_TRUNCATION, 0.3_f64.min(a.t_end))?) } else { None };
        // The full order's own time-step error, on a check run of the
        // same case (speed, torque, start, Δt).
        let check_run = a.t_end.min(CHECK_RUN_S);
        let check_opts = SimOptions { t_end: check_run, keep_last: check_run / 2.0, ..opts.clone() };
        let pb = progress_bar(&format!("paper: {} bearings, time-step check", kind_name(kind)));
        let t = Instant::now();
        let dt_check =
            asm.dt_check(&check_opts, &DtCheckOptions::default(), |f| pb.set_position((f * 1000.0) as u64)).map_err(|e| e.to_string());
        pb.finish_and_clear();
        let check_wall_s = t.elapsed().as_secs_f64();
        let series = to_series(&r);
        let sp = spectra(&series.names, &series.columns, r.dt, Window::Hann, 12, 1e-7)?;
        runs.push(Run { kind, series, spectra: sp, wall_s, steps: r.steps, reduction, dt_check, check_wall_s });
    }

    // Figures 7–14: per node, roller above journal.
    let shown = 0.2_f64.min(a.keep_last);
    for &n in &NODES {
        let prefix = format!("node{n}_");
        let mut time_panels = Vec::new();
        let mut spec_panels = Vec::new();
        for run in &runs {
            let cols: Vec<usize> = (0..run.series.names.len()).filter(|&i| run.series.names[i].starts_with(&prefix)).collect();
            let len = run.series.time.len();
            let from = len - ((shown / a.dt).round() as usize).min(len);
            let sub = TimeSeries {
                names: cols.iter().map(|&i| run.series.names[i].clone()).collect(),
                time: run.series.time[from..].to_vec(),
                columns: cols.iter().map(|&i| run.series.columns[i][from..].to_vec()).collect(),
            };
            let mut ch = time_charts(&sub, &format!("{} bearings, last {shown} s", kind_name(run.kind)));
            time_panels.append(&mut ch);
            // x as the paper's figures, and y: the mesh force's line of
            // action and a journal film's coefficients differ between them.
            let own = run.spectra.iter().filter(|s| s.name.starts_with(&prefix));
            for mut ch in spectrum_charts(own, 1000.0) {
                ch.title = format!("{} — {} bearings", ch.title, kind_name(run.kind));
                spec_panels.push(ch);
            }
        }
        plot::draw_stack(&time_panels, &out(&format!("time_node{n}.png")))?;
        plot::draw_stack(&spec_panels, &out(&format!("spectrum_node{n}.png")))?;
    }
    for run in &runs {
        // The last 0.5 s at full rate: the whole window would be ~100 MB of CSV.
        let len = run.series.time.len();
        let from = len - ((0.5_f64.min(a.keep_last) / a.dt).round() as usize).min(len);
        let tail = TimeSeries {
            names: run.series.names.clone(),
            time: run.series.time[from..].to_vec(),
            columns: run.series.columns.iter().map(|c| c[from..].to_vec()).collect(),
        };
        write_csv(&out(&format!("time_{}.csv", kind_name(run.kind))), &tail)?;
        write_spectra(&out(&format!("spectrum_{}.csv", kind_name(run.kind))), &run.spectra, 1200.0)?;
    }

    // Figure 6 and Figure 15.
    super::mesh_stiffness::run(
        &Common { plot: Some(out("mesh_stiffness.png")), format: crate::output::Format::Json, ..c.clone() },
        speed,
        1,
        400,
    )?;
    let speeds = speeds_or(c, a.speeds.as_deref(), super::CAMPBELL_SWEEP)?;
    let mut camps = Vec::new();
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let camp = asm.campbell_at(&OperatingPoint::new(0.0, torque, kind), &speeds, &ModalOptions::default())?;
        plot::draw(&campbell::chart(&camp, c.rpm, &asm.model.name, None), &out(&format!("campbell_{}.png", kind_name(kind))))?;
        camps.push(camp);
    }
    let report = report(&asm, a, torque, &runs, &camps);
    std::fs::write(out("report.md"), &report).map_err(|e| format!("cannot write report: {e}"))?;
    let mut warn = String::new();
    for run in &runs {
        if let Some(red) = run.reduction.as_ref().and_then(|e| e.warning()) {
            warn += &format!("{} bearings, reduced order — {red}", kind_name(run.kind));
        }
        if let Ok(chk) = &run.dt_check {
            let flagged: Vec<_> = chk.flagged().collect();
            if let Some(worst) = flagged.iter().max_by(|x, y| x.change_below.total_cmp(&y.change_below)) {
                warn += &format!(
                    "WARNING: {} bearings: {} of {} outputs change by more than {} % below {:.1} Hz from Δt = {} s to Δt/2 (worst {}: {:.2} %, estimated error of the Δt run {:.2} %); see the time-step check in report.md\n",
                    kind_name(run.kind),
                    flagged.len(),
                    chk.outputs.len(),
                    100.0 * WARNING_CHANGE,
                    chk.split_hz,
                    chk.dt_s,
                    worst.name,
                    100.0 * worst.change_below,
                    100.0 * worst.error_below_dt()
                );
            }
        }
    }
    Ok(format!("{}\n{warn}wrote {}/report.md and the figures beside it\n", summary(&runs, a), a.out.display()))
}

fn write_spectra(path: &Path, sp: &[ColumnSpectrum], fmax: f64) -> Result<(), String> {
    let df = sp[0].spectrum.df;
    let kmax = ((fmax / df) as usize).min(sp[0].spectrum.amplitude.len() - 1);
    let series = TimeSeries {
        names: sp.iter().map(|s| s.name.clone()).collect(),
        time: (0..=kmax).map(|k| k as f64 * df).collect(),
        columns: sp.iter().map(|s| s.spectrum.amplitude[..=kmax].to_vec()).collect(),
    };
    // Same layout as a time series, with frequency in the first column.
    write_csv(path, &series)?;
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    std::fs::write(path, text.replacen("time_s", "frequency_hz", 1)).map_err(|e| e.to_string())
}

fn summary(runs: &[Run], a: &PaperArgs) -> String {
    runs.iter()
        .map(|r| {
            format!(
                "{} bearings: {} steps ({} s at {} s) in {:.1} s wall ({:.2} us/step{})",
                kind_name(r.kind),
                r.steps,
                a.t_end,
                a.dt,
                r.wall_s,
                r.wall_s / r.steps as f64 * 1e6,
                if a.reduced { ", reduced" } else { "" }
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn peak_amplitude_near(peaks: &[Peak], f: f64, tol: f64) -> Option<f64> {
    peaks.iter().filter(|p| (p.frequency_hz - f).abs() <= tol).map(|p| p.amplitude).fold(None, |m, v| Some(m.map_or(v, |x: f64| x.max(v))))
}

fn rms_dynamic(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

fn report(asm: &Assembly, a: &PaperArgs, torque: f64, runs: &[Run], camps: &[Campbell]) -> String {
    let speed = a.speed.expect("resolved in run");
    let eta2 = asm.topology.speed_ratio.get(1).copied().unwrap_or(1.0).abs();
    let f1 = speed / (2.0 * std::f64::consts::PI);
    let f2 = eta2 * f1;
    let fm = asm.meshes.first().map_or(0.0, |m| m.geometry.mesh_frequency_hz(speed));
    let df = runs[0].spectra[0].spectrum.df;
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's case on `{}`\n", asm.model.name);
    let _ = writeln!(
        s,
        "Input speed {} rad/s ({:.2} rpm), input torque {} N·m, Newmark average acceleration at Δt = {} s from 0 to {} s, start `{:?}`, Cai time-varying mesh stiffness; the last {} s are analysed (Hann window, resolution {:.3} Hz). Expected lines: input shaft 1x {:.3} Hz, output shaft 1x {:.3} Hz, mesh {:.3} Hz.\n",
        speed,
        speed * RPM_PER_RAD_S,
        torque,
        a.dt,
        a.t_end,
        a.start,
        a.keep_last,
        df,
        f1,
        f2,
        fm
    );
    let _ = writeln!(s, "{}\n", summary(runs, a).replace('\n', "  \n"));
    let _ = writeln!(s, "Figures: `mesh_stiffness.png` (Fig. 6), `time_node{{1,23,34,56}}.png` (Figs. 7–10), `spectrum_node{{1,23,34,56}}.png` (Figs. 11–14, x and y, the largest peaks labelled), `campbell_roller.png` and `campbell_journal.png` (Fig. 15). Data: `time_*.csv` (last 0.5 s), `spectrum_*.csv`.\n");
    for run in runs {
        if let Some(red) = &run.reduction {
            let _ = writeln!(s, "## Reduced order: error against the full order, {} bearings\n\n{}", kind_name(run.kind), red.markdown());
        }
    }
    let check_run = a.t_end.min(CHECK_RUN_S);
    for run in runs {
        let _ = writeln!(s, "## Time-step check, {} bearings\n", kind_name(run.kind));
        let _ = writeln!(
            s,
            "The same case (speed, torque, start `{:?}`, Δt = {} s, full order) on a check run of {} s, its last {} s compared with the run at Δt/2 ({:.1} s wall for both runs; see docs/time_step.md).\n",
            a.start,
            a.dt,
            check_run,
            check_run / 2.0,
            run.check_wall_s
        );
        match &run.dt_check {
            Ok(chk) => s += &chk.markdown(),
            Err(e) => {
                let _ = writeln!(s, "Not made: {e}.");
            }
        }
        s += "\n";
    }
    let _ = writeln!(s, "## Spectral peaks\n");
    let _ = writeln!(s, "| bearings | output | frequency [Hz] | amplitude | line |\n|---|---|---|---|---|");
    for run in runs {
        for sp in &run.spectra {
            for p in sp.peaks.iter().filter(|p| p.frequency_hz >= 2.0 * df).take(6) {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.3} | {:.4e} | {} |",
                    kind_name(run.kind),
                    sp.name,
                    p.frequency_hz,
                    p.amplitude,
                    identify(p.frequency_hz, f1, f2, fm, 2.0 * df)
                );
            }
        }
    }
    s += &sideband_section(runs, f1, f2, fm, df);
    let _ = writeln!(s, "\n## Roller against journal bearings\n");
    let _ = writeln!(s, "| output | 1x input, roller | 1x input, journal | 1x output, roller | 1x output, journal | RMS roller | RMS journal | RMS journal/roller |\n|---|---|---|---|---|---|---|---|");
    let (r, j) = (&runs[0], &runs[1]);
    for (i, name) in r.series.names.iter().enumerate().filter(|(_, n)| n.ends_with("_m")) {
        let amp =
            |run: &Run, f: f64| peak_amplitude_near(&run.spectra[i].peaks, f, 2.0 * df).map_or("–".to_string(), |v| format!("{v:.3e}"));
        let (rr, rj) = (rms_dynamic(&r.series.columns[i]), rms_dynamic(&j.series.columns[i]));
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {rr:.3e} | {rj:.3e} | {:.3} |",
            amp(r, f1),
            amp(j, f1),
            amp(r, f2),
            amp(j, f2),
            rj / rr
        );
    }
    let _ = writeln!(
        s,
        "\nAmplitudes in m (lines: interpolated Hann peaks; RMS: of the displacement minus its mean over the analysed window)."
    );
    let _ = writeln!(s, "{}\n", comparison_sentence(asm, a, torque, r, j));
    let _ = writeln!(s, "## Campbell diagrams (constant mean mesh stiffness)\n");
    for (camp, kind) in camps.iter().zip(["roller", "journal"]) {
        let onset = camp.instability_onset.as_ref().map_or("none in the sweep".to_string(), |o| {
            format!("{:.1} rad/s ({:.0} rpm), {:.2} Hz", o.speed_rad_s, o.speed_rpm, o.frequency_hz)
        });
        let _ = writeln!(
            s,
            "- {kind}: {} tracked modes, {} critical speeds, onset of instability: {onset}; skipped speeds: {}",
            camp.tracks.len(),
            camp.critical_speeds.len(),
            camp.skipped_speeds.len()
        );
        let low: Vec<String> =
            camp.tracks.iter().filter_map(|t| t.points.first()).map(|p| format!("{:.2}", p.damped_frequency_hz)).take(6).collect();
        let _ = writeln!(s, "  lowest modes at the first analysed speed [Hz]: {}", low.join(", "));
    }
    let _ = writeln!(s, "\n{}", campbell_sentence(camps));
    let _ = writeln!(s, "\n{}", critical_speed_sentence(speed, camps));
    s
}

/// The mesh line and its sidebands at each shaft's rotation frequency, per
/// bearing kind and displacement output: the mesh stiffness modulated by
/// each gear's once-per-revolution variation puts lines at f_m ± f.
fn sideband_section(runs: &[Run], f1: f64, f2: f64, fm: f64, df: f64) -> String {
    let mut s = String::from("\n## Mesh sidebands\n\n");
    if fm <= 0.0 {
        s += "The model has no gear mesh: no mesh line and no sidebands.\n";
        return s;
    }
    // A Hann main lobe spans ±2 bins: lines 4 bins apart do not share one.
    let resolved = |offset: f64| offset >= 4.0 * df;
    let _ = writeln!(
        s,
        "The mesh line f_m = {fm:.3} Hz and its sidebands at the input shaft's f_in = {f1:.3} Hz and the output shaft's f_out = {f2:.3} Hz, read from the Hann spectrum at each expected frequency: the interpolated peak of the local maximum within 2 bins ({:.3} Hz) of it, else the amplitude of the nearest bin, marked † (no maximum there: leakage and noise, not a line). A sideband closer than 4 bins to the mesh line shares its main lobe and is not read (a longer `--keep-last` resolves it); on a short record a weak reading beside the mesh line can still be its leakage or a decaying mode. Ratios: lower / upper sideband over the mesh line, where all three are peaks.\n",
        2.0 * df
    );
    let lines = [("f_m", fm), ("f_m − f_in", fm - f1), ("f_m + f_in", fm + f1), ("f_m − f_out", fm - f2), ("f_m + f_out", fm + f2)];
    let mut head = String::from("| bearings | output |");
    for (name, f) in &lines {
        let _ = write!(head, " {name} = {f:.3} Hz [m] |");
    }
    head += " (f_m ∓ f_in) / f_m [-] | (f_m ∓ f_out) / f_m [-] |";
    let _ = writeln!(s, "{head}\n|{}", "---|".repeat(lines.len() + 4));
    for run in runs {
        for sp in run.spectra.iter().filter(|sp| super::spectrum::unit_of(&sp.name) == "m") {
            // None: a sideband inside the mesh line's main lobe, not read.
            let read: Vec<Option<Option<LineReading>>> =
                lines.iter().map(|&(_, f)| (f == fm || resolved((f - fm).abs())).then(|| sp.spectrum.line_near(f, 2.0))).collect();
            let cell = |r: &Option<Option<LineReading>>| match r {
                None => "unresolved".to_string(),
                Some(None) => "–".to_string(),
                Some(Some(r)) if r.peak => format!("{:.3e}", r.amplitude),
                Some(Some(r)) => format!("{:.3e} †", r.amplitude),
            };
            let ratio = |lo: usize, hi: usize| match (read[0], read[lo], read[hi]) {
                (Some(Some(m)), Some(Some(l)), Some(Some(h))) if m.peak && l.peak && h.peak && m.amplitude > 0.0 => {
                    format!("{:.2e} / {:.2e}", l.amplitude / m.amplitude, h.amplitude / m.amplitude)
                }
                _ => "–".to_string(),
            };
            let cells: Vec<String> = read.iter().map(cell).collect();
            let _ = writeln!(s, "| {} | {} | {} | {} | {} |", kind_name(run.kind), sp.name, cells.join(" | "), ratio(1, 2), ratio(3, 4));
        }
    }
    s
}

/// Whether the operating speed sits on a critical speed of each Campbell
/// sweep: within 0.5 % of a crossing, or inside the crossing mode's
/// half-power band. The line's frequency scales with speed, so for a mode
/// whose frequency changes little near the crossing the band f_n(1 ± ζ)
/// is |Ω/Ω_c − 1| ≤ ζ; that width holds for a lightly damped mode only
/// (ζ ≤ 0.1), a more damped one has no narrow resonance to sit on.
fn critical_speed_sentence(speed: f64, camps: &[Campbell]) -> String {
    let mut parts = Vec::new();
    for (camp, kind) in camps.iter().zip(["roller", "journal"]) {
        let zeta = |d: f64| d.abs() / (4.0 * std::f64::consts::PI.powi(2) + d * d).sqrt();
        let band = |d: f64| if zeta(d) <= 0.1 { zeta(d) } else { 0.0 };
        let off = |w: f64| (speed - w).abs() / w.abs().max(f64::MIN_POSITIVE);
        let describe = |k: &drivetrain::analysis::campbell::CriticalSpeed| {
            let side = if k.speed_rad_s >= speed { "above" } else { "below" };
            let whirl = format!("{:?}", k.whirl).to_lowercase();
            let kind_of = if whirl == "torsional" { whirl } else { format!("{whirl} whirl") };
            format!(
                "the {} line crosses track {} ({:.2} Hz, {kind_of}, ζ = {:.4}) at {:.3} rad/s, {:.3} % {side} the operating speed",
                k.line,
                k.track,
                k.frequency_hz,
                zeta(k.log_decrement),
                k.speed_rad_s,
                100.0 * off(k.speed_rad_s)
            )
        };
        let on: Vec<String> = camp
            .critical_speeds
            .iter()
            .filter(|k| off(k.speed_rad_s) <= 0.005_f64.max(band(k.log_decrement)))
            .map(|k| {
                let why = if off(k.speed_rad_s) <= 0.005 { "within 0.5 %" } else { "within the mode's half-power band" };
                format!("{} ({why})", describe(k))
            })
            .collect();
        if !on.is_empty() {
            parts.push(format!("{kind} bearings: {speed} rad/s sits on a critical speed: {}", on.join("; ")));
        } else if let Some(k) = camp.critical_speeds.iter().min_by(|a, b| off(a.speed_rad_s).total_cmp(&off(b.speed_rad_s))) {
            parts.push(format!(
                "{kind} bearings: {speed} rad/s is on no critical speed; the nearest: {} (outside 0.5 % and any lightly damped mode's half-power band)",
                describe(k)
            ));
        } else {
            parts.push(format!("{kind} bearings: the sweep has no critical speed to compare {speed} rad/s with"));
        }
    }
    format!(
        "Operating point against the critical speeds (the sweeps' crossings with each shaft's 1x line and the mesh line) — {}.",
        parts.join("; ")
    )
}

/// The roller/journal comparison in words, from this run's numbers only:
/// the film stiffness against the roller bearings' at the run's speed, and
/// which case has the larger vibration at the disk nodes.
fn comparison_sentence(asm: &Assembly, a: &PaperArgs, torque: f64, r: &Run, j: &Run) -> String {
    let speed = a.speed.expect("resolved in run");
    let mut out = String::new();
    let direct = |kind| {
        asm.bearing_state(&OperatingPoint::new(speed, torque, kind), None)
            .map(|bs| bs.terms.iter().flat_map(|(c, _, _)| [c.k[(0, 0)], c.k[(1, 1)]]).collect::<Vec<f64>>())
            .unwrap_or_default()
    };
    let (kr, kj) = (direct(BearingKind::Roller), direct(BearingKind::Journal));
    let range = |k: &[f64]| {
        let (lo, hi) = k.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        if (hi - lo).abs() <= 1e-9 * hi {
            format!("{lo:.3e} N/m")
        } else {
            format!("{lo:.3e} to {hi:.3e} N/m")
        }
    };
    if !kr.is_empty() && !kj.is_empty() {
        let _ = write!(
            out,
            "At {} rad/s the journal films' direct stiffness is {} against the roller bearings' {}. ",
            speed,
            range(&kj),
            range(&kr)
        );
    }
    let disks: Vec<usize> = asm.model.disks.iter().map(|d| d.node).collect();
    let mut ratios = Vec::new();
    for (i, name) in r.series.names.iter().enumerate().filter(|(_, n)| n.ends_with("_m")) {
        if disks.iter().any(|n| name.starts_with(&format!("node{n}_"))) {
            let (rr, rj) = (rms_dynamic(&r.series.columns[i]), rms_dynamic(&j.series.columns[i]));
            if rr > 0.0 {
                ratios.push((name.clone(), rj / rr));
            }
        }
    }
    if !ratios.is_empty() {
        let larger = ratios.iter().filter(|(_, x)| *x > 1.0).count();
        let which = match larger {
            0 => "the roller case has the larger vibration (RMS) at every disk output",
            n if n == ratios.len() => "the journal case has the larger vibration (RMS) at every disk output",
            _ => "neither case has the larger vibration at every disk output",
        };
        let list: Vec<String> = ratios.iter().map(|(n, x)| format!("{n} {x:.2}")).collect();
        let _ = write!(out, "From the `{:?}` start, {which} (journal/roller: {}).", a.start, list.join(", "));
    }
    out
}

/// The Campbell diagrams' lowest modes in words, from the sweeps themselves.
fn campbell_sentence(camps: &[Campbell]) -> String {
    let mut parts = Vec::new();
    for (camp, kind) in camps.iter().zip(["roller", "journal"]) {
        // First and last analysed speeds (a journal sweep skips speeds where a film is outside its theory).
        let analysed = || camp.tracks.iter().flat_map(|t| t.points.iter()).map(|p| p.speed_index);
        let (Some(k0), Some(k1)) = (analysed().min(), analysed().max()) else { continue };
        let (s0, s1) = (camp.speeds_rad_s[k0], camp.speeds_rad_s[k1]);
        let lowest_at = |k: usize| {
            camp.tracks
                .iter()
                .flat_map(|t| t.points.iter())
                .filter(|p| p.speed_index == k)
                .min_by(|a, b| a.damped_frequency_hz.total_cmp(&b.damped_frequency_hz))
        };
        if let (Some(p0), Some(p1)) = (lowest_at(k0), lowest_at(k1)) {
            let trend = if p1.damped_frequency_hz > 1.1 * p0.damped_frequency_hz {
                "rising with speed"
            } else if p1.damped_frequency_hz < p0.damped_frequency_hz / 1.1 {
                "falling with speed"
            } else {
                "nearly constant"
            };
            let whirl = format!("{:?}", p0.whirl).to_lowercase();
            let kind_of = if whirl == "torsional" { whirl } else { format!("{whirl} whirl") };
            parts.push(format!(
                "{kind}: the lowest mode is {:.2} Hz ({kind_of}) at {s0} rad/s and {:.2} Hz at {s1} rad/s, {trend}",
                p0.damped_frequency_hz, p1.damped_frequency_hz
            ));
        }
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!("Lowest modes over the sweeps — {}.", parts.join("; "))
    }
}
