//! Cai (1995) stiffness of a helical tooth pair and its sum over the pairs in
//! contact (He et al. 2007), paper Eqs. 12–25 with the units of SPEC §6.

use super::PairGeometry;

/// Least-squares coefficients c1..c5 of Cai's peak-stiffness fit (Eqs. 21–25).
const C1: f64 = -0.00854;
const C2: f64 = -0.11654;
const C3: f64 = 2.9784;
const C4: f64 = -0.00635;
const C5: f64 = 0.00529;

/// The time-varying mesh stiffness of one gear pair as a function of the
/// contact position `s = r_b1 φ₁` along the line of action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaiStiffness {
    /// Peak stiffness of one tooth pair k_p [N/m].
    pub k_peak: f64,
    /// Exponent coefficient C_a (Eq. 13), negative.
    pub c_a: f64,
    pub base_pitch: f64,
    pub contact_ratio_transverse: f64,
    pub contact_ratio_total: f64,
    /// Driver base radius: the contact position advances by r_b1 per radian.
    pub base_radius1: f64,
    pub teeth1: u32,
    /// Number of tooth pairs that can share the line of contact, ⌈ε_γ⌉.
    pub pairs: usize,
}

impl CaiStiffness {
    pub fn new(g: &PairGeometry) -> CaiStiffness {
        let beta_deg = g.helix_angle.to_degrees();
        // Eqs. 13 and 20 take β in degrees and b/h dimensionless.
        let bh = g.face_width / g.tooth_height;
        let c_a = 0.322 * (beta_deg - 5.0) + (0.23 * bh - 23.26);
        let c0 = 2.25 / ((-0.166 * bh + 0.08) * (beta_deg - 5.0) + 44.5);
        let (zv1, zv2) = (g.virtual_teeth1, g.virtual_teeth2);
        // y and C_y are the gears' profile shift coefficients x: Cai's c2,
        // c4, c5 are ISO 6336-1's coefficients of x₁/z_n1, x₁ and x₁² in the
        // single-tooth stiffness fit (its C5, C4, C8), applied to both
        // gears alike. Unshifted, the terms vanish. A ring's y/z_v is 0.
        let (y1, y2) = (g.profile_shift1, g.profile_shift2);
        let (cy1, cy2) = (y1, y2);
        let denom = c0
            + C1 * (1.0 / zv1 + 1.0 / zv2)
            + C2 * (y1 / zv1 + y2 / zv2)
            + C3 * (1.0 / (zv1 * zv1) + 1.0 / (zv2 * zv2))
            + C4 * (cy1 + cy2)
            + C5 * (cy1 * cy1 + cy2 * cy2);
        // Eq. 19 takes b in mm and gives N/µm.
        let k_peak = g.face_width * 1e3 / denom * 1e6;
        CaiStiffness {
            k_peak,
            c_a,
            base_pitch: g.base_pitch,
            contact_ratio_transverse: g.contact_ratio_transverse,
            contact_ratio_total: g.contact_ratio_total,
            base_radius1: g.base_radius1,
            teeth1: g.z1,
            pairs: g.contact_ratio_total.ceil() as usize,
        }
    }

    /// Stiffness [N/m] of one tooth pair at its own position `xi` [m] along
    /// the line of contact, measured from where it enters; zero outside
    /// `0 ≤ ξ ≤ ε_γ P_bt`.
    pub fn single_pair(&self, xi: f64) -> f64 {
        let p = self.base_pitch;
        let length = self.contact_ratio_total * p;
        if !(0.0..=length).contains(&xi) {
            return 0.0;
        }
        let x = (xi - 0.5 * length) / (1.125 * self.contact_ratio_transverse * p);
        self.k_peak * (self.c_a * x.abs().powi(3)).exp()
    }

    /// Stiffness of contact slot `i` (0-based, Eq. 16) at contact position
    /// `s` [m]: the pair that entered `N-1-i` pitches before the current one.
    pub fn pair_stiffness(&self, s: f64, i: usize) -> f64 {
        let p = self.base_pitch;
        self.single_pair(s.rem_euclid(p) + (self.pairs - 1 - i) as f64 * p)
    }

    /// Total mesh stiffness [N/m] at contact position `s` [m] (Eq. 15).
    pub fn at_position(&self, s: f64) -> f64 {
        (0..self.pairs).map(|i| self.pair_stiffness(s, i)).sum()
    }

    /// Total mesh stiffness [N/m] at driver rotation angle `phi1` [rad].
    pub fn at_angle(&self, phi1: f64) -> f64 {
        self.at_position(self.base_radius1 * phi1)
    }

    /// Tooth-pass period in driver rotation, 2π/z₁ [rad].
    pub fn period_angle(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.teeth1 as f64
    }

    /// Mean, minimum and maximum over one period [N/m], from `n` uniform
    /// samples (the mean is the periodic trapezoid rule, spectrally accurate
    /// apart from the contact-entry steps of relative size e^{C_a·0.85³·…}).
    pub fn statistics(&self, n: usize) -> StiffnessStatistics {
        let p = self.base_pitch;
        let (mut sum, mut min, mut max) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            let k = self.at_position(p * i as f64 / n as f64);
            sum += k;
            min = min.min(k);
            max = max.max(k);
        }
        StiffnessStatistics { mean: sum / n as f64, min, max }
    }

    /// Mean stiffness over one period [N/m], used by the modal analyses and
    /// constant-stiffness runs.
    pub fn mean(&self) -> f64 {
        self.statistics(20_000).mean
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffnessStatistics {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}
