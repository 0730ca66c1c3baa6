//! Helical gear pair: ISO 21771 geometry, the Kubur et al. (2004) mesh
//! vector h (K = k h hᵀ) and Cai's (1995) time-varying mesh stiffness.

pub mod cai;
pub mod geometry;
pub mod mesh;

pub use cai::CaiStiffness;
pub use geometry::PairGeometry;
pub use mesh::MeshVector;
