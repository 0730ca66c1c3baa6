//! `drivetrain campbell`: tracked modes over a speed sweep, reference lines,
//! critical speeds and the Campbell diagram figure.

use super::{json, load, operating_point, RPM_PER_RAD_S};
use crate::output::{exact, num, num_or_dash, Format, Table};
use crate::plot::{self, Chart, Series};
use crate::Common;
use drivetrain::analysis::campbell::Campbell;
use drivetrain::analysis::modal::{ModalOptions, Whirl};
use drivetrain::analysis::unbalance::UnbalanceSweep;
use drivetrain::assembly::{Assembly, OperatingPoint};
use std::f64::consts::PI;

pub fn run(
    c: &Common,
    speeds: &[f64],
    n_modes: usize,
    api684: Option<&str>,
    max_hz: Option<f64>,
    shape: Option<&str>,
) -> Result<String, String> {
    if let Some(f) = max_hz.filter(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(format!("--max-hz {f}: must be finite and > 0"));
    }
    let asm = load(c)?;
    if n_modes == 0 {
        return Err("--modes = 0: ask for at least one mode".into());
    }
    let opts = ModalOptions { n_modes, ..Default::default() };
    let base = operating_point(c, 0.0)?;
    let range = api684.map(|r| range_arg(c, r)).transpose()?;
    let shape = shape.map(|s| shape_arg(c, s)).transpose()?;
    if shape.is_some() && range.is_some() {
        return Err("--shape and --api684: one at a time (each replaces the diagram's output)".into());
    }
    let camp = asm.campbell_at(&base, speeds, &opts)?;
    if let Some((track, w)) = shape {
        let mode = asm.track_mode_at(&base, &camp, track, w, &opts)?;
        let s = asm.mode_shape(w, &mode);
        if let Some(path) = &c.plot {
            super::modal::draw_shapes(std::slice::from_ref(&s), &asm.model.name, c.rpm, path)?;
        }
        let head = if c.format == Format::Table {
            format!("Track {track} at {w:.4} rad/s is mode {} there.\n", mode.number)
        } else {
            String::new()
        };
        return Ok(head + &super::modal::shape_output(c, std::slice::from_ref(&s)));
    }
    if let Some(path) = &c.plot {
        plot::draw(&chart(&camp, c.rpm, &asm.model.name, max_hz), path)?;
    }
    if let Some(range) = range {
        return assessment(c, &asm, &base, &camp, range, &opts);
    }
    match c.format {
        Format::Json => Ok(json(&camp)),
        Format::Csv => {
            let mut t = Table::new(&[
                "speed_rad_s",
                "speed_rpm",
                "track",
                "damped_frequency_hz",
                "natural_frequency_hz",
                "damping_ratio",
                "log_decrement",
                "whirl",
                "whirl_index",
                "mac",
                "unstable",
            ]);
            for tr in &camp.tracks {
                for p in &tr.points {
                    t.push(vec![
                        exact(p.speed_rad_s),
                        exact(p.speed_rad_s * RPM_PER_RAD_S),
                        tr.id.to_string(),
                        exact(p.damped_frequency_hz),
                        exact(p.natural_frequency_hz),
                        exact(p.damping_ratio),
                        exact(p.log_decrement),
                        p.whirl.as_str().into(),
                        exact(p.whirl_index),
                        exact(p.mac),
                        p.unstable.to_string(),
                    ]);
                }
            }
            Ok(t.to_csv())
        }
        Format::Table => {
            let mut out = format!(
                "Campbell diagram: {} speeds from {:.3} to {:.3} rad/s, {} modes per speed, {} tracks\n\n",
                speeds.len(),
                speeds[0],
                speeds[speeds.len() - 1],
                n_modes,
                camp.tracks.len()
            );
            let mut cs = Table::new(&["speed_rad_s", "speed_rpm", "frequency_hz", "line", "track", "whirl", "log_dec"]);
            for k in &camp.critical_speeds {
                cs.push(vec![
                    num(k.speed_rad_s, 3),
                    num(k.speed_rpm, 1),
                    num(k.frequency_hz, 3),
                    k.line.clone(),
                    k.track.to_string(),
                    k.whirl.as_str().into(),
                    format!("{:.3e}", k.log_decrement),
                ]);
            }
            out += &format!("Bearings: {:?}, torque {} N.m\n", camp.bearings, camp.torque_n_m);
            for sk in &camp.skipped_speeds {
                out += &format!("skipped {:.3} rad/s: {}\n", sk.speed_rad_s, sk.reason);
            }
            match &camp.instability_onset {
                Some(o) if o.unstable_from_first_point => {
                    out += &format!(
                        "Onset of instability at or below {:.3} rad/s: track {} ({:.3} Hz) is already unstable where it first appears; refine the sweep to locate it\n",
                        o.speed_rad_s, o.track, o.frequency_hz
                    )
                }
                Some(o) => {
                    out += &format!(
                        "Onset of instability (a log decrement turns negative): {:.3} rad/s ({:.1} rpm), track {} at {:.3} Hz\n",
                        o.speed_rad_s, o.speed_rpm, o.track, o.frequency_hz
                    )
                }
                None => out += "No unstable mode in the sweep (all log decrements >= 0)\n",
            }
            out += "\nCritical speeds (tracked mode crossing a reference line)\n";
            out += &cs.to_text();
            let mut tt = Table::new(&["track", "first_speed_rad_s", "first_freq_hz", "last_speed_rad_s", "last_freq_hz", "whirl_at_last"]);
            for tr in &camp.tracks {
                let (a, b) = (&tr.points[0], &tr.points[tr.points.len() - 1]);
                tt.push(vec![
                    tr.id.to_string(),
                    num(a.speed_rad_s, 3),
                    num(a.damped_frequency_hz, 3),
                    num(b.speed_rad_s, 3),
                    num(b.damped_frequency_hz, 3),
                    b.whirl.as_str().into(),
                ]);
            }
            out += "\nTracks\n";
            out += &tt.to_text();
            Ok(out)
        }
    }
}

/// `TRACK:SPEED` → (track id, speed [rad/s]).
fn shape_arg(c: &Common, s: &str) -> Result<(usize, f64), String> {
    let bad = || format!("--shape = {s:?}: expected TRACK:SPEED, e.g. 3:250 (track 3 at 250 rad/s, rpm with --rpm)");
    let (t, w) = s.split_once(':').ok_or_else(bad)?;
    let t: usize = t.trim().parse().map_err(|_| bad())?;
    let w: f64 = w.trim().parse().map_err(|_| bad())?;
    Ok((t, super::speed_arg(c, "shape", w)?))
}

/// `MIN:MAX` → the operating range [rad/s].
fn range_arg(c: &Common, s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("--api684 = {s:?}: expected MIN:MAX, the operating speed range (0 < MIN <= MAX)");
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    let (a, b) = (super::speed_arg(c, "api684", a)?, super::speed_arg(c, "api684", b)?);
    if !(a > 0.0 && a <= b) {
        return Err(bad());
    }
    Ok((a, b))
}

/// The API 684 table: each 1x critical speed's unbalance peak is found on a
/// local sweep (±5 %, 21 speeds, refined) at whichever of the model's disk,
/// gear and bearing nodes responds most, which gives its amplification factor.
fn assessment(
    c: &Common,
    asm: &Assembly,
    base: &OperatingPoint,
    camp: &Campbell,
    range: (f64, f64),
    opts: &ModalOptions,
) -> Result<String, String> {
    let nodes = asm.model.output_nodes();
    let mut sweep = UnbalanceSweep { points: Vec::new(), peaks: Vec::new(), skipped: Vec::new() };
    for cs in camp.critical_speeds.iter() {
        let Some(shaft) = asm.model.shafts.iter().position(|s| cs.line == format!("1x {}", s.name)) else { continue };
        if asm.model.unbalances.iter().any(|u| asm.topology.shaft_of(u.node) == shaft && u.magnitude_kg_m != 0.0) {
            sweep.peaks.extend(asm.unbalance_peak_near(base, shaft, cs.speed_rad_s, 0.05, &nodes)?);
        }
    }
    let a = asm.api684(base, camp, &sweep, range, opts)?;
    if c.format == Format::Json {
        return Ok(json(&a));
    }
    let unit = |w: f64| if c.rpm { w * RPM_PER_RAD_S } else { w };
    let unit_name = if c.rpm { "rpm" } else { "rad/s" };
    let speed_col = if c.rpm { "speed_rpm" } else { "speed_rad_s" };
    let mut t = Table::new(&[
        speed_col,
        "frequency_hz",
        "line",
        "track",
        "whirl",
        "log_dec",
        "amplification_factor",
        "peak_node",
        "position",
        "required_margin_pct",
        "actual_margin_pct",
        "verdict",
    ]);
    for k in &a.criticals {
        t.push(vec![
            num(unit(k.speed_rad_s), 3),
            num(k.frequency_hz, 3),
            k.line.clone(),
            k.track.to_string(),
            k.whirl.as_str().into(),
            format!("{:.3e}", k.log_decrement),
            num_or_dash(k.amplification_factor, 1),
            k.peak_node.map_or("-".into(), |n| n.to_string()),
            format!("{:?}", k.position).to_lowercase(),
            num_or_dash(k.required_margin_pct, 1),
            num(k.actual_margin_pct, 1),
            match k.pass {
                Some(true) => "pass".into(),
                Some(false) => "FAIL".into(),
                None => "not excited".into(),
            },
        ]);
    }
    let s = &a.stability;
    let mut out = format!(
        "API 684 assessment: operating range {:.3}-{:.3} {unit_name}, {:?} bearings, torque {} N.m\n\
         Required separation margin: 17(1 - 1/(AF - 1.5)) % (at most 16) below the range, 10 + 17(1 - 1/(AF - 1.5)) % (at most 26) above; none for AF < 2.5\n\n",
        unit(range.0),
        unit(range.1),
        camp.bearings,
        camp.torque_n_m
    );
    out += &t.to_text();
    out += &format!(
        "\nLevel I stability at the maximum continuous speed {:.3} {unit_name}: lowest log decrement {:.3e} of {} modes (threshold {}; the model adds no aerodynamic cross-coupling): {}\n",
        unit(s.speed_rad_s),
        s.min_log_decrement,
        s.modes.len(),
        s.threshold,
        if s.pass { "pass" } else { "FAIL" }
    );
    Ok(out)
}

/// Line style of a whirl kind (colour is the track's).
fn whirl_series(w: Whirl, legend: Option<String>, pts: Vec<(f64, f64)>, color: plotters::style::RGBColor) -> Series {
    match w {
        Whirl::Forward => Series::line(legend, pts, color, 2),
        Whirl::Backward => Series::dashed(legend, pts, color, 2),
        Whirl::Mixed => Series::dotted(legend, pts, color, 2),
        Whirl::Torsional => Series::line(legend, pts, color, 4),
    }
}

fn whirl_name(w: Whirl) -> &'static str {
    match w {
        Whirl::Forward => "forward whirl",
        Whirl::Backward => "backward whirl",
        Whirl::Mixed => "mixed / planar",
        Whirl::Torsional => "torsional (thick)",
    }
}

/// Frequency against speed: each tracked mode in one colour along its
/// length, its whirl by line style; reference lines thin black, named at
/// their end; critical speeds as black dots labelled with their speed
/// (1x lines); the onset and unstable points in magenta, a colour no track
/// uses. `max_hz` caps the frequency axis.
pub fn chart(camp: &Campbell, rpm: bool, title: &str, max_hz: Option<f64>) -> Chart {
    let xs = |w: f64| if rpm { w * RPM_PER_RAD_S } else { w };
    let (w0, w1) = (camp.speeds_rad_s[0], camp.speeds_rad_s[camp.speeds_rad_s.len() - 1]);
    let f_max = max_hz
        .unwrap_or_else(|| camp.tracks.iter().flat_map(|t| t.points.iter().map(|p| p.damped_frequency_hz)).fold(1.0, f64::max) * 1.05);
    let mut series = Vec::new();
    // The whirl legend: line styles in black, drawn nowhere.
    for w in [Whirl::Forward, Whirl::Backward, Whirl::Mixed, Whirl::Torsional] {
        series.push(whirl_series(w, Some(whirl_name(w).to_string()), Vec::new(), plot::BLACK_));
    }
    for (k, t) in camp.tracks.iter().enumerate() {
        let color = plot::PALETTE[k % plot::PALETTE.len()];
        // Split the track where the whirl changes or a speed is skipped,
        // joining the runs so the curve stays continuous.
        let mut start = 0;
        for i in 1..=t.points.len() {
            let end_run = i == t.points.len()
                || t.points[i].whirl != t.points[start].whirl
                || t.points[i].speed_index != t.points[i - 1].speed_index + 1;
            if end_run {
                let hi = if i < t.points.len() && t.points[i].speed_index == t.points[i - 1].speed_index + 1 { i + 1 } else { i };
                // Only what lies inside the frequency window (plotters would
                // pile points above it onto the top edge).
                let pts: Vec<(f64, f64)> = t.points[start..hi]
                    .iter()
                    .filter(|p| p.damped_frequency_hz <= f_max)
                    .map(|p| (xs(p.speed_rad_s), p.damped_frequency_hz))
                    .collect();
                if !pts.is_empty() {
                    series.push(whirl_series(t.points[start].whirl, None, pts, color));
                }
                start = i;
            }
        }
    }
    let mut notes = Vec::new();
    for l in &camp.lines {
        let f = |w: f64| l.order * w / (2.0 * PI);
        // Clipped to the frequency window, and named where it leaves it.
        let w_top = if l.order > 0.0 { (f_max * 2.0 * PI / l.order).min(w1) } else { w1 };
        series.push(Series::line(None, vec![(xs(w0), f(w0)), (xs(w_top), f(w_top))], plot::BLACK_, 1));
        notes.push((xs(w_top) - 0.06 * xs(w1 - w0).abs(), f(w_top) * 0.97, l.name.clone()));
    }
    let unstable: Vec<(f64, f64)> = camp
        .tracks
        .iter()
        .flat_map(|t| t.points.iter().filter(|p| p.unstable).map(|p| (xs(p.speed_rad_s), p.damped_frequency_hz)))
        .collect();
    if !unstable.is_empty() {
        series.push(Series::markers(Some("unstable (log dec < 0)".into()), unstable, plot::MAGENTA_, 4));
    }
    if let Some(o) = &camp.instability_onset {
        series.push(Series::dashed(
            Some(format!("instability onset {:.1} rad/s", o.speed_rad_s)),
            vec![(xs(o.speed_rad_s), 0.0), (xs(o.speed_rad_s), f_max)],
            plot::MAGENTA_,
            2,
        ));
    }
    if !camp.critical_speeds.is_empty() {
        series.push(Series::markers(
            Some("critical speeds".into()),
            camp.critical_speeds.iter().filter(|k| k.frequency_hz <= f_max).map(|k| (xs(k.speed_rad_s), k.frequency_hz)).collect(),
            plot::BLACK_,
            5,
        ));
        // The 1x ones (the unbalance resonances) labelled with their speed.
        // A label that would overprint one already placed (closer than a
        // label's width, 5 % of the speed axis, and its height, 3 % of the
        // frequency axis) is left out: the table lists every one.
        let (dx, dy) = (0.05 * xs(w1 - w0).abs(), 0.03 * f_max);
        let mut placed: Vec<(f64, f64)> = Vec::new();
        for k in camp.critical_speeds.iter().filter(|k| k.line.starts_with("1x ") && k.frequency_hz <= f_max) {
            let at = (xs(k.speed_rad_s), k.frequency_hz + 0.012 * f_max);
            if placed.iter().all(|p| (p.0 - at.0).abs() > dx || (p.1 - at.1).abs() > dy) {
                placed.push(at);
                notes.push((at.0, at.1, format!("{:.1}", at.0)));
            }
        }
    }
    Chart {
        title: format!(
            "Campbell diagram, {} bearings — {}",
            match camp.bearings {
                drivetrain::elements::bearing::BearingKind::Roller => "roller",
                drivetrain::elements::bearing::BearingKind::Journal => "journal",
            },
            plot::model_title(title)
        ),
        x_label: if rpm { "Input shaft speed [rpm]".into() } else { "Input shaft speed [rad/s]".into() },
        y_label: "Damped natural frequency [Hz]".into(),
        x_range: (xs(w0), xs(w1)),
        y_range: (0.0, f_max),
        log_y: false,
        series,
        equal_aspect: false,
        notes,
    }
}
