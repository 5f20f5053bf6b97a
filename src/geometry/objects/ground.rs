//! Where an atlas texel lies against the terrain, which both bakers ask: a mesh's
//! part under the ground gets no light (the Vulkan raster hides it behind the ground;
//! the cpu leaves it out of a texel's samples and scales the texel by its share above).

use super::texels::Piece;
use super::AtlasTriangle;
use crate::geometry::terrain::Terrain;
use glam::{Vec2, Vec3};

/// Whether `p` lies under the terrain: a mesh's buried part gets no light (the
/// Vulkan raster hides it behind the ground; a horizon walked from below the
/// surface would still find sky downhill).
pub fn buried(t: &Terrain, p: Vec3) -> bool {
    let inside = (0.0..=t.sx).contains(&p.x) && (0.0..=t.sz).contains(&p.z);
    inside && p.y < t.height_at(p.x, p.z)
}

/// The area-weighted share of the texel at `corner` above the ground, from a
/// 16×16 grid (height look-ups, no rays): a wall's texel at the ground line holds
/// its light times this share, so the ground line's place within the texel is not
/// left to the light samples' few points.
pub fn exposed(terrain: &Terrain, tris: &[AtlasTriangle], pieces: &[Piece], corner: Vec2) -> f32 {
    let (mut up, mut all) = (0.0f64, 0.0f64);
    for (density, p) in share_grid(tris, pieces, corner) {
        all += density as f64;
        if !buried(terrain, p) {
            up += density as f64;
        }
    }
    if all == 0.0 {
        // A sliver between the grid's points: its centroid decides.
        return if centroid_buried(terrain, tris, pieces) {
            0.0
        } else {
            1.0
        };
    }
    (up / all) as f32
}

/// Whether the triangle lies wholly above the terrain: its lowest corner at or above
/// the highest grid vertex of the cells its horizontal bounds touch (the surface's
/// highest point over a region is one of them), so none of it can be buried.
pub fn above_ground(terrain: &Terrain, tri: &AtlasTriangle) -> bool {
    let [a, b, c] = tri.world;
    let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
    terrain
        .highest_vertex_under(lo, hi)
        .is_none_or(|top| lo.y >= top)
}

/// Every texel's share above the ground ([`exposed`]; 1 for an unmapped texel and
/// where all its triangles are [`above_ground`]).
pub fn texel_shares(terrain: &Terrain, atlas: &super::ObjectAtlas) -> Vec<f32> {
    use rayon::prelude::*;
    let above: Vec<bool> = atlas
        .triangles
        .par_iter()
        .map(|t| above_ground(terrain, t))
        .collect();
    let w = atlas.size[0] as usize;
    (0..atlas.texel_count())
        .into_par_iter()
        .map(|t| {
            let pieces = atlas.texels.of(t);
            if pieces.iter().all(|p| above[p.triangle as usize]) {
                return 1.0;
            }
            let corner = Vec2::new((t % w) as f32, (t / w) as f32);
            exposed(terrain, &atlas.triangles, pieces, corner)
        })
        .collect()
}

/// Whether [`exposed`] is 0 (the texel wholly under the ground), stopping at the first
/// point above it: the Vulkan baker asks this of every texel, and on the forest's atlas
/// the whole share took about 1–2 s of a bake's preparation.
pub fn wholly_buried(
    terrain: &Terrain,
    tris: &[AtlasTriangle],
    pieces: &[Piece],
    corner: Vec2,
) -> bool {
    let mut any = false;
    for (_, p) in share_grid(tris, pieces, corner) {
        if !buried(terrain, p) {
            return false;
        }
        any = true;
    }
    any || centroid_buried(terrain, tris, pieces)
}

/// The 16×16 grid of [`exposed`] over the texel at `corner`: each point some piece
/// covers, in world space, with its triangle's density (world area per atlas area).
fn share_grid<'a>(
    tris: &'a [AtlasTriangle],
    pieces: &'a [Piece],
    corner: Vec2,
) -> impl Iterator<Item = (f32, Vec3)> + 'a {
    const M: u32 = 16;
    (0..M * M).filter_map(move |k| {
        let (a, b) = (k % M, k / M);
        let p = corner + Vec2::new((a as f32 + 0.5) / M as f32, (b as f32 + 0.5) / M as f32);
        let pc = pieces
            .iter()
            .find(|pc| tris[pc.triangle as usize].contains(p))?;
        let tri = &tris[pc.triangle as usize];
        Some((tri.density, tri.world_at(p)))
    })
}

/// Whether the first piece's centroid lies under the ground (a sliver no grid point
/// falls on).
fn centroid_buried(terrain: &Terrain, tris: &[AtlasTriangle], pieces: &[Piece]) -> bool {
    let tri = &tris[pieces[0].triangle as usize];
    buried(terrain, tri.world_at(pieces[0].centroid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::objects::texels::TexelPieces;

    /// Texel (0, 0) over flat ground at 0, its surface standing from height `y0` at
    /// v = 0 to `y0 + 1` at v = 1, covering the UV corner triangle of side `side` (or
    /// the whole texel for 1).
    fn texel(y0: f32, side: f32) -> Vec<AtlasTriangle> {
        let tri = |uv: [Vec2; 3]| AtlasTriangle {
            world: uv.map(|p| Vec3::new(p.x, y0 + p.y, 0.5)),
            uv,
            normal: Vec3::Z,
            density: 1.0,
            source: 0,
        };
        let (o, x, y) = (Vec2::ZERO, Vec2::X * side, Vec2::Y * side);
        let mut out = vec![tri([o, x, y])];
        if side == 1.0 {
            out.push(tri([x, Vec2::ONE, y]));
        }
        out
    }

    #[test]
    fn wholly_buried_is_an_exposed_share_of_zero() {
        let ground = Terrain::from_heights(2, 2, 1.0, vec![0.0; 4]);
        // (lowest height, covered side, wholly buried): above, half under, just under
        // at its foot, all under, and two slivers no grid point falls on.
        for (y0, side, want) in [
            (0.5, 1.0, false),
            (-0.5, 1.0, false),
            (-0.01, 1.0, false),
            (-2.0, 1.0, true),
            (-0.5, 0.02, true),
            (0.5, 0.02, false),
        ] {
            let tris = texel(y0, side);
            let pieces = TexelPieces::new(&tris, [1, 1]);
            let of = pieces.of(0);
            let share = exposed(&ground, &tris, of, Vec2::ZERO);
            let wholly = wholly_buried(&ground, &tris, of, Vec2::ZERO);
            assert_eq!(wholly, want, "y0 {y0}, side {side}: share {share}");
            assert_eq!(wholly, share == 0.0, "y0 {y0}, side {side}: share {share}");
        }
    }
}
