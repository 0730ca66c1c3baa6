//! `drivetrain fmu --out FILE`: packages GearedDrivetrain.fmu from the
//! release cdylib beside this executable, and writes the generated
//! modelDescription.xml into `--description-dir` too.

use super::load_model;
use crate::Common;
use drivetrain::fmi::package::write_fmu;
use std::path::PathBuf;

pub fn run(c: &Common, out: &PathBuf, library: Option<&PathBuf>, description_dir: Option<&PathBuf>) -> Result<String, String> {
    let model = load_model(c)?;
    let lib = match library {
        Some(p) => p.clone(),
        None => std::env::current_exe().map_err(|e| e.to_string())?.with_file_name("libdrivetrain.so"),
    };
    let xml = write_fmu(out, &lib, &model)?;
    let mut note = String::new();
    if let Some(dir) = description_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let p = dir.join("modelDescription.xml");
        std::fs::write(&p, &xml).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        note = format!(", {}", p.display());
    }
    Ok(format!("wrote {} (library {}){note}\n", out.display(), lib.display()))
}
