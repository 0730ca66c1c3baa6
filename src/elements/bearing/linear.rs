//! Linear (roller) bearing: constant coefficients given directly (Table 2).

use super::BearingCoefficients;
use crate::model::LinearBearing;
use nalgebra::Matrix2;

impl LinearBearing {
    pub fn coefficients(&self) -> BearingCoefficients {
        BearingCoefficients {
            k: Matrix2::new(self.kxx_n_m, self.kxy_n_m, self.kyx_n_m, self.kyy_n_m),
            c: Matrix2::new(self.cxx_n_s_m, self.cxy_n_s_m, self.cyx_n_s_m, self.cyy_n_s_m),
        }
    }
}
