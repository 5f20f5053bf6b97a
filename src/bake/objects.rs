//! Object lightmaps in a bake, whichever baker (docs/objects.md): the atlas laid out
//! once from the options, the texels each baker computes dilated into the atlas, and
//! what is written beside the lightmap (`OUT-objects.<ext>`, `OUT-objects.json`).

use super::quality::Quality;
use super::{ms_since, BakeOptions, ObjectStats};
use crate::cpu::objects::TexelGrid;
use crate::error::Result;
use crate::geometry::objects::{texels, ObjectAtlas};
use crate::lightmap::Lightmap;
use crate::scene::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A bake's objects: the atlas and its texels, unmapped ones dilated.
#[derive(Debug, Clone)]
pub struct BakedObjects {
    /// The layout.
    pub atlas: ObjectAtlas,
    /// The atlas's texels as a lightmap (its size is the atlas's).
    pub lightmap: Lightmap,
    /// Which texels some triangle maps to (the others are dilated or 0).
    pub mapped: Vec<bool>,
    /// What laying out the atlas took.
    pub atlas_ms: f64,
    /// Mapped texels with no exposed part (SPEC §2), filled from their chart.
    pub covered: u64,
}

/// The atlas of `scene` when `opts` has objects on, and the milliseconds it took.
pub fn atlas(scene: &Scene, opts: &BakeOptions) -> Result<Option<(ObjectAtlas, f64)>> {
    if !opts.objects {
        return Ok(None);
    }
    fits_memory(scene, opts)?;
    let t = Instant::now();
    let atlas = ObjectAtlas::build(scene, opts.texel, opts.size)?;
    Ok(Some((atlas, ms_since(t))))
}

/// Host bytes an atlas texel costs at least, whichever baker (src/bake/memory.rs counts
/// about 41 a texel for the cpu and 73 for Vulkan over its texels and pieces, and the
/// charts' padding and slack add half again to the surface's texels).
const ATLAS_BYTES_PER_SURFACE_TEXEL: f64 = 60.0;

/// Refuses, before laying it out, an atlas whose surface alone would not fit the host's
/// memory, naming `texel` and a value that fits (the layout of a 1.4 GB atlas took 52 s
/// before the check after it refused it).
fn fits_memory(scene: &Scene, opts: &BakeOptions) -> Result<()> {
    let Some(limit) = super::memory::host_limit()? else {
        return Ok(());
    };
    let texel = crate::geometry::objects::texel_side(scene, opts.texel, opts.size);
    let (least, _) = crate::geometry::objects::surface_texels(scene, texel);
    let need = least * ATLAS_BYTES_PER_SURFACE_TEXEL;
    // Past the layout's own bound, ObjectAtlas::build refuses it (naming its limit).
    let beyond = least > crate::geometry::objects::MAX_ATLAS_TEXELS as f64;
    if need <= limit.bytes as f64 || beyond {
        return Ok(());
    }
    let line = scene
        .meshes
        .iter()
        .find(|m| m.lightmap)
        .map_or(0, |m| m.line);
    let most = limit.bytes as f64 / ATLAS_BYTES_PER_SURFACE_TEXEL;
    let fit = crate::geometry::objects::fitting_texel(texel, least, most);
    Err(crate::Error::input(
        &scene.path,
        line,
        format!(
        "the object atlas alone needs about {:.0} MiB of host memory at texel = {texel} ({least:.3e} texels of mesh surface) and {:.0} MiB is available ({}); raise `[bake] texel` to {fit} or more, or set `lightmap = no` on some meshes",
        need / (1u64 << 20) as f64,
        limit.bytes as f64 / (1u64 << 20) as f64,
        limit.source
    ),
    ))
}

/// The mapped texels the object atlas will have where objects are on or bounces lay it
/// out: the lit meshes' surface over a texel's area, without building it (`auto`
/// decides before the bake lays it out). It counts low where charts are thin or small
/// meshes share a larger one's layout (the forest: about 67 000 against the atlas's
/// 256 000); the memory estimate counts the laid-out atlas instead.
pub fn estimated_texels(scene: &Scene, opts: &BakeOptions) -> f64 {
    if !opts.objects && opts.bounces == 0 {
        return 0.0;
    }
    let texel = crate::geometry::objects::texel_side(scene, opts.texel, opts.size);
    crate::geometry::objects::surface_texels(scene, texel).0
}

/// The cpu baker's texels of `atlas` (E at each mapped texel, 0 elsewhere) and the
/// rays they took, at `opts`' quality, sky and seed. They do not depend on the
/// terrain's lumels (without bounces), so a part or a test may bake them alone.
pub fn cpu_texels(
    cpu_scene: &crate::cpu::CpuScene,
    scene: &Scene,
    atlas: &ObjectAtlas,
    opts: &BakeOptions,
    progress: &dyn crate::progress::Progress,
) -> (Vec<[f32; 3]>, u64) {
    crate::cpu::objects::bake(
        cpu_scene,
        &scene.lights,
        atlas,
        opts.cpu_sky_on(scene),
        texel_grid(opts.quality),
        opts.seed,
        progress,
    )
}

/// Each texel's share above the ground (1 for all under `LUMEL_PATCH_MEAN=1`, the
/// renderer test's control): what [`finish`] fills by and the Vulkan baker's lenders.
pub fn texel_shares(atlas: &ObjectAtlas, terrain: &crate::geometry::terrain::Terrain) -> Vec<f32> {
    match super::cover::patch_mean_control() {
        true => vec![1.0; atlas.texel_count()],
        false => crate::geometry::objects::ground::texel_shares(terrain, atlas),
    }
}

/// The texels baked (`data`: patch means, 0 where unmapped) (`shares`: [`texel_shares`]) turned into exposed means
/// (SPEC §2): a texel the ground line crosses or buries takes the light of its chart's
/// texels wholly above `terrain` (ring by ring, [`crate::cpu::cover::fill_covered`]),
/// the others are kept; then the unmapped ones are filled from their neighbours over
/// the padding's width. Dividing a crossed texel's patch mean by its share above
/// instead multiplied each baker's error by up to 1/share: with shares under ½ filled
/// and the rest divided, the Vulkan texels of the yard at `high` reached p99 0.0108
/// and the night village's at `normal` 0.0265 (over their bounds); slivers divided
/// put the yard's cpu `draft` at p99 0.18.
pub fn finish(
    atlas: ObjectAtlas,
    data: Vec<[f32; 3]>,
    atlas_ms: f64,
    shares: &[f32],
) -> BakedObjects {
    let mapped: Vec<bool> = (0..atlas.texel_count())
        .map(|t| atlas.texels.is_mapped(t))
        .collect();
    let mut data = data;
    let mut covered = 0;
    for ((e, s), m) in data.iter_mut().zip(shares).zip(&mapped) {
        match (*m, *s >= 1.0) {
            (false, _) | (true, true) => {}
            (true, false) => {
                *e = [f32::NAN; 3];
                covered += 1;
            }
        }
    }
    if covered > 0 {
        // As for lumels: from the wholly exposed texels first, then any of the chart.
        let w = atlas.size[0] as usize;
        let whole: Vec<bool> = (0..data.len())
            .map(|t| mapped[t] && (shares[t] >= 1.0 || data[t][0].is_nan()))
            .collect();
        let flat = bytemuck::cast_slice_mut(&mut data);
        crate::cpu::cover::fill_covered(flat, 3, w, Some(&whole));
        crate::cpu::cover::fill_covered(flat, 3, w, Some(&mapped));
        // A chart with no exposed texel: dark.
        flat.iter_mut()
            .filter(|v| v.is_nan())
            .for_each(|v| *v = 0.0);
    }
    let rings = atlas.padding;
    texels::dilate(&mut data, atlas.size, &mapped, rings);
    BakedObjects {
        lightmap: Lightmap {
            width: atlas.size[0],
            height: atlas.size[1],
            data,
        },
        atlas,
        mapped,
        atlas_ms,
        covered,
    }
}

/// The cpu baker's samples per texel side for a quality: direct, its refinement, sky,
/// its refinement (src/cpu/objects.rs). Chosen on the forest's first 40 placements at
/// 64² (its trees: many triangles far smaller than a texel, their own branches
/// shadowing and hiding the sky inside one texel) against a cpu bake at twice the
/// reference's grids and sky directions; kept on the yard and the villages
/// (tests/objects.rs, docs/objects.md "Measured").
pub fn texel_grid(q: Quality) -> TexelGrid {
    let (direct, fine, sky, sky_fine) = match q {
        Quality::Draft => (4, 12, 2, 8),
        Quality::Normal => (6, 18, 4, 12),
        Quality::High => (8, 32, 6, 16),
        // Finer sun grids, and a sky refinement of 3× the coarse grid, not 4×: its
        // fine points then keep 1/9 of the sky's directions each, not 1/16. The
        // forest's 40 placements at 64² against the doubled bake, mean: the sky alone
        // 0.00052 at (6, 24), 0.00028 at (8, 24), 6.0 and 10.7 s; the sun alone
        // 0.00031 at (8, 40), 0.00014 at (12, 60), 0.2 and 0.3 s (the ignored
        // `objects::texel_reference_grids_against_the_doubled_bake`, tests/objects.rs).
        Quality::Reference => (12, 60, 8, 24),
    };
    TexelGrid {
        direct,
        fine,
        sky,
        sky_fine,
    }
}

impl BakedObjects {
    /// `--stats`' `objects`.
    pub fn stats(&self) -> ObjectStats {
        let mapped = self.mapped.iter().filter(|m| **m).count() as u64;
        ObjectStats {
            atlas: self.atlas.size,
            texel: self.atlas.texel,
            instances: self.atlas.instances.len(),
            mapped_texels: mapped,
            fill: mapped as f64 / (self.mapped.len().max(1)) as f64,
            unwrap_ms: self.atlas.unwrap_ms,
            atlas_ms: self.atlas_ms,
        }
    }

    /// `OUT-objects.json`: the atlas's size and texel, and every instance's rectangle.
    pub fn json(&self) -> serde_json::Value {
        let instances: Vec<serde_json::Value> = self
            .atlas
            .instances
            .iter()
            .map(|i| {
                serde_json::json!({
                    "name": i.name,
                    "file": i.file.display().to_string(),
                    "section": i.section,
                    "rect": i.rect,
                    "uv": i.uv,
                })
            })
            .collect();
        serde_json::json!({
            "atlas": self.atlas.size,
            "texel": self.atlas.texel,
            "instances": instances,
        })
    }
}

/// Where the atlas and its description go beside the lightmap `out`:
/// `NAME-objects.EXT` and `NAME-objects.json`.
pub fn paths(out: &Path) -> (PathBuf, PathBuf) {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = out
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let dir = out.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}-objects{ext}")),
        dir.join(format!("{stem}-objects.json")),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_sit_beside_the_lightmap() {
        let (a, j) = paths(Path::new("out/village.png"));
        assert_eq!(a, Path::new("out/village-objects.png"));
        assert_eq!(j, Path::new("out/village-objects.json"));
    }
}
