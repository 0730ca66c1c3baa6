//! `drivetrain`: the command-line tool for the analyses (SPEC §10).

mod commands;
mod output;
mod plot;

use clap::{Args, Parser, Subcommand};
use output::Format;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "drivetrain",
    version = concat!(env!("CARGO_PKG_VERSION"), " (", env!("DRIVETRAIN_GIT_REV"), ")"),
    about = "Finite-element analyses of a multi-shaft helical-geared drivetrain (SI units; speeds in rad/s unless --rpm)",
    after_help = "The options above may also come before the subcommand (`drivetrain --bearings journal campbell`); \
                  each subcommand's --help lists the ones it takes."
)]
struct Cli {
    #[command(flatten)]
    top: AllOpts,
    #[command(subcommand)]
    command: Command,
}

/// The options as resolved for the command: every field has its value.
#[derive(Clone)]
pub struct Common {
    model: Option<PathBuf>,
    format: Format,
    plot: Option<PathBuf>,
    rpm: bool,
    bearings: commands::BearingArg,
    torque: Option<f64>,
    drive: commands::fmu::DriveArg,
    generator_torque: Option<f64>,
}

// One small struct per shared option: a subcommand flattens the ones it
// uses, so its --help lists only options that do something for it.

#[derive(Args, Clone, Default)]
struct ModelOpt {
    /// Model file (JSON, SI units); default: the embedded paper model.
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
}
#[derive(Args, Clone, Default)]
struct FormatOpt {
    /// Output format on stdout [default: table].
    #[arg(long, value_enum)]
    format: Option<Format>,
}
#[derive(Args, Clone, Default)]
struct PlotOpt {
    /// Also draw a figure (.png or .svg).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}
#[derive(Args, Clone, Default)]
struct RpmOpt {
    /// Speeds on the command line are in rpm instead of rad/s.
    #[arg(long)]
    rpm: bool,
}
#[derive(Args, Clone, Default)]
struct BearingsOpt {
    /// Bearing description used for all bearings [default: roller].
    #[arg(long, value_enum)]
    bearings: Option<commands::BearingArg>,
}
#[derive(Args, Clone, Default)]
struct TorqueOpt {
    /// Input torque on the input node [N.m] (static load; journal coefficients; mesh flank).
    /// Default 0, except `paper`: 100.
    #[arg(long, allow_hyphen_values = true)]
    torque: Option<f64>,
}
#[derive(Args, Clone, Default)]
struct DriveOpt {
    /// speed: the paper's rig, the input speed imposed and the torque reacted by the
    /// generator support (`fmu`: GearedDrivetrain); torque: the generator node's support
    /// removed, the train turns freely between --torque and --generator-torque (statics hold
    /// the generator node; modal gives the free-free modes; `fmu`: GearedDrivetrainTorque)
    /// [default: speed].
    #[arg(long, value_enum)]
    drive: Option<commands::fmu::DriveArg>,
}
#[derive(Args, Clone, Default)]
struct GeneratorTorqueOpt {
    /// Torque drive: generator torque [N.m], positive braking (default: the torque that
    /// balances --torque, T/|η_g|, so the speed holds).
    #[arg(long, allow_hyphen_values = true)]
    generator_torque: Option<f64>,
}

/// Every shared option (before the subcommand; and the analyses' set).
#[derive(Args, Clone, Default)]
struct AllOpts {
    #[command(flatten)]
    model: ModelOpt,
    #[command(flatten)]
    format: FormatOpt,
    #[command(flatten)]
    plot: PlotOpt,
    #[command(flatten)]
    rpm: RpmOpt,
    #[command(flatten)]
    bearings: BearingsOpt,
    #[command(flatten)]
    torque: TorqueOpt,
    #[command(flatten)]
    drive: DriveOpt,
    #[command(flatten)]
    generator_torque: GeneratorTorqueOpt,
}

impl AllOpts {
    /// The options given, by flag name.
    fn given(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let mut add = |on: bool, name| {
            if on {
                v.push(name)
            }
        };
        add(self.model.model.is_some(), "model");
        add(self.format.format.is_some(), "format");
        add(self.plot.plot.is_some(), "plot");
        add(self.rpm.rpm, "rpm");
        add(self.bearings.bearings.is_some(), "bearings");
        add(self.torque.torque.is_some(), "torque");
        add(self.drive.drive.is_some(), "drive");
        add(self.generator_torque.generator_torque.is_some(), "generator-torque");
        v
    }

    /// `self` (the subcommand's options, `takes` naming the ones it has)
    /// over `top` (the ones before the subcommand): a top-level option the
    /// subcommand does not take is an error, not silently ignored.
    fn resolve(mut self, top: &AllOpts, cmd: &str, takes: &[&str]) -> Result<Common, String> {
        if let Some(f) = top.given().into_iter().find(|f| !takes.contains(f)) {
            return Err(format!("--{f}: `{cmd}` takes no --{f} (see `drivetrain {cmd} --help`)"));
        }
        let or = |a: &mut Option<_>, b: &Option<_>| {
            if a.is_none() {
                a.clone_from(b)
            }
        };
        or(&mut self.model.model, &top.model.model);
        self.format.format = self.format.format.or(top.format.format);
        or(&mut self.plot.plot, &top.plot.plot);
        self.rpm.rpm |= top.rpm.rpm;
        self.bearings.bearings = self.bearings.bearings.or(top.bearings.bearings);
        self.torque.torque = self.torque.torque.or(top.torque.torque);
        self.drive.drive = self.drive.drive.or(top.drive.drive);
        self.generator_torque.generator_torque = self.generator_torque.generator_torque.or(top.generator_torque.generator_torque);
        Ok(Common {
            model: self.model.model,
            format: self.format.format.unwrap_or(Format::Table),
            plot: self.plot.plot,
            rpm: self.rpm.rpm,
            bearings: self.bearings.bearings.unwrap_or(commands::BearingArg::Roller),
            torque: self.torque.torque,
            drive: self.drive.drive.unwrap_or(commands::fmu::DriveArg::Speed),
            generator_torque: self.generator_torque.generator_torque,
        })
    }
}

/// The flags of [`AllOpts`], for a subcommand that takes them all.
const ALL: &[&str] = &["model", "format", "plot", "rpm", "bearings", "torque", "drive", "generator-torque"];

#[derive(Subcommand)]
enum Command {
    /// Summary of the model; --dump writes it as JSON (a start for a custom model).
    Model {
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        f: FormatOpt,
        #[command(flatten)]
        p: PlotOpt,
        #[command(flatten)]
        d: DriveOpt,
        /// Write the model as JSON (SI units) instead of the summary.
        #[arg(long)]
        dump: bool,
    },
    /// Natural frequencies, damping, log decrements and whirl at one speed.
    Modal {
        #[command(flatten)]
        o: AllOpts,
        /// Input-shaft speed.
        #[arg(long, allow_hyphen_values = true)]
        speed: f64,
        /// Number of modes (lowest by damped frequency).
        #[arg(long, allow_hyphen_values = true, default_value_t = 30)]
        modes: usize,
        /// Eigensolver: shift-invert Arnoldi (fast) or the dense oracle.
        #[arg(long, value_enum, default_value = "arnoldi")]
        solver: commands::SolverArg,
        /// Mode shapes instead of the mode table: per node and DOF (normalised) with the whirl
        /// orbit; a list (1,3,4) picks modes, alone every mode. --plot draws them (default: modes 1-6).
        #[arg(long, value_delimiter = ',', num_args = 0.., value_name = "MODES")]
        shapes: Option<Vec<usize>>,
    },
    /// Campbell diagram over a speed range, with critical speeds.
    Campbell {
        #[command(flatten)]
        o: AllOpts,
        /// A:B:N — N speeds from A to B inclusive [default: 0:1000:101 in rad/s, whatever the unit].
        #[arg(long)]
        speeds: Option<String>,
        /// Number of modes tracked (lowest by damped frequency).
        #[arg(long, allow_hyphen_values = true, default_value_t = 30)]
        modes: usize,
        /// API 684 assessment against the operating speed range MIN:MAX (rpm with --rpm):
        /// amplification factors, separation margins, Level I stability.
        #[arg(long, value_name = "MIN:MAX")]
        api684: Option<String>,
        /// Top of the figure's frequency axis [Hz] (default: the highest mode, +5 %).
        #[arg(long, allow_hyphen_values = true)]
        max_hz: Option<f64>,
        /// TRACK:SPEED — instead of the diagram, the shape of that track's mode at that speed
        /// (rpm with --rpm), followed from the sweep by MAC; --plot draws it.
        #[arg(long, value_name = "TRACK:SPEED")]
        shape: Option<String>,
    },
    /// Static equilibrium under gravity and the input torque: bearing reactions, mesh force, displacements.
    Static {
        #[command(flatten)]
        o: AllOpts,
        /// Input-shaft speed, needed by journal bearings [default: 100 rad/s, whatever the unit].
        #[arg(long, allow_hyphen_values = true)]
        speed: Option<f64>,
    },
    /// Journal bearing coefficients, eccentricity and attitude.
    Bearing {
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        f: FormatOpt,
        #[command(flatten)]
        p: PlotOpt,
        #[command(flatten)]
        r: RpmOpt,
        #[command(flatten)]
        t: TorqueOpt,
        /// Input-shaft speed (the bearing's shaft turns at its speed ratio times this).
        #[arg(long, allow_hyphen_values = true)]
        speed: Option<f64>,
        /// A:B:N speed sweep instead of one speed.
        #[arg(long)]
        speeds: Option<String>,
        /// A load [N] along -y instead of the model's static load.
        #[arg(long, allow_hyphen_values = true)]
        load: Option<f64>,
        /// Only the bearing on this node.
        #[arg(long, allow_hyphen_values = true)]
        node: Option<usize>,
    },
    /// Package the FMI 2.0 Co-Simulation FMU (GearedDrivetrain.fmu).
    Fmu {
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        d: DriveOpt,
        /// Default: <modelIdentifier>.fmu, i.e. GearedDrivetrain.fmu or GearedDrivetrainTorque.fmu.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The cdylib to package (default: libdrivetrain.so beside this executable).
        #[arg(long)]
        library: Option<PathBuf>,
        /// The Windows DLL to package as binaries/win64 (default: drivetrain.dll
        /// beside this executable, if there is one).
        #[arg(long)]
        win64_library: Option<PathBuf>,
        /// Also write modelDescription.xml into this folder.
        #[arg(long)]
        description_dir: Option<PathBuf>,
        /// Package the rotor FMU (TurbineRotor, default NREL5MW_Rotor.fmu)
        /// of this rotor table (JSON, `python -m drivetrain_cosim rotor-table`)
        /// instead of a drivetrain.
        #[arg(long)]
        rotor: Option<PathBuf>,
        /// Package the controller FMU (TurbineController, default
        /// ROSCO_Controller.fmu) with this parameter file (DISCON.IN; the
        /// rotor-performance file it names is packaged beside it) instead of
        /// a drivetrain. Needs --discon-library.
        #[arg(long, requires = "discon_library", conflicts_with = "rotor")]
        controller: Option<PathBuf>,
        /// The controller's DISCON shared library (ROSCO's libdiscon.so).
        #[arg(long, requires = "controller")]
        discon_library: Option<PathBuf>,
        /// A shared object the DISCON library needs that is not a system
        /// library (repeat for each; ROSCO's wheel: rosco.libs/*).
        #[arg(long = "discon-dependency", requires = "controller")]
        discon_dependencies: Vec<PathBuf>,
        /// The DISCON library's licence file, packaged with it.
        #[arg(long, requires = "controller")]
        discon_licence: Option<PathBuf>,
        /// The controller's name in the FMU's description.
        #[arg(long, requires = "controller", default_value = "ROSCO (NREL), NREL-5MW tuning")]
        controller_name: String,
        /// The controller's default sample time [s] (its parameter controller_dt).
        #[arg(long, requires = "controller", default_value_t = 0.01)]
        controller_dt: f64,
    },
    /// The main job: the paper's figures and a report for both bearing kinds.
    Paper {
        #[command(flatten)]
        a: commands::paper::PaperArgs,
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        r: RpmOpt,
        #[command(flatten)]
        t: TorqueOpt,
    },
    /// Time response (Newmark, Cai mesh stiffness) written as CSV.
    Simulate {
        #[command(flatten)]
        a: commands::simulate::SimulateArgs,
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        p: PlotOpt,
        #[command(flatten)]
        r: RpmOpt,
        #[command(flatten)]
        b: BearingsOpt,
        #[command(flatten)]
        t: TorqueOpt,
        #[command(flatten)]
        d: DriveOpt,
        #[command(flatten)]
        g: GeneratorTorqueOpt,
    },
    /// Amplitude spectrum and peak list of a stored time response.
    Spectrum {
        #[command(flatten)]
        a: commands::spectrum::SpectrumArgs,
        #[command(flatten)]
        f: FormatOpt,
        #[command(flatten)]
        p: PlotOpt,
    },
    /// Steady-state unbalance response over speed.
    Unbalance {
        #[command(flatten)]
        o: AllOpts,
        /// A:B:N — N speeds from A to B inclusive [default: 10:1000:100 in rad/s, whatever the unit].
        #[arg(long)]
        speeds: Option<String>,
        /// Nodes to report, comma separated [default: the model's disk, gear and bearing nodes].
        #[arg(long, value_delimiter = ',')]
        nodes: Option<Vec<usize>>,
    },
    /// Frequency response between two points (amplitude, phase), incl. the gear-noise path.
    Frf {
        #[command(flatten)]
        o: AllOpts,
        /// Excitation: NODE:DOF (a unit force [N] or torque [N.m]) or mesh:K (a unit
        /// transmission error [m] of mesh K).
        #[arg(long)]
        input: String,
        /// Response: NODE:DOF (displacement [m] or rotation [rad]) or bearing:NODE:x|y (the
        /// force of the bearing at NODE on its housing [N]).
        #[arg(long)]
        output: String,
        /// Input-shaft speed of the linearisation [default: 100 rad/s, whatever the unit].
        #[arg(long, allow_hyphen_values = true)]
        speed: Option<f64>,
        /// A:B:N — N frequencies [Hz] from A to B inclusive.
        #[arg(long, default_value = "1:1000:1000")]
        freqs: String,
    },
    /// Cai time-varying mesh stiffness, contact ratios and mesh frequency.
    MeshStiffness {
        #[command(flatten)]
        m: ModelOpt,
        #[command(flatten)]
        f: FormatOpt,
        #[command(flatten)]
        p: PlotOpt,
        #[command(flatten)]
        r: RpmOpt,
        /// Input-shaft speed, sets the time axis and mesh frequency [default: 100 rad/s, whatever the unit].
        #[arg(long, allow_hyphen_values = true)]
        speed: Option<f64>,
        /// Which mesh, 1-based in model order.
        #[arg(long, allow_hyphen_values = true, default_value_t = 1)]
        mesh: usize,
        /// Samples per mesh period in the CSV and the plot.
        #[arg(long, allow_hyphen_values = true, default_value_t = 400)]
        samples: usize,
    },
}

fn main() -> ExitCode {
    // Matrices here are small (hundreds of DOFs): threads cost more than they
    // give, and one core is what the performance targets assume.
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    let top = &cli.top;
    let d = AllOpts::default;
    // Each subcommand's own options over the ones before it.
    let resolved = match &cli.command {
        Command::Model { m, f, p, d: dr, .. } => AllOpts { model: m.clone(), format: f.clone(), plot: p.clone(), drive: dr.clone(), ..d() }
            .resolve(top, "model", &["model", "format", "plot", "drive"]),
        Command::Modal { o, .. } => o.clone().resolve(top, "modal", ALL),
        Command::Campbell { o, .. } => o.clone().resolve(top, "campbell", ALL),
        Command::Static { o, .. } => o.clone().resolve(top, "static", ALL),
        Command::Unbalance { o, .. } => o.clone().resolve(top, "unbalance", ALL),
        Command::Frf { o, .. } => o.clone().resolve(top, "frf", ALL),
        Command::Bearing { m, f, p, r, t, .. } => {
            AllOpts { model: m.clone(), format: f.clone(), plot: p.clone(), rpm: r.clone(), torque: t.clone(), ..d() }.resolve(
                top,
                "bearing",
                &["model", "format", "plot", "rpm", "torque"],
            )
        }
        Command::Fmu { m, d: dr, .. } => AllOpts { model: m.clone(), drive: dr.clone(), ..d() }.resolve(top, "fmu", &["model", "drive"]),
        Command::MeshStiffness { m, f, p, r, .. } => {
            AllOpts { model: m.clone(), format: f.clone(), plot: p.clone(), rpm: r.clone(), ..d() }.resolve(
                top,
                "mesh-stiffness",
                &["model", "format", "plot", "rpm"],
            )
        }
        Command::Paper { m, r, t, .. } => {
            AllOpts { model: m.clone(), rpm: r.clone(), torque: t.clone(), ..d() }.resolve(top, "paper", &["model", "rpm", "torque"])
        }
        Command::Simulate { m, p, r, b, t, d: dr, g, .. } => AllOpts {
            model: m.clone(),
            plot: p.clone(),
            rpm: r.clone(),
            bearings: b.clone(),
            torque: t.clone(),
            drive: dr.clone(),
            generator_torque: g.clone(),
            ..d()
        }
        .resolve(top, "simulate", &["model", "plot", "rpm", "bearings", "torque", "drive", "generator-torque"]),
        Command::Spectrum { f, p, .. } => {
            AllOpts { format: f.clone(), plot: p.clone(), ..d() }.resolve(top, "spectrum", &["format", "plot"])
        }
    };
    let c = match resolved {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let c = &c;
    let result = match cli.command {
        Command::Model { dump, .. } => commands::model::run(c, dump),
        Command::Modal { speed, modes, solver, shapes, .. } => commands::modal::run(c, speed, modes, solver, shapes.as_deref()),
        Command::Campbell { speeds, modes, api684, max_hz, shape, .. } => {
            commands::speeds_or(c, speeds.as_deref(), commands::CAMPBELL_SWEEP)
                .and_then(|w| commands::campbell::run(c, &w, modes, api684.as_deref(), max_hz, shape.as_deref()))
        }
        Command::MeshStiffness { speed, mesh, samples, .. } => {
            commands::speed_or(c, "speed", speed, 100.0).and_then(|w| commands::mesh_stiffness::run(c, w, mesh, samples))
        }
        Command::Frf { input, output, speed, freqs, .. } => {
            commands::speed_or(c, "speed", speed, 100.0).and_then(|w| commands::frf::run(c, &input, &output, w, &freqs))
        }
        Command::Static { speed, .. } => commands::speed_or(c, "speed", speed, 100.0).and_then(|w| commands::statics::run(c, w)),
        Command::Simulate { a, .. } => commands::simulate::run(c, &a),
        Command::Paper { a, .. } => commands::paper::run(c, &a),
        Command::Fmu {
            out,
            library,
            controller: Some(discon_in),
            discon_library: Some(discon_library),
            discon_dependencies,
            discon_licence,
            controller_name,
            controller_dt,
            ..
        } => {
            let files = drivetrain::fmi::package::ControllerFiles {
                discon_in: &discon_in,
                library: &discon_library,
                dependencies: &discon_dependencies,
                licence: discon_licence.as_deref(),
                name: &controller_name,
                dt_s: controller_dt,
            };
            commands::fmu::run_controller(&files, out.as_ref(), library.as_ref())
        }
        Command::Fmu { out, library, win64_library, description_dir, rotor: Some(table), .. } => {
            commands::fmu::run_rotor(&table, out.as_ref(), library.as_ref(), win64_library.as_ref(), description_dir.as_ref())
        }
        Command::Fmu { out, library, win64_library, description_dir, rotor: None, .. } => {
            commands::fmu::run(c, c.drive.into(), out.as_ref(), library.as_ref(), win64_library.as_ref(), description_dir.as_ref())
        }
        Command::Spectrum { a, .. } => commands::spectrum::run(c, &a),
        Command::Unbalance { speeds, nodes, .. } => {
            commands::speeds_or(c, speeds.as_deref(), (10.0, 1000.0, 100)).and_then(|w| commands::unbalance::run(c, &w, nodes.as_deref()))
        }
        Command::Bearing { speed, speeds, load, node, .. } => commands::bearing::run(c, speed, speeds.as_deref(), load, node),
    };
    match result {
        Ok(text) => {
            // A reader that stops early (`| head`) closes the pipe: not an
            // error of ours, so exit quietly instead of panicking in print!.
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("error: writing the output: {e}");
                    ExitCode::from(2)
                }
                _ => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
