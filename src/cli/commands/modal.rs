//! `drivetrain modal`: the modes at one speed.

use super::{json, load, operating_point, speed_arg, SolverArg, RPM_PER_RAD_S};
use crate::output::{exact, num, Format, Table};
use crate::Common;
use drivetrain::analysis::modal::ModalOptions;

pub fn run(c: &Common, speed: f64, n_modes: usize, solver: SolverArg) -> Result<String, String> {
    let asm = load(c)?;
    let w = speed_arg(c, "speed", speed)?;
    if n_modes == 0 {
        return Err("--modes = 0: ask for at least one mode".into());
    }
    let res = asm.modal_at(&operating_point(c, w)?, &ModalOptions { n_modes, solver: solver.into() })?;
    if c.plot.is_some() {
        return Err("modal has no plot; use `campbell --plot`".into());
    }
    if c.format == Format::Json {
        return Ok(json(&res));
    }
    let shafts: Vec<String> = asm.model.shafts.iter().map(|s| format!("energy_fraction_{}", s.name)).collect();
    let mut head =
        vec!["mode", "damped_freq_hz", "natural_freq_hz", "damping_ratio", "log_dec", "whirl", "whirl_index", "torsional_energy_fraction"];
    head.extend(shafts.iter().map(|s| s.as_str()));
    let mut t = Table::new(&head);
    // CSV keeps every digit; the table rounds for reading.
    let csv = c.format == Format::Csv;
    let f = |v: f64, d: usize| if csv { exact(v) } else { num(v, d) };
    let e = |v: f64| if csv { exact(v) } else { format!("{v:.3e}") };
    for m in &res.modes {
        let mut row = vec![
            m.number.to_string(),
            f(m.damped_frequency_hz, 4),
            f(m.natural_frequency_hz, 4),
            e(m.damping_ratio),
            e(m.log_decrement),
            m.whirl.as_str().into(),
            f(m.whirl_index, 3),
            f(m.torsional_energy_fraction, 3),
        ];
        row.extend(m.shaft_energy_fraction.iter().map(|x| f(*x, 3)));
        t.push(row);
    }
    let mut out = String::new();
    if c.format == Format::Table {
        out += &format!(
            "Modes at {:.4} rad/s ({:.2} rpm) of the input shaft, {:?} bearings, torque {} N.m\n",
            w,
            w * RPM_PER_RAD_S,
            c.bearings,
            c.torque.unwrap_or(0.0)
        );
    }
    out += &t.render(c.format);
    let unstable: Vec<String> =
        res.modes.iter().filter(|m| m.log_decrement < 0.0).map(|m| format!("{} ({:.3} Hz)", m.number, m.damped_frequency_hz)).collect();
    if c.format == Format::Table && !unstable.is_empty() {
        out += &format!("UNSTABLE (negative log decrement): modes {}\n", unstable.join(", "));
    }
    if c.format == Format::Table && !res.overdamped_eigenvalues_1_s.is_empty() {
        out += &format!("overdamped (real) eigenvalues [1/s]: {:?}\n", res.overdamped_eigenvalues_1_s);
    }
    Ok(out)
}
