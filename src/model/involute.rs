//! Involute gear geometry of ISO 21771 with profile shift and tip
//! alteration: what a pair's teeth make of its operating pressure angle,
//! centre distance, tip and root circles, tip thickness and transverse
//! contact ratio. In the model layer because validation refuses a design
//! whose teeth do not work (undercut, pointed, contact ratio below 1,
//! unequal centre distances in a planetary stage); the elements build the
//! mesh from the same numbers.
//!
//! Conventions (ISO 21771, DIN 3960): tooth counts are positive, a pair
//! is external or internal; a positive profile shift `x` moves the tool
//! away from the gear's axis for an external gear and thickens an internal
//! gear's teeth (its tip and root circles move towards its axis), so an
//! internal pair's shifts add as x₁ + x₂ in inv α_wt, over z₁ − z₂ (< 0). The basic
//! rack is ISO 53 profile A: addendum 1·m_n, dedendum 1.25·m_n, root radius
//! 0.38·m_n. The tip alteration `k` (k·m_n, usually negative) shortens the
//! addendum: d_a = d + 2 m_n (1 + x + k) external, d − 2 m_n (1 + x + k)
//! internal.

use super::format::Gear;
use std::f64::consts::PI;

/// Basic rack (ISO 53 profile A) in units of the normal module.
pub const ADDENDUM: f64 = 1.0;
pub const DEDENDUM: f64 = 1.25;
pub const ROOT_RADIUS: f64 = 0.38;

/// The involute function inv α = tan α − α.
pub fn inv(alpha: f64) -> f64 {
    alpha.tan() - alpha
}

/// The angle α in (0, π/2) whose involute is `v` ≥ 0 (Newton from
/// Cheng's start, converged to the last bit in a few steps).
pub fn inv_inverse(v: f64) -> f64 {
    if v <= 0.0 {
        return 0.0;
    }
    let mut a = (3.0 * v).cbrt().min(1.5);
    for _ in 0..60 {
        let f = inv(a) - v;
        let next = a - f / a.tan().powi(2);
        let next = if next > 0.0 && next < 0.5 * PI { next } else { 0.5 * (a + if f > 0.0 { 0.0 } else { 0.5 * PI }) };
        if (next - a).abs() <= 1e-15 * a {
            return next;
        }
        a = next;
    }
    a
}

/// One gear's tooth data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tooth {
    pub teeth: u32,
    /// Reference (pitch) radius m_t z / 2 [m], as the model gives it.
    pub reference_radius: f64,
    /// Profile shift coefficient x.
    pub shift: f64,
    /// Tip alteration coefficient k (k·m_n shortens the addendum).
    pub tip_alteration: f64,
    /// An internal gear (a ring).
    pub internal: bool,
}

impl Tooth {
    /// A model gear's teeth (`internal` for a ring).
    pub fn of_gear(g: &Gear, internal: bool) -> Tooth {
        Tooth {
            teeth: g.teeth,
            reference_radius: 0.5 * g.pitch_diameter_m,
            shift: g.profile_shift,
            tip_alteration: g.tip_alteration,
            internal,
        }
    }
}

/// The common data of a pair: normal and transverse module [m] (m_n / cos β,
/// as the model's diameters give it), normal pressure angle and helix angle [rad].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rack {
    pub normal_module: f64,
    pub transverse_module: f64,
    pub normal_pressure_angle: f64,
    pub helix_angle: f64,
}

impl Rack {
    /// The rack of normal module `mn` [m]: m_t = m_n / cos β.
    pub fn of_module(mn: f64, normal_pressure_angle: f64, helix_angle: f64) -> Rack {
        Rack { normal_module: mn, transverse_module: mn / helix_angle.cos(), normal_pressure_angle, helix_angle }
    }

    /// The rack of a model gear: its module from the pitch diameter and
    /// teeth, as the gear gives them.
    pub fn of_gear(g: &Gear) -> Rack {
        let mt = g.pitch_diameter_m / g.teeth as f64;
        Rack {
            normal_module: g.pitch_diameter_m * g.helix_angle_rad.cos() / g.teeth as f64,
            transverse_module: mt,
            normal_pressure_angle: g.normal_pressure_angle_rad,
            helix_angle: g.helix_angle_rad,
        }
    }

    /// The tooth of `teeth` on this rack.
    pub fn tooth(&self, teeth: u32, shift: f64, tip_alteration: f64, internal: bool) -> Tooth {
        Tooth { teeth, reference_radius: 0.5 * self.transverse_module * teeth as f64, shift, tip_alteration, internal }
    }

    /// α_t = atan(tan α_n / cos β).
    pub fn transverse_pressure_angle(&self) -> f64 {
        (self.normal_pressure_angle.tan() / self.helix_angle.cos()).atan()
    }

    pub fn base_radius(&self, t: &Tooth) -> f64 {
        t.reference_radius * self.transverse_pressure_angle().cos()
    }

    /// Tip radius: r ± m_n (1 + x + k) (+ external, − internal).
    pub fn tip_radius(&self, t: &Tooth) -> f64 {
        let s = if t.internal { -1.0 } else { 1.0 };
        t.reference_radius + s * self.normal_module * (ADDENDUM + t.shift + t.tip_alteration)
    }

    /// Root radius: r ∓ m_n (1.25 − x) (− external, + internal).
    pub fn root_radius(&self, t: &Tooth) -> f64 {
        let s = if t.internal { -1.0 } else { 1.0 };
        t.reference_radius - s * self.normal_module * (DEDENDUM - t.shift)
    }

    /// Tooth height m_n (2.25 + k).
    pub fn tooth_height(&self, t: &Tooth) -> f64 {
        self.normal_module * (ADDENDUM + DEDENDUM + t.tip_alteration)
    }

    /// Transverse tooth thickness at the tip circle [m] (≤ 0: pointed). For
    /// an external tooth s(r) = 2r (s_t/d + inv α_t − inv α_r); an internal
    /// gear's tooth thins towards its tip (a smaller radius): s(r) =
    /// 2r (s_t/d − inv α_t + inv α_r); s_t = m_t (π/2 + 2 x tan α_n).
    pub fn tip_thickness(&self, t: &Tooth) -> f64 {
        let (r, ra, rb) = (t.reference_radius, self.tip_radius(t), self.base_radius(t));
        let st = self.transverse_module * (0.5 * PI + 2.0 * t.shift * self.normal_pressure_angle.tan());
        let at = self.transverse_pressure_angle();
        let aa = if ra > rb { (rb / ra).acos() } else { 0.0 };
        let s = if t.internal { -1.0 } else { 1.0 };
        2.0 * ra * (st / (2.0 * r) + s * (inv(at) - inv(aa)))
    }

    /// The least profile shift an external gear cut by the basic rack takes
    /// without undercut: x_min = 1.25 − 0.38 (1 − sin α_n) − z sin²α_t / (2 cos β)
    /// (the tool's addendum is the gear's dedendum).
    pub fn undercut_limit(&self, t: &Tooth) -> f64 {
        let at = self.transverse_pressure_angle();
        DEDENDUM
            - ROOT_RADIUS * (1.0 - self.normal_pressure_angle.sin())
            - t.teeth as f64 * at.sin().powi(2) / (2.0 * self.helix_angle.cos())
    }
}

/// The operating geometry of a pair (gear 1 external; gear 2 external or
/// internal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operating {
    /// Operating transverse pressure angle α_wt [rad].
    pub pressure_angle: f64,
    /// Operating centre distance a_w [m].
    pub centre_distance: f64,
    /// Reference centre distance r₁ + r₂ (r₂ − r₁ internal) [m].
    pub reference_centre_distance: f64,
    /// Transverse contact ratio ε_α on the real tip circles.
    pub contact_ratio: f64,
}

/// α_wt from inv α_wt = inv α_t + 2 tan α_n (x₁ + x₂)/(z₁ ± z₂) (+ external,
/// − internal), a_w = a cos α_t / cos α_wt, and ε_α = (√(r_a1² − r_b1²) ±
/// √(r_a2² − r_b2²) ∓ a_w sin α_wt)/p_bt. Unshifted, α_wt is α_t and a_w is a
/// exactly (no root finding).
pub fn operating(rack: &Rack, t1: &Tooth, t2: &Tooth) -> Operating {
    let at = rack.transverse_pressure_angle();
    let (z1, z2) = (t1.teeth as f64, t2.teeth as f64);
    let s = if t2.internal { -1.0 } else { 1.0 };
    let a = if t2.internal { t2.reference_radius - t1.reference_radius } else { t1.reference_radius + t2.reference_radius };
    let sum = t1.shift + t2.shift;
    let (awt, aw) = if sum == 0.0 {
        (at, a)
    } else {
        let w = inv_inverse(inv(at) + 2.0 * rack.normal_pressure_angle.tan() * sum / (z1 + s * z2));
        (w, a * at.cos() / w.cos())
    };
    let (ra1, rb1) = (rack.tip_radius(t1), rack.base_radius(t1));
    let (ra2, rb2) = (rack.tip_radius(t2), rack.base_radius(t2));
    let pbt = PI * rack.transverse_module * at.cos();
    let root = |ra: f64, rb: f64| (ra * ra - rb * rb).max(0.0).sqrt();
    let ea = (root(ra1, rb1) + s * root(ra2, rb2) - s * aw * awt.sin()) / pbt;
    Operating { pressure_angle: awt, centre_distance: aw, reference_centre_distance: a, contact_ratio: ea }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    #[test]
    fn the_inverse_involute_inverts() {
        // tan α − α cancels at small angles: 1e-13 from 5° on (gears run at 10°–35°)
        for d in [5.0, 14.5, 20.0, 28.118, 45.0, 70.0, 85.0] {
            let a = deg(d);
            assert!((inv_inverse(inv(a)) - a).abs() <= 1e-13 * a, "{d} deg: {}", inv_inverse(inv(a)) - a);
        }
        assert_eq!(inv_inverse(0.0), 0.0);
    }

    /// The NREL 5-MW reference gearbox (Nejad et al. 2016) against its
    /// KISSsoft reports (gfsReboucas/Drivetrain, @NREL_5MW/stage_0{1,2,3}.rtf):
    /// per stage m_n, β, teeth, the design's shifts (the KISSsoft input files
    /// stage_0?.Z1?, 10 digits) and tip alterations k·m_n, and the reported
    /// operating pressure angles [°] and transverse contact ratios (3
    /// decimals), a_w (the design's 863/584/861 mm) and tip and root
    /// diameters [mm] (3 decimals). stage_01.rtf was saved from an earlier
    /// state (x 0.617/0.8021/−0.5013 as printed, 4 decimals): its diameters
    /// are checked with those shifts, to the 5 µm their print allows.
    #[test]
    fn kisssoft_reports_of_the_nrel_5mw_reference_gearbox() {
        struct Stage {
            mn: f64,
            beta: f64,
            k_mm: f64,
            z: [u32; 3],
            x: [f64; 3],
            x_printed: [f64; 3],
            a_w_mm: f64,
            alpha_wt: [f64; 2],
            eps: [f64; 2],
            da: [f64; 3],
            df: [f64; 3],
            d_tol_mm: f64,
        }
        let stages = [
            Stage {
                mn: 0.045,
                beta: 0.0,
                k_mm: -10.861,
                z: [19, 17, 56],
                x: [0.6171342559, 0.802, -0.5011746547],
                x_printed: [0.617, 0.8021, -0.5013],
                a_w_mm: 863.0,
                alpha_wt: [28.118, 17.161],
                eps: [1.115, 1.278],
                da: [978.808, 905.470, 2475.118],
                df: [798.030, 724.692, 2677.618],
                d_tol_mm: 5e-3,
            },
            Stage {
                mn: 0.021,
                beta: 0.0,
                k_mm: -1.75,
                z: [18, 36, 93],
                x: [0.389, 0.5038693136, 0.1171157398],
                x_printed: [0.389, 0.5038693136, 0.1171157398],
                a_w_mm: 584.0,
                alpha_wt: [24.169, 15.630],
                eps: [1.370, 1.618],
                da: [432.838, 815.663, 1906.081],
                df: [341.838, 724.663, 2000.581],
                d_tol_mm: 1e-3,
            },
            // stage 3: pinion and wheel (no ring; its third column repeats the wheel)
            Stage {
                mn: 0.014,
                beta: 10.0,
                k_mm: -0.938,
                z: [24, 95, 95],
                x: [0.48, 0.6690873067, 0.6690873067],
                x_printed: [0.48, 0.6690873067, 0.6690873067],
                a_w_mm: 861.0,
                alpha_wt: [22.856, 22.856],
                eps: [1.463, 1.463],
                da: [380.747, 1395.376, 1395.376],
                df: [319.623, 1334.252, 1334.252],
                d_tol_mm: 1e-3,
            },
        ];
        for (n, st) in stages.iter().enumerate() {
            let rack = Rack::of_module(st.mn, deg(20.0), deg(st.beta));
            let k = st.k_mm * 1e-3 / st.mn;
            let planetary = n < 2;
            let teeth = |x: [f64; 3]| {
                [rack.tooth(st.z[0], x[0], k, false), rack.tooth(st.z[1], x[1], k, false), rack.tooth(st.z[2], x[2], 0.0, planetary)]
            };
            let [a, b, c] = teeth(st.x);
            let meshes = if planetary { vec![operating(&rack, &a, &b), operating(&rack, &b, &c)] } else { vec![operating(&rack, &a, &b)] };
            for (m, o) in meshes.iter().enumerate() {
                let what = format!("stage {} mesh {m}", n + 1);
                assert!((o.centre_distance * 1e3 - st.a_w_mm).abs() < 2e-5, "{what}: a_w {} mm", o.centre_distance * 1e3);
                // the print's half unit (stage 2's 15.62949° is printed 15.630)
                assert!((o.pressure_angle.to_degrees() - st.alpha_wt[m]).abs() < 5.2e-4, "{what}: α_wt {}", o.pressure_angle.to_degrees());
                assert!((o.contact_ratio - st.eps[m]).abs() < 5e-4, "{what}: ε_α {}", o.contact_ratio);
            }
            let printed = teeth(st.x_printed);
            for (i, t) in printed.iter().enumerate().take(if planetary { 3 } else { 2 }) {
                let (da, df) = (2e3 * rack.tip_radius(t), 2e3 * rack.root_radius(t));
                assert!((da - st.da[i]).abs() < st.d_tol_mm, "stage {} gear {i}: d_a {da} mm", n + 1);
                assert!((df - st.df[i]).abs() < st.d_tol_mm, "stage {} gear {i}: d_f {df} mm", n + 1);
                assert!(rack.tip_thickness(t) > 0.0 && (t.internal || t.shift >= rack.undercut_limit(t)));
            }
        }
    }

    #[test]
    fn unshifted_is_the_standard_pair_exactly() {
        let rack = Rack::of_module(0.004, deg(20.0), deg(15.0));
        let t = |z| rack.tooth(z, 0.0, 0.0, false);
        let o = operating(&rack, &t(50), &t(125));
        assert_eq!(o.pressure_angle, rack.transverse_pressure_angle());
        assert_eq!(o.centre_distance, t(50).reference_radius + t(125).reference_radius);
    }

    #[test]
    fn a_shift_that_points_the_tooth_or_undercuts_shows() {
        let rack = Rack::of_module(0.01, deg(20.0), 0.0);
        // a 12-tooth pinion: undercut below x_min = 1 − 12 sin²20°/2 = 0.298
        // (the rack's 1.25 dedendum less its 0.38 root radius's rise), its
        // tooth pointed at x = 1.2 (tip thickness < 0) and not at 0
        let t = |x| rack.tooth(12, x, 0.0, false);
        let limit = rack.undercut_limit(&t(0.0));
        let expected = 1.25 - 0.38 * (1.0 - deg(20.0).sin()) - 6.0 * deg(20.0).sin().powi(2);
        assert!((limit - expected).abs() < 1e-15 && (limit - 0.298).abs() < 1e-3, "{limit}");
        assert!(rack.tip_thickness(&t(0.0)) > 0.0);
        assert!(rack.tip_thickness(&t(1.2)) < 0.0, "{}", rack.tip_thickness(&t(1.2)));
    }
}
