//! Every subcommand on the planetary models (issue 13): the Lin & Parker
//! file (lumped nodes only, no shaft) and the planetary 5 MW example run or
//! refuse with a message, never panic; figures are written.

use std::process::Command;

fn run(model: &str, args: &[&str]) -> (i32, String, String) {
    let path = format!("{}/models/{model}", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_drivetrain")).arg("--model").arg(path).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn subcommands_run_on_planetary_models() {
    let dir = std::env::temp_dir().join(format!("planetary_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = |name: &str| dir.join(name).to_string_lossy().into_owned();
    for model in ["lin_parker_1999_n3.json", "nrel5mw_planetary.json"] {
        let cases: Vec<Vec<String>> = vec![
            vec!["model".into(), "--plot".into(), f("model.png")],
            vec!["static".into(), "--torque".into(), "1000".into()],
            vec!["modal".into(), "--speed".into(), "10".into(), "--modes".into(), "10".into()],
            vec!["modal".into(), "--speed".into(), "10".into(), "--shapes".into(), "1,2".into(), "--plot".into(), f("shapes.png")],
            vec!["campbell".into(), "--speeds".into(), "0:20:3".into(), "--modes".into(), "10".into(), "--plot".into(), f("campbell.png")],
            vec!["simulate".into(), "--speed".into(), "10".into(), "--t-end".into(), "0.002".into(), "--out".into(), f("sim.csv")],
            vec!["frf".into(), "--input".into(), "2:x".into(), "--output".into(), "2:x".into(), "--plot".into(), f("frf.png")],
        ];
        for args in cases {
            let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
            let (code, _, err) = run(model, &a);
            assert_eq!(code, 0, "{model} {a:?}: {err}");
        }
        let (_, table, _) = run(model, &["static", "--torque", "1000"]);
        assert!(table.contains("Planetary stages at carrier angle 0"), "{model}: {table}");
    }
    // Refusals with a reason, not a panic.
    let (code, _, err) = run("lin_parker_1999_n3.json", &["static", "--plot", &f("static.png")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no shafts"), "{err}");
    // The reduced integrator follows the meshes' backlash, and reports its
    // error against the full order.
    let (code, out, err) =
        run("nrel5mw_planetary.json", &["simulate", "--speed", "1", "--t-end", "0.2", "--reduced", "--out", &f("r.csv")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Reduced against full order"), "{out}");
    // The unbalance response through a stage: the 5 MW example with a hub unbalance.
    let text = std::fs::read_to_string(format!("{}/models/nrel5mw_planetary.json", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut m = drivetrain::model::Model::from_json(&text).unwrap();
    m.unbalances = vec![drivetrain::model::Unbalance { node: 1, magnitude_kg_m: 10.0, phase_rad: 0.0 }];
    let path = dir.join("unbalanced.json");
    std::fs::write(&path, serde_json::to_string(&m).unwrap()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_drivetrain"))
        .args(["--model", path.to_str().unwrap(), "unbalance", "--speeds", "0.5:2:16", "--nodes", "3,7", "--plot", &f("unbalance.png")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for name in ["model.png", "shapes.png", "campbell.png", "frf.png", "unbalance.png"] {
        assert!(std::fs::metadata(dir.join(name)).unwrap().len() > 10_000, "{name}");
    }
}
