//! Regions of a lightmap (`--region U0,V0,W,H`, `--tiles N --tile-index I`): the
//! window a part bakes, the row bands of about equal predicted cost a tiled bake is cut
//! into, and the hash that ties parts to their scene and flags.

use super::BakeOptions;
use crate::scene::Scene;

pub use crate::lightmap::region::Region;

/// Predicted cost of each row of the lightmap for `opts`: every lumel costs 1, plus,
/// for each placed mesh, its triangles / 64 for each lumel its bounds cover in that row
/// (a ray near a mesh walks the BVH deeper, and its shadow lumels refine). Rough, and
/// the same for every part, which is what a split needs.
pub fn row_costs(scene: &Scene, opts: &BakeOptions) -> Vec<f64> {
    let (w, h) = opts.size;
    let [sx, sz] = scene.terrain.size;
    let mut cost = vec![w as f64; h as usize];
    for m in &scene.meshes {
        let c = m.world_corners();
        let (lo, hi) = c
            .iter()
            .fold((c[0], c[0]), |(a, b), p| (a.min(*p), b.max(*p)));
        let v0 = ((lo.z / sz * h as f32).floor().max(0.0) as usize).min(h as usize);
        let v1 = ((hi.z / sz * h as f32).ceil().max(0.0) as usize).min(h as usize);
        let cols = ((hi.x - lo.x) / sx * w as f32).max(1.0) as f64;
        let per = m.mesh.triangles.len() as f64 / 64.0 * cols;
        for r in &mut cost[v0..v1] {
            *r += per;
        }
    }
    cost
}

/// Band `index` of `n` row bands of about equal predicted cost: the boundaries are the
/// rows where the running cost crosses k/n of the total, every band at least one row.
pub fn band(costs: &[f64], n: u32, index: u32, width: u32) -> Region {
    let h = costs.len() as u32;
    let n = n.min(h).max(1);
    let total: f64 = costs.iter().sum();
    let mut bounds = vec![0u32];
    let mut run = 0.0;
    let mut k = 1;
    for (v, c) in costs.iter().enumerate() {
        run += c;
        while k < n && run >= total * k as f64 / n as f64 {
            let at = (v as u32 + 1).max(bounds[bounds.len() - 1] + 1);
            bounds.push(at.min(h - (n - k)));
            k += 1;
        }
    }
    while bounds.len() < n as usize {
        let last = bounds[bounds.len() - 1];
        bounds.push(last + 1);
    }
    bounds.push(h);
    let i = index.min(n - 1) as usize;
    Region {
        u0: 0,
        v0: bounds[i],
        w: width,
        h: bounds[i + 1] - bounds[i],
    }
}

/// FNV-1a over the scene file, every file it names, and the options that change
/// lumel values: parts of one bake share it, parts of another do not.
pub fn part_hash(scene: &Scene, opts: &BakeOptions, baker: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= *b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    eat(&std::fs::read(&scene.path).unwrap_or_default());
    eat(&std::fs::read(&scene.terrain.heightmap_path).unwrap_or_default());
    for m in &scene.meshes {
        eat(&std::fs::read(&m.file).unwrap_or_default());
    }
    for l in &scene.lights {
        if let crate::scene::lighting::LightKind::Image(m) = &l.kind {
            eat(&std::fs::read(&m.image.path).unwrap_or_default());
        }
    }
    let flags = format!(
        "{baker} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} objects {:?} {:?} bounces {} {:?}",
        opts.output,
        opts.tile_max,
        opts.size,
        opts.sky_samples,
        opts.quality,
        opts.supersample,
        opts.seed,
        opts.passes,
        opts.pixels_per_lumel,
        opts.reduce,
        opts.objects,
        opts.texel,
        opts.bounces,
        opts.bounce_directions
    );
    eat(flags.as_bytes());
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_every_row_once_and_follow_the_cost() {
        for n in [1, 3, 7, 64, 100] {
            let costs: Vec<f64> = (0..64).map(|v| if v < 16 { 10.0 } else { 1.0 }).collect();
            let bands: Vec<Region> = (0..n).map(|i| band(&costs, n, i, 5)).collect();
            let mut next = 0;
            for b in &bands[..n.min(64) as usize] {
                assert_eq!(b.v0, next, "n = {n}");
                assert!(b.h >= 1);
                next = b.v0 + b.h;
            }
            assert_eq!(next, 64, "n = {n}");
        }
        // Two bands: the expensive first 16 rows (160) against the rest (48) plus
        // enough: the split lands inside the expensive rows.
        let costs: Vec<f64> = (0..64).map(|v| if v < 16 { 10.0 } else { 1.0 }).collect();
        let first = band(&costs, 2, 0, 5);
        assert!(first.h < 16, "{first:?}");
    }

    #[test]
    fn regions_parse_and_fit() {
        assert_eq!(
            Region::parse("1, 2,3,4"),
            Some(Region {
                u0: 1,
                v0: 2,
                w: 3,
                h: 4
            })
        );
        assert_eq!(Region::parse("1,2,0,4"), None);
        assert_eq!(Region::parse("1,2,3"), None);
        let r = Region::parse("250,0,6,10").unwrap();
        assert!(r.fits((256, 10)) && !r.fits((255, 10)));
    }
}
