//! Time-varying torques for the time response: a harmonic ripple on the
//! mean, or a tabulated profile (`time_s, torque_n_m` CSV, linear
//! interpolation, held at its end values outside its range).

use std::path::Path;

/// A torque [N·m] as a function of time [s].
#[derive(Debug, Clone, PartialEq)]
pub enum TorqueSignal {
    /// `T(t) = T₀ + A sin 2πFt`, T₀ the operating point's torque.
    Ripple { amplitude_n_m: f64, frequency_hz: f64 },
    /// Linear interpolation in a table of strictly increasing times.
    Profile { time_s: Vec<f64>, torque_n_m: Vec<f64> },
}

impl TorqueSignal {
    /// `A@F`: amplitude [N·m] at frequency [Hz], e.g. `500@120`; `flag`
    /// names the option in errors.
    pub fn parse_ripple(flag: &str, text: &str) -> Result<TorqueSignal, String> {
        let (a, f) =
            text.split_once('@').ok_or_else(|| format!("{flag} {text:?}: expected AMPLITUDE@FREQUENCY, e.g. 500@120 (N.m, Hz)"))?;
        let num = |what: &str, s: &str| -> Result<f64, String> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{flag} {text:?}: {what} {s:?} is not a finite number"))
        };
        let (amplitude_n_m, frequency_hz) = (num("amplitude", a)?, num("frequency", f)?);
        if frequency_hz < 0.0 {
            return Err(format!("{flag} {text:?}: frequency {frequency_hz} Hz must be >= 0"));
        }
        Ok(TorqueSignal::Ripple { amplitude_n_m, frequency_hz })
    }

    /// A profile from a CSV file with a header and the columns `time_s,
    /// torque_n_m`; `flag` names the option in errors.
    pub fn read_profile(flag: &str, path: &Path) -> Result<TorqueSignal, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{flag} {}: {e}", path.display()))?;
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
        if header != ["time_s", "torque_n_m"] {
            return Err(format!("{flag} {}: the header must be `time_s,torque_n_m`, got {:?}", path.display(), header.join(",")));
        }
        let (mut time_s, mut torque_n_m) = (Vec::new(), Vec::new());
        for (k, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let parsed: Option<Vec<f64>> = cells.iter().map(|c| c.parse::<f64>().ok().filter(|v| v.is_finite())).collect();
            match parsed.as_deref() {
                Some([t, v]) => {
                    if time_s.last().is_some_and(|&last| *t <= last) {
                        return Err(format!("{flag} {}: row {}: time {t} s does not increase", path.display(), k + 2));
                    }
                    time_s.push(*t);
                    torque_n_m.push(*v);
                }
                _ => return Err(format!("{flag} {}: row {}: {line:?} is not two finite numbers", path.display(), k + 2)),
            }
        }
        if time_s.is_empty() {
            return Err(format!("{flag} {}: no rows", path.display()));
        }
        Ok(TorqueSignal::Profile { time_s, torque_n_m })
    }

    /// The torque at time `t` [s] about the mean `mean` [N·m] (a profile
    /// ignores the mean: it gives the torque itself).
    pub fn at(&self, t: f64, mean: f64) -> f64 {
        match self {
            TorqueSignal::Ripple { amplitude_n_m, frequency_hz } => {
                mean + amplitude_n_m * (2.0 * std::f64::consts::PI * frequency_hz * t).sin()
            }
            TorqueSignal::Profile { time_s, torque_n_m } => {
                let k = time_s.partition_point(|&x| x <= t);
                if k == 0 {
                    torque_n_m[0]
                } else if k == time_s.len() {
                    torque_n_m[k - 1]
                } else {
                    let (t0, t1) = (time_s[k - 1], time_s[k]);
                    torque_n_m[k - 1] + (torque_n_m[k] - torque_n_m[k - 1]) * (t - t0) / (t1 - t0)
                }
            }
        }
    }
}

/// The time-varying torques of a run; `None`: the operating point's constant one.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TorqueInputs {
    /// On the input node (the rotor torque in the torque drive).
    pub input: Option<TorqueSignal>,
    /// On the generator node, positive braking (torque drive only).
    pub generator: Option<TorqueSignal>,
}

impl TorqueInputs {
    pub fn is_constant(&self) -> bool {
        self.input.is_none() && self.generator.is_none()
    }
}
