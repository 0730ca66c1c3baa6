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
    description_dir: Option<&PathBuf>,
) -> Result<String, String> {
    let model = load_model(c)?;
    let lib = match library {
        Some(p) => p.clone(),
        None => std::env::current_exe().map_err(|e| e.to_string())?.with_file_name("libdrivetrain.so"),
    };
    let out = out.cloned().unwrap_or_else(|| PathBuf::from(format!("{}.fmu", model_identifier(drive))));
    let xml = write_fmu(&out, &lib, &model, drive)?;
    let mut note = String::new();
    if let Some(dir) = description_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let p = dir.join("modelDescription.xml");
        std::fs::write(&p, &xml).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        note = format!(", {}", p.display());
    }
    Ok(format!("wrote {} ({} drive, library {}){note}\n", out.display(), drive.name(), lib.display()))
}
