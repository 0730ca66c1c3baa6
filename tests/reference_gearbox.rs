//! The NREL 5-MW reference gearbox (Nejad, Guo, Gao & Moan, Wind Energy 19,
//! 2016) against its published ratings (issue 28, item 3): its five meshes
//! from their tooth data (docs/nrel5mw_reference/sources.md: the KISSsoft
//! input files' shifts), the ISO 6336-1 stiffnesses against the KISSsoft
//! reports' c′ and c_γα, and Cai's mean stiffness, which the time response
//! uses, against c_γα × b (the ratio per mesh; docs/nrel5mw_reference/stiffness.md).

use drivetrain::elements::gear::{CaiStiffness, IsoStiffness, PairGeometry};
use drivetrain::model::Gear;

struct Mesh {
    name: &'static str,
    mn_m: f64,
    helix_deg: f64,
    face_width_m: f64,
    /// (teeth, shift, tip alteration k·m_n [mm]) of gear 1 (a sun, a
    /// planet, the pinion) and gear 2 (a planet, a ring, the wheel)
    g1: (u32, f64, f64),
    g2: (u32, f64, f64),
    internal: bool,
    /// the report's gear-blank factor C_R (web b_s/b 0.25 and the rim)
    c_r: f64,
    /// KISSsoft c′ and c_γα [N/(mm·µm)]
    c_prime: f64,
    c_gamma_alpha: f64,
    /// Cai's mean stiffness over c_γα·b, as measured here (documented)
    cai_over_iso: f64,
}

const MESHES: [Mesh; 5] = [
    Mesh {
        name: "stage 1 sun–planet",
        mn_m: 0.045,
        helix_deg: 0.0,
        face_width_m: 0.491,
        g1: (19, 0.6171342559, -10.861),
        g2: (17, 0.802, -10.861),
        internal: false,
        c_r: 0.862,
        c_prime: 12.362,
        c_gamma_alpha: 13.426,
        cai_over_iso: 1.1133,
    },
    Mesh {
        name: "stage 1 planet–ring",
        mn_m: 0.045,
        helix_deg: 0.0,
        face_width_m: 0.491,
        g1: (17, 0.802, -10.861),
        g2: (56, -0.5011746547, 0.0),
        internal: true,
        c_r: 0.862,
        c_prime: 13.289,
        c_gamma_alpha: 16.063,
        cai_over_iso: 1.0137,
    },
    Mesh {
        name: "stage 2 sun–planet",
        mn_m: 0.021,
        helix_deg: 0.0,
        face_width_m: 0.55,
        g1: (18, 0.389, -1.75),
        g2: (36, 0.5038693136, -1.75),
        internal: false,
        c_r: 0.862,
        c_prime: 12.240,
        c_gamma_alpha: 15.640,
        cai_over_iso: 1.3660,
    },
    Mesh {
        name: "stage 2 planet–ring",
        mn_m: 0.021,
        helix_deg: 0.0,
        face_width_m: 0.55,
        g1: (36, 0.5038693136, -1.75),
        g2: (93, 0.1171157398, 0.0),
        internal: true,
        c_r: 0.862,
        c_prime: 14.053,
        c_gamma_alpha: 20.563,
        cai_over_iso: 1.3822,
    },
    Mesh {
        name: "stage 3 pinion–wheel",
        mn_m: 0.014,
        helix_deg: 10.0,
        face_width_m: 0.36,
        g1: (24, 0.48, -0.938),
        g2: (95, 0.6690873067, -0.938),
        internal: false,
        c_r: 0.898,
        c_prime: 13.832,
        c_gamma_alpha: 18.632,
        cai_over_iso: 0.9555,
    },
];

fn pair(m: &Mesh) -> PairGeometry {
    let beta = m.helix_deg.to_radians();
    let gear = |(z, x, k_mm): (u32, f64, f64)| Gear {
        node: 0,
        teeth: z,
        pitch_diameter_m: m.mn_m / beta.cos() * z as f64,
        face_width_m: m.face_width_m,
        normal_pressure_angle_rad: 20f64.to_radians(),
        helix_angle_rad: beta,
        bore_diameter_m: 0.0,
        density_kg_m3: 7830.0,
        profile_shift: x,
        tip_alteration: k_mm * 1e-3 / m.mn_m,
    };
    let (a, b) = (gear(m.g1), gear(m.g2));
    if m.internal {
        PairGeometry::internal(&a, &b)
    } else {
        PairGeometry::new(&a, &b)
    }
}

#[test]
fn iso_6336_stiffnesses_are_kisssofts() {
    // N/(mm·µm) = 1e9 N/m²; the reports print 3 decimals
    for m in &MESHES {
        let s = IsoStiffness::new(&pair(m), m.c_r);
        let (cp, cga) = (s.c_prime / 1e9, s.c_gamma_alpha / 1e9);
        assert!((cp / m.c_prime - 1.0).abs() < 6e-4, "{}: c′ {cp:.4} vs KISSsoft {}", m.name, m.c_prime);
        assert!((cga / m.c_gamma_alpha - 1.0).abs() < 6e-4, "{}: c_γα {cga:.4} vs KISSsoft {}", m.name, m.c_gamma_alpha);
    }
}

#[test]
fn cai_against_iso_mesh_stiffness_per_mesh() {
    // The time response's mesh stiffness (Cai's, its mean over a mesh
    // period) against the rating's c_γα b: the ratios of the table in
    // docs/nrel5mw_reference/stiffness.md, to their 4 decimals.
    for m in &MESHES {
        let g = pair(m);
        let cai = CaiStiffness::new(&g).mean();
        let ratio = cai / (m.c_gamma_alpha * 1e9 * m.face_width_m);
        assert!((ratio - m.cai_over_iso).abs() < 6e-5, "{}: Cai / c_γα b = {ratio:.5}", m.name);
    }
    // Why they differ: Cai's fit is of theoretical (Umezawa's) stiffness
    // and grows with b/h. Against ISO's theoretical c′_th (no C_M, C_R,
    // C_B) times (0.75 ε_α + 0.25), Cai is below it for the narrow stage-1
    // and helical stage-3 teeth and at it for the wide stage-2 ones.
    let theory: Vec<f64> = MESHES
        .iter()
        .map(|m| {
            let g = pair(m);
            let s = IsoStiffness::new(&g, m.c_r);
            CaiStiffness::new(&g).mean() / (s.c_th * (0.75 * g.contact_ratio_transverse + 0.25) * m.face_width_m)
        })
        .collect();
    assert!(theory.iter().all(|&r| r > 0.6 && r < 1.1), "{theory:?}");
    let bh = |m: &Mesh| m.face_width_m / pair(m).tooth_height;
    assert!(bh(&MESHES[2]) > 2.0 * bh(&MESHES[0]) && theory[2] > theory[0] + 0.1, "{theory:?}");
}
