//! How the cpu baker estimates the sky visibility A(p) (docs/lumels.md): the fixed set of K
//! directions (`--sky-samples K`, the study's way), or the terrain's exact horizon per
//! azimuth with the meshes by rays (what `--quality` picks without `--sky-samples`).
//!
//! With horizons, V = V_terrain · V_mesh splits A into the terrain's part, integrated
//! exactly in elevation over n azimuth sectors ([`super::horizon`]), less the part of
//! the sky above the terrain's horizon that meshes hide:
//!
//!     A = A_terrain − (1/π) ∫ max(0, N·ω) · V_terrain(ω) · (1 − V_mesh(ω)) dω
//!
//! and only the second term is sampled by rays, along the fixed set of K_m directions:
//! a term that is zero away from meshes, so its sampling error is too. H, the sampled
//! second term, is subtracted where it is at most half of A_terrain (so A ≥ A_terrain/2
//! there); where it is more (under and beside houses, where subtracting it took light
//! down to −0.0034 and the sky-view factor to −0.022), the meshes take the fraction
//! H/O of A_terrain instead, O the facing-weighted directions the terrain leaves open
//! over the same directions (a ratio estimator, issue 44): A = A_terrain · (1 − H/O)
//! lies in [0, A_terrain], and is 0 where a mesh hides every open direction. Both
//! forms converge to the integral as K_m grows (O → A_terrain).

use super::horizon::{horizon, sky_view, sky_visibility};
use super::sky_table::RadianceTable;
use super::CpuScene;
use crate::scene::image_sky::ImageSky;
use crate::scene::lighting::sky_directions;
pub use crate::scene::lighting::Measure;
use glam::Vec3;
use std::sync::Arc;

/// The cpu baker's sky estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sky {
    /// docs/lumels.md's fixed set of K directions, weighted 2/K (K = 0: A = 1).
    Fixed(u32),
    /// The terrain's horizon over `sectors` azimuths, exact in elevation; the sky that
    /// meshes hide above it by rays along the fixed set of `mesh_directions`.
    Horizon {
        /// n azimuth sectors.
        sectors: u32,
        /// K_m directions for the meshes' share (unused without meshes).
        mesh_directions: u32,
        /// A coarse cell whose corners' horizons give A differing by more than this
        /// walks horizons at every stratum (adaptive sampling's refinement).
        refine: f32,
    },
}

impl Sky {
    /// Twice the directions: K, or n and K_m (for `reference`'s convergence check, docs/quality.md).
    pub fn doubled(self) -> Sky {
        match self {
            Sky::Fixed(k) => Sky::Fixed(k * 2),
            Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            } => Sky::Horizon {
                sectors: sectors * 2,
                mesh_directions: mesh_directions * 2,
                refine,
            },
        }
    }

    /// In a few words, for `--stats` and messages.
    pub fn describe(self) -> String {
        match self {
            Sky::Fixed(k) => format!("fixed set of {k} directions"),
            Sky::Horizon {
                sectors,
                mesh_directions,
                refine,
            } => format!(
                "horizons in {sectors} sectors (refined over {refine}), meshes by {mesh_directions} directions"
            ),
        }
    }
}

/// How many times the quality's directions an image sky's meshes' share takes
/// (docs/skies.md): the bounds are relative to the map's E (SPEC §12), about three
/// times stricter near the village's houses than the uniform village's absolute bound,
/// and the share is a fixed set's, the same directions at every point, so its error
/// does not average out over a lumel. Measured on village-sky at 128² against the cpu
/// `reference`, mean |Δ|/E: `draft` 0.0113 at twice the directions, 0.0086 at four
/// times; `normal` 0.0037, 0.0028; `high` 0.0015, 0.0007. (Its horizons' sectors are
/// the sky pilot's, `bake::sky_pilot::cpu_image_sectors`, given in [`Sky::Horizon`].)
pub const IMAGE_MESH_DIRECTIONS: u32 = 4;

/// How many turnings of the sector set a horizon sky uses (see [`HorizonSky`]).
pub const ROTATIONS: usize = 16;

/// Rotation `r`'s sector offset ξ in [0, 1): golden-ratio offsets, so that any few
/// rotations cover [0, 1) evenly.
fn rotation_offset(r: usize) -> f64 {
    (0.5 + (r % ROTATIONS) as f64 * 0.618_033_988_749_894_9).fract()
}

/// The directions a horizon sky samples, prepared once a bake.
///
/// Each point walks its n sectors at azimuths (j + ξ)·2π/n with an offset ξ of its
/// own, one of [`ROTATIONS`] chosen by hashing the point's place in the lattice: the
/// midpoint rule's error in azimuth (what is left with exact elevations) then differs
/// from point to point and averages out over the points of a lumel instead of adding
/// up. Measured on canyon at 128², `normal` against the fixed set at K = 1024: one set
/// for every point gave mean |Δ| 0.0043 at n = 16 and 0.00095 at n = 64 (`bash
/// benches/sky.sh`).
#[derive(Debug, Clone)]
pub struct HorizonSky {
    /// Each rotation's sectors' (cos φ, sin φ), rotation r at `r·n..(r + 1)·n`.
    pub sectors: Vec<(f32, f32)>,
    /// n.
    pub n: usize,
    /// The fixed set for the meshes' share, and one direction's weight 2/K_m.
    pub mesh_directions: Vec<Vec3>,
    /// 2/K_m (1/K_m by solid angle).
    pub mesh_weight: f32,
    /// What a direction counts.
    pub measure: Measure,
    /// See [`Sky::Horizon`].
    pub refine: f32,
    /// Under an image sky: the map (its radiance along the meshes' directions) and the
    /// sectors' moments ([`RadianceTable`]); None under a uniform sky.
    pub image: Option<Arc<ImageSky>>,
    radiance: Option<Arc<RadianceTable>>,
    /// Each mesh direction's colour weight: 2/K_m in every channel, times the image
    /// sky's radiance along it.
    mesh_colors: Vec<[f32; 3]>,
    /// What a difference of light counts for against `refine`: 1 per channel, under an
    /// image sky 1/E of open flat ground (the bounds are relative to it, SPEC §12).
    pub scale: [f64; 3],
}

impl HorizonSky {
    /// The sector and mesh directions of a [`Sky::Horizon`].
    pub fn new(sectors: u32, mesh_directions: u32, refine: f32, measure: Measure) -> Self {
        let n = sectors.max(1) as usize;
        let mesh_weight = measure.weight(mesh_directions);
        HorizonSky {
            image: None,
            radiance: None,
            mesh_colors: vec![[mesh_weight; 3]; mesh_directions as usize],
            scale: [1.0; 3],
            refine,
            measure,
            n,
            sectors: (0..ROTATIONS)
                .flat_map(|r| {
                    let xi = rotation_offset(r);
                    (0..n).map(move |j| {
                        let a = (j as f64 + xi) * std::f64::consts::TAU / n as f64;
                        (a.cos() as f32, a.sin() as f32)
                    })
                })
                .collect(),
            mesh_directions: sky_directions(mesh_directions),
            mesh_weight,
        }
    }

    /// The same sectors under the image sky `sky` (the cosine measure; the sky-view
    /// factor has no light to weigh): their moments tabulated, the meshes' directions
    /// [`IMAGE_MESH_DIRECTIONS`] times as many, weighted by its radiance.
    pub fn with_image(mut self, sky: &Arc<ImageSky>) -> Self {
        if self.measure != Measure::Cosine {
            return self;
        }
        let mesh = self.mesh_directions.len() as u32 * IMAGE_MESH_DIRECTIONS;
        self = HorizonSky::new(self.n as u32, mesh, self.refine, self.measure);
        self.radiance = Some(Arc::new(RadianceTable::new(sky, &self.sectors, self.n)));
        self.mesh_colors = self
            .mesh_directions
            .iter()
            .map(|d| sky.radiance(*d).map(|l| l * self.mesh_weight))
            .collect();
        self.scale = sky.open_flat.map(|e| 1.0 / (e as f64).max(1e-12));
        self.image = Some(sky.clone());
        self
    }

    /// Under `sky` when there is one, else as it is.
    pub fn under(self, sky: Option<&Arc<ImageSky>>) -> Self {
        match sky {
            Some(s) => self.with_image(s),
            None => self,
        }
    }

    /// Rotation `r`'s sector directions.
    fn turned(&self, r: usize) -> &[(f32, f32)] {
        &self.sectors[(r % ROTATIONS) * self.n..][..self.n]
    }

    /// The rotation of the point with lattice (or stratum) index (a, b).
    pub fn rotation(a: u64, b: u64) -> usize {
        (super::hash_angle(0x05ee_d5e7, a, b) / std::f32::consts::TAU * ROTATIONS as f32) as usize
            % ROTATIONS
    }

    /// The horizon elevation of every sector of rotation `r` seen from `origin`.
    pub fn horizons(&self, scene: &CpuScene, origin: Vec3, r: usize, out: &mut [f32]) {
        for (g, &(c, s)) in out.iter_mut().zip(self.turned(r)) {
            *g = horizon(&scene.terrain, &scene.mip, origin, c, s);
        }
    }

    /// The terrain's A (or sky-view factor) for `normal` under the horizons `gammas` of
    /// rotation `r`.
    pub fn terrain_share(&self, normal: Vec3, gammas: &[f32], r: usize) -> f64 {
        match self.measure {
            Measure::Cosine => sky_visibility(normal, gammas, self.turned(r)),
            Measure::SolidAngle => sky_view(normal, gammas, self.turned(r)),
        }
    }

    /// Under an image sky, the sectors' moments ([`RadianceTable`]).
    pub fn radiance_table(&self) -> Option<&RadianceTable> {
        self.radiance.as_deref()
    }

    /// Each mesh direction's colour weight (see [`Self::with_image`]).
    pub fn mesh_colors(&self) -> &[[f32; 3]] {
        &self.mesh_colors
    }

    /// The terrain's share of the sky's light per channel: under an image sky from the
    /// sectors' moments, else A (or the sky-view factor) in every channel.
    pub fn terrain_light(&self, normal: Vec3, gammas: &[f32], r: usize) -> [f64; 3] {
        match &self.radiance {
            Some(t) => t.share(normal, gammas, self.turned(r), r % ROTATIONS),
            None => [self.terrain_share(normal, gammas, r); 3],
        }
    }

    /// Whether the meshes hide direction `d` from `origin` where the terrain does not:
    /// the rays of the second term. Counts the rays traced into `rays`.
    #[inline]
    pub fn mesh_hides(scene: &CpuScene, origin: Vec3, d: Vec3, rays: &mut u64) -> bool {
        *rays += 1;
        scene.meshes.occluded(origin, d) && {
            *rays += 1;
            !scene.mip.occluded(&scene.terrain, origin, d)
        }
    }

    /// As [`Self::at`], with the meshes' directions turned by `turn` radians about the
    /// vertical: a texel's fine sky samples each see other directions, so that many
    /// points with few directions each integrate the sky jointly (src/cpu/objects.rs).
    /// Per channel: under an image sky its light, else A(p) in every channel.
    pub fn at_turned(
        &self,
        scene: &CpuScene,
        origin: Vec3,
        normal: Vec3,
        r: usize,
        turn: f32,
        rays: &mut u64,
    ) -> [f32; 3] {
        let mut gammas = vec![0.0f32; self.n];
        self.horizons(scene, origin, r, &mut gammas);
        let mut a = self.terrain_light(normal, &gammas, r);
        if scene.meshes.triangle_count() > 0 {
            let (s, c) = turn.sin_cos();
            let turned = |d: &Vec3| Vec3::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c);
            let mut hidden = [0.0f64; 3];
            for (i, d) in self.mesh_directions.iter().map(turned).enumerate() {
                let cos = normal.dot(d);
                if cos > 0.0 && Self::mesh_hides(scene, origin, d, rays) {
                    let col = self.mesh_color(i, d, turn);
                    let f = self.measure.facing(cos);
                    (0..3).for_each(|ch| hidden[ch] += (f * col[ch]) as f64);
                }
            }
            if (0..3).any(|ch| hidden[ch] > 0.5 * a[ch]) {
                // The ratio: the fraction of the open directions the meshes hide.
                let mut open = [0.0f64; 3];
                for (i, d) in self.mesh_directions.iter().map(turned).enumerate() {
                    let cos = normal.dot(d);
                    if cos > 0.0 {
                        *rays += 1;
                        if !scene.mip.occluded(&scene.terrain, origin, d) {
                            let col = self.mesh_color(i, d, turn);
                            let f = self.measure.facing(cos);
                            (0..3).for_each(|ch| open[ch] += (f * col[ch]) as f64);
                        }
                    }
                }
                for ch in 0..3 {
                    a[ch] *= 1.0 - (hidden[ch] / open[ch].max(hidden[ch])).min(1.0);
                }
            } else {
                (0..3).for_each(|ch| a[ch] -= hidden[ch]);
            }
        }
        a.map(|v| v as f32)
    }

    /// Mesh direction `i`'s colour weight (turned to `d` by `turn`): 2/K_m (1/K_m by
    /// solid angle) in every channel, under an image sky times its radiance along `d`.
    #[inline]
    fn mesh_color(&self, i: usize, d: Vec3, turn: f32) -> [f32; 3] {
        match &self.image {
            Some(sky) if turn != 0.0 => sky.radiance(d).map(|l| l * self.mesh_weight),
            _ => self.mesh_colors[i],
        }
    }

    /// A(p) (per channel, see [`Self::at_turned`]) at one point of rotation `r`:
    /// horizons walked from `origin`, the meshes' share by rays. (Turning by 0 leaves
    /// every direction's bits as they are.)
    pub fn at(
        &self,
        scene: &CpuScene,
        origin: Vec3,
        normal: Vec3,
        r: usize,
        rays: &mut u64,
    ) -> [f32; 3] {
        self.at_turned(scene, origin, normal, r, 0.0, rays)
    }
}
