//! `drivetrain unbalance`: steady-state unbalance response over speed
//! (frequency domain, mean mesh stiffness), amplitude and phase, with a
//! Bode-style figure.

use super::{json, load, operating_point, RPM_PER_RAD_S};
use crate::output::{exact, num, num_or_dash, sci, Format, Table};
use crate::plot::{self, Chart, Series};
use crate::Common;
use drivetrain::analysis::unbalance::UnbalanceSweep;

pub fn run(c: &Common, speeds: &[f64], nodes: Option<&[usize]>) -> Result<String, String> {
    let asm = load(c)?;
    let nodes = nodes.map_or_else(|| asm.model.output_nodes(), <[usize]>::to_vec);
    let sw = asm.unbalance_sweep(&operating_point(c, 0.0)?, speeds, &nodes)?;
    if sw.points.is_empty() {
        return Err(match sw.skipped.first() {
            Some((w, e)) => format!("no speed could be analysed: at {w} rad/s, {e}"),
            None => "the model has no unbalance (or every speed is 0)".into(),
        });
    }
    let names: Vec<String> = asm.model.shafts.iter().map(|s| s.name.clone()).collect();
    if let Some(path) = &c.plot {
        plot::draw_stack(&charts(&sw, &names, c.rpm), path)?;
    }
    let csv = c.format == Format::Csv;
    match c.format {
        Format::Json => Ok(json(&sw)),
        _ => {
            let mut t = Table::new(&[
                "speed_rad_s",
                "speed_rpm",
                "node",
                "excitation",
                "frequency_hz",
                "x_amplitude_m",
                "x_phase_rad",
                "y_amplitude_m",
                "y_phase_rad",
            ]);
            let f = |v: f64| if csv { exact(v) } else { sci(v) };
            for p in &sw.points {
                t.push(vec![
                    if csv { exact(p.speed_rad_s) } else { num(p.speed_rad_s, 3) },
                    if csv { exact(p.speed_rad_s * RPM_PER_RAD_S) } else { num(p.speed_rad_s * RPM_PER_RAD_S, 1) },
                    p.node.to_string(),
                    format!("1x {}", names[p.excitation_shaft]),
                    if csv { exact(p.frequency_hz) } else { num(p.frequency_hz, 3) },
                    f(p.x_amplitude_m),
                    if csv { exact(p.x_phase_rad) } else { num(p.x_phase_rad, 4) },
                    f(p.y_amplitude_m),
                    if csv { exact(p.y_phase_rad) } else { num(p.y_phase_rad, 4) },
                ]);
            }
            if csv {
                return Ok(t.to_csv());
            }
            let mut pk = Table::new(&[
                "node",
                "excitation",
                "speed_rad_s",
                "speed_rpm",
                "frequency_hz",
                "amplitude_m",
                "half_power_low_rad_s",
                "half_power_high_rad_s",
                "amplification_factor",
            ]);
            for p in &sw.peaks {
                pk.push(vec![
                    p.node.to_string(),
                    format!("1x {}", names[p.excitation_shaft]),
                    num(p.speed_rad_s, 4),
                    num(p.speed_rad_s * RPM_PER_RAD_S, 2),
                    num(p.frequency_hz, 4),
                    sci(p.amplitude_m),
                    num_or_dash(p.half_power_rad_s.map(|h| h.0), 4),
                    num_or_dash(p.half_power_rad_s.map(|h| h.1), 4),
                    num_or_dash(p.amplification_factor, 1),
                ]);
            }
            let mut out =
                String::from("Steady-state unbalance response (amplitude and phase of x, y at each shaft's synchronous frequency)\n");
            out += &t.to_text();
            out += "\nResonance peaks (each grid maximum refined by golden-section search; half-power points and the API 684 amplification factor)\n";
            out += &pk.to_text();
            for (w, e) in &sw.skipped {
                out += &format!("skipped {w} rad/s: {e}\n");
            }
            Ok(out)
        }
    }
}

fn charts(sw: &UnbalanceSweep, names: &[String], rpm: bool) -> Vec<Chart> {
    let xs = |w: f64| if rpm { w * RPM_PER_RAD_S } else { w };
    let mut nodes: Vec<usize> = Vec::new();
    let mut keys: Vec<(usize, usize)> = Vec::new();
    for p in &sw.points {
        if !keys.contains(&(p.node, p.excitation_shaft)) {
            keys.push((p.node, p.excitation_shaft));
        }
        if !nodes.contains(&p.node) {
            nodes.push(p.node);
        }
    }
    // One colour per node; the exciting shaft by line style.
    let color = |node: usize| plot::PALETTE[nodes.iter().position(|&n| n == node).unwrap_or(0) % plot::PALETTE.len()];
    let (mut amp, mut phase) = (Vec::new(), Vec::new());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    let (mut plo, mut phi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(node, s) in &keys {
        let pts: Vec<_> = sw.points.iter().filter(|p| p.node == node && p.excitation_shaft == s).collect();
        let a: Vec<(f64, f64)> = pts.iter().map(|p| (xs(p.speed_rad_s), p.x_amplitude_m.max(p.y_amplitude_m).max(1e-300))).collect();
        for p in &a {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
        let ph: Vec<(f64, f64)> =
            pts.iter().map(|p| xs(p.speed_rad_s)).zip(plot::unwrapped_degrees(pts.iter().map(|p| p.x_phase_rad))).collect();
        for &(_, d) in &ph {
            plo = plo.min(d);
            phi = phi.max(d);
        }
        let label = format!("node {node}, 1x {}", names[s]);
        let line = |l: Option<String>, v: Vec<(f64, f64)>| {
            if s == 0 {
                Series::line(l, v, color(node), 2)
            } else {
                Series::dashed(l, v, color(node), 2)
            }
        };
        amp.push(line(Some(label.clone()), a));
        phase.push(line(Some(label), ph));
    }
    // The refined peaks, marked; the largest few labelled with their values.
    for &node in &nodes {
        let pk: Vec<(f64, f64)> = sw.peaks.iter().filter(|p| p.node == node).map(|p| (xs(p.speed_rad_s), p.amplitude_m)).collect();
        amp.push(Series::markers(None, pk, color(node), 4));
    }
    let mut largest: Vec<_> = sw.peaks.iter().collect();
    largest.sort_by(|a, b| b.amplitude_m.total_cmp(&a.amplitude_m));
    let unit = if rpm { "rpm" } else { "rad/s" };
    let mut notes = Vec::new();
    for p in largest {
        if notes.len() == 3 {
            break;
        }
        // One label per resonance: skip peaks of the same speed at other nodes.
        if notes.iter().any(|(x, _, _): &(f64, f64, String)| (x - xs(p.speed_rad_s)).abs() < 0.01 * x.abs()) {
            continue;
        }
        // Staggered upwards so neighbouring labels do not overprint.
        let lift = 1.5 * 10f64.powi(notes.len() as i32);
        notes.push((xs(p.speed_rad_s), p.amplitude_m * lift, format!("{:.2} {unit}: {}", xs(p.speed_rad_s), plot::length(p.amplitude_m))));
    }
    hi = hi.max(sw.peaks.iter().map(|p| p.amplitude_m).fold(0.0, f64::max));
    let (w0, w1) = (xs(sw.points[0].speed_rad_s), xs(sw.points[sw.points.len() - 1].speed_rad_s));
    let x_label = if rpm { "Input shaft speed [rpm]" } else { "Input shaft speed [rad/s]" };
    vec![
        Chart {
            title: "Unbalance response: amplitude, larger of x and y (markers: refined peaks)".into(),
            x_label: x_label.into(),
            y_label: "Amplitude [m]".into(),
            x_range: (w0, w1.max(w0 + 1e-9)),
            y_range: (lo.max(hi * 1e-8) * 0.5, hi * 1e3),
            log_y: true,
            series: amp,
            equal_aspect: false,
            notes,
        },
        Chart {
            title: "Unbalance response: phase of x (unwrapped)".into(),
            x_label: x_label.into(),
            y_label: "Phase [deg]".into(),
            x_range: (w0, w1.max(w0 + 1e-9)),
            y_range: (plo - 20.0, phi + 20.0),
            log_y: false,
            series: phase,
            equal_aspect: false,
            notes: Vec::new(),
        },
    ]
}
