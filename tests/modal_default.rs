//! Modal analysis of the default model (SPEC §7, §8): solver agreement, the
//! lowest (torsional) mode, and the decoupling of the shafts by a
//! zero-stiffness mesh.

use drivetrain::analysis::modal::{ModalOptions, ModalResult, Solver, Whirl};
use drivetrain::assembly::Assembly;
use drivetrain::model::Model;

fn dense(n: usize) -> ModalOptions {
    ModalOptions { n_modes: n, solver: Solver::Dense }
}

fn freqs(r: &ModalResult) -> Vec<f64> {
    r.modes.iter().map(|m| m.damped_frequency_hz).collect()
}

// The default model's modal analysis runs at 0, 100 and 1000 rad/s and gives
// the 30 requested modes, numbered 1..30, with positive damped and natural
// frequencies in non-decreasing order, and every mode stable and underdamped
// (0 < ζ < 1: bearings and the generator damper dissipate, nothing feeds
// energy in; the generator damper, 50 N·m·s/rad on the small output disk,
// damps one torsional mode near 205 Hz to ζ ≈ 0.31, the rest have ζ < 0.05).
#[test]
fn thirty_modes_at_three_speeds() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    for &w in &[0.0, 100.0, 1000.0] {
        let r = asm.modal(w, &ModalOptions::default()).unwrap();
        println!("Ω={w}: {:?}", freqs(&r).iter().map(|f| (f * 100.0).round() / 100.0).collect::<Vec<_>>());
        println!("   ζ: {:?}", r.modes.iter().map(|m| (m.damping_ratio * 1e4).round() / 1e4).collect::<Vec<_>>());
        println!("   whirl: {:?}", r.modes.iter().map(|m| m.whirl.as_str()).collect::<Vec<_>>());
        assert_eq!(r.modes.len(), 30, "Ω={w}");
        for (i, m) in r.modes.iter().enumerate() {
            assert_eq!(m.number, i + 1);
            assert!(m.damped_frequency_hz > 0.0 && m.natural_frequency_hz >= m.damped_frequency_hz);
            assert!(m.damping_ratio > 0.0 && m.damping_ratio < 1.0, "Ω={w} mode {}: ζ = {}", i + 1, m.damping_ratio);
            if m.damping_ratio > 0.05 {
                assert_eq!(m.whirl, Whirl::Torsional, "Ω={w} mode {}: heavily damped but not torsional", i + 1);
            }
            if i > 0 {
                assert!(m.damped_frequency_hz >= r.modes[i - 1].damped_frequency_hz);
            }
        }
        assert!(r.modes[0].damped_frequency_hz > 30.0);
    }
}

// Shift-invert Arnoldi against the dense oracle at 100 rad/s (and 0, 1000): damped
// frequencies of the first 30 modes to 1e-9 relative (the SPEC §7 agreement;
// Ritz residual tolerance 1e-12), damping ratios to 1e-6 absolute, and the
// same whirl labels.
#[test]
fn arnoldi_agrees_with_dense() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    for w in [100.0, 0.0, 1000.0] {
        let a = asm.modal(w, &ModalOptions { n_modes: 30, solver: Solver::Arnoldi }).unwrap();
        let d = asm.modal(w, &dense(30)).unwrap();
        assert_eq!(a.modes.len(), 30);
        assert_eq!(d.modes.len(), 30);
        let mut worst: f64 = 0.0;
        for (x, y) in a.modes.iter().zip(&d.modes) {
            let e = (x.damped_frequency_hz - y.damped_frequency_hz).abs() / y.damped_frequency_hz;
            worst = worst.max(e);
            assert!(e < 1e-9, "mode {}: Arnoldi {} vs dense {}", x.number, x.damped_frequency_hz, y.damped_frequency_hz);
            assert!((x.damping_ratio - y.damping_ratio).abs() < 1e-6, "mode {}: ζ {} vs {}", x.number, x.damping_ratio, y.damping_ratio);
            assert!((x.natural_frequency_hz - y.natural_frequency_hz).abs() < 1e-9 * y.natural_frequency_hz);
            assert_eq!(x.whirl, y.whirl, "mode {}", x.number);
        }
        println!("Ω={w}: worst relative frequency difference {worst:.3e}");
    }
}

// The lowest mode (SPEC §8): torsional, ≈ 37.3 Hz with θz carrying ≈ 74 % of
// the modal kinetic energy, just below the output shaft's 1x line at 100 rad/s
// (2.5·100/2π = 39.79 Hz). Tolerances: 0.1 Hz and 0.01 on the fraction (the
// SPEC quotes three and two digits), and strictly below 39.8 Hz.
#[test]
fn lowest_mode_is_torsional_below_output_line() {
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let r = asm.modal(100.0, &ModalOptions::default()).unwrap();
    let m = &r.modes[0];
    println!(
        "lowest: {:.4} Hz, {:?}, torsional fraction {:.4}, ζ {:.3e}",
        m.damped_frequency_hz, m.whirl, m.torsional_energy_fraction, m.damping_ratio
    );
    assert_eq!(m.whirl, Whirl::Torsional);
    assert!(m.torsional_energy_fraction > 0.5);
    assert!((m.torsional_energy_fraction - 0.74).abs() < 0.01);
    assert!((m.damped_frequency_hz - 37.3).abs() < 0.1);
    assert!(m.damped_frequency_hz < 2.5 * 100.0 / (2.0 * std::f64::consts::PI));
    assert!(m.damped_frequency_hz < 39.8);
}

/// One shaft of the default model alone, with its bodies, bearings and
/// torsional supports, nodes renumbered from 1, no meshes or unbalances.
fn shaft_alone(model: &Model, shaft: usize) -> Model {
    let topo = model.validate().unwrap();
    let (first, last) = topo.shaft_nodes[shaft];
    let on = |n: usize| n >= first && n <= last;
    let re = |n: usize| n - first + 1;
    let mut m = model.clone();
    m.name = format!("shaft {} alone", shaft + 1);
    m.input_node = 1;
    m.shafts = vec![model.shafts[shaft].clone()];
    m.disks = model.disks.iter().filter(|d| on(d.node)).map(|d| drivetrain::model::Disk { node: re(d.node), ..*d }).collect();
    m.gears = model.gears.iter().filter(|g| on(g.node)).map(|g| drivetrain::model::Gear { node: re(g.node), ..*g }).collect();
    m.bearings = model.bearings.iter().filter(|b| on(b.node)).map(|b| drivetrain::model::Bearing { node: re(b.node), ..*b }).collect();
    m.torsional_supports = model
        .torsional_supports
        .iter()
        .filter(|t| on(t.node))
        .map(|t| drivetrain::model::TorsionalSupport { node: re(t.node), ..*t })
        .collect();
    m.meshes = vec![];
    m.unbalances = vec![];
    m.generator_node = model.generator_node.filter(|&n| on(n)).map(re);
    m
}

// A zero-stiffness mesh decouples the shafts: the decoupled model's spectrum
// is the union of the two shafts' spectra, each shaft modelled alone. Shaft 1
// alone runs at Ω; shaft 2 alone is its own input shaft (η = +1) while in the
// two-shaft model it spins at η₂Ω = −2.5Ω, so it is analysed at −2.5Ω (at
// Ω = 0 both at 0). Shaft 1's free torsional rigid-body mode (no generator on
// it once decoupled) is dropped by the |λ| < 0.1 rad/s rule in both models.
// For the 30 lowest modes at Ω = 0, 100, 1000 rad/s, with both solvers:
// damped frequency to 1e-8 relative and ζ to 1e-6 (the same matrices, so only
// solver round-off), the mode lives entirely on the shaft it was matched to
// (energy share > 1 − 1e-9), the torsional energy share agrees (1e-6), and for
// lateral modes the whirl index agrees at Ω ≠ 0 (it is measured against each
// shaft's actual spin sgn(η_s Ω), which for shaft 2 is the same −2.5Ω in the
// coupled model and alone).
#[test]
fn zero_stiffness_mesh_decouples_shafts() {
    let model = Model::paper_default();
    let mut dec = model.clone();
    dec.meshes[0].constant_stiffness_n_m = Some(0.0);
    let asm = Assembly::new(&dec).unwrap();
    assert_eq!(asm.topology.speed_ratio, vec![1.0, -2.5]);
    let s1 = Assembly::new(&shaft_alone(&model, 0)).unwrap();
    let s2 = Assembly::new(&shaft_alone(&model, 1)).unwrap();
    assert_eq!(s1.n_dof + s2.n_dof, asm.n_dof);
    assert_eq!(s2.model.torsional_supports[0].node, 28);
    assert_eq!(s2.model.gears[0].node, 6);
    for solver in [Solver::Arnoldi, Solver::Dense] {
        let opts = ModalOptions { n_modes: 30, solver };
        for &w in &[0.0, 100.0, 1000.0] {
            let d = asm.modal(w, &opts).unwrap();
            let a = s1.modal(w, &opts).unwrap();
            let b = s2.modal(-2.5 * w, &opts).unwrap();
            let mut union: Vec<(usize, &drivetrain::analysis::modal::Mode)> =
                a.modes.iter().map(|m| (0, m)).chain(b.modes.iter().map(|m| (1, m))).collect();
            union.sort_by(|x, y| x.1.damped_frequency_hz.partial_cmp(&y.1.damped_frequency_hz).unwrap());
            assert_eq!(d.modes.len(), 30);
            let mut worst: f64 = 0.0;
            for (md, (shaft, mu)) in d.modes.iter().zip(&union) {
                let e = (md.damped_frequency_hz - mu.damped_frequency_hz).abs() / mu.damped_frequency_hz;
                worst = worst.max(e);
                let ctx = format!("{solver:?} Ω={w} mode {} ({:.4} Hz, shaft {})", md.number, md.damped_frequency_hz, shaft + 1);
                assert!(e < 1e-8, "{ctx}: alone {}", mu.damped_frequency_hz);
                assert!((md.damping_ratio - mu.damping_ratio).abs() < 1e-6, "{ctx}: ζ {} vs {}", md.damping_ratio, mu.damping_ratio);
                // Degenerate pairs at Ω = 0 mix freely between the two copies, but
                // every mode still lives on one shaft.
                assert!(md.shaft_energy_fraction[*shaft] > 1.0 - 1e-9, "{ctx}: energy shares {:?}", md.shaft_energy_fraction);
                if w != 0.0 {
                    assert!((md.torsional_energy_fraction - mu.torsional_energy_fraction).abs() < 1e-6, "{ctx}: torsional share");
                    // A torsional mode has no x, y content, so its whirl index is
                    // a ratio of round-off (SPEC §7 tests torsion first).
                    if md.torsional_energy_fraction < 0.5 {
                        assert!(
                            (md.whirl_index - mu.whirl_index).abs() < 1e-6,
                            "{ctx}: whirl index {} vs {}",
                            md.whirl_index,
                            mu.whirl_index
                        );
                    }
                }
            }
            println!(
                "{solver:?} Ω={w}: worst rel diff {worst:.2e}; shaft-1 modes in first 30: {}, lowest {:.4} Hz",
                union.iter().take(30).filter(|(s, _)| *s == 0).count(),
                d.modes[0].damped_frequency_hz,
            );
            // The rigid torsion of shaft 1 is a double eigenvalue λ = 0 of the
            // decoupled model and of shaft 1 alone (|λ| far below 0.1 rad/s),
            // absent from shaft 2 alone (generator spring) and the coupled model.
            let rigid = |x: &Assembly, sp: f64| {
                x.eigenpairs_at(&drivetrain::assembly::OperatingPoint::roller(sp), &opts)
                    .unwrap()
                    .iter()
                    .filter(|p| p.lambda.norm() < 0.1)
                    .count()
            };
            assert_eq!(rigid(&asm, w), 2, "{solver:?} Ω={w}: decoupled rigid modes");
            assert_eq!(rigid(&s1, w), 2, "{solver:?} Ω={w}: shaft 1 rigid modes");
            assert_eq!(rigid(&s2, -2.5 * w), 0);
            assert!(d.modes[0].damped_frequency_hz > 50.0);
        }
    }
}
