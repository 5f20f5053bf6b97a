//! SPEC §2's exposed mean, one step both bakers take after their light and bounces:
//! each lumel's patch mean divided by its exposed share (covered points get no light
//! in either baker), lumels with none filled from their neighbours. A part bakes the
//! rows (and columns) its covered lumels' fill reaches ([`widen_part`]), so its lumels
//! are the whole bake's.

use super::BakeOptions;
use crate::cpu::{cover, CpuScene};
use crate::lightmap::Lightmap;

/// The rows a bake computes: `--rows`, the region's, or all.
pub fn baked_rows(opts: &BakeOptions) -> std::ops::Range<u32> {
    match (opts.rows, opts.region) {
        (Some([a, b]), _) => a..b,
        (None, Some([_, v0, _, h])) => v0..v0 + h,
        (None, None) => 0..opts.size.1,
    }
}

/// Whether `LUMEL_PATCH_MEAN=1` asks for the patch mean of before SPEC §2's change
/// (covered points counted, nothing filled): the negative control of the renderer test
/// (`exposed::the_engine_view_matches_a_path_traced_truth`), not a user setting.
pub fn patch_mean_control() -> bool {
    std::env::var("LUMEL_PATCH_MEAN").is_ok_and(|v| v == "1")
}

/// Turns `lm`'s patch means into exposed means; returns the covered lumels (0 without
/// meshes).
pub fn expose(scene: &CpuScene, opts: &BakeOptions, lm: &mut Lightmap) -> u64 {
    expose_with(scene, opts, lm, None)
}

/// [`expose`] with the shares a bake already classified (`CpuBake::exposed`).
pub fn expose_with(
    scene: &CpuScene,
    opts: &BakeOptions,
    lm: &mut Lightmap,
    shares: Option<Vec<f32>>,
) -> u64 {
    if patch_mean_control() {
        return 0;
    }
    match shares {
        // The adaptive cpu baker left its covered samples out: fill, do not divide.
        Some(s) => expose_by(opts, lm, &s, false),
        None => {
            let size = [lm.width, lm.height];
            expose_bands(scene, opts, bytemuck::cast_slice_mut(&mut lm.data), 3, size)
        }
    }
}

/// [`expose`] with shares from [`lumel_shares`]; `divide`: the baker's means are patch
/// means (Vulkan: only its wholly exposed lumels are kept).
pub fn expose_by(opts: &BakeOptions, lm: &mut Lightmap, shares: &[f32], divide: bool) -> u64 {
    let w = lm.width as usize;
    let data = bytemuck::cast_slice_mut(&mut lm.data);
    cover::expose(data, 3, shares, w, baked_rows(opts), divide)
}

/// Each lumel's exposed share over the rows a bake computes and one more on each side
/// (a lumel's neighbours, which the Vulkan baker's lumels without pixels borrow from),
/// or None where nothing is covered (no meshes, or `LUMEL_PATCH_MEAN=1`).
pub fn lumel_shares(scene: &CpuScene, opts: &BakeOptions) -> Option<Vec<f32>> {
    if patch_mean_control() {
        return None;
    }
    let (w, h) = opts.size;
    let rows = baked_rows(opts);
    let rows = rows.start.saturating_sub(1)..(rows.end + 1).min(h);
    cover::exposed_shares(scene, w, h, rows)
}

/// [`expose`] for `bands` values a lumel of a `size` map (radiation's bands).
pub fn expose_bands(
    scene: &CpuScene,
    opts: &BakeOptions,
    data: &mut [f32],
    bands: usize,
    size: [u32; 2],
) -> u64 {
    if patch_mean_control() {
        return 0;
    }
    let rows = baked_rows(opts);
    let Some(shares) = cover::exposed_shares(scene, size[0], size[1], rows.clone()) else {
        return 0;
    };
    cover::expose(data, bands, &shares, size[0] as usize, rows, true)
}

/// Widens a part's rows (and its region's columns) over every group of covered lumels
/// it meets, and one lumel round them: a covered lumel's fill reads its group's border
/// alone ([`cover::fill_covered`] goes ring by ring inward from it), so the part then
/// fills them as the whole bake does. The part's own window is cropped afterwards.
pub fn widen_part(scene: &crate::scene::Scene, opts: &mut BakeOptions) {
    if scene.meshes.is_empty() || patch_mean_control() {
        return;
    }
    let (w, h) = opts.size;
    // With bounces a part bakes the whole map and gathers its last bounce over its
    // own rows (cli/bake.rs): those are what the fill must reach round.
    let rows = match opts.last_bounce {
        Some(scope) => scope.rows[0]..scope.rows[1],
        None => baked_rows(opts),
    };
    let cols = opts.region.map_or(0..w, |[u0, _, rw, _]| u0..u0 + rw);
    let cpu_scene = CpuScene::with_meshes(
        crate::geometry::terrain::Terrain::from_spec(&scene.terrain),
        &scene.mesh_triangles(),
    );
    let Some(shares) = cover::exposed_shares(&cpu_scene, w, h, 0..h) else {
        return;
    };
    let covered: Vec<bool> = shares.iter().map(|s| *s < cover::MIN_SHARE).collect();
    let [u0, v0, u1, v1] = cover::groups_reach(&covered, w as usize, [cols, rows]);
    if let Some(scope) = &mut opts.last_bounce {
        scope.rows = [v0, v1];
    }
    if opts.rows.is_some() {
        opts.rows = Some([v0, v1]);
    }
    if opts.region.is_some() {
        opts.region = Some([u0, v0, u1 - u0, v1 - v0]);
    }
}
