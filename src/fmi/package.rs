//! Packages the FMU: binaries/linux64/GearedDrivetrain.so (and, when built,
//! binaries/win64/GearedDrivetrain.dll), the generated modelDescription.xml,
//! the model as a resource and an HTML page.

use super::variables::{model_identifier, Causality, ControllerManifest, VariableTable, CONTROLLER_RESOURCE, ROTOR_RESOURCE};
use super::xml::model_description;
use crate::model::{Drive, Model};
use crate::rotor::RotorTable;
use std::io::Write;
use std::path::Path;

/// Writes `out` (.fmu) for `drive` from the cdylib at `library` (Linux),
/// the Windows DLL at `win64` if given, and `model`.
pub fn write_fmu(out: &Path, library: &Path, win64: Option<&Path>, model: &Model, drive: Drive) -> Result<String, String> {
    model.validate().map_err(|e| e.to_string())?;
    // A model the drive refuses is refused here, not at the user's first run.
    let driven = model.for_drive(drive).map_err(|e| format!("{} drive: {e}", drive.name()))?;
    let with_step;
    let model = if model.newmark_step_s.is_some() {
        model
    } else {
        // No step in the model: the step rule's at the rated (else 100 rad/s)
        // input speed, recorded in the packaged model and the start value.
        with_step = Model { newmark_step_s: Some(rule_step(&driven)?), ..model.clone() };
        &with_step
    };
    let table = VariableTable::for_model(model, drive);
    let id = model_identifier(drive);
    let xml = model_description(&table, &model.name);
    let doc = documentation(&table, model, id);
    write_archive(out, id, &xml, (library, win64), &[("resources/model.json", model.to_json_pretty().into_bytes())], &doc)?;
    Ok(xml)
}

/// Writes the rotor FMU `out` for `rotor` (its table as resources/rotor.json)
/// from the same libraries as the drivetrain's.
pub fn write_rotor_fmu(out: &Path, library: &Path, win64: Option<&Path>, rotor: &RotorTable) -> Result<String, String> {
    rotor.validate()?;
    let table = VariableTable::for_rotor(rotor);
    let id = table.model_identifier();
    let xml = model_description(&table, &rotor.name);
    let json = serde_json::to_vec(rotor).map_err(|e| e.to_string())?;
    let doc = format!(
        r#"<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;padding:.2em .5em;text-align:left}}</style></head>
<body><h1>{id} — FMI 2.0 Co-Simulation</h1>
<p>Quasi-steady aerodynamic rotor: torque 1/2 &rho; &pi; R<sup>3</sup> C<sub>q</sub> v<sup>2</sup> and thrust 1/2 &rho; &pi; R<sup>2</sup> C<sub>t</sub> v<sup>2</sup>,
bilinear in tip-speed ratio and pitch on the packaged table: <b>{}</b> (<code>resources/{ROTOR_RESOURCE}</code>), R = {} m,
{} tip-speed ratios &times; {} pitch angles; {}. Outside the table its edge values hold and <code>clamped_samples</code> counts the points.
Every output depends directly on the inputs.</p>
<h2>Variables (SI units)</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>type</th><th>unit</th><th>description</th></tr>
{}</table>
</body></html>
"#,
        esc(&rotor.name),
        rotor.radius_m,
        rotor.tsr.len(),
        rotor.pitch_rad.len(),
        esc(&rotor.source),
        variable_rows(&table)
    );
    write_archive(out, id, &xml, (library, win64), &[(&format!("resources/{ROTOR_RESOURCE}"), json)], &doc)?;
    Ok(xml)
}

/// What the controller FMU packages besides the FMI library.
pub struct ControllerFiles<'a> {
    /// The controller's parameter file (DISCON.IN); the rotor-performance
    /// file it names (PerfFileName, relative to it) goes beside it.
    pub discon_in: &'a Path,
    /// The DISCON shared library (Linux x86-64).
    pub library: &'a Path,
    /// Shared objects it needs that a Linux system does not have.
    pub dependencies: &'a [std::path::PathBuf],
    /// The library's licence, shipped as resources/discon/LICENSE.
    pub licence: Option<&'a Path>,
    /// What the controller is (shown in the description).
    pub name: &'a str,
    pub dt_s: f64,
}

/// The value of a ROSCO input line `VALUE  ! KEYWORD - comment` (or
/// OpenFAST's `VALUE  KEYWORD  - comment`).
pub fn discon_value(text: &str, keyword: &str) -> Option<String> {
    text.lines().find_map(|l| {
        let mut t = l.split_whitespace();
        let v = t.next()?;
        let k = match t.next()? {
            "!" => t.next()?,
            k => k.trim_start_matches('!'),
        };
        (k == keyword).then(|| v.trim_matches('"').to_string())
    })
}

/// Writes the controller FMU `out` (Linux only: the DISCON library is a
/// Linux shared object) from the FMI library `library` and `files`.
pub fn write_controller_fmu(out: &Path, library: &Path, files: &ControllerFiles) -> Result<String, String> {
    let read = |p: &Path, what: &str| std::fs::read(p).map_err(|e| format!("cannot read {what} {}: {e}", p.display()));
    let discon = read(files.discon_in, "the controller parameter file")?;
    let text = String::from_utf8_lossy(&discon);
    let eff_text = discon_value(&text, "VS_GenEff").ok_or_else(|| format!("{}: no VS_GenEff line", files.discon_in.display()))?;
    let eff_pct: f64 = eff_text.parse().map_err(|_| format!("{}: VS_GenEff = {eff_text:?} is not a number", files.discon_in.display()))?;
    if !(eff_pct > 0.0 && eff_pct <= 100.0) {
        return Err(format!("{}: VS_GenEff = {eff_pct} % must lie in (0, 100]", files.discon_in.display()));
    }
    if !(files.dt_s.is_finite() && files.dt_s > 0.0) {
        return Err(format!("controller dt = {} s must be finite and > 0", files.dt_s));
    }
    let mut resources: Vec<(String, Vec<u8>)> = vec![("resources/DISCON.IN".into(), discon.clone())];
    if let Some(perf) = discon_value(&text, "PerfFileName") {
        let p = Path::new(&perf);
        if p.is_absolute() || p.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            return Err(format!(
                "{}: PerfFileName {perf:?} must be a path below the file's folder to be packaged",
                files.discon_in.display()
            ));
        }
        let src = files.discon_in.parent().unwrap_or(Path::new(".")).join(p);
        resources.push((format!("resources/{perf}"), read(&src, "the rotor-performance file")?));
    }
    let name_of = |p: &Path| p.file_name().map(|n| n.to_string_lossy().to_string()).ok_or_else(|| format!("{}: no file name", p.display()));
    let lib_name = format!("discon/{}", name_of(files.library)?);
    resources.push((format!("resources/{lib_name}"), read(files.library, "the DISCON library")?));
    let mut deps = Vec::new();
    for d in files.dependencies {
        let n = format!("discon/libs/{}", name_of(d)?);
        resources.push((format!("resources/{n}"), read(d, "a DISCON library dependency")?));
        deps.push(n);
    }
    if let Some(l) = files.licence {
        resources.push(("resources/discon/LICENSE".into(), read(l, "the controller's licence")?));
    }
    let manifest = ControllerManifest {
        name: files.name.to_string(),
        library: lib_name,
        dependencies: deps,
        discon_file: "DISCON.IN".into(),
        generator_efficiency: eff_pct / 100.0,
        dt_s: files.dt_s,
    };
    resources.push((format!("resources/{CONTROLLER_RESOURCE}"), serde_json::to_vec_pretty(&manifest).map_err(|e| e.to_string())?));
    let table = VariableTable::for_controller(&manifest);
    let id = table.model_identifier();
    let xml = model_description(&table, &manifest.name);
    let doc = format!(
        r#"<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;padding:.2em .5em;text-align:left}}</style></head>
<body><h1>{id} — FMI 2.0 Co-Simulation</h1>
<p>Wind-turbine controller: <b>{}</b>, the Bladed-style DISCON library <code>resources/{}</code> called through the avrSWAP array once per
<code>controller_dt</code> (default {} s) with the parameter file <code>resources/DISCON.IN</code>. The inputs are sampled at the start of a
communication step and the commands are its outputs after the step (one step of computation delay); before the first step the commands are the
measured values. A communication step must be a whole multiple of <code>controller_dt</code>. Each instance loads its own copy of the library in a
temporary folder (its output files go there), removed at fmi2FreeInstance. No FMU state. Linux x86-64 only. Licence of the library:
<code>resources/discon/LICENSE</code>.</p>
<h2>Variables (SI units)</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>type</th><th>unit</th><th>description</th></tr>
{}</table>
</body></html>
"#,
        esc(&manifest.name),
        esc(&manifest.library),
        manifest.dt_s,
        variable_rows(&table)
    );
    let refs: Vec<(&str, Vec<u8>)> = resources.iter().map(|(n, d)| (n.as_str(), d.clone())).collect();
    write_archive(out, id, &xml, (library, None), &refs, &doc)?;
    Ok(xml)
}

/// The .fmu archive: modelDescription.xml, the Linux library (and the
/// Windows DLL) under the modelIdentifier, the resources and the page.
fn write_archive(
    out: &Path,
    id: &str,
    xml: &str,
    (library, win64): (&Path, Option<&Path>),
    resources: &[(&str, Vec<u8>)],
    doc: &str,
) -> Result<(), String> {
    let so = std::fs::read(library)
        .map_err(|e| format!("cannot read the FMU library {}: {e} (build it with `cargo build --release`)", library.display()))?;
    let dll = match win64 {
        Some(p) => {
            Some(std::fs::read(p).map_err(|e| format!("cannot read the Windows DLL {}: {e} (scripts/build-fmu builds it)", p.display()))?)
        }
        None => None,
    };
    let file = std::fs::File::create(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let io = |e: zip::result::ZipError| format!("writing {}: {e}", out.display());
    let mut put = |name: &str, data: &[u8]| -> Result<(), String> {
        zip.start_file(name, opts).map_err(io)?;
        zip.write_all(data).map_err(|e| format!("writing {}: {e}", out.display()))
    };
    put("modelDescription.xml", xml.as_bytes())?;
    put(&format!("binaries/linux64/{id}.so"), &so)?;
    if let Some(dll) = &dll {
        put(&format!("binaries/win64/{id}.dll"), dll)?;
    }
    for (name, data) in resources {
        put(name, data)?;
    }
    put("documentation/index.html", doc.as_bytes())?;
    zip.finish().map_err(io)?;
    Ok(())
}

/// The step rule's internal step for `model` (in its drive) at its rated
/// input speed, or 100 rad/s, roller bearings, no torque
/// ([`crate::analysis::step_rule`]).
pub fn rule_step(model: &Model) -> Result<f64, String> {
    use crate::analysis::step_rule::DEFAULT_TOLERANCE;
    use crate::assembly::{Assembly, OperatingPoint};
    use crate::elements::bearing::BearingKind;
    let asm = Assembly::new(model).map_err(|e| e.to_string())?;
    let op = OperatingPoint::new(model.rated_input_speed_rad_s.unwrap_or(100.0), 0.0, BearingKind::Roller);
    asm.default_time_step(&op, DEFAULT_TOLERANCE).map(|r| r.step_s).map_err(|e| format!("newmark_step_s from the step rule: {e}"))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One HTML table row per variable.
fn variable_rows(table: &VariableTable) -> String {
    let mut rows = String::new();
    for v in &table.variables {
        rows += &format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(&v.name),
            v.vr,
            v.causality.as_str(),
            v.type_name(),
            v.unit.unwrap_or("-"),
            esc(&v.description)
        );
    }
    rows
}

fn documentation(table: &VariableTable, model: &Model, id: &str) -> String {
    let rows = variable_rows(table);
    let n_out = table.variables.iter().filter(|v| v.causality == Causality::Output).count();
    format!(
        r#"<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;padding:.2em .5em;text-align:left}}</style></head>
<body><h1>{id} — FMI 2.0 Co-Simulation, {} drive</h1>
<p>Finite-element model of a multi-shaft helical-geared drivetrain: Timoshenko shafts (5 DOF per node), rigid disks, roller or short journal bearings,
a helical mesh with Cai's time-varying stiffness, integrated internally by Newmark average acceleration at <code>newmark_step</code>.
Packaged model: <b>{}</b> (<code>resources/model.json</code>), {} shafts, {} bearings, {} meshes.</p>
<h2>How to use it</h2>
<ul>
<li>Set parameters before <code>fmi2ExitInitializationMode</code>; inputs {} at any communication point: they are held over a step.</li>
<li>Any communication step size: it is split into internal steps of <code>newmark_step</code> (plus one exact remainder step when it is not a multiple).</li>
<li>The start is the static equilibrium plus the steady unbalance response (<code>start_at_equilibrium</code>), or rest.</li>
<li>The 796 Hz mesh content cannot be seen at a 5 ms step: <code>mesh.force_rms</code>, <code>mesh.force_max</code> and <code>bearing_n*.r_max</code> summarise the internal steps of each communication step.</li>
<li>Get/set and serialise FMU state are supported; many instances per process.</li>
</ul>
<h2>Variables ({} in all, {n_out} outputs; SI units)</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>type</th><th>unit</th><th>description</th></tr>
{rows}</table>
</body></html>
"#,
        table.drive.name(),
        esc(&model.name),
        model.shafts.len(),
        model.bearings.len(),
        model.meshes.len(),
        match table.drive {
            Drive::Speed => "<code>input_speed</code> [rad/s] and <code>input_torque</code> [N.m] (reacted by the generator support)",
            Drive::Torque => "<code>rotor_torque</code> [N.m] (driving) and <code>generator_torque</code> [N.m] (braking); the train turns freely and <code>rotor_speed</code>, <code>generator_speed</code> come out",
        },
        table.variables.len()
    )
}

#[cfg(test)]
mod tests {
    use super::discon_value;

    #[test]
    fn discon_values_in_roscos_and_openfasts_layouts() {
        let text = "1                   ! LoggingLevel\t\t- 0: write no debug files\n\
                    94.40000            ! VS_GenEff\t\t\t- Generator efficiency [%]\n\
                    \"Cp_Ct_Cq.NREL5MW.txt\"      ! PerfFileName      - File containing rotor performance tables\n\
                    0.0125   DT   - OpenFAST style\n\
                    !94.4 ! VS_Commented\n";
        assert_eq!(discon_value(text, "VS_GenEff").as_deref(), Some("94.40000"));
        assert_eq!(discon_value(text, "PerfFileName").as_deref(), Some("Cp_Ct_Cq.NREL5MW.txt"));
        assert_eq!(discon_value(text, "DT").as_deref(), Some("0.0125"));
        assert_eq!(discon_value(text, "LoggingLevel").as_deref(), Some("1"));
        assert_eq!(discon_value(text, "VS_Missing"), None);
        // the keyword must be the line's second token: a comment naming it is no value
        assert_eq!(discon_value("0.5 ! other - see VS_GenEff\n", "VS_GenEff"), None);
    }
}
