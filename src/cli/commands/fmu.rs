//! `drivetrain fmu [--drive speed|torque] [--out FILE]`: packages the FMU of
//! the chosen drive from the release cdylib beside this executable, and
//! writes the generated modelDescription.xml into `--description-dir` too.

use super::load_model;
use crate::Common;
use drivetrain::fmi::package::write_fmu;
use drivetrain::fmi::variables::model_identifier;
use drivetrain::model::Drive;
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
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let lib = match library {
        Some(p) => p.clone(),
        None => exe.with_file_name("libdrivetrain.so"),
    };
    // The Windows DLL: as given, else the one scripts/build-fmu leaves
    // beside this executable, else none (a Linux-only FMU, said so).
    let dll = win64.cloned().or_else(|| Some(exe.with_file_name("drivetrain.dll")).filter(|p| p.is_file()));
    let out = out.cloned().unwrap_or_else(|| PathBuf::from(format!("{}.fmu", model_identifier(drive))));
    let xml = write_fmu(&out, &lib, dll.as_deref(), &model, drive)?;
    let mut note = String::new();
    if let Some(dir) = description_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let p = dir.join("modelDescription.xml");
        std::fs::write(&p, &xml).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        note = format!(", {}", p.display());
    }
    let platforms = match &dll {
        Some(d) => format!("linux64 {}, win64 {}", lib.display(), d.display()),
        None => format!("linux64 {}; no win64 DLL (scripts/build-fmu builds one)", lib.display()),
    };
    Ok(format!("wrote {} ({} drive; {platforms}){note}\n", out.display(), drive.name()))
}
