//! SPEC §2's exposed mean, one step both bakers take after their light and bounces:
//! each lumel's patch mean divided by its exposed share (covered points get no light
//! in either baker), lumels with none filled from their neighbours — in a part marked
//! (`cpu::cover::COVERED_IN_PART`) for `lumel merge` to fill, since their neighbours
//! may lie in another part.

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

/// Whether the bake is a part of a lightmap (`--region`, `--tiles`).
pub fn is_part(opts: &BakeOptions) -> bool {
    opts.rows.is_some() || opts.region.is_some()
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
    let (w, h) = (lm.width, lm.height);
    expose_bands(
        scene,
        opts,
        bytemuck::cast_slice_mut(&mut lm.data),
        3,
        [w, h],
    )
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
    let part = is_part(opts);
    cover::expose(data, bands, &shares, size[0] as usize, rows, part)
}
