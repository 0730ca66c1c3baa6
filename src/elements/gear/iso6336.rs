//! ISO 6336-1 (method B) mesh stiffness of a spur or helical pair: the
//! single-tooth stiffness c′ and the mesh stiffness c_γα per unit face
//! width, the gear-rating standard's numbers against which Cai's (`cai.rs`)
//! can be compared. Checked against the KISSsoft reports of the NREL 5-MW
//! reference gearbox (`tests/reference_gearbox.rs`).
//!
//! c′_th = 1/q′, q′ = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2
//! + C7 x2/z_n2 + C8 x1² + C9 x2² [mm·µm/N], gear 1 the pinion (the fewer
//! teeth), z_n = z/(cos²β_b cos β), an internal gear's z_n2 = ∞;
//! c′ = c′_th C_M C_R C_B cos β with C_M = 0.8, C_B = [1 + 0.5 (1.2 −
//! h_fP/m_n)] [1 − 0.02 (20° − α_n)], and c_γα = c′ (0.75 ε_α + 0.25). The
//! load correction for F_t/b < 100 N/mm is left out (rated loads are above).

use super::PairGeometry;

const C: [f64; 9] = [0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182];
/// Theoretical to measured (ISO 6336-1's C_M).
pub const C_M: f64 = 0.8;

/// ISO 6336-1 stiffnesses of a pair per unit face width [N/m² = N/m per m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoStiffness {
    /// Theoretical single-tooth stiffness c′_th.
    pub c_th: f64,
    /// Single-tooth stiffness c′.
    pub c_prime: f64,
    /// Mesh stiffness c_γα.
    pub c_gamma_alpha: f64,
}

impl IsoStiffness {
    /// For `g` (gear 2 internal when its virtual teeth are infinite, as
    /// [`PairGeometry::internal`] makes it), with the gear-blank factor
    /// `c_r` (1 for solid gears; 1 + ln(b_s/b)/(5 e^{s_R/(5 m_n)}) for a
    /// web b_s and rim s_R) and the ISO 53 A rack's dedendum 1.25 m_n.
    pub fn new(g: &PairGeometry, c_r: f64) -> IsoStiffness {
        let internal = g.virtual_teeth2.is_infinite();
        let zn = |z: u32| z as f64 / (g.base_helix_angle.cos().powi(2) * g.helix_angle.cos());
        // gear 1 is the pinion: the external gear with fewer teeth
        let ((z1, x1), (z2, x2)) = if !internal && g.z2 < g.z1 {
            ((g.z2, g.profile_shift2), (g.z1, g.profile_shift1))
        } else {
            ((g.z1, g.profile_shift1), (g.z2, g.profile_shift2))
        };
        let (zn1, zn2) = (zn(z1), if internal { f64::INFINITY } else { zn(z2) });
        let q =
            C[0] + C[1] / zn1 + C[2] / zn2 + C[3] * x1 + C[4] * x1 / zn1 + C[5] * x2 + C[6] * x2 / zn2 + C[7] * x1 * x1 + C[8] * x2 * x2;
        // 1/q′ is N/(mm·µm) = 1e9 N/m²
        let c_th = 1e9 / q;
        let c_b = (1.0 + 0.5 * (1.2 - crate::model::involute::DEDENDUM)) * (1.0 - 0.02 * (20.0 - g.normal_pressure_angle.to_degrees()));
        let c_prime = c_th * C_M * c_r * c_b * g.helix_angle.cos();
        IsoStiffness { c_th, c_prime, c_gamma_alpha: c_prime * (0.75 * g.contact_ratio_transverse + 0.25) }
    }
}
