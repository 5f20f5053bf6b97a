//! The surfaces both bakers see: the terrain's triangle grid and its lumel patches,
//! the meshes placed on it, and the orthographic light views that frame them.

pub mod light_view;
pub mod mesh;
pub mod terrain;
pub mod terrain_mesh;
