//! `drivetrain fmu [--drive speed|torque] [--out FILE]`: packages the FMU of
//! the chosen drive from the release cdylib beside this executable, and
//! writes the generated modelDescription.xml into `--description-dir` too;
//! `drivetrain fmu --rotor TABLE` packages the rotor FMU from the same
//! library.

use super::load_model;
use crate::Common;
use drivetrain::fmi::package::{write_fmu, write_rotor_fmu};
use drivetrain::fmi::variables::model_identifier;
use drivetrain::model::Drive;
use drivetrain::rotor::RotorTable;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum DriveArg {
    Speed,
    Torque,
}

impl From<DriveArg> for Drive {
    fn from(d: DriveArg) -> Drive {
        match d {
            DriveArg::Speed => Drive::Speed,
            DriveArg::Torque => Drive::Torque,
        }
    }
}

pub fn run(
    c: &Common,
    drive: Drive,
    out: Option<&PathBuf>,
    library: Option<&PathBuf>,
    win64: Option<&PathBuf>,
    description_dir: Option<&PathBuf>,
) -> Result<String, String> {
    let model = load_model(c)?;
    let (lib, dll) = libraries(library, win64)?;
    let out = out.cloned().unwrap_or_else(|| PathBuf::from(format!("{}.fmu", model_identifier(drive))));
    let xml = write_fmu(&out, &lib, dll.as_deref(), &model, drive)?;
    let note = description(description_dir, &xml)?;
    Ok(format!("wrote {} ({} drive; {}){note}\n", out.display(), drive.name(), platforms(&lib, dll.as_deref())))
}

/// `drivetrain fmu --rotor TABLE`: the rotor FMU of a rotor table.
pub fn run_rotor(
    table: &PathBuf,
    out: Option<&PathBuf>,
    library: Option<&PathBuf>,
    win64: Option<&PathBuf>,
    description_dir: Option<&PathBuf>,
) -> Result<String, String> {
    let text = std::fs::read_to_string(table).map_err(|e| format!("cannot read the rotor table {}: {e}", table.display()))?;
    let rotor: RotorTable = serde_json::from_str(&text).map_err(|e| format!("rotor table {}: {e}", table.display()))?;
    let (lib, dll) = libraries(library, win64)?;
    let out = out.cloned().unwrap_or_else(|| PathBuf::from("NREL5MW_Rotor.fmu"));
    let xml = write_rotor_fmu(&out, &lib, dll.as_deref(), &rotor).map_err(|e| format!("rotor table {}: {e}", table.display()))?;
    let note = description(description_dir, &xml)?;
    Ok(format!("wrote {} (rotor {}; {}){note}\n", out.display(), rotor.name, platforms(&lib, dll.as_deref())))
}

/// The controller FMU (Linux only: the DISCON library is a Linux shared object).
pub fn run_controller(
    files: &drivetrain::fmi::package::ControllerFiles,
    out: Option<&PathBuf>,
    library: Option<&PathBuf>,
) -> Result<String, String> {
    let (lib, _) = libraries(library, None)?;
    let out = out.cloned().unwrap_or_else(|| PathBuf::from("ROSCO_Controller.fmu"));
    drivetrain::fmi::package::write_controller_fmu(&out, &lib, files)?;
    Ok(format!(
        "wrote {} (controller {}; linux64 {} only: the DISCON library is a Linux shared object)\n",
        out.display(),
        files.name,
        lib.display()
    ))
}

/// The Linux library (as given, else beside this executable) and the
/// Windows DLL: as given, else the one scripts/build-fmu leaves beside this
/// executable, else none (a Linux-only FMU, said so).
fn libraries(library: Option<&PathBuf>, win64: Option<&PathBuf>) -> Result<(PathBuf, Option<PathBuf>), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let lib = library.cloned().unwrap_or_else(|| exe.with_file_name("libdrivetrain.so"));
    let dll = win64.cloned().or_else(|| Some(exe.with_file_name("drivetrain.dll")).filter(|p| p.is_file()));
    Ok((lib, dll))
}

fn platforms(lib: &std::path::Path, dll: Option<&std::path::Path>) -> String {
    match dll {
        Some(d) => format!("linux64 {}, win64 {}", lib.display(), d.display()),
        None => format!("linux64 {}; no win64 DLL (scripts/build-fmu builds one)", lib.display()),
    }
}

/// Writes modelDescription.xml into `dir` if given; the note for the output line.
fn description(dir: Option<&PathBuf>, xml: &str) -> Result<String, String> {
    let Some(dir) = dir else { return Ok(String::new()) };
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let p = dir.join("modelDescription.xml");
    std::fs::write(&p, xml).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    Ok(format!(", {}", p.display()))
}
