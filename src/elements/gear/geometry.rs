//! Gear-pair geometry from the gear data alone (ISO 21771, full-depth
//! teeth of the ISO 53 A rack, with profile shift and tip alteration:
//! [`crate::model::involute`]), SPEC §6.

use crate::model::involute::{operating, Rack, Tooth};
use crate::model::Gear;
use std::f64::consts::PI;

/// Derived geometry of a meshing pair; gear 1 is the driver. Lengths in m,
/// angles in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGeometry {
    pub z1: u32,
    pub z2: u32,
    pub normal_module: f64,
    pub transverse_module: f64,
    pub normal_pressure_angle: f64,
    pub helix_angle: f64,
    /// α_t = atan(tan α_n / cos β)
    pub transverse_pressure_angle: f64,
    /// Operating transverse pressure angle α_wt (α_t unshifted): the
    /// line of action's angle.
    pub operating_pressure_angle: f64,
    pub profile_shift1: f64,
    pub profile_shift2: f64,
    /// β_b = asin(sin β cos α_n)
    pub base_helix_angle: f64,
    pub pitch_radius1: f64,
    pub pitch_radius2: f64,
    pub base_radius1: f64,
    pub base_radius2: f64,
    pub tip_radius1: f64,
    pub tip_radius2: f64,
    pub root_radius1: f64,
    pub root_radius2: f64,
    /// Operating centre distance a_w (r₁ + r₂, or r₂ − r₁ internal, unshifted).
    pub centre_distance: f64,
    /// Tooth height, the mean of the two gears' m_n (2.25 + k): 2.25 m_n
    /// without tip alteration.
    pub tooth_height: f64,
    /// Common (smaller) face width b.
    pub face_width: f64,
    /// Transverse base pitch P_bt = π m_t cos α_t.
    pub base_pitch: f64,
    pub contact_ratio_transverse: f64,
    pub contact_ratio_overlap: f64,
    pub contact_ratio_total: f64,
    /// Virtual numbers of teeth z_v = z / cos³β.
    pub virtual_teeth1: f64,
    pub virtual_teeth2: f64,
}

impl PairGeometry {
    /// An external pair. Validation (`Model::validate`) guarantees equal
    /// module, pressure and helix angles; the driver's values are used.
    pub fn new(driver: &Gear, driven: &Gear) -> PairGeometry {
        PairGeometry::pair(driver, driven, false)
    }

    /// An internal pair (SPEC §12): the external `pinion` (gear 1, a
    /// planet) inside the internal `ring` (gear 2). The centre distance is
    /// (r₂ − r₁) cos α_t / cos α_wt, the ring's tip circle lies m_n (1 + x + k)
    /// inside its pitch circle, and the transverse contact ratio is ISO
    /// 21771's for an internal pair, (√(r_a1² − r_b1²) − √(r_a2² − r_b2²) +
    /// a_w sin α_wt)/p_bt. Cai's fit (made for external pairs) takes the
    /// ring's tooth as a rack's, 1/z_v2 = 0: an approximation, named in the README.
    pub fn internal(pinion: &Gear, ring: &Gear) -> PairGeometry {
        PairGeometry::pair(pinion, ring, true)
    }

    fn pair(driver: &Gear, driven: &Gear, internal: bool) -> PairGeometry {
        let beta = driver.helix_angle_rad;
        let an = driver.normal_pressure_angle_rad;
        let rack = Rack::of_gear(driver);
        let (mn, mt) = (rack.normal_module, rack.transverse_module);
        let (t1, t2) = (Tooth::of_gear(driver, false), Tooth::of_gear(driven, internal));
        let op = operating(&rack, &t1, &t2);
        let at = (an.tan() / beta.cos()).atan();
        let bb = (beta.sin() * an.cos()).asin();
        let (r1, r2) = (driver.pitch_diameter_m / 2.0, driven.pitch_diameter_m / 2.0);
        let (rb1, rb2) = (r1 * at.cos(), r2 * at.cos());
        let pbt = PI * mt * at.cos();
        let b = driver.face_width_m.min(driven.face_width_m);
        let eb = b * beta.sin() / (PI * mn);
        let c3 = beta.cos().powi(3);
        PairGeometry {
            z1: driver.teeth,
            z2: driven.teeth,
            normal_module: mn,
            transverse_module: mt,
            normal_pressure_angle: an,
            helix_angle: beta,
            transverse_pressure_angle: at,
            operating_pressure_angle: op.pressure_angle,
            profile_shift1: t1.shift,
            profile_shift2: t2.shift,
            base_helix_angle: bb,
            pitch_radius1: r1,
            pitch_radius2: r2,
            base_radius1: rb1,
            base_radius2: rb2,
            tip_radius1: rack.tip_radius(&t1),
            tip_radius2: rack.tip_radius(&t2),
            root_radius1: rack.root_radius(&t1),
            root_radius2: rack.root_radius(&t2),
            centre_distance: op.centre_distance,
            tooth_height: 0.5 * (rack.tooth_height(&t1) + rack.tooth_height(&t2)),
            face_width: b,
            base_pitch: pbt,
            contact_ratio_transverse: op.contact_ratio,
            contact_ratio_overlap: eb,
            contact_ratio_total: op.contact_ratio + eb,
            virtual_teeth1: driver.teeth as f64 / c3,
            virtual_teeth2: if internal { f64::INFINITY } else { driven.teeth as f64 / c3 },
        }
    }

    /// Mesh (tooth-pass) frequency [Hz] at driver speed `omega` [rad/s].
    pub fn mesh_frequency_hz(&self, omega: f64) -> f64 {
        self.z1 as f64 * omega.abs() / (2.0 * PI)
    }
}
