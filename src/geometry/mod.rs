//! The surfaces both bakers see: the terrain's triangle grid and its lumel patches,
//! the meshes placed on it, and the orthographic light views that frame them.

pub mod light_view;
pub mod mesh;
pub mod objects;
pub mod terrain;
pub mod terrain_mesh;
pub mod triangle;

use glam::Vec3;

/// The eight corners of the axis-aligned box from `lo` to `hi`; bit 0 of the index picks
/// x, bit 1 y and bit 2 z (0: `lo`, 1: `hi`).
pub fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}
