//! API 684 / API 617 lateral assessment of the critical speeds against an
//! operating speed range: the amplification factor of each 1x critical
//! speed from the unbalance response (half-power method), the separation
//! margin it requires, the margin it has, and the Level I stability
//! screening (log decrement against the API threshold).

use super::campbell::Campbell;
use super::modal::{ModalOptions, Whirl};
use super::unbalance::UnbalanceSweep;
use crate::assembly::{Assembly, OperatingPoint};
use serde::Serialize;

/// Below this amplification factor a resonance is critically damped: no
/// separation margin is required (API 617 §2.6.2.10, API 684 §2.8.3).
pub const AF_CRITICALLY_DAMPED: f64 = 2.5;
/// The Level I screening threshold on the log decrement (API 617).
pub const LOG_DEC_THRESHOLD: f64 = 0.1;

/// The required separation margin [%] for amplification factor `af` of a
/// critical speed below the minimum (`below` true) or above the maximum
/// continuous speed: SM = 17(1 − 1/(AF − 1.5)), at most 16 %, below;
/// SM = 10 + 17(1 − 1/(AF − 1.5)), at most 26 %, above; none under AF 2.5.
pub fn required_margin_pct(af: f64, below: bool) -> f64 {
    if af < AF_CRITICALLY_DAMPED {
        return 0.0;
    }
    let base = 17.0 * (1.0 - 1.0 / (af - 1.5));
    if below {
        base.min(16.0)
    } else {
        (10.0 + base).min(26.0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Position {
    Below,
    Inside,
    Above,
}

#[derive(Debug, Clone, Serialize)]
pub struct CriticalAssessment {
    pub track: usize,
    pub line: String,
    pub speed_rad_s: f64,
    pub frequency_hz: f64,
    pub whirl: Whirl,
    pub log_decrement: f64,
    /// From the unbalance response peak of the same excitation nearest to
    /// the critical speed (within 2 %), at the node with the largest peak;
    /// absent when the model's unbalances do not excite it.
    pub amplification_factor: Option<f64>,
    pub peak_node: Option<usize>,
    pub peak_speed_rad_s: Option<f64>,
    pub position: Position,
    /// Required separation margin [%] (0 when critically damped).
    pub required_margin_pct: Option<f64>,
    /// Distance to the operating range [% of its nearer end]; negative inside it.
    pub actual_margin_pct: f64,
    /// True when the margin is met (inside the range: only if critically damped).
    pub pass: Option<bool>,
}

#[derive(Debug, Clone, Serialize)]
pub struct StabilityMode {
    pub frequency_hz: f64,
    pub whirl: Whirl,
    pub log_decrement: f64,
}

/// Level I screening at the maximum continuous speed: every mode's log
/// decrement against [`LOG_DEC_THRESHOLD`]. The model has no aerodynamic
/// cross-coupling to add (API 617's Q_A): the check is on the rotor-bearing
/// system as modelled.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityCheck {
    pub speed_rad_s: f64,
    pub threshold: f64,
    pub modes: Vec<StabilityMode>,
    pub min_log_decrement: f64,
    pub pass: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Api684 {
    pub operating_min_rad_s: f64,
    pub operating_max_rad_s: f64,
    pub criticals: Vec<CriticalAssessment>,
    pub stability: StabilityCheck,
}

impl Assembly {
    /// The assessment of `camp`'s 1x critical speeds (mesh lines are not
    /// unbalance resonances) with the amplification factors of `sweep`
    /// (same operating point, every node), against `[min, max]` rad/s.
    pub fn api684(
        &self,
        base: &OperatingPoint,
        camp: &Campbell,
        sweep: &UnbalanceSweep,
        (min, max): (f64, f64),
        opts: &ModalOptions,
    ) -> Result<Api684, String> {
        if !(min.is_finite() && max.is_finite() && 0.0 < min && min <= max) {
            return Err(format!("operating range {min}..{max} rad/s: need 0 < min <= max, both finite"));
        }
        let mut criticals = Vec::new();
        for c in &camp.critical_speeds {
            let Some(shaft) = self.model.shafts.iter().position(|s| c.line == format!("1x {}", s.name)) else { continue };
            let w = c.speed_rad_s;
            let peak = sweep
                .peaks
                .iter()
                .filter(|p| p.excitation_shaft == shaft && (p.speed_rad_s - w).abs() <= 0.02 * w)
                .max_by(|a, b| a.amplitude_m.total_cmp(&b.amplitude_m));
            let af = peak.and_then(|p| p.amplification_factor);
            let (position, actual) = if w < min {
                (Position::Below, 100.0 * (min - w) / min)
            } else if w > max {
                (Position::Above, 100.0 * (w - max) / max)
            } else {
                (Position::Inside, -100.0 * ((w - min) / min).min((max - w) / max))
            };
            let required =
                af.map(|af| if position == Position::Above { required_margin_pct(af, false) } else { required_margin_pct(af, true) });
            let pass = af.map(|af| match position {
                Position::Inside => af < AF_CRITICALLY_DAMPED,
                _ => actual >= required.unwrap_or(0.0),
            });
            criticals.push(CriticalAssessment {
                track: c.track,
                line: c.line.clone(),
                speed_rad_s: w,
                frequency_hz: c.frequency_hz,
                whirl: c.whirl,
                log_decrement: c.log_decrement,
                amplification_factor: af,
                peak_node: peak.map(|p| p.node),
                peak_speed_rad_s: peak.map(|p| p.speed_rad_s),
                position,
                required_margin_pct: required,
                actual_margin_pct: actual,
                pass,
            });
        }
        let res = self.modal_at(&OperatingPoint { speed_rad_s: max, ..*base }, opts)?;
        let modes: Vec<StabilityMode> = res
            .modes
            .iter()
            .map(|m| StabilityMode { frequency_hz: m.damped_frequency_hz, whirl: m.whirl, log_decrement: m.log_decrement })
            .collect();
        let min_ld = modes.iter().map(|m| m.log_decrement).fold(f64::INFINITY, f64::min);
        Ok(Api684 {
            operating_min_rad_s: min,
            operating_max_rad_s: max,
            criticals,
            stability: StabilityCheck {
                speed_rad_s: max,
                threshold: LOG_DEC_THRESHOLD,
                modes,
                min_log_decrement: min_ld,
                pass: min_ld >= LOG_DEC_THRESHOLD,
            },
        })
    }
}
