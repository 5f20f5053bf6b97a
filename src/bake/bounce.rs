//! Bounced light in a bake (docs/bounces.md): the albedos the surfaces reflect with,
//! the gather density each quality asks for, the object atlas meshes reflect from when
//! objects are off, and the cpu baker's bounces run over E_0.

use super::quality::Quality;
use super::stats::BounceStats;
use super::{objects, BakeOptions};
use crate::cpu::bounce::{self, Gather, Reflectors};
use crate::cpu::CpuScene;
use crate::error::Result;
use crate::geometry::objects::ObjectAtlas;
use crate::lightmap::Lightmap;
use crate::preview::Texture;
use crate::progress::Progress;
use crate::scene::{Scene, DEFAULT_TERRAIN_ALBEDO};

/// The cpu gather for `opts` on `scene`: points per lumel and texel side, directions
/// per point side; `opts.bounce_gather` when given.
///
/// `reference` puts at least two points along each heightmap cell a lumel spans: a
/// lumel's E_k is the mean over its patch, and the patch's facets face apart, so at
/// 64² over a 256² heightmap (4 cells a lumel side) its 4×4 points missed the mean by
/// 0.00069 (mean |Δ| against twice the points and directions, hills, one bounce) while
/// the directions were already converged (24² against 48² at the same points: 0.00009).
/// The other qualities keep theirs: at the same rays 2×2 points of 8² directions are
/// nearer the converged bounce than 4×4 of 4² (0.00157 against 0.00185, the same
/// measurement); `bash benches/bounces.sh` and docs/bounces.md.
pub fn gather(scene: &Scene, opts: &BakeOptions) -> Gather {
    if let Some(g) = opts.bounce_gather {
        return g;
    }
    let (points, rays) = match opts.quality {
        Quality::Draft => (1, 6),
        Quality::Normal => (2, 8),
        Quality::High => (3, 12),
        Quality::Reference => (4, 24),
    };
    let lumel_points = match opts.quality {
        Quality::Reference => {
            let cells = super::quality::cells_per_lumel(scene, opts.size);
            points.max(2 * cells.ceil() as u32)
        }
        _ => points,
    };
    Gather {
        points: lumel_points,
        texel_points: points,
        rays,
    }
}

/// The lumels of a heightmap cell per lumel, along x and z, when the cpu bounces over a
/// map of cells: a terrain hit reads E_{k−1} bilinearly between lumel centres, and a
/// lumel spanning several cells holds facets lit apart, so at `reference` (or
/// `opts.cell_map`) a lightmap coarser than its heightmap is baked at a lumel a cell
/// and each patch's cells averaged by their surface areas (the lumel's mean over its patch, docs/lumels.md;
/// [`at_cells`]). Measured on hills at 64² (4 cells a lumel), one bounce, converged
/// gathers over the same E_0: the bounce over the 64² map was 0.00086 / 0.0037 (mean /
/// p99) from one over the 256² map, which was 0.00013 / 0.0005 from one over 512²
/// (docs/bounces.md). None: no bounces, or a lumel no larger than a cell.
pub fn cell_map(scene: &Scene, opts: &BakeOptions) -> Option<[u32; 2]> {
    let on = opts.cell_map.unwrap_or(opts.quality == Quality::Reference);
    if !on || opts.bounces == 0 {
        return None;
    }
    let [x, z] = super::quality::cells_per_lumel_axes(scene, opts.size);
    let f = [x.ceil() as u32, z.ceil() as u32];
    (f != [1, 1]).then_some(f)
}

/// The options of the bake at a lumel a cell that `opts` averages down from (`f`
/// lumels a lumel, [`cell_map`]): the same atlas texels, the same gather points over
/// each lumel's patch (spread over its cells), no blur until averaged, the last
/// bounce's rows scaled.
pub fn at_cells(scene: &Scene, opts: &BakeOptions, f: [u32; 2]) -> BakeOptions {
    let g = gather(scene, opts);
    let texel = crate::geometry::objects::texel_side(scene, opts.texel, opts.size);
    BakeOptions {
        size: (opts.size.0 * f[0], opts.size.1 * f[1]),
        texel: Some(texel),
        blur: 0.0,
        bounce_gather: Some(Gather {
            points: g.points.div_ceil(f[0].max(f[1])),
            ..g
        }),
        last_bounce: opts.last_bounce.map(|s| bounce::Scope {
            rows: s.rows.map(|r| r * f[1]),
            ..s
        }),
        cell_map: Some(false),
        ..opts.clone()
    }
}

/// The terrain's albedo per lumel of a `size` lightmap: the `albedo` key, else the
/// material's mean over the lumel's patch (as the preview maps it: repeated
/// `materialscale` times, sRGB-decoded, bilinear, at up to 8×8 points a lumel), else
/// [`DEFAULT_TERRAIN_ALBEDO`].
pub fn terrain_albedo(scene: &Scene, size: (u32, u32)) -> Result<Vec<[f32; 3]>> {
    let n = size.0 as usize * size.1 as usize;
    let spec = &scene.terrain;
    if let Some(a) = spec.albedo {
        return Ok(vec![a; n]);
    }
    let Some(path) = &spec.material else {
        return Ok(vec![[DEFAULT_TERRAIN_ALBEDO; 3]; n]);
    };
    let tex = Texture::load(path)?;
    let scale = spec.material_scale;
    let per_lumel =
        (tex.width as f32 * scale / size.0 as f32).max(tex.height as f32 * scale / size.1 as f32);
    let m = (per_lumel.ceil() as u32).clamp(2, 8);
    let mut out = Vec::with_capacity(n);
    for v in 0..size.1 {
        for u in 0..size.0 {
            let mut acc = [0.0f32; 3];
            for b in 0..m {
                for a in 0..m {
                    let s = (u as f32 + (a as f32 + 0.5) / m as f32) / size.0 as f32;
                    let t = (v as f32 + (b as f32 + 0.5) / m as f32) / size.1 as f32;
                    let c = tex.sample(s * scale, t * scale);
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                }
            }
            out.push(acc.map(|c| c / (m * m) as f32));
        }
    }
    Ok(out)
}

/// Each atlas triangle's albedo: its `[mesh]`'s
/// [`reflectance`](crate::scene::MeshSpec::reflectance).
pub fn mesh_albedo(scene: &Scene, atlas: &ObjectAtlas) -> Vec<[f32; 3]> {
    let mut owner = Vec::new();
    let mut first = 0;
    for m in &scene.meshes {
        owner.push((first, m.reflectance()));
        first += m.mesh.triangles.len();
    }
    atlas
        .triangles
        .iter()
        .map(|t| {
            let k = owner.partition_point(|(f, _)| *f <= t.source);
            owner[k.saturating_sub(1)].1
        })
        .collect()
}

/// E_0 with the bounces added, and what they took.
pub struct WithBounces {
    /// The terrain's lumels, E_0 + … + E_N.
    pub lightmap: Lightmap,
    /// The atlas's texels, E_0 + … + E_N (None without objects on).
    pub texels: Option<Vec<[f32; 3]>>,
    /// `--stats` `bounce`.
    pub stats: BounceStats,
}

/// The light meshes reflect: the atlas the bake already has (objects on), else one laid
/// out and lit here so that meshes reflect with objects off too (none without meshes).
pub struct MeshLight {
    /// The atlas and its E_0 texels.
    pub atlas: Option<(ObjectAtlas, Vec<[f32; 3]>)>,
    /// Whether it was made for the bounces alone (not written out).
    pub hidden: bool,
}

/// Whether the first bounce takes the suns at the hit point ([`first_light`]): at
/// `high` and `reference`. Against Cycles on a ridged terrain (docs/bounces.md) it took
/// `high` from 0.00217 to 0.00160 and left `normal` where its own gather's sampling keeps
/// it (0.00331 against 0.00323), at a quarter more time a bounce: `normal` keeps the map.
pub fn suns_at_hits(q: Quality) -> bool {
    matches!(q, Quality::High | Quality::Reference)
}

/// What the first bounce reads at a terrain hit ([`bounce::FirstLight`]): the scene's
/// suns (`type = 2` above the horizon) at the hit itself, E_0 less their own bake
/// (`suns`, the same sampling over the suns alone) from the map, and the rays that bake
/// took. None without a sun. `classify`: each lumel's [`bounce::SunSeen`] from that
/// bake, so that hits in lumels seen all lit or all dark trace no shadow ray (`high`);
/// else every hit traces (`reference`, and a forced `suns_at_hits` below `high`).
pub fn first_light(
    scene: &Scene,
    cpu_scene: &CpuScene,
    params: &crate::cpu::CpuParams,
    lightmap: &Lightmap,
    classify: bool,
) -> Option<(bounce::FirstLight, u64)> {
    let suns: Vec<crate::scene::lighting::Light> = scene
        .lights
        .iter()
        .filter(|l| l.toward_light().is_some())
        .cloned()
        .collect();
    if suns.is_empty() {
        return None;
    }
    let own = crate::cpu::bake(cpu_scene, &suns, params, &crate::progress::NoProgress);
    let mut rest = lightmap.clone();
    for (r, s) in rest.data.iter_mut().zip(&own.lightmap.data) {
        for c in 0..3 {
            r[c] -= s[c];
        }
    }
    let suns: Vec<(glam::Vec3, [f32; 3])> = suns
        .iter()
        .filter_map(|l| l.toward_light().map(|s| (s, l.color)))
        .collect();
    let seen = match classify {
        true => sun_seen(&cpu_scene.terrain, &suns, &own.lightmap),
        false => Vec::new(),
    };
    let first = bounce::FirstLight { rest, suns, seen };
    Some((first, own.rays))
}

/// Each lumel's [`bounce::SunSeen`]: the suns' own bake (`own`) against their
/// unshadowed value over its patch's facets (exact areas, [`PatchFacets`]).
fn sun_seen(
    terrain: &crate::geometry::terrain::Terrain,
    suns: &[(glam::Vec3, [f32; 3])],
    own: &Lightmap,
) -> Vec<bounce::SunSeen> {
    let facets = crate::geometry::terrain::PatchFacets::new(terrain, own.width, own.height);
    own.data
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let unshadowed: f32 = suns
                .iter()
                .map(|(s, c)| {
                    let f = facets.facing(k, *s, crate::scene::lighting::Measure::Cosine);
                    f * (c[0] + c[1] + c[2])
                })
                .sum();
            bounce::SunSeen::classify(e[0] + e[1] + e[2], unshadowed)
        })
        .collect()
}

/// The cpu baker's bounces over E_0 (`lightmap`, `mesh.atlas`'s texels; `first`: the
/// first bounce's E_0 at terrain hits, [`first_light`]).
pub fn cpu(
    scene: &Scene,
    cpu_scene: &CpuScene,
    opts: &BakeOptions,
    lightmap: &Lightmap,
    mesh: &MeshLight,
    first: Option<&bounce::FirstLight>,
    progress: &dyn Progress,
) -> Result<WithBounces> {
    let terrain = terrain_albedo(scene, opts.size)?;
    let atlas = mesh.atlas.as_ref().map(|(a, _)| a);
    let albedo = atlas.map(|a| mesh_albedo(scene, a)).unwrap_or_default();
    let triangles = cpu_scene.meshes.triangle_count();
    let refl = Reflectors::new(&terrain, atlas, albedo, triangles);
    let g = gather(scene, opts);
    let texels = mesh.atlas.as_ref().map(|(_, t)| t.as_slice());
    let b = bounce::bounce(
        cpu_scene,
        lightmap,
        texels,
        &refl,
        bounce::Steps {
            bounces: opts.bounces,
            gather: g,
            last: last_scope(opts, mesh.hidden),
        },
        first,
        progress,
    );
    let hidden_texels = match (&mesh.atlas, mesh.hidden) {
        (Some((a, _)), true) => a.mapped_count() as u64,
        _ => 0,
    };
    Ok(WithBounces {
        lightmap: b.lightmap,
        texels: if mesh.hidden { None } else { b.texels },
        stats: BounceStats {
            rays: b.rays,
            points: g.points,
            directions: g.rays * g.rays,
            bounce_ms: b.bounce_ms,
            hidden_texels,
            framebuffer: None,
            long_lists: None,
            sun_map: None,
            sun_map_ms: None,
            pairs: None,
        },
    })
}

/// What the cpu's last bounce gathers: the part's rows, or every row; the texels only
/// where they are written (a hidden atlas's last bounce reaches no lumel).
fn last_scope(opts: &BakeOptions, hidden: bool) -> bounce::Scope {
    let mut s = opts.last_bounce.unwrap_or(bounce::Scope {
        rows: [0, opts.size.1],
        texels: true,
    });
    s.texels &= !hidden;
    s
}

/// The object atlas of a bake, and whether it is there only for the bounces (objects
/// off, meshes reflecting: lit, never written). Bounces read every lumel's light, so
/// a bake of some rows or one region cannot bounce: `lumel bake` makes a part with
/// bounces a whole bake with a [`BakeOptions::last_bounce`] (docs/cluster.md).
pub fn atlas(scene: &Scene, opts: &BakeOptions) -> Result<(Option<(ObjectAtlas, f64)>, bool)> {
    if opts.bounces > 0 && (opts.rows.is_some() || opts.region.is_some()) {
        return Err(crate::Error::Usage(format!(
            "{}: bounced light needs the whole lightmap (a bounce reads every lumel's light); bake every row and set `last_bounce` to the part's rows instead of `rows`/`region`",
            scene.path.display()
        )));
    }
    Ok(match objects::atlas(scene, opts)? {
        Some(a) => (Some(a), false),
        None if opts.bounces > 0 => (hidden_atlas(scene, opts)?.map(|a| (a, 0.0)), true),
        None => (None, false),
    })
}

/// The atlas meshes reflect from under objects off: laid out as `--objects` would.
fn hidden_atlas(scene: &Scene, opts: &BakeOptions) -> Result<Option<ObjectAtlas>> {
    if scene.meshes.iter().all(|m| !m.lightmap) {
        return Ok(None);
    }
    let on = BakeOptions {
        objects: true,
        ..opts.clone()
    };
    Ok(objects::atlas(scene, &on)?.map(|(a, _)| a))
}

/// The Vulkan baker's directions a bounce per quality (each a line both ways).
/// Measured against the cpu `reference` on hills and canyon (docs/bounces.md, `bash
/// benches/bounces.sh`).
pub fn vulkan_directions(q: Quality) -> u32 {
    match q {
        Quality::Draft => 32,
        Quality::Normal => 96,
        Quality::High => 256,
        Quality::Reference => 512,
    }
}

/// What the ray bundles start from: E_0 per lumel then texel, albedos, inverse areas,
/// and the meshes that only block.
pub fn vulkan_input<'a>(
    scene: &Scene,
    opts: &BakeOptions,
    terrain: &'a crate::geometry::terrain::Terrain,
    atlas: Option<&'a ObjectAtlas>,
    lumels: &[[f32; 3]],
    texels: &[[f32; 3]],
) -> Result<crate::gpu::BounceInput<'a>> {
    let (w, h) = opts.size;
    let mut albedo = terrain_albedo(scene, opts.size)?;
    let patches = crate::geometry::terrain::PatchFacets::new(terrain, w, h);
    let mut facets: Vec<[f32; 4]> = patches
        .normals
        .iter()
        .zip(&patches.shares)
        .map(|(n, s)| [n.x, n.y, n.z, *s])
        .collect();
    let mut offsets = patches.offsets;
    let mut light = lumels.to_vec();
    if let Some(a) = atlas {
        let tri_albedo = mesh_albedo(scene, a);
        for t in 0..a.texel_count() {
            let pieces = a.texels.of(t);
            let area: f32 = pieces.iter().map(|p| p.area).sum();
            albedo.push(
                pieces
                    .first()
                    .map_or([0.0; 3], |p| tri_albedo[p.triangle as usize]),
            );
            for p in pieces.iter().filter(|_| area > 0.0) {
                let n = a.triangles[p.triangle as usize].normal;
                facets.push([n.x, n.y, n.z, p.area / area]);
            }
            offsets.push(facets.len() as u32);
        }
        light.extend_from_slice(texels);
    }
    let in_atlas = |i: usize| atlas.is_some_and(|a| a.instances.iter().any(|inst| inst.mesh == i));
    let mut blockers = Vec::new();
    for (i, m) in scene.meshes.iter().enumerate() {
        if !in_atlas(i) {
            blockers.extend(
                m.mesh
                    .triangles
                    .iter()
                    .map(|t| t.map(|k| m.transform.transform_point3(m.mesh.positions[k as usize]))),
            );
        }
    }
    // A pixel under 0.7 of a lumel (texel) keeps neighbouring surfaces from leaking
    // into each other's gaps; half of one is what the quality tests were measured at
    // (tests/bounces.rs; `bash benches/bounces.sh` for the sweep).
    let lumel = (terrain.sx / w as f32).min(terrain.sz / h as f32);
    let side = atlas.map_or(lumel, |a| lumel.min(a.texel));
    Ok(crate::gpu::BounceInput {
        size: [w, h],
        terrain,
        atlas,
        blockers,
        light,
        albedo,
        facets,
        offsets,
        bounces: opts.bounces,
        directions: opts
            .bounce_directions
            .unwrap_or_else(|| vulkan_directions(opts.quality)),
        pitch: 0.5 * side as f64,
        on_host: opts.reduce == crate::gpu::Reduce::Readback,
        sun_map: None,
    })
}
