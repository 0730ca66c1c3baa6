//! The `drivetrain` binary end to end: outputs parse, carry units, plots are
//! written, and bad input fails with a message naming the argument.

use serde_json::Value;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drivetrain")).args(args).output().expect("binary runs")
}

fn ok_json(args: &[&str]) -> Value {
    let out = run(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("drivetrain-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn dump_round_trips_to_the_default_model() {
    let out = run(&["model", "--dump"]);
    assert!(out.status.success());
    let m = drivetrain::model::Model::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    assert_eq!(m, drivetrain::model::Model::paper_default());
    // And a dumped file is accepted back with --model.
    let p = tmp("dumped.json");
    std::fs::write(&p, &out.stdout).unwrap();
    let v = ok_json(&["model", "--format", "json", "--model", p.to_str().unwrap()]);
    assert_eq!(v["dofs"], 280);
}

#[test]
fn mesh_stiffness_json_reports_the_required_fields() {
    let v = ok_json(&["mesh-stiffness", "--format", "json"]);
    for k in [
        "k_peak_n_per_m",
        "k_mean_n_per_m",
        "k_min_n_per_m",
        "k_max_n_per_m",
        "mesh_frequency_hz",
        "contact_ratio_transverse",
        "contact_ratio_overlap",
        "contact_ratio_total",
    ] {
        assert!(v[k].is_f64(), "missing {k}");
    }
    assert!((v["mesh_frequency_hz"].as_f64().unwrap() - 795.7747).abs() < 1e-3);
    let (kmin, kmean, kmax) =
        (v["k_min_n_per_m"].as_f64().unwrap(), v["k_mean_n_per_m"].as_f64().unwrap(), v["k_max_n_per_m"].as_f64().unwrap());
    assert!(kmin < kmean && kmean < kmax);
}

#[test]
fn mesh_stiffness_csv_covers_two_periods_with_units() {
    let out = run(&["mesh-stiffness", "--format", "csv", "--samples", "50"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,driver_angle_rad,contact_position_m,k_total_n_per_m,k_pair1_n_per_m,k_pair2_n_per_m,k_pair3_n_per_m"
    );
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 101);
    let t_end = rows.last().unwrap()[0];
    assert!((t_end - 2.0 / 795.7747154594767).abs() < 1e-12);
    // Periodic: the first and last samples are two periods apart.
    assert!((rows[0][3] - rows[100][3]).abs() < 1e-6 * rows[0][3]);
}

#[test]
fn modal_json_and_rpm_agree() {
    let a = ok_json(&["modal", "--speed", "100", "--format", "json"]);
    let b = ok_json(&["modal", "--speed", &format!("{}", 100.0 * 60.0 / (2.0 * std::f64::consts::PI)), "--rpm", "--format", "json"]);
    let modes = a["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 30);
    // The CLI prints the library's modes (tests/modal_default.rs checks
    // those against the dense oracle and ROSS): the JSON equals a direct
    // call, every mode to 1e-12; the lowest is SPEC §7's 37.3 Hz torsional
    // mode (stated to 0.1 Hz, so ±0.05).
    let asm = drivetrain::assembly::Assembly::new(&drivetrain::model::Model::paper_default()).unwrap();
    let lib = asm.modal(100.0, &drivetrain::analysis::modal::ModalOptions::default()).unwrap();
    assert_eq!(lib.modes.len(), modes.len());
    for (m, l) in modes.iter().zip(&lib.modes) {
        let f = m["damped_frequency_hz"].as_f64().unwrap();
        assert!((f - l.damped_frequency_hz).abs() <= 1e-12 * l.damped_frequency_hz, "CLI {f} Hz vs library {} Hz", l.damped_frequency_hz);
    }
    let f1 = modes[0]["damped_frequency_hz"].as_f64().unwrap();
    assert!((f1 - 37.3).abs() < 0.05, "{f1}");
    assert_eq!(modes[0]["whirl"], "torsional");
    let g1 = b["modes"][0]["damped_frequency_hz"].as_f64().unwrap();
    assert!((f1 - g1).abs() < 1e-9 * f1);
}

#[test]
fn campbell_csv_and_plots() {
    let png = tmp("campbell.png");
    let svg = tmp("mesh.svg");
    let out = run(&["campbell", "--speeds", "0:300:4", "--modes", "8", "--format", "csv", "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("speed_rad_s,speed_rpm,track,damped_frequency_hz,"));
    assert_eq!(text.lines().count(), 1 + 4 * 8);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 20_000, "a real figure, not an empty canvas");
    let out = run(&["mesh-stiffness", "--plot", svg.to_str().unwrap()]);
    assert!(out.status.success());
    let s = std::fs::read_to_string(&svg).unwrap();
    // Engineering units: a mesh stiffness of ~3e8 N/m is drawn in N/µm.
    assert!(s.contains("<svg") && s.contains("Mesh stiffness [N/µm]") && s.contains("Time [ms]"));
}

#[test]
fn campbell_json_lists_lines_and_critical_speeds() {
    let v = ok_json(&["campbell", "--speeds", "0:400:9", "--modes", "6", "--format", "json"]);
    let lines: Vec<&str> = v["lines"].as_array().unwrap().iter().map(|l| l["name"].as_str().unwrap()).collect();
    assert_eq!(lines, vec!["1x input", "1x output", "mesh"]);
    let cs = v["critical_speeds"].as_array().unwrap();
    assert!(!cs.is_empty());
    for c in cs {
        // A crossing lies on its line: f = order·Ω/2π.
        let order = v["lines"].as_array().unwrap().iter().find(|l| l["name"] == c["line"]).unwrap()["order"].as_f64().unwrap();
        let w = c["speed_rad_s"].as_f64().unwrap();
        assert!((c["frequency_hz"].as_f64().unwrap() - order * w / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
    }
}

#[test]
fn bad_arguments_fail_with_a_message() {
    for (args, needle) in [
        (vec!["campbell", "--speeds", "0:100"], "--speeds"),
        (vec!["campbell", "--speeds", "0:100:0"], "--speeds"),
        (vec!["modal", "--speed", "100", "--modes", "0"], "--modes"),
        (vec!["modal", "--speed", "100", "--model", "/nonexistent/model.json"], "/nonexistent/model.json"),
        (vec!["mesh-stiffness", "--mesh", "2"], "--mesh = 2"),
        (vec!["mesh-stiffness", "--plot", "/tmp/x.jpg"], ".png or .svg"),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn invalid_model_file_names_field_and_value() {
    let mut v: Value = serde_json::from_str(drivetrain::model::DEFAULT_MODEL_JSON).unwrap();
    v["disks"][0]["outer_diameter_m"] = Value::from(-0.25);
    let p = tmp("bad.json");
    std::fs::write(&p, v.to_string()).unwrap();
    let out = run(&["modal", "--speed", "0", "--model", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("disks[0].outer_diameter_m") && err.contains("-0.25"), "{err}");
}

#[test]
fn static_json_balances_the_weight() {
    let v = ok_json(&["static", "--torque", "100", "--bearings", "journal", "--format", "json"]);
    let b = v["bearings"].as_array().unwrap();
    assert_eq!(b.len(), 4);
    let sum: f64 = b.iter().map(|x| x["reaction_y_n"].as_f64().unwrap()).sum();
    let w = v["weight_n"].as_f64().unwrap();
    assert!((sum - w).abs() < 1e-6 * w, "{sum} vs {w}");
    assert!(b.iter().all(|x| x["eccentricity_ratio"].as_f64().unwrap() > 0.0));
    let f = v["meshes"][0]["force_n"].as_f64().unwrap();
    assert!((f - 1638.4).abs() < 0.1, "{f}");
}

#[test]
fn bearing_command_given_load_and_sweep() {
    // Friswell Example 5.5.1 through the CLI needs its own bearing; here the
    // default bearing under a typed load, one speed and a sweep with a plot.
    let v = ok_json(&["bearing", "--speed", "100", "--load", "500", "--node", "3", "--format", "json"]);
    let s = &v["states"][0];
    assert_eq!(s["node"], 3);
    assert!((s["load_n"].as_f64().unwrap() - 500.0).abs() < 1e-9);
    let eps = s["eccentricity_ratio"].as_f64().unwrap();
    assert!(eps > 0.0 && eps < 0.95);
    let png = tmp("bearing.png");
    let out = run(&["bearing", "--speeds", "50:500:10", "--node", "27", "--format", "csv", "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8(out.stdout).unwrap().lines().count(), 11);
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    // Outside the theory: refused, naming the node and the value.
    let out = run(&["bearing", "--speed", "0", "--node", "3"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("node 3") && err.contains("0 rad/s"), "{err}");
    let out = run(&["bearing", "--speed", "1", "--load", "5000", "--node", "3"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("node 3") && err.contains("eccentricity ratio"), "{err}");
}

#[test]
fn journal_campbell_reports_instability_and_skips() {
    let v = ok_json(&["campbell", "--bearings", "journal", "--speeds", "0:600:7", "--modes", "10", "--format", "json"]);
    assert_eq!(v["bearings"], "journal");
    assert_eq!(v["skipped_speeds"][0]["speed_rad_s"], 0.0);
    let onset = v["instability_onset"]["speed_rad_s"].as_f64().unwrap();
    assert!(onset > 200.0 && onset <= 400.0, "{onset}");
    let out = run(&["campbell", "--bearings", "journal", "--speeds", "0:600:7", "--modes", "10"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Onset of instability") && text.contains("skipped 0.000 rad/s"), "{text}");
    // A fine sweep locates the onset by interpolation between stable and unstable points.
    let v = ok_json(&["campbell", "--bearings", "journal", "--speeds", "250:350:11", "--modes", "8", "--format", "json"]);
    assert_eq!(v["instability_onset"]["unstable_from_first_point"], false);
}

/// The paper report's sentences come from the run's own numbers (issue 14):
/// on a model whose torsional support is 16× stiffer the roller diagram's
/// lowest mode is no longer the default's 37.3 Hz torsional one, and the
/// report must say what this sweep found, which `modal` confirms.
#[test]
fn paper_report_sentences_follow_the_model() {
    let mut m = drivetrain::model::Model::paper_default();
    for t in &mut m.torsional_supports {
        t.stiffness_n_m_rad *= 16.0;
    }
    let p = tmp("stiff_support.json");
    std::fs::write(&p, serde_json::to_string(&m).unwrap()).unwrap();
    let out_dir = tmp("paper_stiff");
    let out = run(&["--model", p.to_str().unwrap(), "paper", "--t-end", "0.05", "--keep-last", "0.04", "--out", out_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    let modal = ok_json(&["--model", p.to_str().unwrap(), "modal", "--speed", "0", "--format", "json"]);
    let f0 = modal["modes"][0]["damped_frequency_hz"].as_f64().expect("lowest mode");
    let want = format!("roller: the lowest mode is {f0:.2} Hz");
    assert!(report.contains(&want), "report lacks {want:?}:\n{report}");
    assert!(!report.contains("37.3 Hz torsional"), "a fixed sentence survived:\n{report}");
    assert!(report.contains("journal/roller:"), "no derived roller/journal comparison:\n{report}");
}

/// The paper report's mesh sidebands, critical-speed sentence and mesh
/// harmonics (issue 11, item 15), against the model's own numbers: the
/// sideband columns sit at f_m ± f_in and f_m ± f_out of the default
/// model, every line is read at a 1.25 Hz resolution and the mesh line
/// agrees with the spectrum CSV's bins; the sentence names the crossing
/// the library's Campbell sweep finds nearest 100 rad/s; a peak on the 5x
/// mesh line is named as such.
#[test]
fn paper_report_sidebands_critical_speed_and_harmonics() {
    use drivetrain::analysis::campbell::linspace;
    use drivetrain::analysis::modal::ModalOptions;
    use drivetrain::assembly::{Assembly, OperatingPoint};
    use drivetrain::elements::bearing::BearingKind;
    let asm = Assembly::new(&drivetrain::model::Model::paper_default()).unwrap();
    let speed = 100.0;
    let f1 = speed / (2.0 * std::f64::consts::PI);
    let f2 = asm.topology.speed_ratio[1].abs() * f1;
    let fm = asm.meshes[0].geometry.mesh_frequency_hz(speed);
    let out_dir = tmp("paper_sidebands");
    let o = out_dir.to_str().unwrap();
    let args = ["paper", "--reduced", "--t-end", "1", "--keep-last", "0.8", "--speeds", "0:200:21", "--out", o];
    let out = run(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    let df = 1.0 / 0.8;

    // Sideband columns at the model's frequencies, amplitudes in m.
    let section = report.split("## Mesh sidebands").nth(1).expect("sideband section").split("\n## ").next().unwrap();
    for (name, f) in [("f_m", fm), ("f_m − f_in", fm - f1), ("f_m + f_in", fm + f1), ("f_m − f_out", fm - f2), ("f_m + f_out", fm + f2)]
    {
        let col = format!("{name} = {f:.3} Hz [m]");
        assert!(section.contains(&col), "no column {col:?}:\n{section}");
    }
    let rows: Vec<Vec<&str>> = section
        .lines()
        .filter(|l| l.starts_with("| roller | node") || l.starts_with("| journal | node"))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), 16, "8 displacement outputs per bearing kind:\n{section}");
    let num = |c: &str| c.trim_end_matches(" †").parse::<f64>().unwrap_or_else(|_| panic!("not an amplitude: {c:?}"));
    for r in &rows {
        assert_eq!(r.len(), 9, "{r:?}");
        assert!(!r[2].contains('†') && num(r[2]) > 0.0, "the mesh line is a peak: {r:?}");
        for c in &r[3..7] {
            assert!(num(c) >= 0.0, "{r:?}");
        }
        // The ratio cells are the sidebands over the mesh line.
        if r[7] != "–" {
            let lo: f64 = r[7].split(" / ").next().unwrap().parse().unwrap();
            assert!((lo - num(r[3]) / num(r[2])).abs() <= 0.01 * lo.abs() + 1e-12, "{r:?}");
        }
    }
    // The mesh amplitude is the Hann-interpolated peak: at least the
    // largest bin beside f_m, at most the window's scalloping loss above it.
    let csv = std::fs::read_to_string(out_dir.join("spectrum_roller.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = head.iter().position(|h| *h == "node34_x_m").unwrap();
    let bin_max = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect::<Vec<_>>())
        .filter(|v| (v[0] - fm).abs() <= df)
        .map(|v| v[col])
        .fold(0.0, f64::max);
    let table = num(rows.iter().find(|r| r[0] == "roller" && r[1] == "node34_x_m").unwrap()[2]);
    assert!(table >= 0.999 * bin_max && table <= 1.19 * bin_max, "mesh line {table} against bins up to {bin_max}");

    // The critical-speed sentence names the crossing nearest the operating speed.
    let camp = asm
        .campbell_at(&OperatingPoint::new(0.0, 100.0, BearingKind::Roller), &linspace(0.0, 200.0, 21), &ModalOptions::default())
        .unwrap();
    let near = camp.critical_speeds.iter().min_by(|a, b| (a.speed_rad_s - speed).abs().total_cmp(&(b.speed_rad_s - speed).abs())).unwrap();
    // The default case sits on a mesh-line crossing (README, reduced order).
    assert!(near.line == "mesh" && (near.speed_rad_s / speed - 1.0).abs() <= 0.005, "{near:?}");
    let want = format!("roller bearings: 100 rad/s sits on a critical speed: the mesh line crosses track {} ", near.track);
    assert!(report.contains(&want), "report lacks {want:?}:\n{report}");
    assert!(report.contains(&format!("at {:.3} rad/s", near.speed_rad_s)), "no crossing speed in:\n{report}");
    assert!(report.contains("journal bearings: 100 rad/s "), "no sentence for the journal case:\n{report}");

    // Every listed peak on 5x mesh is named so, and there is one.
    let peaks = report.split("## Spectral peaks").nth(1).unwrap().split("\n## ").next().unwrap();
    let on_5x: Vec<&str> = peaks
        .lines()
        .filter(|l| l.split('|').nth(3).and_then(|f| f.trim().parse::<f64>().ok()).is_some_and(|f| (f - 5.0 * fm).abs() <= 2.0 * df))
        .collect();
    assert!(!on_5x.is_empty(), "no peak near 5 f_m = {:.1} Hz to check:\n{peaks}", 5.0 * fm);
    for l in on_5x {
        assert!(l.trim_end().ends_with("| 5x mesh |"), "{l}");
    }
}

/// No input panics the CLI (issue 14): every subcommand over a table of
/// degenerate arguments exits with code 2 and an `error:` line, never 101.
/// The first two once indexed an empty stored window (`--plot` after a run
/// shorter than one step, or a `--keep-last` shorter than one step).
#[test]
fn degenerate_arguments_exit_2_with_a_message() {
    let (csv, png) = (tmp("degenerate.csv"), tmp("degenerate.png"));
    let (csv, png) = (csv.to_str().unwrap(), png.to_str().unwrap());
    let empty = tmp("empty.csv");
    std::fs::write(&empty, "time_s,node1_x_m\n").unwrap();
    let one = tmp("one_row.csv");
    std::fs::write(&one, "time_s,node1_x_m\n0,1\n").unwrap();
    // A rotor table whose pitch grid does not increase.
    let bad_rotor = tmp("bad_rotor.json");
    std::fs::write(
        &bad_rotor,
        r#"{"name":"x","source":"test","radius_m":63,"air_density_kg_m3":1.225,"tsr":[0,1],"pitch_rad":[0,0],"ct":[0,0,0,0],"cq":[0,0,0,0]}"#,
    )
    .unwrap();
    let paper_out = tmp("paper_degenerate");
    let po = paper_out.to_str().unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["simulate", "--speed", "100", "--t-end", "1e-7", "--out", csv, "--plot", png],
        vec!["simulate", "--speed", "100", "--t-end", "0.01", "--keep-last", "1e-9", "--out", csv, "--plot", png],
        vec!["simulate", "--speed", "100", "--dt", "0", "--out", csv],
        vec!["simulate", "--speed", "100", "--t-end", "inf", "--out", csv],
        vec!["simulate", "--speed", "100", "--t-end", "0.001", "--nodes", "999", "--out", csv],
        vec!["simulate", "--speed", "100", "--t-end", "0.001", "--modes", "0", "--out", csv],
        vec!["simulate", "--speed", "100", "--t-end", "0.001", "--out", csv, "--plot", "x.xyz"],
        vec!["simulate", "--speed", "100", "--t-end", "0.001", "--out", "/nonexistent-dir/a.csv"],
        vec!["paper", "--t-end", "0", "--out", po],
        vec!["paper", "--dt", "0", "--out", po],
        vec!["paper", "--keep-last", "1e-9", "--out", po],
        vec!["paper", "--speed", "0", "--t-end", "0.01", "--keep-last", "0.005", "--out", po],
        vec!["model", "--model", "/nonexistent.json"],
        vec!["modal", "--speed", "nan"],
        vec!["modal", "--speed", "100", "--modes", "0"],
        vec!["campbell", "--speeds", "0:0:0"],
        vec!["campbell", "--speeds", "0:100:2", "--modes", "0"],
        vec!["static", "--speed", "inf"],
        vec!["bearing", "--speed", "0", "--load", "100"],
        vec!["bearing", "--speed", "100", "--load", "0"],
        vec!["bearing", "--speed", "100", "--load", "100", "--node", "999"],
        vec!["unbalance", "--speeds", "5:1:0"],
        vec!["unbalance", "--speeds", "10:20:3", "--nodes", "0"],
        vec!["mesh-stiffness", "--samples", "0"],
        vec!["mesh-stiffness", "--speed", "0"],
        vec!["spectrum", "/nonexistent.csv"],
        vec!["spectrum", empty.to_str().unwrap()],
        vec!["spectrum", one.to_str().unwrap()],
        vec!["fmu", "--out", "/nonexistent-dir/x.fmu"],
        vec!["fmu", "--out", "/tmp/cli_bad_dll.fmu", "--win64-library", "/nonexistent/drivetrain.dll"],
        vec!["fmu", "--rotor", "/nonexistent/rotor_table.json", "--out", "/tmp/cli_bad_rotor.fmu"],
        vec!["fmu", "--rotor", bad_rotor.to_str().unwrap(), "--out", "/tmp/cli_bad_rotor.fmu"],
    ];
    for args in &cases {
        let out = run(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: exit {:?}, stderr: {err}", out.status.code());
        assert!(err.contains("error:") && !err.contains("panicked"), "{args:?}: stderr {err:?}");
    }
}

// Issue 11 items 3–6: a closed pipe ends the output quietly; a default is a
// physical quantity whatever unit the user types; negative values parse
// without `=`; misuse is named, not silently accepted.
#[test]
fn closed_pipe_exits_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_drivetrain"))
        .args(["campbell", "--speeds", "0:1000:21", "--format", "csv"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read one byte, then close our end, as `| head -c 1` does.
    let mut first = [0u8; 1];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn defaults_keep_their_physical_value_with_rpm() {
    let a = ok_json(&["campbell", "--speeds", "0:1000:3", "--format", "json"]);
    let b = ok_json(&["--rpm", "campbell", "--format", "json"]);
    let w = b["speeds_rad_s"].as_array().unwrap();
    assert_eq!((w.len(), w[w.len() - 1].as_f64().unwrap()), (101, 1000.0), "campbell --rpm default sweep is 0..1000 rad/s");
    assert_eq!(a["speeds_rad_s"][2].as_f64().unwrap(), 1000.0);
    for cmd in ["static", "mesh-stiffness"] {
        let v = ok_json(&["--rpm", cmd, "--format", "json"]);
        assert_eq!(v["speed_rad_s"].as_f64().unwrap(), 100.0, "{cmd} --rpm default speed");
    }
    // A typed value is read in rpm.
    let v = ok_json(&["--rpm", "static", "--speed", "60", "--format", "json"]);
    assert!((v["speed_rad_s"].as_f64().unwrap() - 2.0 * std::f64::consts::PI).abs() < 1e-12);
}

#[test]
fn negative_values_parse_without_equals() {
    let csv = tmp("negdt.csv");
    let out = run(&["simulate", "--speed", "100", "--dt", "-1e-5", "--out", csv.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("--dt") && err.contains("must be finite and > 0"), "{err}");
    let v = ok_json(&["modal", "--speed", "-1e2", "--modes", "2", "--format", "json"]);
    assert_eq!(v["speed_rad_s"].as_f64().unwrap(), -100.0);
    let out = run(&["bearing", "--speed", "100", "--load", "-5"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("unexpected argument"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn misuse_is_named() {
    let csv = tmp("misuse.csv");
    let out = run(&["simulate", "--speed", "100", "--dt", "1e-4", "--t-end", "0.005", "--keep-last", "1", "--out", csv.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // 1/(795.8 Hz · 1e-4 s) = 12.6 steps per mesh period.
    assert!(err.contains("12.6 steps per period of the mesh 23-34"), "{err}");
    assert!(err.contains("--keep-last 1 s exceeds --t-end 0.005 s"), "{err}");
    // Default output nodes: the model's disk, gear and bearing nodes.
    let header = std::fs::read_to_string(&csv).unwrap().lines().next().unwrap().to_string();
    for n in [1, 3, 23, 27, 30, 34, 54, 56] {
        assert!(header.contains(&format!("node{n}_x_m")), "{header}");
    }
    let png = tmp("noplot.png");
    for cmd in [vec!["fmu"], vec!["paper"]] {
        let mut args = cmd.clone();
        args.extend(["--plot", png.to_str().unwrap()]);
        let out = run(&args);
        // Not a flag of theirs: refused by name, not ignored.
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("'--plot'"), "{args:?}");
    }
}

#[test]
fn frf_command_reports_units_and_refuses_bad_points() {
    let v = ok_json(&["frf", "--input", "mesh:1", "--output", "bearing:3:y", "--freqs", "100:800:3", "--format", "json"]);
    assert_eq!(v["unit"], "N/m");
    assert_eq!(v["points"].as_array().unwrap().len(), 3);
    let v = ok_json(&["frf", "--input", "1:theta_z", "--output", "56:theta_z", "--freqs", "37:38:2", "--format", "json"]);
    assert_eq!(v["unit"], "rad/N.m");
    for (args, needle) in [
        (vec!["frf", "--input", "1:z", "--output", "56:y"], "--input: DOF \"z\""),
        (vec!["frf", "--input", "mesh:2", "--output", "56:y"], "meshes 1..=1"),
        (vec!["frf", "--input", "1:x", "--output", "bearing:4:y"], "no bearing at node 4"),
        (vec!["frf", "--input", "1:x", "--output", "56:y", "--freqs", "1:2"], "--freqs"),
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn campbell_frequency_window() {
    let png = tmp("camp400.png");
    let out = run(&["campbell", "--speeds", "0:1000:11", "--max-hz", "400", "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let out = run(&["campbell", "--speeds", "0:1000:11", "--max-hz", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-hz 0"));
}

/// `modal --shapes`: one shape per chosen mode, every node, the reference
/// DOF 1 at phase 0, the same modes as the table; `--plot` draws them;
/// `campbell --shape` gives a track's shape at a speed (issue 11 item 7).
#[test]
fn mode_shapes_per_node_and_drawn() {
    let v = ok_json(&["modal", "--speed", "100", "--shapes", "1,3", "--format", "json"]);
    let table = ok_json(&["modal", "--speed", "100", "--format", "json"]);
    let shapes = v.as_array().unwrap();
    assert_eq!(shapes.len(), 2);
    for (s, k) in shapes.iter().zip([1, 3]) {
        assert_eq!(s["mode"], k);
        assert_eq!(s["damped_frequency_hz"], table["modes"][k - 1]["damped_frequency_hz"]);
        let nodes = s["nodes"].as_array().unwrap();
        assert_eq!(nodes.len(), 56);
        let r = &nodes[s["reference_node"].as_u64().unwrap() as usize - 1][s["reference_dof"].as_str().unwrap()];
        assert_eq!((r["re"].as_f64(), r["im"].as_f64()), (Some(1.0), Some(0.0)));
    }
    let out = run(&["modal", "--speed", "100", "--shapes", "2", "--format", "csv"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 1 + 56);
    assert!(text.lines().next().unwrap().contains("orbit_semi_major"));
    let png = tmp("shapes.png");
    let out = run(&["modal", "--speed", "100", "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    for bad in ["0", "31"] {
        let out = run(&["modal", "--speed", "100", "--shapes", bad]);
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("--shapes {bad}")));
    }
    // Track 1 at a sweep speed is the modal solve's mode there.
    let c = ok_json(&["campbell", "--speeds", "0:200:5", "--shape", "1:100", "--format", "json"]);
    let f = c[0]["damped_frequency_hz"].as_f64().unwrap();
    assert!((f - table["modes"][0]["damped_frequency_hz"].as_f64().unwrap()).abs() < 1e-9, "{f}");
    let out = run(&["campbell", "--speeds", "0:200:5", "--shape", "99:100"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("track 99"));
}

/// `static --plot` (deflection lines, reactions, gear tilt) and `model
/// --plot` (the model to scale) draw figures; the static JSON names the
/// gear tilt, mismatch and K_Hβ of each mesh (issue 11 items 9, 10).
#[test]
fn static_and_model_figures() {
    for (cmd, name) in [(vec!["static", "--torque", "100"], "static.png"), (vec!["model"], "model.png"), (vec!["static"], "static.svg")] {
        let p = tmp(name);
        let mut args = cmd.clone();
        args.extend(["--plot", p.to_str().unwrap()]);
        let out = run(&args);
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(std::fs::metadata(&p).unwrap().len() > 10_000, "{args:?}");
    }
    let svg = std::fs::read_to_string(tmp("static.svg")).unwrap();
    assert!(svg.contains("Deflection [µm]") && svg.contains("node 3: "), "engineering units and reaction labels");
    let v = ok_json(&["static", "--torque", "100", "--format", "json"]);
    let m = &v["meshes"][0];
    for k in ["driver_tilt_rad", "driven_tilt_rad", "misalignment_rad", "face_mismatch_m", "face_load_factor"] {
        assert!(!m[k].is_null(), "{k}");
    }
}

/// A subcommand's --help lists only the options that do something for it
/// (issue 11 item 6), and the same option before the subcommand is taken
/// when the subcommand has it, refused by name when it does not.
#[test]
fn each_subcommand_lists_only_its_options() {
    let help = |cmd: &str| String::from_utf8(run(&[cmd, "--help"]).stdout).unwrap();
    let (spectrum, fmu, paper, modal) = (help("spectrum"), help("fmu"), help("paper"), help("modal"));
    for absent in ["--bearings", "--torque", "--drive", "--rpm", "--model"] {
        assert!(!spectrum.contains(absent), "spectrum lists {absent}");
    }
    for absent in ["--format", "--plot", "--bearings", "--rpm"] {
        assert!(!fmu.contains(absent), "fmu lists {absent}");
    }
    for absent in ["--plot", "--bearings", "--drive", "--format"] {
        assert!(!paper.contains(absent), "paper lists {absent}");
    }
    for present in ["--model", "--format", "--plot", "--rpm", "--bearings", "--torque", "--drive", "--generator-torque", "--shapes"] {
        assert!(modal.contains(present), "modal lacks {present}");
    }
    let out = run(&["--bearings", "journal", "mesh-stiffness"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bearings: `mesh-stiffness` takes no --bearings"));
    // Before or after the subcommand: the same result; after wins over before.
    let a = ok_json(&["--torque", "100", "static", "--format", "json"]);
    let b = ok_json(&["static", "--torque", "100", "--format", "json"]);
    let c = ok_json(&["--torque", "5", "static", "--torque", "100", "--format", "json"]);
    assert_eq!(a, b);
    assert_eq!(b, c);
}
