//! Helical gear pair: ISO 21771 geometry, the Kubur et al. (2004) mesh
//! vector h (K = k h hᵀ), Cai's (1995) time-varying mesh stiffness, and
//! ISO 6336-1's rating stiffnesses to compare it with.

pub mod cai;
pub mod geometry;
pub mod iso6336;
pub mod mesh;

pub use cai::CaiStiffness;
pub use geometry::PairGeometry;
pub use iso6336::IsoStiffness;
pub use mesh::MeshVector;
