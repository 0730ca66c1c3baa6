//! Timoshenko shaft element (Nelson 1980) with torsion (Rao et al. 1998):
//! shear deformation, rotary inertia, gyroscopic coupling and a torsional
//! bar, 5 DOF per node. Formulas: SPEC §2.

use super::{dof, Mat10};
use crate::model::Material;
use nalgebra::SMatrix;

type Mat4 = SMatrix<f64, 4, 4>;

/// Annular cross-section properties.
#[derive(Debug, Clone, Copy)]
pub struct Section {
    pub area: f64,
    /// Second moment of area about a diameter.
    pub inertia: f64,
    /// Polar moment, 2I.
    pub polar: f64,
    /// Cowper's shear coefficient κ for a hollow circle.
    pub shear_coefficient: f64,
}

impl Section {
    pub fn annulus(outer: f64, inner: f64, poisson: f64) -> Section {
        let pi = std::f64::consts::PI;
        let area = pi * (outer * outer - inner * inner) / 4.0;
        let inertia = pi * (outer.powi(4) - inner.powi(4)) / 64.0;
        let m = inner / outer;
        let m2 = m * m;
        let nu = poisson;
        let shear_coefficient = 6.0 * (1.0 + nu) * (1.0 + m2).powi(2) / ((7.0 + 6.0 * nu) * (1.0 + m2).powi(2) + (20.0 + 12.0 * nu) * m2);
        Section { area, inertia, polar: 2.0 * inertia, shear_coefficient }
    }
}

/// One shaft element between two consecutive nodes.
#[derive(Debug, Clone, Copy)]
pub struct ShaftElement {
    pub length: f64,
    pub section: Section,
    pub material: Material,
    /// Shear parameter Φ = 12EI/(κGAL²); 0 gives Euler–Bernoulli.
    pub phi: f64,
}

// Element DOF indices of the two bending planes, (w1, ψ1, w2, ψ2).
const XZ: [usize; 4] = [dof::X, dof::TY, 5 + dof::X, 5 + dof::TY];
const YZ: [usize; 4] = [dof::Y, dof::TX, 5 + dof::Y, 5 + dof::TX];
// θx = -∂y/∂z, so the Y–Z plane sees ψ = -θx: T = diag(1, -1, 1, -1).
const YZ_SIGN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

impl ShaftElement {
    pub fn new(length: f64, outer: f64, inner: f64, material: Material) -> ShaftElement {
        let section = Section::annulus(outer, inner, material.poisson_ratio);
        let g = material.youngs_modulus_pa / (2.0 * (1.0 + material.poisson_ratio));
        let phi = 12.0 * material.youngs_modulus_pa * section.inertia / (section.shear_coefficient * g * section.area * length * length);
        ShaftElement { length, section, material, phi }
    }

    /// The same element with shear deformation switched off (Φ = 0).
    pub fn euler_bernoulli(mut self) -> ShaftElement {
        self.phi = 0.0;
        self
    }

    pub fn shear_modulus(&self) -> f64 {
        self.material.youngs_modulus_pa / (2.0 * (1.0 + self.material.poisson_ratio))
    }

    fn place_planes(plane: &Mat4) -> Mat10 {
        let mut m = Mat10::zeros();
        for a in 0..4 {
            for b in 0..4 {
                m[(XZ[a], XZ[b])] += plane[(a, b)];
                m[(YZ[a], YZ[b])] += YZ_SIGN[a] * YZ_SIGN[b] * plane[(a, b)];
            }
        }
        m
    }

    fn rotary_terms(&self) -> (f64, f64, f64) {
        let (l, p) = (self.length, self.phi);
        ((3.0 - 15.0 * p) * l, (4.0 + 5.0 * p + 10.0 * p * p) * l * l, (-1.0 - 5.0 * p + 5.0 * p * p) * l * l)
    }

    /// Consistent mass: translational + rotary inertia per plane, and torsion.
    pub fn mass(&self) -> Mat10 {
        let (l, p) = (self.length, self.phi);
        let rho = self.material.density_kg_m3;
        let a = self.section.area;
        let i = self.section.inertia;
        let t1 = 312.0 + 588.0 * p + 280.0 * p * p;
        let t2 = (44.0 + 77.0 * p + 35.0 * p * p) * l;
        let t3 = 108.0 + 252.0 * p + 140.0 * p * p;
        let t4 = (26.0 + 63.0 * p + 35.0 * p * p) * l;
        let t5 = (8.0 + 14.0 * p + 7.0 * p * p) * l * l;
        let t6 = (6.0 + 14.0 * p + 7.0 * p * p) * l * l;
        let ct = rho * a * l / (840.0 * (1.0 + p).powi(2));
        let mt = Mat4::new(t1, t2, t3, -t4, t2, t5, t4, -t6, t3, t4, t1, -t2, -t4, -t6, -t2, t5) * ct;
        let (r2, r3, r4) = self.rotary_terms();
        let cr = rho * i / (30.0 * l * (1.0 + p).powi(2));
        let mr = Mat4::new(36.0, r2, -36.0, r2, r2, r3, -r2, r4, -36.0, -r2, 36.0, -r2, r2, r4, -r2, r3) * cr;
        let mut m = Self::place_planes(&(mt + mr));
        let jt = rho * self.section.polar * l / 6.0;
        m[(dof::TZ, dof::TZ)] = 2.0 * jt;
        m[(5 + dof::TZ, 5 + dof::TZ)] = 2.0 * jt;
        m[(dof::TZ, 5 + dof::TZ)] = jt;
        m[(5 + dof::TZ, dof::TZ)] = jt;
        m
    }

    /// Bending (with shear) and torsional stiffness.
    pub fn stiffness(&self) -> Mat10 {
        let (l, p) = (self.length, self.phi);
        let ei = self.material.youngs_modulus_pa * self.section.inertia;
        let c = ei / (l.powi(3) * (1.0 + p));
        let kb = Mat4::new(
            12.0,
            6.0 * l,
            -12.0,
            6.0 * l,
            6.0 * l,
            (4.0 + p) * l * l,
            -6.0 * l,
            (2.0 - p) * l * l,
            -12.0,
            -6.0 * l,
            12.0,
            -6.0 * l,
            6.0 * l,
            (2.0 - p) * l * l,
            -6.0 * l,
            (4.0 + p) * l * l,
        ) * c;
        let mut k = Self::place_planes(&kb);
        let kt = self.shear_modulus() * self.section.polar / l;
        k[(dof::TZ, dof::TZ)] = kt;
        k[(5 + dof::TZ, 5 + dof::TZ)] = kt;
        k[(dof::TZ, 5 + dof::TZ)] = -kt;
        k[(5 + dof::TZ, dof::TZ)] = -kt;
        k
    }

    /// Gyroscopic matrix for unit spin about +Z (skew-symmetric), SPEC §2.
    pub fn gyroscopic(&self) -> Mat10 {
        let (l, p) = (self.length, self.phi);
        let c = self.material.density_kg_m3 * self.section.polar / (30.0 * l * (1.0 + p).powi(2));
        let (r2, r3, r4) = self.rotary_terms();
        // Rows/columns in the order x_i y_i θx_i θy_i x_j y_j θx_j θy_j.
        #[rustfmt::skip]
        let g8: [[f64; 8]; 8] = [
            [0.0, 36.0, -r2, 0.0, 0.0, -36.0, -r2, 0.0],
            [-36.0, 0.0, 0.0, -r2, 36.0, 0.0, 0.0, -r2],
            [r2, 0.0, 0.0, r3, -r2, 0.0, 0.0, r4],
            [0.0, r2, -r3, 0.0, 0.0, -r2, -r4, 0.0],
            [0.0, -36.0, r2, 0.0, 0.0, 36.0, r2, 0.0],
            [36.0, 0.0, 0.0, r2, -36.0, 0.0, 0.0, r2],
            [r2, 0.0, 0.0, r4, -r2, 0.0, 0.0, r3],
            [0.0, r2, -r4, 0.0, 0.0, -r2, -r3, 0.0],
        ];
        const MAP: [usize; 8] = [0, 1, 2, 3, 5, 6, 7, 8];
        let mut g = Mat10::zeros();
        for a in 0..8 {
            for b in 0..8 {
                g[(MAP[a], MAP[b])] = c * g8[a][b];
            }
        }
        g
    }
}
