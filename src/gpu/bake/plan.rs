//! What a Vulkan bake draws, decided before any device work: the light directions
//! (suns, then the sky set), each one's light view and tiles, the framebuffer that holds
//! the largest tile, and the terrain's triangles. Device-free, so it is tested without
//! Vulkan.

use super::params::{VulkanParams, VulkanSampling};
use super::{DEFAULT_TILE_MAX, SKY_VIEW_BUDGET, SUN_VIEW_BUDGET};
use crate::error::Result;
use crate::geometry::light_view::{cube_face_clip, jitter, LightView};
use crate::geometry::terrain::Terrain;
use crate::geometry::terrain_mesh::{terrain_indices, terrain_points, terrain_skirts};
use crate::scene::lighting::Measure;
use crate::scene::lighting::{fixed_sky, Lamp, LightSet};
use crate::scene::Scene;
use glam::Vec3;

/// One light direction to rasterise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// Travel direction of the light.
    pub travel: Vec3,
    /// Colour weight: the sun's colour, or ambient · 2/K for a sky direction.
    pub weight: [f32; 3],
    /// Pixels along a lumel side in this direction's light camera.
    pub pixels_per_lumel: f64,
    /// How tall its view may grow (see [`LightView::fit`]).
    pub budget: f64,
    /// How its light counts on a lumel: by cosine (suns, A's sky) or by solid angle
    /// (the sky-view factor's sky).
    pub measure: Measure,
}

/// One raster of a light: its clip matrix, the viewport it maps onto and the pixels of
/// it that are drawn (a tile of an orthographic view, or a lamp's cube face).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// World → clip.
    pub clip: glam::Mat4,
    /// Viewport size in pixels (a whole tile, or the cube face).
    pub viewport: [u32; 2],
    /// The corner of the pixels drawn and counted in the framebuffer: (0, 0), or where
    /// a region's footprint starts in its tile.
    pub offset: [u32; 2],
    /// Pixels drawn and counted from `offset` on.
    pub extent: [u32; 2],
    /// Whether the terrain is drawn two-sided, back faces as occluders (a lamp may be
    /// under the ground; a sun never is).
    pub two_sided: bool,
}

/// Every frame of an orthographic view: each pass's tiles, jittered; with `keep` (a
/// region's footprint, pixels [x0, y0, x1, y1) of the view), only the tiles that meet
/// it, each drawn and counted only inside it. The tile's projection and viewport stay
/// the whole bake's and the rest is scissored away, so every pixel drawn is the whole
/// bake's to the bit.
pub fn view_frames(view: &LightView, passes: u32, keep: Option<[u32; 4]>) -> Vec<Frame> {
    let mut out = Vec::new();
    let tiles = view.used_tiles();
    for p in 0..passes {
        for &(tx, ty) in &tiles {
            let ext = view.tile_extent(tx, ty);
            let corner = [tx * view.tile_size[0], ty * view.tile_size[1]];
            let Some((offset, extent)) = window_in_tile(corner, ext, keep) else {
                continue;
            };
            out.push(Frame {
                clip: view.clip_matrix(tx, ty, view.tile_size, jitter(p, passes)),
                viewport: view.tile_size,
                offset,
                extent,
                two_sided: false,
            });
        }
    }
    out
}

/// The part of the tile at view pixel `corner` with `extent` that `keep` covers, as
/// (offset in the tile, extent); None when they do not meet. The whole tile without
/// `keep`.
fn window_in_tile(
    corner: [u32; 2],
    extent: [u32; 2],
    keep: Option<[u32; 4]>,
) -> Option<([u32; 2], [u32; 2])> {
    let Some([x0, y0, x1, y1]) = keep else {
        return Some(([0, 0], extent));
    };
    let lo = [x0.max(corner[0]), y0.max(corner[1])];
    let hi = [x1.min(corner[0] + extent[0]), y1.min(corner[1] + extent[1])];
    (lo[0] < hi[0] && lo[1] < hi[1]).then(|| {
        (
            [lo[0] - corner[0], lo[1] - corner[1]],
            [hi[0] - lo[0], hi[1] - lo[1]],
        )
    })
}

/// The pixels of `view` that the lumels of `region` (and `margin` lumels around it, for
/// the accumulation's 3×3 neighbourhoods) can cover, with two pixels more for jitter:
/// [x0, y0, x1, y1). The terrain vertices over those lumels bound them.
pub fn region_pixels(
    view: &LightView,
    terrain: &Terrain,
    size: [u32; 2],
    region: [u32; 4],
    margin: u32,
) -> [u32; 4] {
    let [u0, v0, w, h] = region;
    let lumel_to_cell = |l: u32, lumels: u32, cells: usize| l as f64 * cells as f64 / lumels as f64;
    let i0 = lumel_to_cell(u0.saturating_sub(margin), size[0], terrain.cells_x()).floor() as usize;
    let i1 = (lumel_to_cell((u0 + w + margin).min(size[0]), size[0], terrain.cells_x()).ceil()
        as usize)
        .min(terrain.nx - 1);
    let j0 = lumel_to_cell(v0.saturating_sub(margin), size[1], terrain.cells_z()).floor() as usize;
    let j1 = (lumel_to_cell((v0 + h + margin).min(size[1]), size[1], terrain.cells_z()).ceil()
        as usize)
        .min(terrain.nz - 1);
    let b = &view.basis;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = terrain.vertex(i, j).as_dvec3();
            let c = [p.dot(b.right), p.dot(b.up)];
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
    }
    let px = |v: f64, k: usize| (v - view.origin[k]) / view.pitch[k];
    let clamp = |v: f64, k: usize| v.clamp(0.0, view.extent[k] as f64) as u32;
    [
        clamp(px(lo[0], 0).floor() - 2.0, 0),
        clamp(px(lo[1], 1).floor() - 2.0, 1),
        clamp(px(hi[0], 0).ceil() + 2.0, 0),
        clamp(px(hi[1], 1).ceil() + 2.0, 1),
    ]
}

/// A lamp and its cube map: six 90° perspective faces of `size` pixels, depth over
/// [`near`, `far`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LampPlan {
    /// The lamp.
    pub lamp: Lamp,
    /// Pixels along a face's side.
    pub size: u32,
    /// Near plane distance.
    pub near: f64,
    /// Far plane distance: beyond every corner of the scene.
    pub far: f64,
}

impl LampPlan {
    /// Sized so that a lumel at the lamp's range spans `pixels_per_lumel` pixels a
    /// side (nearer lumels more, farther fewer, as their light falls off), within
    /// 64..=`max` pixels.
    fn new(
        lamp: Lamp,
        lumel_side: f64,
        pixels_per_lumel: f64,
        scene_corners: &[Vec3],
        max: u32,
    ) -> Self {
        let size = (2.0 * lamp.range as f64 * pixels_per_lumel / lumel_side).ceil();
        let far = scene_corners
            .iter()
            .map(|c| (*c - lamp.position).length() as f64)
            .fold(0.0, f64::max)
            * 1.01
            + 1.0;
        LampPlan {
            lamp,
            size: (size as u32).clamp(64.min(max), max),
            near: (far * 1e-5).max(1e-4),
            far,
        }
    }

    /// The six faces, each pass jittered.
    pub fn frames(&self, passes: u32) -> Vec<Frame> {
        (0..passes)
            .flat_map(|p| {
                (0..6).map(move |f| Frame {
                    clip: cube_face_clip(
                        self.lamp.position,
                        f,
                        self.near,
                        self.far,
                        jitter(p, passes),
                        self.size,
                    ),
                    viewport: [self.size; 2],
                    offset: [0, 0],
                    extent: [self.size; 2],
                    two_sided: true,
                })
            })
            .collect()
    }
}

/// The terrain as the light pass draws it: the vertex grid and its skirts, two
/// triangles a cell, diagonal (i, j)–(i+1, j+1), wound (i,j), (i+1,j), (i+1,j+1) and
/// (i,j), (i+1,j+1), (i,j+1): clockwise in the light camera's framebuffer for faces that
/// face the light. The skirts' indices follow the surface's.
#[derive(Debug, Clone)]
pub struct TerrainGeometry {
    /// Surface vertices, then skirt vertices.
    pub points: Vec<Vec3>,
    /// Surface triangles, then skirt triangles.
    pub indices: Vec<u32>,
    /// Indices of the surface (drawn with lumel indices).
    pub surface_indices: u32,
    /// Indices of the skirts (drawn as occluders).
    pub occluder_indices: u32,
}

impl TerrainGeometry {
    /// The surface and skirts of `terrain`.
    pub fn new(terrain: &Terrain) -> Self {
        let mut points = terrain_points(terrain);
        let surface_vertices = points.len() as u32;
        let (skirt_points, skirt_indices) = terrain_skirts(terrain);
        points.extend_from_slice(&skirt_points);
        let mut indices = terrain_indices(terrain);
        let surface_indices = indices.len() as u32;
        indices.extend(skirt_indices.iter().map(|i| i + surface_vertices));
        let occluder_indices = indices.len() as u32 - surface_indices;
        TerrainGeometry {
            points,
            indices,
            surface_indices,
            occluder_indices,
        }
    }

    /// The vertices as x, y, z floats.
    pub fn vertices(&self) -> Vec<f32> {
        self.points.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
    }
}

/// Every light direction with its view, and what the device must hold for them.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Lightmap W, H.
    pub size: [u32; 2],
    /// Suns, then the K sky directions.
    pub directions: Vec<Direction>,
    /// One view a direction.
    pub views: Vec<LightView>,
    /// The framebuffer: the largest tile of any view.
    pub framebuffer: [u32; 2],
    /// Jittered passes per direction.
    pub passes: u32,
    /// The most tiles one view is cut into.
    pub max_tiles: u32,
    /// With K = 0 the sky is plain ambient (A = 1): added to the lightmap on the host.
    pub flat_ambient: [f32; 3],
    /// K, the sky's directions (0 without ambient light).
    pub sky_directions: u32,
    /// The lamps' cube maps.
    pub lamps: Vec<LampPlan>,
}

impl Plan {
    /// The plan for `scene` with `params`: views fit around `points` (the terrain's and
    /// the lit meshes') and `occluders` (the meshes' corners), drawn only where `groups`
    /// (the terrain's points, each lit mesh's corners) are when they lie far apart
    /// ([`LightView::sparse`]); no tile side exceeds `max_dim`.
    pub fn new(
        scene: &Scene,
        params: &VulkanParams,
        terrain: &Terrain,
        points: &[Vec3],
        occluders: &[Vec3],
        groups: &[&[Vec3]],
        max_dim: u32,
    ) -> Result<Plan> {
        let [w, h] = params.size;
        let sampling = params.sampling;
        let lights = LightSet::new(&scene.lights);
        let (directions, flat_ambient) = directions(
            &lights,
            params.sky_directions,
            params.sky_measure,
            &sampling,
        );
        // Pixels are sized by the finest of a lumel's sides and a heightmap cell's
        // (shadow edges are as fine as the cells): for square lumels the lumel side /
        // cells per lumel as before, and a long thin lumel (256 cells by 1/4) no longer
        // gets its short side divided by its long side's cell count (2 M pixels a
        // direction instead of 2 G).
        let lumel_side = (terrain.sx as f64 / w as f64)
            .min(terrain.sz as f64 / h as f64)
            .min(terrain.dx as f64)
            .min(terrain.dz as f64);
        let tile_max = params
            .tile_max
            .unwrap_or(DEFAULT_TILE_MAX)
            .min(max_dim)
            .max(16);
        let views: Vec<LightView> = directions
            .iter()
            .map(|d| {
                LightView::fit(
                    d.travel,
                    points,
                    occluders,
                    lumel_side,
                    d.pixels_per_lumel,
                    d.budget,
                    tile_max,
                )
                .sparse(groups)
            })
            .collect();
        let corners: Vec<Vec3> = points.iter().chain(occluders).copied().collect();
        let lamps: Vec<LampPlan> = lights
            .lamps
            .iter()
            .map(|l| {
                LampPlan::new(
                    *l,
                    lumel_side,
                    sampling.sun_pixels_per_lumel,
                    &corners,
                    tile_max,
                )
            })
            .collect();
        let framebuffer = views
            .iter()
            .map(|v| v.tile_size)
            .chain(lamps.iter().map(|l| [l.size; 2]))
            .fold([1u32, 1u32], |a, s| [a[0].max(s[0]), a[1].max(s[1])]);
        let max_tiles = views
            .iter()
            .map(|v| v.used_tiles().len() as u32)
            .chain(lamps.iter().map(|_| 6))
            .max()
            .unwrap_or(1);
        Ok(Plan {
            size: [w, h],
            directions,
            views,
            framebuffer,
            passes: sampling.passes.max(1),
            max_tiles,
            flat_ambient,
            sky_directions: if lights.ambient.is_some() {
                params.sky_directions
            } else {
                0
            },
            lamps,
        })
    }

    /// Lumels in the lightmap.
    pub fn lumels(&self) -> usize {
        self.size[0] as usize * self.size[1] as usize
    }
}

/// The directions for `lights` with K = `k` sky samples, and the flat ambient term
/// (K = 0).
fn directions(
    lights: &LightSet,
    k: u32,
    measure: Measure,
    sampling: &VulkanSampling,
) -> (Vec<Direction>, [f32; 3]) {
    let mut out: Vec<Direction> = lights
        .suns
        .iter()
        .map(|sun| Direction {
            travel: -sun.toward,
            weight: sun.color,
            pixels_per_lumel: sun_path_pixels(sampling, sun.of),
            budget: SUN_VIEW_BUDGET,
            measure: Measure::Cosine,
        })
        .collect();
    let Some(ambient) = lights.ambient else {
        return (out, [0.0; 3]);
    };
    if k == 0 {
        return (out, lights.image.as_ref().map_or(ambient, |i| i.open_flat));
    }
    // A direction's counting error per lumel goes as weight / (pixels per side)² and the
    // weight as 1/K: resolution ∝ √(32/K) keeps the sky's error and its pixel count
    // about the same for any K (clamped to ½..4 times the base).
    // Under an image sky the pilot may take K = 2048 (src/bake/sky_pilot.rs); its
    // directions keep K = 1024's pixels (1/8 of the base would lose what the extra
    // directions gain).
    let k_pixels = match lights.image {
        Some(_) => k.min(1024),
        None => k,
    };
    let sky_ppl = match measure {
        Measure::Cosine => sky_pixels(sampling, k_pixels),
        // By solid angle the grazing directions weigh as much as the steep ones, and
        // seen at a grazing angle a lumel covers few pixels: below a pixel or two a
        // side, most lumels borrow their neighbours' lit fraction (the 3×3 fallback of
        // accumulate.comp), which blurs ridges. Measured on jacksboro-svf at 242×256
        // against the cpu `reference`: K = 768 at 0.53 px, mean |Δ| 0.0063, 54 s; K =
        // 512 at 2 px, 0.0030, 32 s (`benches/gis.sh`).
        Measure::SolidAngle => sky_pixels(sampling, k).max(sampling.sky_pixels_per_lumel * 0.75),
    };
    out.extend(
        fixed_sky(ambient, lights.image.as_deref(), k, measure)
            .into_iter()
            .map(|(omega, weight)| Direction {
                travel: -omega,
                weight,
                pixels_per_lumel: sky_ppl,
                budget: SKY_VIEW_BUDGET,
                measure,
            }),
    );
    (out, [0.0; 3])
}

/// A sky direction's pixels per lumel side among K (see `directions`).
///
/// The √(32/K) factor goes down to 1/8 (K = 2048), so that the large K the sky pilot
/// picks on rough terrain does not multiply the pixels (canyon at `high`, K = 1024: 80 s
/// on lavapipe at the old floor of ½, 40 s at 1/8, mean |Δ| 0.0011), but a direction
/// never gets fewer than half a pixel a lumel side (canyon `draft`, K = 128: 0.375 px
/// left mean |Δ| 0.0097 against the bound's 0.01).
pub fn sky_pixels(sampling: &VulkanSampling, k: u32) -> f64 {
    (sampling.sky_pixels_per_lumel * (32.0 / k.max(1) as f64).sqrt().clamp(0.125, 4.0))
        .max(0.5_f64.min(sampling.sky_pixels_per_lumel))
}

/// The resolution for a sun that is one of T samples of its light: a direction's
/// counting error per lumel goes as weight / (pixels per side)², and a sample weighs
/// 1/T, so sun resolution / √T keeps its share of the error; never below the sky's
/// (whose directions weigh about as little). T = 1, a directional light, keeps the sun's.
pub fn sun_path_pixels(sampling: &VulkanSampling, of: u32) -> f64 {
    let scaled = sampling.sun_pixels_per_lumel / (of.max(1) as f64).sqrt();
    scaled.max(
        sampling
            .sky_pixels_per_lumel
            .min(sampling.sun_pixels_per_lumel),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::lighting::{Light, LightKind};

    fn sampling() -> VulkanSampling {
        VulkanSampling {
            sky_pixels_per_lumel: 1.0,
            sun_pixels_per_lumel: 4.0,
            passes: 1,
        }
    }

    fn light(kind: LightKind, color: [f32; 3]) -> Light {
        Light {
            name: String::new(),
            kind,
            color,
        }
    }

    #[test]
    fn suns_come_first_then_the_sky_set_weighted_two_over_k() {
        let sun = |y: f32| LightKind::Directional {
            travel: Vec3::new(0.6, y, 0.0).normalize(),
        };
        let lights = [
            light(LightKind::Ambient, [0.2, 0.4, 0.6]),
            light(sun(-0.8), [1.0, 0.5, 0.25]),
            light(sun(0.3), [9.0, 9.0, 9.0]), // below the horizon: dropped
            light(LightKind::Ambient, [0.2, 0.0, 0.0]),
        ];
        let (d, flat) = directions(&LightSet::new(&lights), 8, Measure::Cosine, &sampling());
        assert_eq!(d.len(), 1 + 8);
        assert_eq!(flat, [0.0; 3]);
        assert_eq!(d[0].weight, [1.0, 0.5, 0.25]);
        assert_eq!(d[0].pixels_per_lumel, 4.0);
        assert!((d[0].travel - Vec3::new(0.6, -0.8, 0.0).normalize()).length() < 1e-6);
        // Sky: ambient summed (0.4, 0.4, 0.6) · 2/8, every direction travelling down,
        // finer for K = 8 than the base by √(32/8) = 2.
        for s in &d[1..] {
            assert_eq!(s.weight, [0.4 * 0.25, 0.4 * 0.25, 0.6 * 0.25]);
            assert!(s.travel.y < 0.0);
            assert_eq!(s.pixels_per_lumel, 2.0);
        }
        // Σ weight · cos over the set is the ambient colour on flat ground.
        let a: f32 = d[1..].iter().map(|s| s.weight[2] * -s.travel.y).sum();
        assert!((a - 0.6).abs() < 1e-5, "{a}");
    }

    #[test]
    fn k_zero_is_flat_ambient_and_no_sky_views() {
        let lights = [light(LightKind::Ambient, [0.3, 0.2, 0.1])];
        let (d, flat) = directions(&LightSet::new(&lights), 0, Measure::Cosine, &sampling());
        assert!(d.is_empty());
        assert_eq!(flat, [0.3, 0.2, 0.1]);
        let (d, flat) = directions(&LightSet::new(&[]), 32, Measure::Cosine, &sampling());
        assert!(d.is_empty() && flat == [0.0; 3]);
    }

    #[test]
    fn geometry_puts_skirts_after_the_surface() {
        let t = Terrain::from_heights(4, 3, 6.0, vec![0.0; 12]);
        let g = TerrainGeometry::new(&t);
        assert_eq!(g.surface_indices, 3 * 2 * 6);
        // The ring has 2·(3 + 2) = 10 border vertices, two skirt triangles each.
        assert_eq!(g.occluder_indices, 10 * 6);
        assert_eq!(g.points.len(), 12 + 20);
        assert!(g.indices[g.surface_indices as usize..]
            .iter()
            .all(|&i| i >= 12 && (i as usize) < g.points.len()));
        assert_eq!(g.vertices().len(), 3 * g.points.len());
    }
}
