//! The terrain as triangles for rasterising (the light pass and the preview): the
//! vertex grid, two triangles a cell, and the skirts that close its sides.

use super::terrain::Terrain;
use glam::Vec3;

/// Skirts: vertical walls hanging from the terrain's border down to below its lowest
/// point, wound to face outward. The surface alone is open at its sides, so a ray that
/// enters the ground under a slope could leave through the border unseen by a light
/// camera that culls back faces; with the skirts the ground is a closed solid, and a
/// light camera sees an occluder wherever the ray tracer's ray would hit the surface.
///
/// Returns vertices and triangle indices (into the returned vertices).
pub fn terrain_skirts(t: &Terrain) -> (Vec<Vec3>, Vec<u32>) {
    let (lo, hi) = t.height_range();
    let bottom = lo - 1.0 - 0.01 * (hi - lo);
    // The border, counter-clockwise seen from above (+y), as (i, j) vertices.
    let mut ring: Vec<(usize, usize)> = Vec::new();
    ring.extend((0..t.nx - 1).map(|i| (i, 0)));
    ring.extend((0..t.nz - 1).map(|j| (t.nx - 1, j)));
    ring.extend((1..t.nx).rev().map(|i| (i, t.nz - 1)));
    ring.extend((1..t.nz).rev().map(|j| (0, j)));
    let mut verts = Vec::with_capacity(ring.len() * 2);
    for &(i, j) in &ring {
        let top = t.vertex(i, j);
        verts.push(top);
        verts.push(Vec3::new(top.x, bottom, top.z));
    }
    let n = ring.len() as u32;
    let mut idx = Vec::with_capacity(ring.len() * 6);
    for k in 0..n {
        let (a, b) = (2 * k, 2 * ((k + 1) % n));
        // Same handedness as the surface's triangles, so outward faces are front faces.
        idx.extend_from_slice(&[a, a + 1, b + 1, a, b + 1, b]);
    }
    (verts, idx)
}

/// The surface's triangles as indices into [`terrain_points`]: two a cell, diagonal
/// (i, j)–(i+1, j+1), wound (i,j), (i+1,j), (i+1,j+1) and (i,j), (i+1,j+1), (i,j+1) —
/// clockwise in a light camera's framebuffer for faces that face the light.
pub fn terrain_indices(t: &Terrain) -> Vec<u32> {
    let mut indices = Vec::with_capacity(t.cells_x() * t.cells_z() * 6);
    for j in 0..t.cells_z() {
        for i in 0..t.cells_x() {
            let v = |i: usize, j: usize| (j * t.nx + i) as u32;
            indices.extend_from_slice(&[
                v(i, j),
                v(i + 1, j),
                v(i + 1, j + 1),
                v(i, j),
                v(i + 1, j + 1),
                v(i, j + 1),
            ]);
        }
    }
    indices
}

/// The world positions the light views must contain: every terrain vertex.
pub fn terrain_points(t: &Terrain) -> Vec<Vec3> {
    (0..t.nz)
        .flat_map(|j| (0..t.nx).map(move |i| t.vertex(i, j)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skirts_face_outward() {
        let t = Terrain::from_heights(
            3,
            4,
            6.0,
            vec![1.0, 2.0, 1.5, 0.5, 3.0, 1.0, 2.0, 0.0, 1.0, 1.0, 2.0, 0.7],
        );
        let (v, idx) = terrain_skirts(&t);
        let centre = Vec3::new(3.0, 0.0, 3.0);
        for tri in idx.chunks(3) {
            let (a, b, c) = (v[tri[0] as usize], v[tri[1] as usize], v[tri[2] as usize]);
            // The surface's winding has a downward geometric normal for an upward face;
            // likewise the skirt's geometric normal must point inward.
            let n = (b - a).cross(c - a);
            let out = ((a + b + c) / 3.0 - centre) * Vec3::new(1.0, 0.0, 1.0);
            assert!(n.dot(out) < 0.0, "{tri:?}");
        }
        // A surface triangle's geometric normal points down for the same convention.
        let (a, b, c) = (
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
        );
        assert!((b - a).cross(c - a).y < 0.0);
    }
}
