//! Rigid disk (and gear body): mass, transverse and polar inertia on one
//! node, and its gyroscopic coupling (SPEC §3).

use super::{dof, Mat5};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidDisk {
    pub mass: f64,
    /// Polar moment of inertia Ip [kg·m²].
    pub polar_inertia: f64,
    /// Diametral (transverse) moment of inertia Id [kg·m²].
    pub diametral_inertia: f64,
}

impl RigidDisk {
    /// An annulus of width `w`, bore `di` and outer diameter `d_out`.
    pub fn annulus(d_out: f64, di: f64, w: f64, density: f64) -> RigidDisk {
        let mass = density * std::f64::consts::PI * w * (d_out * d_out - di * di) / 4.0;
        let polar_inertia = mass * (d_out * d_out + di * di) / 8.0;
        let diametral_inertia = polar_inertia / 2.0 + mass * w * w / 12.0;
        RigidDisk { mass, polar_inertia, diametral_inertia }
    }

    pub fn mass_matrix(&self) -> Mat5 {
        Mat5::from_diagonal(&nalgebra::Vector5::new(
            self.mass,
            self.mass,
            self.diametral_inertia,
            self.diametral_inertia,
            self.polar_inertia,
        ))
    }

    /// Gyroscopic matrix for unit spin about +Z: `G[θx,θy] = +Ip`.
    pub fn gyroscopic(&self) -> Mat5 {
        let mut g = Mat5::zeros();
        g[(dof::TX, dof::TY)] = self.polar_inertia;
        g[(dof::TY, dof::TX)] = -self.polar_inertia;
        g
    }
}
