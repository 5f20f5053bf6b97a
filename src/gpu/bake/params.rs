//! What the Vulkan baker is asked for and what it gives back, in its own terms: bake/
//! resolves the options into [`VulkanParams`] once (qualities, flags and `[bake]`
//! already merged) and builds the bake's statistics from [`VulkanBaked`]; nothing in
//! gpu/ reads a bake option.

use crate::geometry::objects::ObjectAtlas;
use crate::scene::lighting::Measure;
use serde::Serialize;

/// Where the Vulkan baker counts pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Reduce {
    /// A compute shader counts on the device; only the lightmap is read back.
    Gpu,
    /// Every pass's index image is copied to the host and counted there (2007).
    Readback,
}

/// The Vulkan baker's parameters for a quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VulkanSampling {
    /// Light-camera pixels along a lumel's side for a sky direction (at K = 32).
    pub sky_pixels_per_lumel: f64,
    /// The same for a sun.
    pub sun_pixels_per_lumel: f64,
    /// Jittered passes per light direction.
    pub passes: u32,
}

/// One Vulkan bake's settings, resolved.
pub struct VulkanParams<'a> {
    /// Lightmap size W×H.
    pub size: [u32; 2],
    /// Pixels per lumel and passes.
    pub sampling: VulkanSampling,
    /// K, the sky's fixed set.
    pub sky_directions: u32,
    /// How a sky direction counts (cosine, or solid angle for the sky-view factor).
    pub sky_measure: Measure,
    /// The largest tile side (`--tile-max`), else [`super::DEFAULT_TILE_MAX`].
    pub tile_max: Option<u32>,
    /// Where pixels are counted.
    pub reduce: Reduce,
    /// A part's window (U0, V0, W, H), else the whole lightmap.
    pub region: Option<[u32; 4]>,
    /// With objects on: the atlas whose texels are baked beside the lumels.
    pub atlas: Option<&'a ObjectAtlas>,
    /// The terrain's sky from horizons on the device instead of K rasterised
    /// directions (`sky_directions` is then 0 and no flat ambient is added).
    pub horizon_sky: Option<&'a super::horizon_sky::SkyByHorizons>,
    /// Each terrain lumel's exposed share (SPEC §2) where meshes cover some, else None.
    pub exposed: Option<&'a [f32]>,
    /// With objects: each atlas texel's share above the ground.
    pub texel_exposed: Option<&'a [f32]>,
    /// bake/'s memory policy: asked once the framebuffer's pixels are known, before
    /// anything is allocated; an error refuses the bake.
    pub memory_check: &'a dyn Fn(u64) -> crate::error::Result<()>,
}

/// The device's phases, in milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VulkanPhases {
    /// Planning and creating the resources (host).
    pub prepare: f64,
    /// Drawing the light views (with timestamps: the device's own time).
    pub render: f64,
    /// Copies from the device (readback).
    pub transfer: f64,
    /// Counting pixels and accumulating light (the host's counting included).
    pub evaluate: f64,
    /// The terrain's sky from horizons on the device (0 without).
    pub sky: f64,
}

/// What one Vulkan bake gives back: lumels before blur, texels as accumulated (the
/// flat ambient in every texel), and its numbers.
pub struct VulkanBaked {
    /// W×H lumels, row-major.
    pub lumels: Vec<[f32; 3]>,
    /// The atlas's texels (empty without objects).
    pub texels: Vec<[f32; 3]>,
    /// Pixels, passes, tiles, directions, bytes.
    pub stats: VulkanStats,
    /// Where the time went.
    pub phases: VulkanPhases,
}

/// What the Vulkan baker measures.
#[derive(Debug, Clone, PartialEq)]
pub struct VulkanStats {
    /// The device's name.
    pub device: String,
    /// Framebuffer pixels counted.
    pub pixels: u64,
    /// Passes per light direction.
    pub passes: u32,
    /// Framebuffer size [w, h] of one tile.
    pub framebuffer: [u32; 2],
    /// Most tiles one light view was cut into.
    pub tiles: u32,
    /// Light directions rasterised (suns and sky).
    pub directions: u32,
    /// K, the sky's directions among them.
    pub sky_directions: u32,
    /// With the sky from horizons on the device: the lattice's horizon walks.
    pub horizon_walks: Option<u64>,
    /// Wall time of the light passes and reduction.
    pub bake_wall_ms: f64,
    /// Bytes copied from device to host.
    pub bytes_read_back: u64,
    /// Where pixels were counted.
    pub reduce: Reduce,
    /// Validation messages of warning or error severity (with validation on).
    pub validation_messages: Option<u64>,
}
