//! The wind-turbine rotor as a quasi-steady aerodynamic load: torque and
//! thrust from a rotor-performance table over tip-speed ratio λ = ωR/v and
//! blade pitch β,
//!
//! ```text
//! T_aero = ½ ρ π R³ C_q(λ, β) v²,   F_thrust = ½ ρ π R² C_t(λ, β) v²,
//! ```
//!
//! bilinear on a rectilinear grid (λ, β). The table is data, not code: the
//! project's one NREL 5-MW table is written by the co-simulation package
//! (`python -m drivetrain_cosim rotor-table`) from ROSCO's Cp/Ct/Cq surface
//! and its extension to feather, so the Python loop and the rotor FMU use the
//! same coefficients. Outside the grid the edge values hold and the sample
//! is counted as clamped (the caller reports it): a dense table that covers
//! the operating range (λ 0–20, β −5–90° for the NREL 5-MW) leaves only
//! genuine out-of-range inputs to count.
//!
//! ```
//! use drivetrain::rotor::RotorTable;
//! // A 2 × 2 table: Cq linear in λ, nothing from pitch.
//! let t = RotorTable {
//!     name: "toy".into(), source: "doc".into(), radius_m: 10.0, air_density_kg_m3: 1.2,
//!     tsr: vec![0.0, 10.0], pitch_rad: vec![0.0, 1.0],
//!     ct: vec![0.0, 0.0, 1.0, 1.0], cq: vec![0.0, 0.0, 0.05, 0.05],
//! };
//! t.validate().unwrap();
//! let a = t.aero(10.0, 5.0, 0.5).unwrap(); // v = 10 m/s, ω = 5 rad/s: λ = 5
//! assert!((a.tsr - 5.0).abs() < 1e-12 && (a.cq - 0.025).abs() < 1e-12 && !a.clamped);
//! let k = 0.5 * 1.2 * std::f64::consts::PI * 1000.0 * 100.0;
//! assert!((a.torque_n_m - k * 0.025).abs() < 1e-6);
//! ```

use serde::{Deserialize, Serialize};

/// A rotor-performance table and the rotor it belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RotorTable {
    /// What rotor this is (e.g. "NREL 5-MW").
    pub name: String,
    /// Where the numbers come from (file, tool, extension rule).
    pub source: String,
    /// Rotor radius R [m].
    pub radius_m: f64,
    /// Air density ρ [kg/m³] the FMU starts from.
    pub air_density_kg_m3: f64,
    /// Tip-speed ratios of the grid, strictly increasing.
    pub tsr: Vec<f64>,
    /// Blade pitch angles of the grid [rad], strictly increasing.
    pub pitch_rad: Vec<f64>,
    /// Thrust and torque coefficients, row-major `[λ index][β index]` (the
    /// power coefficient is λ C_q, the torque's: P = T ω exactly).
    pub ct: Vec<f64>,
    pub cq: Vec<f64>,
}

/// The rotor's loads at one (wind, speed, pitch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aero {
    /// Aerodynamic torque on the low-speed shaft [N·m].
    pub torque_n_m: f64,
    /// Rotor thrust [N].
    pub thrust_n: f64,
    /// Tip-speed ratio ωR/v [-].
    pub tsr: f64,
    /// Power coefficient λ C_q.
    pub cp: f64,
    pub ct: f64,
    pub cq: f64,
    /// True when (λ, β) lay outside the grid and the edge values were held.
    pub clamped: bool,
}

/// The interval of a strictly increasing grid holding `x` and the weight of
/// its upper node, clamped to the grid (and whether it was).
fn locate(grid: &[f64], x: f64) -> (usize, f64, bool) {
    let n = grid.len();
    if x <= grid[0] {
        return (0, 0.0, x < grid[0]);
    }
    if x >= grid[n - 1] {
        return (n - 2, 1.0, x > grid[n - 1]);
    }
    let i = grid.partition_point(|&g| g <= x) - 1;
    (i, (x - grid[i]) / (grid[i + 1] - grid[i]), false)
}

impl RotorTable {
    /// Refuses a table that cannot be interpolated, naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let increasing = |name: &str, g: &[f64]| {
            if g.len() < 2 {
                return Err(format!("rotor table `{name}`: needs at least 2 values, has {}", g.len()));
            }
            if let Some(w) = g.windows(2).find(|w| !(w[1] > w[0]) || !w[0].is_finite() || !w[1].is_finite()) {
                return Err(format!("rotor table `{name}`: must be finite and strictly increasing ({} then {})", w[0], w[1]));
            }
            Ok(())
        };
        increasing("tsr", &self.tsr)?;
        increasing("pitch_rad", &self.pitch_rad)?;
        let n = self.tsr.len() * self.pitch_rad.len();
        for (name, c) in [("ct", &self.ct), ("cq", &self.cq)] {
            if c.len() != n {
                return Err(format!("rotor table `{name}`: {} values, the grid needs {n} (tsr × pitch_rad)", c.len()));
            }
            if let Some(i) = c.iter().position(|x| !x.is_finite()) {
                return Err(format!("rotor table `{name}`[{i}] = {}: must be finite", c[i]));
            }
        }
        for (name, x) in [("radius_m", self.radius_m), ("air_density_kg_m3", self.air_density_kg_m3)] {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("rotor table `{name}` = {x}: must be finite and > 0"));
            }
        }
        Ok(())
    }

    /// (C_t, C_q) at (λ, β) by bilinear interpolation, and whether the
    /// point was clamped to the grid.
    pub fn coefficients(&self, tsr: f64, pitch_rad: f64) -> ([f64; 2], bool) {
        let (i, fi, ci) = locate(&self.tsr, tsr);
        let (j, fj, cj) = locate(&self.pitch_rad, pitch_rad);
        let np = self.pitch_rad.len();
        let at = |c: &[f64]| {
            let (a, b) = (c[i * np + j], c[i * np + j + 1]);
            let (d, e) = (c[(i + 1) * np + j], c[(i + 1) * np + j + 1]);
            (1.0 - fi) * ((1.0 - fj) * a + fj * b) + fi * ((1.0 - fj) * d + fj * e)
        };
        ([at(&self.ct), at(&self.cq)], ci || cj)
    }

    /// The loads at wind `wind_m_s` (> 0), rotor speed `speed_rad_s` and
    /// pitch `pitch_rad`, with the table's radius and density.
    pub fn aero(&self, wind_m_s: f64, speed_rad_s: f64, pitch_rad: f64) -> Result<Aero, String> {
        self.aero_with(wind_m_s, speed_rad_s, pitch_rad, self.radius_m, self.air_density_kg_m3)
    }

    /// [`RotorTable::aero`] with another radius [m] and air density [kg/m³].
    pub fn aero_with(&self, wind_m_s: f64, speed_rad_s: f64, pitch_rad: f64, radius_m: f64, rho: f64) -> Result<Aero, String> {
        if !(wind_m_s.is_finite() && wind_m_s > 0.0) {
            return Err(format!("wind speed {wind_m_s} m/s: must be finite and > 0"));
        }
        if !speed_rad_s.is_finite() {
            return Err(format!("rotor speed {speed_rad_s} rad/s: must be finite"));
        }
        if !pitch_rad.is_finite() {
            return Err(format!("blade pitch {pitch_rad} rad: must be finite"));
        }
        let tsr = speed_rad_s * radius_m / wind_m_s;
        let ([ct, cq], clamped) = self.coefficients(tsr, pitch_rad);
        let q = 0.5 * rho * std::f64::consts::PI * radius_m * radius_m * wind_m_s * wind_m_s;
        Ok(Aero { torque_n_m: q * radius_m * cq, thrust_n: q * ct, tsr, cp: tsr * cq, ct, cq, clamped })
    }
}

/// A wind record (`time_s, wind_m_s` CSV with that header): linear in time,
/// the end values held outside it.
#[derive(Debug, Clone, PartialEq)]
pub struct WindRecord {
    pub time_s: Vec<f64>,
    pub wind_m_s: Vec<f64>,
}

impl WindRecord {
    /// Parses the CSV text; `what` names the file in errors.
    pub fn parse(text: &str, what: &str) -> Result<WindRecord, String> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines.next().ok_or_else(|| format!("wind file {what}: empty"))?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if cols != ["time_s", "wind_m_s"] {
            return Err(format!("wind file {what}: header {header:?}, expected \"time_s,wind_m_s\""));
        }
        let (mut time_s, mut wind_m_s) = (Vec::new(), Vec::new());
        for (k, l) in lines.enumerate() {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("wind file {what}: line {}: {e}", k + 2))?;
            if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
                return Err(format!("wind file {what}: line {}: two finite numbers needed, got {l:?}", k + 2));
            }
            if v[1] <= 0.0 {
                return Err(format!("wind file {what}: line {}: wind_m_s = {}: must be > 0", k + 2, v[1]));
            }
            if time_s.last().is_some_and(|&t: &f64| !(v[0] > t)) {
                return Err(format!("wind file {what}: line {}: time_s = {} does not increase", k + 2, v[0]));
            }
            time_s.push(v[0]);
            wind_m_s.push(v[1]);
        }
        if time_s.is_empty() {
            return Err(format!("wind file {what}: no samples"));
        }
        Ok(WindRecord { time_s, wind_m_s })
    }

    /// The wind at `t` [s].
    pub fn at(&self, t: f64) -> f64 {
        let n = self.time_s.len();
        if n == 1 || t <= self.time_s[0] {
            return self.wind_m_s[0];
        }
        if t >= self.time_s[n - 1] {
            return self.wind_m_s[n - 1];
        }
        let (i, f, _) = locate(&self.time_s, t);
        self.wind_m_s[i] + f * (self.wind_m_s[i + 1] - self.wind_m_s[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> RotorTable {
        // C = 0.1 λ + 0.01 β on a non-uniform grid: bilinear reproduces it.
        let tsr = vec![0.0, 2.0, 5.0, 10.0];
        let pitch_rad = vec![-0.1, 0.0, 0.5, 1.6];
        let f = |a: f64, b: f64| tsr.iter().flat_map(|&l| pitch_rad.iter().map(move |&p| a * l + b * p)).collect::<Vec<_>>();
        RotorTable {
            name: "plane".into(),
            source: "test".into(),
            radius_m: 63.0,
            air_density_kg_m3: 1.225,
            ct: f(0.1, 0.3),
            cq: f(0.01, -0.004),
            tsr,
            pitch_rad,
        }
    }

    #[test]
    fn bilinear_reproduces_a_plane_and_the_nodes() {
        let t = table();
        t.validate().unwrap();
        for (l, p) in [(0.0, -0.1), (2.0, 0.0), (3.7, 0.21), (9.99, 1.5), (10.0, 1.6)] {
            let ([ct, cq], clamped) = t.coefficients(l, p);
            assert!(!clamped);
            for (got, want) in [(ct, 0.1 * l + 0.3 * p), (cq, 0.01 * l - 0.004 * p)] {
                assert!((got - want).abs() < 1e-14, "({l}, {p}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn outside_the_grid_the_edges_hold_and_it_is_flagged() {
        let t = table();
        let (edge, _) = t.coefficients(10.0, 1.6);
        for (l, p) in [(12.0, 1.6), (10.0, 2.0), (15.0, 3.0)] {
            let (c, clamped) = t.coefficients(l, p);
            assert!(clamped && c == edge, "({l}, {p})");
        }
        let (c, clamped) = t.coefficients(-1.0, -0.1);
        assert!(clamped && c == t.coefficients(0.0, -0.1).0);
    }

    #[test]
    fn loads_follow_the_closed_forms() {
        let t = table();
        let a = t.aero(11.4, 1.2671, 0.05).unwrap();
        let lam = 1.2671 * 63.0 / 11.4;
        let q = 0.5 * 1.225 * std::f64::consts::PI * 63.0 * 63.0 * 11.4 * 11.4;
        assert!((a.tsr - lam).abs() < 1e-14);
        assert!((a.torque_n_m - q * 63.0 * (0.01 * lam - 0.004 * 0.05)).abs() < 1e-6 * a.torque_n_m.abs());
        assert!((a.thrust_n - q * (0.1 * lam + 0.3 * 0.05)).abs() < 1e-6 * a.thrust_n.abs());
        assert!((a.cp - lam * a.cq).abs() < 1e-15 && (a.torque_n_m * 1.2671 - a.cp * q * 11.4).abs() < 1e-6 * a.torque_n_m.abs());
    }

    #[test]
    fn bad_inputs_and_tables_are_refused_by_name() {
        let t = table();
        for (w, s, p, name) in [
            (0.0, 1.0, 0.0, "wind speed"),
            (f64::NAN, 1.0, 0.0, "wind speed"),
            (10.0, f64::NAN, 0.0, "rotor speed"),
            (10.0, 1.0, f64::INFINITY, "blade pitch"),
        ] {
            let e = t.aero(w, s, p).unwrap_err();
            assert!(e.starts_with(name), "{e}");
        }
        let mut bad = table();
        bad.pitch_rad[2] = -1.0;
        assert!(bad.validate().unwrap_err().contains("pitch_rad"));
        let mut bad = table();
        bad.cq.pop();
        assert!(bad.validate().unwrap_err().contains("`cq`"));
        let mut bad = table();
        bad.ct[3] = f64::NAN;
        assert!(bad.validate().unwrap_err().contains("`ct`[3]"));
    }

    #[test]
    fn a_wind_record_is_linear_in_time_and_refuses_bad_lines() {
        let w = WindRecord::parse("time_s,wind_m_s\n0,10\n10,15\n", "w.csv").unwrap();
        assert_eq!((w.at(-1.0), w.at(0.0), w.at(4.0), w.at(10.0), w.at(99.0)), (10.0, 10.0, 12.0, 15.0, 15.0));
        for (text, what) in [
            ("t,v\n0,1\n", "header"),
            ("time_s,wind_m_s\n0,1\n0,2\n", "does not increase"),
            ("time_s,wind_m_s\n0,-1\n", "must be > 0"),
            ("time_s,wind_m_s\n0,x\n", "line 2"),
            ("time_s,wind_m_s\n", "no samples"),
        ] {
            let e = WindRecord::parse(text, "w.csv").unwrap_err();
            assert!(e.contains(what) && e.contains("w.csv"), "{e}");
        }
    }
}
