//! Push-constant blocks, `#[repr(C)]` mirrors of the GLSL blocks in `glsl/include/`
//! (one include a block, shared by every shader that uses it). Sizes are checked here at
//! compile time and against the device's `maxPushConstantsSize` when a pipeline layout
//! is made ([`super::pipelines::pipeline_layout`]).

use bytemuck::{Pod, Zeroable};

/// `light_push.glsl`: the light camera's clip matrix and 1 / (SX, SZ) (terrain sides).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct LightPush {
    /// Column-major clip-from-world matrix.
    pub clip_from_world: [f32; 16],
    /// (1 / SX, 1 / SZ), turning x and z into lightmap u and v.
    pub inv_size: [f32; 2],
    /// std430 puts the uvec4 on 16 bytes.
    pub pad: [f32; 2],
    /// Objects: the index offset of the atlas (the terrain's lumel count), the atlas's
    /// width and height; w unused.
    pub atlas: [u32; 4],
}

/// `count_push.glsl`: the tile's extent in pixels and the lumel count.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct CountPush {
    /// Tile width and height.
    pub extent: [u32; 2],
    /// Lumels in the lightmap; larger indices (the occluder value) are not lumels.
    pub lumels: u32,
}

/// `accumulate_push.glsl`: a direction's colour weight and the lightmap's shape.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct AccumulatePush {
    /// RGB weight (the sun's colour, or ambient · 2/K for a sky direction); w unused.
    pub weight: [f32; 4],
    /// Lumels in the grid accumulated (the lightmap's, or the object atlas's texels).
    pub lumels: u32,
    /// Lumels a row of that grid.
    pub width: u32,
    /// The first lumel index accumulated (a region's first row · width).
    pub first: u32,
    /// Lumels accumulated from `first` on; for the atlas, its texels facing the
    /// direction (the host's list the shaders read at binding 8).
    pub count: u32,
    /// The widest neighbourhood radius a lumel without pixels borrows from: 1 (3×3)
    /// for light, 4 (up to 9×9) for the sky-view factor's solid-angle sky.
    pub reach: u32,
    /// The grid's first index: 0 for the lightmap, its lumel count for the atlas
    /// that follows it (neighbours are looked up within the grid).
    pub base: u32,
    /// 1 for the atlas: a texel without pixels in its 3×3 neighbourhood takes its
    /// chart's lit fraction, else its instance's (`glsl/texel_groups.comp`).
    pub groups: u32,
}

/// `preview_push.glsl`: the preview camera and its lights.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct PreviewPush {
    /// Column-major clip-from-world matrix.
    pub clip_from_world: [f32; 16],
    /// x: material repetitions over the terrain, y, z: 1 / SX, 1 / SZ.
    pub params: [f32; 4],
    /// rgb: the sum of the ambient lights.
    pub ambient: [f32; 4],
    /// xyz: toward the first sun.
    pub sun_dir: [f32; 4],
    /// rgb: its colour (0 without a sun).
    pub sun_color: [f32; 4],
}

/// `horizon_push.glsl`: the terrain, the sky lattice's band and the sky (the device's
/// horizon sky, `gpu::bake::horizon_sky`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct HorizonPush {
    /// Heightmap cells along x and z, max-mip levels, sectors n.
    pub cells: [u32; 2],
    /// Max-mip levels.
    pub levels: u32,
    /// Sectors n.
    pub n: u32,
    /// 1/dx, 1/dz, dx, dz.
    pub cell: [f32; 4],
    /// Lattice points along x.
    pub lw: u32,
    /// The band's first lattice row, counted in the lattice buffer.
    pub lattice_row0: u32,
    /// The first refined cell of a round of refined walks.
    pub chunk: u32,
    /// Coarse cells along a lumel's x side.
    pub cx: u32,
    /// Along its z side.
    pub cz: u32,
    /// Strata along a coarse cell's side.
    pub f: u32,
    /// Lumels a row.
    pub width: u32,
    /// The band's first lumel row.
    pub lumel_row0: u32,
    /// Lumel rows in the band.
    pub lumel_rows: u32,
    /// Bit 0: the sky-view factor; bit 1: an image sky.
    pub flags: u32,
    /// Refined cells in a round.
    pub chunk_cells: u32,
    /// The moments' elevation steps E.
    pub elev: u32,
    /// A lumel's sides, the origins' lift, the refinement threshold.
    pub su_sv_eps_refine: [f32; 4],
    /// The sky's colour (w unused).
    pub amb: [f32; 4],
    /// What a difference of light counts for against `refine` (w unused).
    pub scale: [f32; 4],
}

// The GLSL blocks' std430-like push layout: these sizes are what the shaders declare.
const _: () = assert!(std::mem::size_of::<LightPush>() == 96);
const _: () = assert!(std::mem::size_of::<CountPush>() == 12);
const _: () = assert!(std::mem::size_of::<AccumulatePush>() == 44);
const _: () = assert!(std::mem::size_of::<PreviewPush>() == 128);
const _: () = assert!(std::mem::size_of::<HorizonPush>() == 128);

/// `bundle_push.glsl`: one ray-bundle direction's raster (docs/bounces.md).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BundlePush {
    /// Column-major clip-from-world matrix.
    pub clip_from_world: [f32; 16],
    /// (1 / SX, 1 / SZ).
    pub inv_size: [f32; 2],
    /// std430 puts the uvec4 on 16 bytes.
    pub pad: [f32; 2],
    /// Lightmap W, H, lumels W·H, framebuffer width.
    pub grid: [u32; 4],
    /// Atlas W, H, node capacity, framebuffer height.
    pub atlas: [u32; 4],
}

/// `bundle_pairs.comp`'s block.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BundlePairsPush {
    /// Lightmap W, H, lumels W·H, framebuffer width.
    pub grid: [u32; 4],
    /// This direction's pixels along x and y, node capacity; w unused.
    pub view: [u32; 4],
}

/// `bundle_direction.comp`'s block.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BundleDirectionPush {
    /// The direction v (the camera's travel), then 2/D.
    pub dir: [f32; 4],
    /// Lumels and texels, lightmap W, H; w unused.
    pub grid: [u32; 4],
    /// Atlas W, H; z, w unused.
    pub atlas: [u32; 4],
}

/// `bundle_finish.comp`'s block.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BundleFinishPush {
    /// Lumels and texels.
    pub ids: u32,
}

const _: () = assert!(std::mem::size_of::<BundlePush>() == 112);
