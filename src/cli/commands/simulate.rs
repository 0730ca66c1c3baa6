//! `drivetrain simulate`: the time response, stored as CSV.

use super::timeseries::{write_csv, Series as TimeSeries};
use super::{load, operating_point, speed_arg};
use crate::plot::{self, Chart, Series};
use crate::Common;
use drivetrain::analysis::dt_check::{DtCheckError, DtCheckOptions};
use drivetrain::analysis::newmark::Scheme;
use drivetrain::analysis::reduced::{Truncation, DEFAULT_TRUNCATION};
use drivetrain::analysis::signal::{TorqueInputs, TorqueSignal};
use drivetrain::analysis::time_response::{InitialCondition, MeshModel, Order, Probe, SimOptions, TimeResponse};
use drivetrain::elements::dof;
use drivetrain::model::Drive;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args, Clone)]
pub struct SimulateArgs {
    /// Input-shaft speed.
    #[arg(long, allow_hyphen_values = true)]
    pub speed: f64,
    /// End time [s].
    #[arg(long, allow_hyphen_values = true, default_value_t = 1.0)]
    pub t_end: f64,
    /// Store only the last T2 seconds (default: all).
    #[arg(long, allow_hyphen_values = true)]
    pub keep_last: Option<f64>,
    /// Integration step [s].
    #[arg(long, allow_hyphen_values = true, default_value_t = 1e-5)]
    pub dt: f64,
    /// Integration scheme: newmark (average acceleration) or generalized-alpha[:RHO_INF] (RHO_INF in [0, 1], default 0.9; 1 = newmark).
    #[arg(long, default_value = "newmark")]
    pub integrator: String,
    /// Output nodes, comma separated [default: the model's disk, gear and bearing nodes].
    #[arg(long, value_delimiter = ',')]
    pub nodes: Option<Vec<usize>>,
    /// Output DOFs, comma separated, of x,y,theta_x,theta_y,theta_z.
    #[arg(long, value_delimiter = ',', default_value = "x,y")]
    pub dofs: Vec<String>,
    /// Initial state.
    #[arg(long, value_enum, default_value = "steady")]
    pub start: StartArg,
    /// Mesh stiffness: Cai's time-varying one or its constant mean.
    #[arg(long, value_enum, default_value = "cai")]
    pub mesh: MeshArg,
    /// CSV file for the stored outputs.
    #[arg(long)]
    pub out: PathBuf,
    /// Use the modal-reduced integrator with the default basis (40 modes + static vectors).
    #[arg(long)]
    pub reduced: bool,
    /// Reduced integrator keeping this many modes (implies --reduced).
    #[arg(long, allow_hyphen_values = true)]
    pub modes: Option<usize>,
    /// Reduced integrator keeping the modes up to this frequency [Hz] (implies --reduced).
    #[arg(long, allow_hyphen_values = true)]
    pub cutoff_hz: Option<f64>,
    /// Length of the full-order check run the reduced integrator reports its error against [s] (1x lines need four periods in it).
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.3)]
    pub check_time: f64,
    /// Time-step self-check: after the run, the same run at --dt/2, compared over the last WINDOW
    /// seconds [default: the stored window] per output below and above --check-split-hz and at each
    /// 1x and mesh line; WARNING where the band below changes by more than 1 % (full order only).
    #[arg(long, value_name = "WINDOW", num_args = 0..=1, allow_negative_numbers = true, conflicts_with_all = ["reduced", "modes", "cutoff_hz"])]
    pub check_dt: Option<Option<f64>>,
    /// Split frequency of --check-dt's two bands [Hz] [default: 1.5 x the highest mesh frequency].
    #[arg(long, allow_hyphen_values = true, requires = "check_dt")]
    pub check_split_hz: Option<f64>,
    /// A harmonic ripple on the input torque, AMPLITUDE@FREQUENCY [N·m@Hz]: T(t) = T0 + A sin 2πFt, T0 = --torque.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "torque_profile")]
    pub torque_ripple: Option<String>,
    /// The input torque from a CSV file with columns time_s,torque_n_m (linear interpolation, end values held); replaces --torque.
    #[arg(long)]
    pub torque_profile: Option<PathBuf>,
    /// A harmonic ripple on the generator torque (torque drive), AMPLITUDE@FREQUENCY [N·m@Hz].
    #[arg(long, allow_hyphen_values = true, conflicts_with = "generator_torque_profile")]
    pub generator_torque_ripple: Option<String>,
    /// The generator torque (torque drive) from a CSV file with columns time_s,torque_n_m; replaces --generator-torque.
    #[arg(long)]
    pub generator_torque_profile: Option<PathBuf>,
}

impl SimulateArgs {
    pub fn truncation(&self) -> Result<Option<Truncation>, String> {
        match (self.modes, self.cutoff_hz) {
            (Some(_), Some(_)) => Err("give --modes or --cutoff-hz, not both".into()),
            (Some(0), None) => Err("--modes = 0: keep at least one mode".into()),
            (Some(m), None) => Ok(Some(Truncation::Modes(m))),
            (None, Some(f)) if f.is_finite() && f > 0.0 => Ok(Some(Truncation::CutoffHz(f))),
            (None, Some(f)) => Err(format!("--cutoff-hz = {f}: must be > 0")),
            (None, None) => Ok(self.reduced.then_some(DEFAULT_TRUNCATION)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StartArg {
    Rest,
    Static,
    Steady,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshArg {
    Cai,
    Mean,
}

pub fn probes(nodes: &[usize], dofs: &[String]) -> Result<Vec<Probe>, String> {
    let mut out = Vec::new();
    for &n in nodes {
        for d in dofs {
            let k = dof::NAMES.iter().position(|x| x == d).ok_or_else(|| format!("--dofs: {d:?} is not one of {:?}", dof::NAMES))?;
            out.push(Probe { node: n, dof: k });
        }
    }
    Ok(out)
}

pub fn options(c: &Common, a: &SimulateArgs) -> Result<SimOptions, String> {
    let w = speed_arg(c, "speed", a.speed)?;
    window_args(a.t_end, a.dt, a.keep_last)?;
    let nodes = match &a.nodes {
        Some(n) => n.clone(),
        None => load(c)?.model.output_nodes(),
    };
    let torques = torque_inputs(c, a)?;
    // A profile gives the input torque: the operating point (statics, the
    // balancing generator torque) is its value at t = 0.
    let mut c = c.clone();
    if let Some(sig @ TorqueSignal::Profile { .. }) = &torques.input {
        if c.torque.is_some() {
            return Err("--torque-profile gives the input torque: leave out --torque".into());
        }
        c.torque = Some(sig.at(0.0, 0.0));
    }
    let c = &c;
    let mut op = operating_point(c, w)?;
    if let Some(sig @ TorqueSignal::Profile { .. }) = &torques.generator {
        if c.generator_torque.is_some() {
            return Err("--generator-torque-profile gives the generator torque: leave out --generator-torque".into());
        }
        op.generator_torque_n_m = sig.at(0.0, 0.0);
    }
    Ok(SimOptions {
        torques,
        op,
        t_end: a.t_end,
        dt: a.dt,
        keep_last: a.keep_last.unwrap_or(a.t_end),
        start: match a.start {
            StartArg::Rest => InitialCondition::Rest,
            StartArg::Static => InitialCondition::Static,
            StartArg::Steady => InitialCondition::Steady,
        },
        mesh: match a.mesh {
            MeshArg::Cai => MeshModel::Cai,
            MeshArg::Mean => MeshModel::Mean,
        },
        probes: probes(&nodes, &a.dofs)?,
        scheme: Scheme::parse(&a.integrator).map_err(|e| format!("--integrator: {e}"))?,
        order: Order::Full,
    })
}

/// The time-varying torques of the options (the generator's only in the torque drive).
fn torque_inputs(c: &Common, a: &SimulateArgs) -> Result<TorqueInputs, String> {
    let input = match (&a.torque_ripple, &a.torque_profile) {
        (Some(r), _) => Some(TorqueSignal::parse_ripple("--torque-ripple", r)?),
        (None, Some(p)) => Some(TorqueSignal::read_profile("--torque-profile", p)?),
        (None, None) => None,
    };
    let generator = match (&a.generator_torque_ripple, &a.generator_torque_profile) {
        (Some(r), _) => Some(TorqueSignal::parse_ripple("--generator-torque-ripple", r)?),
        (None, Some(p)) => Some(TorqueSignal::read_profile("--generator-torque-profile", p)?),
        (None, None) => None,
    };
    if generator.is_some() && Drive::from(c.drive) != Drive::Torque {
        return Err(
            "--generator-torque-ripple/--generator-torque-profile need --drive torque (the speed drive's support reacts the torque)".into(),
        );
    }
    if (input.is_some() || generator.is_some()) && (a.reduced || a.modes.is_some() || a.cutoff_hz.is_some()) {
        return Err("a time-varying torque needs the full-order integrator: leave out --reduced, --modes and --cutoff-hz".into());
    }
    Ok(TorqueInputs { input, generator })
}

/// Runs that will not resolve what the user is probably after, said on
/// stderr (the run goes ahead): fewer than 20 Newmark steps per mesh
/// period (the Cai stiffness and its harmonics are not followed), a stored
/// window longer than the run.
pub fn misuse_warnings(asm: &drivetrain::assembly::Assembly, speed: f64, t_end: f64, dt: f64, keep_last: Option<f64>) -> Vec<String> {
    let mut w = Vec::new();
    for m in &asm.meshes {
        let driver_speed = asm.topology.eta_of_node(m.driver_node) * speed;
        let f = m.geometry.mesh_frequency_hz(driver_speed);
        if f > 0.0 && 1.0 / (f * dt) < 20.0 {
            w.push(format!(
                "warning: --dt {dt} s gives {:.1} steps per period of the mesh {}-{} ({f:.1} Hz); 20 or more resolve its stiffness variation",
                1.0 / (f * dt),
                m.driver_node,
                m.driven_node
            ));
        }
    }
    if let Some(k) = keep_last.filter(|&k| k > t_end) {
        w.push(format!("warning: --keep-last {k} s exceeds --t-end {t_end} s: the whole run is stored"));
    }
    w
}

/// Checks `--t-end`, `--dt` and `--keep-last` before a run: each finite and
/// positive, and at least one step long, so the stored window is never empty.
pub fn window_args(t_end: f64, dt: f64, keep_last: Option<f64>) -> Result<(), String> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!("--dt {dt} s: must be finite and > 0"));
    }
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(format!("--t-end {t_end} s: must be finite and > 0"));
    }
    if t_end < dt {
        return Err(format!("--t-end {t_end} s is shorter than one step (--dt {dt} s): nothing would be computed"));
    }
    if let Some(k) = keep_last {
        if !(k.is_finite() && k > 0.0) {
            return Err(format!("--keep-last {k} s: must be finite and > 0"));
        }
        if k < dt {
            return Err(format!("--keep-last {k} s is shorter than one step (--dt {dt} s): nothing would be stored"));
        }
    }
    Ok(())
}

/// A progress bar with ETA on a terminal, nothing otherwise.
pub fn progress_bar(label: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::with_draw_target(Some(1000), indicatif::ProgressDrawTarget::stderr());
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% elapsed {elapsed_precise} ETA {eta_precise}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(label.to_string());
    pb
}

pub fn to_series(r: &TimeResponse) -> TimeSeries {
    let mut names: Vec<String> = r.probes.iter().map(|p| p.column()).collect();
    let mut columns = r.values.clone();
    if !r.mesh_force.is_empty() {
        names.push("mesh_force_n".into());
        columns.push(r.mesh_force.clone());
    }
    for (name, col) in r.torques.iter().chain(&r.applied_torques) {
        names.push(name.clone());
        columns.push(col.clone());
    }
    for c in &r.contacts {
        names.push(format!("{}_force_n", c.name));
        columns.push(c.force_n.clone());
        names.push(format!("{}_contact", c.name));
        columns.push(c.contact.iter().map(|&x| x as f64).collect());
    }
    TimeSeries { names, time: (0..r.len()).map(|i| r.time(i)).collect(), columns }
}

pub fn run(c: &Common, a: &SimulateArgs) -> Result<String, String> {
    let asm = Arc::new(load(c)?);
    let opts = options(c, a)?;
    for w in misuse_warnings(&asm, opts.op.speed_rad_s, a.t_end, a.dt, a.keep_last) {
        eprintln!("{w}");
    }
    let trunc = a.truncation()?;
    // Refused before the run, not after it.
    let check = match a.check_dt {
        None => None,
        Some(window_s) => {
            let o = DtCheckOptions { window_s, split_hz: a.check_split_hz };
            asm.dt_check_plan(&opts, &o).map_err(|e| check_error(&e, window_s))?;
            Some(o)
        }
    };
    let pb = progress_bar(if trunc.is_some() { "simulate (reduced)" } else { "simulate" });
    let t = std::time::Instant::now();
    let (r, reduced) = match trunc {
        None => (asm.simulate(&opts, |f| pb.set_position((f * 1000.0) as u64))?, None),
        Some(tr) => {
            let r = asm.simulate(&SimOptions { order: Order::Reduced(tr), ..opts.clone() }, |f| pb.set_position((f * 1000.0) as u64))?;
            let red = r.reduced.clone().ok_or("the reduced run returned no basis")?;
            (r, Some((tr, red)))
        }
    };
    pb.finish_and_clear();
    let wall = t.elapsed().as_secs_f64();
    let mut note = String::new();
    if r.contact_iterations > 0 {
        note += &format!(
            "tooth contact: {} active-set solves over {} steps ({:.3} per step); {} steps did not settle within {} solves (last state kept)\n",
            r.contact_iterations,
            r.steps,
            r.contact_iterations as f64 / r.steps as f64,
            r.contact_unsettled_steps,
            drivetrain::analysis::newmark::CONTACT_ITERATION_CAP
        );
    }
    if let Some((tr, red)) = reduced {
        let err = asm.reduction_error(&opts, tr, a.check_time.min(opts.t_end))?;
        note = format!(
            "reduced basis: {} modes (up to {:.1} Hz) + {} static vectors.\n{}",
            red.modes,
            red.highest_mode_hz,
            red.augmented,
            err.markdown()
        );
    }
    let series = to_series(&r);
    write_csv(&a.out, &series)?;
    let mut check_note = String::new();
    if let Some(o) = check {
        let pb = progress_bar("simulate --check-dt (dt/2)");
        let t = std::time::Instant::now();
        let chk = asm.dt_check_with(&opts, &o, &r, |f| pb.set_position((f * 1000.0) as u64)).map_err(|e| check_error(&e, o.window_s))?;
        pb.finish_and_clear();
        check_note = format!(
            "\n{}\ntime-step check: {} steps of {} s in {:.2} s wall\n",
            chk.markdown(),
            2 * r.steps,
            opts.dt / 2.0,
            t.elapsed().as_secs_f64()
        );
    }
    if let Some(path) = &c.plot {
        plot::draw_stack(&time_charts(&series, &format!("{:.1} rad/s, {:?} bearings", opts.op.speed_rad_s, opts.op.bearings)), path)?;
    }
    Ok(note
        + &format!(
            "{} steps of {} s to t = {} s in {:.2} s wall ({:.2} us/step); stored {} samples from t = {:.6} s in {}\n",
            r.steps,
            opts.dt,
            opts.t_end,
            wall,
            wall / r.steps as f64 * 1e6,
            r.len(),
            r.t0,
            a.out.display()
        )
        + &check_note)
}

/// A check refusal with the flag it comes from and the value given.
fn check_error(e: &DtCheckError, window_s: Option<f64>) -> String {
    let flag = match window_s {
        Some(w) => format!("--check-dt {w}"),
        None => "--check-dt (no WINDOW: the stored window, --keep-last or --t-end)".into(),
    };
    match e {
        DtCheckError::SplitNotPositive(_) | DtCheckError::SplitAboveNyquist { .. } => format!("--check-split-hz: {e}"),
        DtCheckError::NoDefaultSplit { .. } => format!("{flag}: {e} with --check-split-hz"),
        DtCheckError::Simulation(_) => format!("--check-dt, the run at --dt/2: {e}"),
        _ => format!("{flag}: {e}"),
    }
}

/// One panel per stored output against time (each on its own scale: the
/// static offsets differ by orders of magnitude from the vibration).
pub fn time_charts(s: &TimeSeries, what: &str) -> Vec<Chart> {
    let (t0, t1) = (s.time[0], *s.time.last().unwrap());
    // Thin long records for drawing: a million points per curve adds
    // nothing a reader can see.
    let stride = (s.time.len() / 20_000).max(1);
    s.names
        .iter()
        .zip(&s.columns)
        .take(8)
        .map(|(name, col)| {
            let pts: Vec<(f64, f64)> = s.time.iter().zip(col).step_by(stride).map(|(t, v)| (*t, *v)).collect();
            let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.1), h.max(p.1)));
            let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1e-30));
            Chart {
                title: format!("{} — {what}", super::timeseries::column_title(name)),
                x_label: "Time [s]".into(),
                y_label: format!("{} [{}]", super::spectrum::quantity_of(name), super::spectrum::unit_of(name)),
                x_range: (t0, t1.max(t0 + 1e-12)),
                y_range: (lo - pad, hi + pad),
                log_y: false,
                series: vec![Series::line(None, pts, plot::BLUE_, 1)],
                equal_aspect: false,
                notes: Vec::new(),
            }
        })
        .collect()
}
