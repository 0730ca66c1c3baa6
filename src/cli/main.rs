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
    about = "Finite-element analyses of a multi-shaft helical-geared drivetrain (SI units; speeds in rad/s unless --rpm)"
)]
struct Cli {
    #[command(flatten)]
    common: Common,
    #[command(subcommand)]
    command: Command,
}

/// Options every subcommand takes.
#[derive(Args, Clone)]
pub struct Common {
    /// Model file (JSON, SI units); default: the embedded paper model.
    #[arg(long, global = true, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Output format on stdout.
    #[arg(long, global = true, value_enum, default_value = "table")]
    format: Format,
    /// Also draw a figure (.png or .svg).
    #[arg(long, global = true, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Speeds on the command line are in rpm instead of rad/s.
    #[arg(long, global = true)]
    rpm: bool,
    /// Bearing description used for all bearings.
    #[arg(long, global = true, value_enum, default_value = "roller")]
    bearings: commands::BearingArg,
    /// Input torque on the input node [N.m] (static load; journal coefficients; mesh flank).
    /// Default 0, except `paper`: 100.
    #[arg(long, global = true, allow_negative_numbers = true)]
    torque: Option<f64>,
    /// speed: the paper's rig, the input speed imposed and the torque reacted by the
    /// generator support (`fmu`: GearedDrivetrain); torque: the generator node's support
    /// removed, the train turns freely between --torque and --generator-torque (statics hold
    /// the generator node; modal gives the free-free modes; `fmu`: GearedDrivetrainTorque).
    #[arg(long, global = true, value_enum, default_value = "speed")]
    drive: commands::fmu::DriveArg,
    /// Torque drive: generator torque [N.m], positive braking (default: the torque that
    /// balances --torque, T/|η_g|, so the speed holds).
    #[arg(long, global = true, allow_negative_numbers = true)]
    generator_torque: Option<f64>,
}

#[derive(Subcommand)]
enum Command {
    /// Summary of the model; --dump writes it as JSON (a start for a custom model).
    Model {
        #[arg(long)]
        dump: bool,
    },
    /// Natural frequencies, damping, log decrements and whirl at one speed.
    Modal {
        /// Input-shaft speed.
        #[arg(long, allow_negative_numbers = true)]
        speed: f64,
        /// Number of modes (lowest by damped frequency).
        #[arg(long, default_value_t = 30)]
        modes: usize,
        /// Eigensolver: shift-invert Arnoldi (fast) or the dense oracle.
        #[arg(long, value_enum, default_value = "arnoldi")]
        solver: commands::SolverArg,
    },
    /// Campbell diagram over a speed range, with critical speeds.
    Campbell {
        /// A:B:N — N speeds from A to B inclusive.
        #[arg(long, default_value = "0:1000:101")]
        speeds: String,
        #[arg(long, default_value_t = 30)]
        modes: usize,
    },
    /// Static equilibrium under gravity and the input torque: bearing reactions, mesh force, displacements.
    Static {
        /// Input-shaft speed (needed by journal bearings).
        #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
        speed: f64,
    },
    /// Journal bearing coefficients, eccentricity and attitude.
    Bearing {
        /// Input-shaft speed (the bearing's shaft turns at its speed ratio times this).
        #[arg(long, allow_negative_numbers = true)]
        speed: Option<f64>,
        /// A:B:N speed sweep instead of one speed.
        #[arg(long)]
        speeds: Option<String>,
        /// A load [N] along -y instead of the model's static load.
        #[arg(long)]
        load: Option<f64>,
        /// Only the bearing on this node.
        #[arg(long)]
        node: Option<usize>,
    },
    /// Package the FMI 2.0 Co-Simulation FMU (GearedDrivetrain.fmu).
    Fmu {
        /// Default: <modelIdentifier>.fmu, i.e. GearedDrivetrain.fmu or GearedDrivetrainTorque.fmu.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The cdylib to package (default: libdrivetrain.so beside this executable).
        #[arg(long)]
        library: Option<PathBuf>,
        /// Also write modelDescription.xml into this folder.
        #[arg(long)]
        description_dir: Option<PathBuf>,
    },
    /// The main job: the paper's figures and a report for both bearing kinds.
    Paper(commands::paper::PaperArgs),
    /// Time response (Newmark, Cai mesh stiffness) written as CSV.
    Simulate(commands::simulate::SimulateArgs),
    /// Amplitude spectrum and peak list of a stored time response.
    Spectrum(commands::spectrum::SpectrumArgs),
    /// Steady-state unbalance response over speed.
    Unbalance {
        #[arg(long, default_value = "10:1000:100")]
        speeds: String,
        /// Nodes to report, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,23,34,56")]
        nodes: Vec<usize>,
    },
    /// Cai time-varying mesh stiffness, contact ratios and mesh frequency.
    MeshStiffness {
        /// Input-shaft speed (sets the time axis and mesh frequency).
        #[arg(long, default_value_t = 100.0)]
        speed: f64,
        /// Which mesh, 1-based in model order.
        #[arg(long, default_value_t = 1)]
        mesh: usize,
        /// Samples per mesh period in the CSV and the plot.
        #[arg(long, default_value_t = 400)]
        samples: usize,
    },
}

fn main() -> ExitCode {
    // Matrices here are small (hundreds of DOFs): threads cost more than they
    // give, and one core is what the performance targets assume.
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model { dump } => commands::model::run(&cli.common, dump),
        Command::Modal { speed, modes, solver } => commands::modal::run(&cli.common, speed, modes, solver),
        Command::Campbell { speeds, modes } => commands::campbell::run(&cli.common, &speeds, modes),
        Command::MeshStiffness { speed, mesh, samples } => commands::mesh_stiffness::run(&cli.common, speed, mesh, samples),
        Command::Static { speed } => commands::statics::run(&cli.common, speed),
        Command::Simulate(a) => commands::simulate::run(&cli.common, &a),
        Command::Paper(a) => commands::paper::run(&cli.common, &a),
        Command::Fmu { out, library, description_dir } => {
            commands::fmu::run(&cli.common, cli.common.drive.into(), out.as_ref(), library.as_ref(), description_dir.as_ref())
        }
        Command::Spectrum(a) => commands::spectrum::run(&cli.common, &a),
        Command::Unbalance { speeds, nodes } => commands::unbalance::run(&cli.common, &speeds, &nodes),
        Command::Bearing { speed, speeds, load, node } => commands::bearing::run(&cli.common, speed, speeds.as_deref(), load, node),
    };
    match result {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
