//! Object lightmaps (docs/objects.md): every placed mesh with `lightmap` on gets a
//! rectangle of one scene-wide **object atlas**, its triangles mapped into it by the
//! file's own lightmap UVs or by xatlas ([`unwrap`]), and every texel the list of
//! triangle pieces it covers ([`texels`]), which both bakers read: the cpu samples
//! them, the Vulkan baker draws the triangles with the texels' indices and takes each
//! texel's facing term from its pieces.

pub mod creases;
pub mod ground;
pub mod pack;
pub mod texels;
pub mod unwrap;

use crate::error::{Error, Result};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use std::path::PathBuf;
use std::sync::Arc;

/// No atlas side may exceed this (the largest 2D image lavapipe and most GPUs allow).
pub const MAX_ATLAS_SIDE: u32 = 16384;

/// One placed mesh's place in the atlas.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// The `[mesh]`'s `name`.
    pub name: String,
    /// Its mesh file.
    pub file: PathBuf,
    /// The line of its `[mesh]` header.
    pub section: usize,
    /// Its rectangle `[u0, v0, w, h]` in texels.
    pub rect: [u32; 4],
    /// Where its UVs came from: "TEXCOORD_1", "b3d-set-1" or "generated".
    pub uv: &'static str,
    /// Its index in [`Scene::meshes`].
    pub mesh: usize,
}

/// A mesh triangle in world space with its atlas UVs, wound so that
/// (b − a) × (c − a) points to its front.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasTriangle {
    /// World-space corners.
    pub world: [Vec3; 3],
    /// Atlas coordinates in texels (texel (x, y) covers [x, x + 1] × [y, y + 1]).
    pub uv: [Vec2; 3],
    /// The unit front normal.
    pub normal: Vec3,
    /// World area over atlas area (world units² a texel² of this triangle stands for).
    pub density: f32,
    /// Its index in [`Scene::mesh_triangles`] (the ray tracer's triangle numbers).
    pub source: usize,
}

impl AtlasTriangle {
    /// The world point at atlas coordinates `p` (barycentric in the UV triangle).
    pub fn world_at(&self, p: Vec2) -> Vec3 {
        let [a, b, c] = self.uv;
        let d = (b - a).perp_dot(c - a);
        let l1 = (p - a).perp_dot(c - a) / d;
        let l2 = (b - a).perp_dot(p - a) / d;
        self.world[0] + (self.world[1] - self.world[0]) * l1 + (self.world[2] - self.world[0]) * l2
    }

    /// Whether atlas point `p` lies inside the UV triangle (edges included).
    pub fn contains(&self, p: Vec2) -> bool {
        let [a, b, c] = self.uv;
        let s = (b - a).perp_dot(c - a).signum();
        [(a, b), (b, c), (c, a)]
            .iter()
            .all(|(e0, e1)| (*e1 - *e0).perp_dot(p - *e0) * s >= 0.0)
    }
}

/// The scene's object atlas.
#[derive(Debug, Clone)]
pub struct ObjectAtlas {
    /// Width and height in texels.
    pub size: [u32; 2],
    /// The world size a texel spans (about).
    pub texel: f32,
    /// Every instance with lumels, in scene order.
    pub instances: Vec<Instance>,
    /// Every mapped triangle of every instance.
    pub triangles: Vec<AtlasTriangle>,
    /// Each texel's pieces: who covers it and how much.
    pub texels: texels::TexelPieces,
    /// Milliseconds xatlas took over all files.
    pub unwrap_ms: f64,
    /// `[bake] padding`: texels between charts, filled from the nearest chart.
    pub padding: u32,
    /// Messages for stderr (a file's own UVs replaced, every mesh opted out).
    pub warnings: Vec<String>,
}

impl ObjectAtlas {
    /// Lays out the atlas of `scene`'s meshes at `texel` world units a texel (None:
    /// the terrain's lumel size for a `size` lightmap). Meshes with `lightmap = no` are
    /// left out. An atlas that would exceed [`MAX_ATLAS_SIDE`] is bad input.
    pub fn build(scene: &Scene, texel: Option<f32>, size: (u32, u32)) -> Result<ObjectAtlas> {
        let texel = texel_side(scene, texel, size);
        let mut warnings = Vec::new();
        let placed: Vec<usize> = (0..scene.meshes.len())
            .filter(|&i| scene.meshes[i].lightmap)
            .collect();
        if scene.meshes.is_empty() {
            warnings.push(format!(
                "{}: objects are on, but the scene places no [mesh]: the object atlas is empty",
                scene.path.display()
            ));
        } else if placed.is_empty() {
            warnings.push(format!(
                "{}: objects are on, but every [mesh] has `lightmap = no`: the object atlas is empty",
                scene.path.display()
            ));
        }
        // The surface alone needs area / texel² texels: refuse before unwrapping at a
        // density the atlas could never hold (xatlas would pack for minutes).
        let (least, surface) = surface_texels(scene, texel);
        if least > MAX_ATLAS_TEXELS as f64 {
            return Err(too_large(
                scene,
                &placed,
                texel,
                least,
                format!(
                    "at least {least:.3e} texels (the meshes' {surface:.3e} units² of surface)"
                ),
            ));
        }
        check_unwraps(scene, &placed)?;
        let (layouts, unwrap_ms) = file_layouts(scene, &placed, texel, &mut warnings)?;
        let rects: Vec<[u32; 2]> = placed
            .iter()
            .map(|&i| layouts[&layout_key(&scene.meshes[i])].size)
            .collect();
        let (atlas_size, origins) = pack::shelves(&rects);
        if atlas_size[0] > MAX_ATLAS_SIDE || atlas_size[1] > MAX_ATLAS_SIDE {
            let asked = format!(
                "{}x{} texels, {} texels",
                atlas_size[0],
                atlas_size[1],
                atlas_size[0] as u64 * atlas_size[1] as u64
            );
            return Err(too_large(scene, &placed, texel, least, asked));
        }
        let mut instances = Vec::with_capacity(placed.len());
        let mut triangles = Vec::new();
        let first_source: Vec<usize> = scene
            .meshes
            .iter()
            .scan(0, |n, m| {
                let first = *n;
                *n += m.mesh.triangles.len();
                Some(first)
            })
            .collect();
        for (k, &i) in placed.iter().enumerate() {
            let m = &scene.meshes[i];
            let layout = &layouts[&layout_key(m)];
            let origin = Vec2::new(origins[k][0] as f32, origins[k][1] as f32);
            triangles.extend(placed_triangles(m, layout, origin, first_source[i]));
            instances.push(Instance {
                name: m.name.clone(),
                file: m.file.clone(),
                section: m.line,
                rect: [origins[k][0], origins[k][1], rects[k][0], rects[k][1]],
                uv: layout.source,
                mesh: i,
            });
        }
        let texels = texels::TexelPieces::new(&triangles, atlas_size);
        Ok(ObjectAtlas {
            size: atlas_size,
            texel,
            instances,
            triangles,
            texels,
            unwrap_ms,
            padding: scene.bake.padding,
            warnings,
        })
    }

    /// Texels in the atlas.
    pub fn texel_count(&self) -> usize {
        self.size[0] as usize * self.size[1] as usize
    }

    /// Texels some triangle maps to (the ones baked and counted in error statistics).
    pub fn mapped_count(&self) -> usize {
        (0..self.texel_count())
            .filter(|&t| self.texels.is_mapped(t))
            .count()
    }
}

/// Which layout a placed mesh shares: its file and the shape of its scale (the scale
/// over its largest factor, to 1/1000): instances scaled alike share one unwrap; a
/// tower and a hall made of one house file each get charts of their own proportions.
type LayoutKey = (*const crate::geometry::mesh::MeshData, [i64; 3]);

fn layout_key(m: &crate::scene::MeshSpec) -> LayoutKey {
    let shape = m.scale / m.scale.max_element();
    (
        Arc::as_ptr(&m.mesh),
        shape.to_array().map(|c| (c * 1000.0).round() as i64),
    )
}

/// One layout per distinct mesh file and scale shape among `placed`, at the density
/// of the largest such placement; and the unwrapper's total time.
fn file_layouts(
    scene: &Scene,
    placed: &[usize],
    texel: f32,
    warnings: &mut Vec<String>,
) -> Result<(std::collections::HashMap<LayoutKey, unwrap::Layout>, f64)> {
    let mut layouts = std::collections::HashMap::new();
    let mut unwrap_ms = 0.0;
    for &i in placed {
        let m = &scene.meshes[i];
        let key = layout_key(m);
        if layouts.contains_key(&key) {
            continue;
        }
        // Every instance of the key shares its layout, sized for the largest one so
        // that no instance's texel is coarser than `texel`.
        let stretch = placed
            .iter()
            .map(|&j| &scene.meshes[j])
            .filter(|o| layout_key(o) == key)
            .map(|o| o.scale.max_element())
            .fold(0.0f32, f32::max);
        let shape = m.scale / m.scale.max_element();
        let mut shaped = (*m.mesh).clone();
        for p in &mut shaped.positions {
            *p *= shape;
        }
        let charting = unwrap::Charting {
            texels_per_unit: stretch / texel,
            padding: scene.bake.padding,
            crease_deg: scene.bake.crease_deg,
        };
        let (layout, warning) = unwrap::layout(&shaped, charting).map_err(|e| {
            Error::input(
                &scene.path,
                m.line,
                format!("mesh file {}: {e}", m.file.display()),
            )
        })?;
        if let Some(w) = warning {
            warnings.push(format!(
                "{}:{}: mesh file {}: {w}",
                scene.path.display(),
                m.line,
                m.file.display()
            ));
        }
        unwrap_ms += layout.unwrap_ms;
        layouts.insert(key, layout);
    }
    Ok((layouts, unwrap_ms))
}

/// Every mesh file that would be unwrapped must be small enough
/// ([`unwrap::check_unwrap`]): bad input at its `[mesh]` line, before any layout.
fn check_unwraps(scene: &Scene, placed: &[usize]) -> Result<()> {
    for &i in placed {
        let m = &scene.meshes[i];
        if unwrap::needs_unwrap(&m.mesh) {
            unwrap::check_unwrap(&m.mesh).map_err(|e| {
                Error::input(
                    &scene.path,
                    m.line,
                    format!("mesh file {}: {e}", m.file.display()),
                )
            })?;
        }
    }
    Ok(())
}

/// The triangles xatlas would unwrap for `scene`'s lit meshes (each file once) and
/// about how many seconds that takes ([`unwrap::predicted_unwrap_seconds`]): what a
/// bake says before a long layout.
pub fn predicted_unwrap(scene: &Scene) -> (usize, f64) {
    let mut seen = std::collections::HashSet::new();
    scene
        .meshes
        .iter()
        .filter(|m| m.lightmap && unwrap::needs_unwrap(&m.mesh) && seen.insert(&m.file))
        .map(|m| m.mesh.triangles.len())
        .fold((0, 0.0), |(n, s), t| {
            (n + t, s + unwrap::predicted_unwrap_seconds(t))
        })
}

/// The most texels the meshes' surface may ask of an atlas, before padding: 2²² (a
/// 2048² atlas). Laying out a denser one takes minutes here (xatlas packs at that
/// density: the house at `texel = 0.01`, 6.7 M texels, 108 s on the 2-core VM), far
/// more than baking it.
pub const MAX_ATLAS_TEXELS: u64 = 1 << 22;

/// The atlas would exceed [`MAX_ATLAS_TEXELS`] or [`MAX_ATLAS_SIDE`]: bad input at the
/// first mesh's line, naming `texel` and a value that fits for the surface's `least`
/// texels.
fn too_large(scene: &Scene, placed: &[usize], texel: f32, least: f64, asked: String) -> Error {
    let fit = fitting_texel(texel, least, MAX_ATLAS_TEXELS as f64);
    Error::input(
        &scene.path,
        scene.meshes[placed[0]].line,
        format!(
            "the object atlas would need {asked} asked by {} meshes at texel = {texel}; expected at most {MAX_ATLAS_TEXELS} texels ({MAX_ATLAS_SIDE} along a side at most): raise `[bake] texel` to {fit} or more, or set `lightmap = no` on some meshes",
            placed.len()
        ),
    )
}

/// The texel side at which `least` texels (at `texel`) become at most `most`, rounded
/// up to three significant digits and written out: the surface's texels fall with the
/// square of the side.
pub fn fitting_texel(texel: f32, least: f64, most: f64) -> String {
    let t = texel as f64 * (least / most).sqrt().max(1.0);
    let e = t.log10().floor() as i32 - 2;
    let step = 10f64.powi(e);
    let decimals = (-e).max(0) as usize;
    format!("{:.*}", decimals, (t / step).ceil() * step)
}

/// The atlas's texel side: `texel`, else the terrain's lumel size for a `size`
/// lightmap (the finer of its two sides).
pub fn texel_side(scene: &Scene, texel: Option<f32>, size: (u32, u32)) -> f32 {
    let [sx, sz] = scene.terrain.size;
    texel.unwrap_or((sx / size.0 as f32).min(sz / size.1 as f32))
}

/// The texels the lit meshes' surface needs at `texel` (the atlas's least count, before
/// padding and the charts' slack), and that surface in world units².
pub fn surface_texels(scene: &Scene, texel: f32) -> (f64, f64) {
    let surface: f64 = scene
        .meshes
        .iter()
        .filter(|m| m.lightmap)
        .map(world_area)
        .sum();
    (surface / (texel as f64 * texel as f64), surface)
}

/// A placed mesh's surface area in world units².
fn world_area(m: &crate::scene::MeshSpec) -> f64 {
    m.mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.transform.transform_point3(m.mesh.positions[i as usize]));
            (b - a).cross(c - a).length() as f64 * 0.5
        })
        .sum()
}

/// A placed mesh's triangles in world space with their atlas UVs at `origin`.
fn placed_triangles(
    m: &crate::scene::MeshSpec,
    layout: &unwrap::Layout,
    origin: Vec2,
    first_source: usize,
) -> Vec<AtlasTriangle> {
    let mirrored = m.transform.matrix3.determinant() < 0.0;
    m.mesh
        .triangles
        .iter()
        .zip(&layout.corners)
        .enumerate()
        .filter_map(|(k, (t, c))| {
            let mut world = t.map(|i| m.transform.transform_point3(m.mesh.positions[i as usize]));
            let mut uv = c.map(|p| p + origin);
            // A mirroring placement turns the winding: swap back so the front stays.
            if mirrored {
                world.swap(1, 2);
                uv.swap(1, 2);
            }
            let n = (world[1] - world[0]).cross(world[2] - world[0]);
            let uv_area = unwrap::uv_area(uv);
            (n.length() > 0.0 && uv_area > 0.0).then(|| AtlasTriangle {
                world,
                uv,
                normal: n.normalize(),
                density: n.length() * 0.5 / uv_area,
                source: first_source + k,
            })
        })
        .collect()
}
