//! Bounced light by global ray bundles (docs/bounces.md): for each of D parallel
//! directions a bounce, every surface (terrain, meshes with texels, meshes that only
//! block) is rasterised without a depth test into per-pixel lists; a compute shader
//! sorts each pixel's list and lets the two surfaces of every gap between neighbours
//! exchange ρE of the previous bounce; after the D directions a second shader turns
//! the sums into E_k, adds it to the total and keeps it for bounce k + 1. Every bounce
//! stays on the device; the total is read back once. Under `--reduce readback` the host
//! pairs each direction's lists instead ([`super::bundle_host`]): the same sums.

use crate::error::Result;
use crate::geometry::light_view::{LightBasis, LightView};
use crate::geometry::objects::ObjectAtlas;
use crate::geometry::terrain::Terrain;
use crate::gpu::commands::{global_barrier, host_barrier, OneShot};
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::pipelines::{compute_pipeline, graphics_pipeline, pipeline_layout, GraphicsDesc};
use crate::gpu::push::{BundleDirectionPush, BundleFinishPush, BundlePairsPush, BundlePush};
use crate::gpu::resources::{Buffer, Framebuffer, Image, Pipeline, PipelineLayout, RenderPass};
use crate::gpu::staging::Staging;
use crate::gpu::{shaders, unsupported, Context, GpuError};
use crate::progress::ms_since;
use ash::vk;
use glam::{DVec3, Vec3};
use gpu_allocator::MemoryLocation;
use std::time::Instant;

/// What the bounces start from, per id: the lumels (row-major) then the atlas's texels.
pub struct BounceInput<'a> {
    /// Lightmap W×H.
    pub size: [u32; 2],
    /// The terrain surface.
    pub terrain: &'a Terrain,
    /// The object atlas meshes reflect from (None: no mesh has texels).
    pub atlas: Option<&'a ObjectAtlas>,
    /// World triangles of meshes without texels: they block, reflect nothing.
    pub blockers: Vec<[Vec3; 3]>,
    /// E_0 per id.
    pub light: Vec<[f32; 3]>,
    /// ρ per id.
    pub albedo: Vec<[f32; 3]>,
    /// Every id's surface pieces: unit normal and share of the id's area.
    pub facets: Vec<[f32; 4]>,
    /// Id k's pieces are `offsets[k]..offsets[k + 1]`.
    pub offsets: Vec<u32>,
    /// Bounces N.
    pub bounces: u32,
    /// Directions D a bounce (each line serves both ways).
    pub directions: u32,
    /// Pixel side in world units.
    pub pitch: f64,
    /// `--reduce readback`: each direction's lists read back and paired on the host
    /// ([`super::bundle_host`]); else paired on the device.
    pub on_host: bool,
    /// The first bounce's suns read at the hit from a finer map (None: E_0 from the
    /// lightmap's own map at every hit).
    pub sun_map: Option<SunMap>,
}

/// What the first bounce reads at a terrain hit (docs/bounces.md, "E_0 at the hit"):
/// E_0 less the suns' own bake from the lightmap's map, plus the suns alone from a map
/// `factor` times finer along each axis (bilinear between its lumel centres), so that
/// a ridge's sunlit and shadowed faces are not averaged before they reflect.
pub struct SunMap {
    /// E_0 less the suns' part, per terrain lumel (W×H).
    pub rest: Vec<[f32; 3]>,
    /// The suns alone over a (F·W)×(F·H) map.
    pub fine: Vec<[f32; 3]>,
    /// F, at least 2.
    pub factor: u32,
}

/// E_0 + … + E_N per id, and what it took.
pub struct Bounced {
    /// The total per id.
    pub light: Vec<[f32; 3]>,
    /// Milliseconds per bounce.
    pub bounce_ms: Vec<f64>,
    /// The framebuffer's [w, h].
    pub framebuffer: [u32; 2],
    /// Pixel lists longer than the shader keeps (their farthest surfaces dropped).
    pub long_lists: u64,
    /// Node capacity of a direction.
    pub capacity: u64,
    /// Bytes read back for pairing on the host (0 when the device pairs).
    pub bytes_read_back: u64,
    /// Fragments that received from a facing neighbour, over every direction and
    /// bounce.
    pub pairs: u64,
}

const MAX_STORAGE: u64 = 128 << 20;

/// Runs `input.bounces` bounces on `ctx`.
pub fn bounce(ctx: &Context, input: &BounceInput) -> Result<Bounced> {
    let views = views(input);
    let fb = views.iter().fold([1u32, 1], |m, v| {
        [m[0].max(v.view.extent[0]), m[1].max(v.view.extent[1])]
    });
    let max = ctx.info.max_image_dimension_2d;
    if fb[0] > max || fb[1] > max {
        return Err(unsupported(
            ctx,
            &format!(
                "a {}x{} ray-bundle raster exceeds maxImageDimension2D {max}",
                fb[0], fb[1]
            ),
        ));
    }
    let shots = OneShot::new(ctx)?;
    let pass = BundlePass::new(ctx, &shots, input, fb)?;
    let mut bounce_ms = Vec::new();
    let mut host = input.on_host.then(|| HostPairs::new(input));
    for k in 0..input.bounces as usize {
        let t = Instant::now();
        let dirs = &views[k * input.directions as usize..(k + 1) * input.directions as usize];
        match &mut host {
            None => shots.run(ctx, |c| {
                // SAFETY: recording, outside a render pass; every handle lives in `pass`.
                unsafe { pass.record_bounce(ctx, c, dirs, k == 0) }
            })?,
            Some(h) => h.bounce(ctx, &shots, &pass, dirs, k == 0)?,
        }
        bounce_ms.push(ms_since(t));
    }
    let (light, mut counter) = pass.read_back(ctx, &shots)?;
    let mut pairs = counter[3] as u64 | (counter[4] as u64) << 32;
    if let Some(h) = &host {
        counter[2] += h.long_lists;
        pairs += h.pairs;
    }
    if counter[1] > 0 {
        return Err(crate::Error::Internal(format!(
            "{} ray-bundle fragments found their lists full ({} nodes a direction); nothing written",
            counter[1], pass.capacity
        )));
    }
    Ok(Bounced {
        light,
        bounce_ms,
        framebuffer: fb,
        long_lists: counter[2] as u64,
        capacity: pass.capacity,
        bytes_read_back: host.map_or(0, |h| h.bytes),
        pairs,
    })
}

/// `--reduce readback`: the lists of each direction read back and paired on the host,
/// the sums uploaded for the device's direction step.
struct HostPairs {
    albedo: Vec<[f32; 4]>,
    grid: [u32; 2],
    /// The sun map and its F.
    suns: Option<(Vec<[f32; 4]>, u32)>,
    long_lists: u32,
    pairs: u64,
    bytes: u64,
}

impl HostPairs {
    fn new(input: &BounceInput) -> Self {
        HostPairs {
            albedo: vec4s(&input.albedo),
            grid: input.size,
            suns: input.sun_map.as_ref().map(|m| (vec4s(&m.fine), m.factor)),
            long_lists: 0,
            pairs: 0,
            bytes: 0,
        }
    }

    /// One bounce: E_{k−1} read back once, then per direction the raster, its lists
    /// read back and paired here, the sums sent back for the direction step; `first`
    /// reads the suns from the sun map.
    fn bounce(
        &mut self,
        ctx: &Context,
        shots: &OneShot,
        pass: &BundlePass,
        dirs: &[BundleView],
        first: bool,
    ) -> Result<()> {
        let prev: Vec<[f32; 4]> = pass
            .copy_out(ctx, shots, &[(&pass.buffers[PREV], pass.ids as u64 * 16)])?
            .pop()
            .map(|b| bytemuck::pod_collect_to_vec(&b))
            .unwrap_or_default();
        self.bytes += pass.ids as u64 * 16;
        let surfaces = super::bundle_host::Surfaces {
            prev: &prev,
            albedo: &self.albedo,
            grid: self.grid,
            suns: self
                .suns
                .as_ref()
                .filter(|_| first)
                .map(|(m, f)| (m.as_slice(), *f)),
        };
        for d in dirs {
            shots.run(ctx, |c| {
                // SAFETY: recording, outside a render pass; every handle lives in `pass`.
                unsafe { pass.record_raster_step(ctx, c, d) }
            })?;
            let count = pass.copy_out(ctx, shots, &[(&pass.counter, 16)])?;
            let used =
                (bytemuck::pod_read_unaligned::<u32>(&count[0][..4]) as u64).min(pass.capacity);
            let heads = pass.target.extent[0] as u64 * pass.target.extent[1] as u64 * 4;
            let out = pass.copy_out(
                ctx,
                shots,
                &[
                    (&pass.heads, heads),
                    (&pass.buffers[NODES], used * 16),
                    (&pass.buffers[NEXT], used * 4),
                ],
            )?;
            self.bytes += 16 + heads + used * 20;
            let heads: Vec<u32> = bytemuck::pod_collect_to_vec(&out[0]);
            let nodes: Vec<[u32; 4]> = bytemuck::pod_collect_to_vec(&out[1]);
            let next: Vec<u32> = bytemuck::pod_collect_to_vec(&out[2]);
            let lists = super::bundle_host::Lists {
                heads: &heads,
                nodes: &nodes,
                next: &next,
                fb_width: pass.target.extent[0],
                view: d.view.extent,
            };
            let mut sums = vec![0u32; pass.ids as usize * super::bundle_host::WORDS];
            let paired = super::bundle_host::pair(&lists, &surfaces, &mut sums);
            self.long_lists += paired.long_lists;
            self.pairs += paired.pairs;
            let staging = Staging::new(ctx, &[bytemuck::cast_slice(&sums)])?;
            shots.run(ctx, |c| {
                // SAFETY: recording, outside a render pass; the sums fit their buffer.
                unsafe {
                    staging.copy_to_buffer(&ctx.device, c, 0, &pass.buffers[SUMS]);
                    global_barrier(&ctx.device, c);
                    pass.record_direction_step(ctx, c, d);
                }
            })?;
        }
        shots.run(ctx, |c| {
            // SAFETY: recording, outside a render pass.
            unsafe { pass.record_finish(ctx, c) }
        })?;
        Ok(())
    }
}

/// One direction's raster.
struct BundleView {
    view: LightView,
    clip: [f32; 16],
    travel: Vec3,
}

/// The views of every bounce: D directions over the lower hemisphere of uniform solid
/// angle (a spherical Fibonacci set), turned about y per bounce and shifted by a
/// pseudo-random fraction of a pixel each, so bounces do not share one set of lines.
fn views(input: &BounceInput) -> Vec<BundleView> {
    let corners = scene_corners(input);
    let d = input.directions.max(1);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut out = Vec::new();
    for k in 0..input.bounces {
        let turn = crate::cpu::hash_angle(0x5eed, k as u64, 1) as f64;
        for i in 0..d {
            let cos_t = (i as f64 + 0.5) / d as f64;
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let phi = i as f64 * golden + turn;
            let travel = DVec3::new(sin_t * phi.cos(), -cos_t, sin_t * phi.sin()).as_vec3();
            let view = fit(travel, &corners, input.pitch);
            let h = crate::cpu::hash_angle(0x0ff5e7, k as u64, i as u64) as f64;
            let jitter = [h.sin() * 0.5, h.cos() * 0.5];
            let clip = view.clip_matrix(0, 0, view.extent, jitter).to_cols_array();
            out.push(BundleView {
                clip,
                view,
                travel: travel.normalize(),
            });
        }
    }
    out
}

/// The eight corners of the box around the terrain and every mesh triangle.
fn scene_corners(input: &BounceInput) -> Vec<Vec3> {
    let (lo_h, hi_h) = input.terrain.height_range();
    let mut lo = Vec3::new(0.0, lo_h, 0.0);
    let mut hi = Vec3::new(input.terrain.sx, hi_h, input.terrain.sz);
    let atlas = input
        .atlas
        .iter()
        .flat_map(|a| a.triangles.iter().map(|t| t.world));
    for tri in atlas.chain(input.blockers.iter().copied()) {
        for p in tri {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    crate::geometry::box_corners(lo, hi).to_vec()
}

/// An orthographic view along `travel` around `corners` with square pixels `pitch`
/// wide, one pixel of margin for the jitter.
fn fit(travel: Vec3, corners: &[Vec3], pitch: f64) -> LightView {
    let basis = LightBasis::new(travel);
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in corners {
        let p = p.as_dvec3();
        let c = [p.dot(basis.right), p.dot(basis.up), p.dot(basis.forward)];
        for k in 0..3 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    let extent = [0, 1].map(|k| ((hi[k] - lo[k]) / pitch).ceil() as u32 + 2);
    let margin = 1e-3 * (hi[2] - lo[2]).max(1e-6);
    LightView {
        basis,
        pitch: [pitch; 2],
        origin: [lo[0] - pitch, lo[1] - pitch],
        depth: [lo[2] - margin, hi[2] + margin],
        extent,
        tiles: [1, 1],
        tile_size: extent,
        occupied: Vec::new(),
    }
}

/// The device side: geometry, lists, light and the three pipelines.
struct BundlePass<'c> {
    terrain: Buffer<'c>,
    indices: Buffer<'c>,
    index_count: u32,
    meshes: Option<(Buffer<'c>, u32)>,
    heads: Buffer<'c>,
    counter: Buffer<'c>,
    buffers: Vec<Buffer<'c>>,
    capacity: u64,
    ids: u32,
    size: [u32; 2],
    /// The sun map's F (0: none).
    sun_factor: u32,
    atlas: [u32; 2],
    inv_size: [f32; 2],
    weight: f32,
    target: Image<'c>,
    render_pass: RenderPass<'c>,
    framebuffer: Framebuffer<'c>,
    set: DescriptorSet<'c>,
    p: BundlePipelines<'c>,
}

/// The raster's and the three compute shaders' layouts and pipelines over one set.
struct BundlePipelines<'c> {
    draw_layout: PipelineLayout<'c>,
    pairs_layout: PipelineLayout<'c>,
    direction_layout: PipelineLayout<'c>,
    finish_layout: PipelineLayout<'c>,
    draw: Pipeline<'c>,
    pairs: Pipeline<'c>,
    direction: Pipeline<'c>,
    finish: Pipeline<'c>,
}

impl<'c> BundlePipelines<'c> {
    fn new(ctx: &'c Context, render_pass: &RenderPass, set: &DescriptorSet) -> Result<Self> {
        let draw_stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let compute = vk::ShaderStageFlags::COMPUTE;
        let draw_layout = pipeline_layout::<BundlePush>(ctx, &set.layout, draw_stages)?;
        let pairs_layout = pipeline_layout::<BundlePairsPush>(ctx, &set.layout, compute)?;
        let direction_layout = pipeline_layout::<BundleDirectionPush>(ctx, &set.layout, compute)?;
        let finish_layout = pipeline_layout::<BundleFinishPush>(ctx, &set.layout, compute)?;
        let draw = graphics_pipeline(
            ctx,
            render_pass,
            &draw_layout,
            [&shaders::BUNDLE_VERT, &shaders::BUNDLE_FRAG],
            &GraphicsDesc {
                instanced: false,
                uv: true,
                cull: vk::CullModeFlags::NONE,
                samples: vk::SampleCountFlags::TYPE_1,
                color_mask: vk::ColorComponentFlags::empty(),
            },
        )?;
        let pairs = compute_pipeline(ctx, &shaders::BUNDLE_PAIRS, &pairs_layout)?;
        let direction = compute_pipeline(ctx, &shaders::BUNDLE_DIRECTION, &direction_layout)?;
        let finish = compute_pipeline(ctx, &shaders::BUNDLE_FINISH, &finish_layout)?;
        Ok(BundlePipelines {
            draw_layout,
            pairs_layout,
            direction_layout,
            finish_layout,
            draw,
            pairs,
            direction,
            finish,
        })
    }
}

/// The storage buffers: heads, the counter, then `BundlePass::buffers` in its order.
struct Storage<'c> {
    heads: Buffer<'c>,
    counter: Buffer<'c>,
    buffers: Vec<Buffer<'c>>,
}

impl<'c> Storage<'c> {
    /// Refuses what exceeds the device's storage range, then allocates.
    fn new(ctx: &'c Context, input: &BounceInput, capacity: u64, fb: [u32; 2]) -> Result<Self> {
        let ids = input.light.len() as u64;
        for (what, bytes) in [
            ("lists", capacity * 16),
            ("sums", ids * SUM_WORDS * 4),
            ("light", ids * 16),
            ("facets", input.facets.len() as u64 * 16),
        ] {
            if bytes > MAX_STORAGE.min(ctx.info.max_storage_buffer_range as u64) {
                return Err(unsupported(
                    ctx,
                    &format!("ray-bundle {what} of {bytes} bytes exceed maxStorageBufferRange"),
                ));
            }
        }
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        // Heads, nodes, next and the previous bounce are read back under
        // `--reduce readback` (the host pairs them).
        let src = vk::BufferUsageFlags::TRANSFER_SRC;
        let gpu = |name: &str, bytes: u64, usage: vk::BufferUsageFlags| {
            Buffer::new(ctx, name, bytes, usage, MemoryLocation::GpuOnly)
        };
        let heads = gpu(
            "bundle heads",
            fb[0] as u64 * fb[1] as u64 * 4,
            storage | src,
        )?;
        let counter = gpu("bundle counter", COUNTER_BYTES, storage | src)?;
        let sun_map = input.sun_map.as_ref().map_or(1, |m| m.fine.len().max(1)) as u64;
        let buffers = vec![
            gpu("bundle nodes", capacity * 16, storage | src)?,
            gpu("bundle next", capacity * 4, storage | src)?,
            gpu("bundle previous bounce", ids * 16, storage | src)?,
            gpu("bundle albedo", ids * 16, storage)?,
            gpu("bundle sums", ids * SUM_WORDS * 4, storage)?,
            gpu("bundle total", ids * 16, storage | src)?,
            gpu(
                "bundle facets",
                input.facets.len().max(1) as u64 * 16,
                storage,
            )?,
            gpu("bundle offsets", input.offsets.len() as u64 * 4, storage)?,
            gpu("bundle bounce light", ids * 16, storage)?,
            gpu("bundle sun map", sun_map * 16, storage)?,
        ];
        Ok(Storage {
            heads,
            counter,
            buffers,
        })
    }

    /// One descriptor set over every buffer, in binding order (0–11).
    fn descriptor_set(&self, ctx: &'c Context) -> Result<DescriptorSet<'c>> {
        let stages = vk::ShaderStageFlags::FRAGMENT | vk::ShaderStageFlags::COMPUTE;
        let set = DescriptorSet::new(ctx, &[(vk::DescriptorType::STORAGE_BUFFER, stages); 12])?;
        let b = &self.buffers;
        set.write_storage_buffers(
            ctx,
            0,
            &[
                &self.heads,
                &b[NODES],
                &b[NEXT],
                &self.counter,
                &b[PREV],
                &b[ALBEDO],
                &b[SUMS],
                &b[TOTAL],
                &b[FACETS],
                &b[OFFSETS],
                &b[ACC],
                &b[SUNS],
            ],
        );
        Ok(set)
    }
}

/// The lists' render target: an R32 image nothing is written to, its pass and
/// framebuffer.
fn list_target(
    ctx: &Context,
    fb: [u32; 2],
) -> Result<(Image<'_>, RenderPass<'_>, Framebuffer<'_>)> {
    let image = Image::new(
        ctx,
        "bundle target",
        fb,
        vk::Format::R32_UINT,
        vk::ImageUsageFlags::COLOR_ATTACHMENT,
        vk::ImageAspectFlags::COLOR,
    )?;
    let render_pass = render_pass(ctx)?;
    let framebuffer = Framebuffer::of_views(ctx, &render_pass, &[image.view], fb)?;
    Ok((image, render_pass, framebuffer))
}

/// Indices into `BundlePass::buffers`, in binding order after heads (0) and the
/// counter (3): nodes 1, next 2, prev 4, albedo 5, sums 6, total 7, facets 8,
/// offsets 9, the bounce's light 10, the sun map 11.
const NODES: usize = 0;
const NEXT: usize = 1;
const PREV: usize = 2;
const ALBEDO: usize = 3;
const SUMS: usize = 4;
const TOTAL: usize = 5;
const FACETS: usize = 6;
const OFFSETS: usize = 7;
const ACC: usize = 8;
const SUNS: usize = 9;

/// The counter: nodes, overflowing fragments, long lists, pairs (low, high), padding.
const COUNTER_BYTES: u64 = 32;

/// u32 words of `bundle_pairs.comp`'s sums per id.
const SUM_WORDS: u64 = 14;

impl<'c> BundlePass<'c> {
    fn new(ctx: &'c Context, shots: &OneShot, input: &BounceInput, fb: [u32; 2]) -> Result<Self> {
        let ids = input.light.len() as u64;
        let capacity = node_capacity(input);
        let storage = Storage::new(ctx, input, capacity, fb)?;
        let buffers = &storage.buffers;
        let (terrain_v, index_data) = terrain_vertices(input.terrain);
        let mesh_v = mesh_vertices(input);
        let gpu = |name: &str, bytes: u64, usage: vk::BufferUsageFlags| {
            Buffer::new(
                ctx,
                name,
                bytes,
                usage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )
        };
        let vertex = vk::BufferUsageFlags::VERTEX_BUFFER;
        let terrain = gpu("bundle terrain", terrain_v.len() as u64 * 4, vertex)?;
        let indices = gpu(
            "bundle indices",
            index_data.len() as u64 * 4,
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        let meshes = match mesh_v.is_empty() {
            true => None,
            false => Some((
                gpu("bundle meshes", mesh_v.len() as u64 * 4, vertex)?,
                (mesh_v.len() / 5) as u32,
            )),
        };
        let light = vec4s(&input.light);
        let (first, fine) = first_light(input);
        let albedo = vec4s(&input.albedo);
        let mut parts: Vec<(&[u8], &Buffer)> = vec![
            (bytemuck::cast_slice(&terrain_v), &terrain),
            (bytemuck::cast_slice(&index_data), &indices),
            (bytemuck::cast_slice(&first), &buffers[PREV]),
            (bytemuck::cast_slice(&light), &buffers[TOTAL]),
            (bytemuck::cast_slice(&albedo), &buffers[ALBEDO]),
            (bytemuck::cast_slice(&input.facets), &buffers[FACETS]),
            (bytemuck::cast_slice(&input.offsets), &buffers[OFFSETS]),
        ];
        if let Some(fine) = &fine {
            parts.push((bytemuck::cast_slice(fine), &buffers[SUNS]));
        }
        if let Some((b, _)) = &meshes {
            parts.push((bytemuck::cast_slice(&mesh_v), b));
        }
        upload(
            ctx,
            shots,
            &parts,
            &[&buffers[SUMS], &buffers[ACC], &storage.counter],
        )?;
        let (image, render_pass, framebuffer) = list_target(ctx, fb)?;
        let set = storage.descriptor_set(ctx)?;
        let Storage {
            heads,
            counter,
            buffers,
        } = storage;
        let p = BundlePipelines::new(ctx, &render_pass, &set)?;
        Ok(BundlePass {
            terrain,
            indices,
            index_count: index_data.len() as u32,
            meshes,
            heads,
            counter,
            buffers,
            capacity,
            ids: ids as u32,
            size: input.size,
            sun_factor: input.sun_map.as_ref().map_or(0, |m| m.factor),
            atlas: input.atlas.map_or([1, 1], |a| a.size),
            inv_size: [1.0 / input.terrain.sx, 1.0 / input.terrain.sz],
            weight: 2.0 / input.directions.max(1) as f32,
            target: image,
            render_pass,
            framebuffer,
            set,
            p,
        })
    }

    /// Records one bounce: every direction's raster and pairs, then the finish.
    ///
    /// # Safety
    /// `c` is recording outside a render pass; nothing else uses the pass's buffers.
    unsafe fn record_bounce(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        dirs: &[BundleView],
        first: bool,
    ) {
        // SAFETY: per the function's contract.
        unsafe {
            for d in dirs {
                self.record_raster_step(ctx, c, d);
                self.record_pairs_step(ctx, c, d, first);
                self.record_direction_step(ctx, c, d);
            }
            self.record_finish(ctx, c);
        }
    }

    /// Records one direction's lists: heads and counter reset, the raster.
    ///
    /// # Safety
    /// As [`BundlePass::record_bounce`].
    unsafe fn record_raster_step(&self, ctx: &Context, c: vk::CommandBuffer, d: &BundleView) {
        let dev = &ctx.device;
        // SAFETY: per the function's contract.
        unsafe {
            dev.cmd_fill_buffer(c, self.heads.buffer, 0, vk::WHOLE_SIZE, u32::MAX);
            dev.cmd_fill_buffer(c, self.counter.buffer, 0, 4, 0);
            global_barrier(dev, c);
            self.record_raster(dev, c, d);
            global_barrier(dev, c);
        }
    }

    /// Records the device's pairing of one direction's lists into the sums.
    ///
    /// # Safety
    /// As [`BundlePass::record_bounce`].
    /// `first`: the first bounce, which reads the suns from the sun map (if any).
    unsafe fn record_pairs_step(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        d: &BundleView,
        first: bool,
    ) {
        let dev = &ctx.device;
        // SAFETY: per the function's contract.
        unsafe {
            let push = BundlePairsPush {
                grid: [
                    self.size[0],
                    self.size[1],
                    self.size[0] * self.size[1],
                    self.target.extent[0],
                ],
                view: [
                    d.view.extent[0],
                    d.view.extent[1],
                    self.capacity as u32,
                    if first { self.sun_factor } else { 0 },
                ],
            };
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.p.pairs.raw);
            self.bind(dev, c, vk::PipelineBindPoint::COMPUTE, &self.p.pairs_layout);
            dev.cmd_push_constants(
                c,
                self.p.pairs_layout.raw,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&push),
            );
            dispatch(dev, c, d.view.extent[0] * d.view.extent[1]);
            global_barrier(dev, c);
        }
    }

    /// Records one direction's step from the sums to light, and the sums' reset.
    ///
    /// # Safety
    /// As [`BundlePass::record_bounce`].
    unsafe fn record_direction_step(&self, ctx: &Context, c: vk::CommandBuffer, d: &BundleView) {
        let dev = &ctx.device;
        // SAFETY: per the function's contract.
        unsafe {
            let push = BundleDirectionPush {
                dir: [d.travel.x, d.travel.y, d.travel.z, self.weight],
                grid: [self.ids, self.size[0], self.size[1], 0],
                atlas: [self.atlas[0], self.atlas[1], 0, 0],
            };
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.p.direction.raw);
            self.bind(
                dev,
                c,
                vk::PipelineBindPoint::COMPUTE,
                &self.p.direction_layout,
            );
            dev.cmd_push_constants(
                c,
                self.p.direction_layout.raw,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&push),
            );
            dispatch(dev, c, self.ids);
            global_barrier(dev, c);
            dev.cmd_fill_buffer(c, self.buffers[SUMS].buffer, 0, vk::WHOLE_SIZE, 0);
        }
    }

    /// Records the bounce's finish: E_k added to the total and kept as the next source.
    ///
    /// # Safety
    /// As [`BundlePass::record_bounce`].
    unsafe fn record_finish(&self, ctx: &Context, c: vk::CommandBuffer) {
        let dev = &ctx.device;
        // SAFETY: per the function's contract.
        unsafe {
            global_barrier(dev, c);
            let push = BundleFinishPush { ids: self.ids };
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.p.finish.raw);
            self.bind(
                dev,
                c,
                vk::PipelineBindPoint::COMPUTE,
                &self.p.finish_layout,
            );
            dev.cmd_push_constants(
                c,
                self.p.finish_layout.raw,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&push),
            );
            dispatch(dev, c, self.ids);
            global_barrier(dev, c);
        }
    }

    /// # Safety
    /// As [`BundlePass::record_bounce`].
    unsafe fn bind(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        at: vk::PipelineBindPoint,
        layout: &PipelineLayout,
    ) {
        // SAFETY: per the caller's contract.
        unsafe { dev.cmd_bind_descriptor_sets(c, at, layout.raw, 0, &[self.set.raw], &[]) };
    }

    /// # Safety
    /// As [`BundlePass::record_bounce`].
    unsafe fn record_raster(&self, dev: &ash::Device, c: vk::CommandBuffer, d: &BundleView) {
        let fb = self.target.extent;
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D {
                width: fb[0],
                height: fb[1],
            },
        };
        let scissor = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D {
                width: d.view.extent[0].min(fb[0]),
                height: d.view.extent[1].min(fb[1]),
            },
        };
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.render_pass.raw)
            .framebuffer(self.framebuffer.raw)
            .render_area(area);
        // The clip matrix maps the view's extent to the whole NDC square: the viewport
        // is the extent, pixel for pixel.
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: d.view.extent[0] as f32,
            height: d.view.extent[1] as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        let push = BundlePush {
            clip_from_world: d.clip,
            inv_size: self.inv_size,
            pad: [0.0; 2],
            grid: [
                self.size[0],
                self.size[1],
                self.size[0] * self.size[1],
                fb[0],
            ],
            atlas: [self.atlas[0], self.atlas[1], self.capacity as u32, fb[1]],
        };
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        // SAFETY: per the caller's contract; all handles live.
        unsafe {
            dev.cmd_begin_render_pass(c, &begin, vk::SubpassContents::INLINE);
            dev.cmd_set_viewport(c, 0, &[viewport]);
            dev.cmd_set_scissor(c, 0, &[scissor]);
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, self.p.draw.raw);
            self.bind(dev, c, vk::PipelineBindPoint::GRAPHICS, &self.p.draw_layout);
            dev.cmd_push_constants(
                c,
                self.p.draw_layout.raw,
                stages,
                0,
                bytemuck::bytes_of(&push),
            );
            dev.cmd_bind_vertex_buffers(c, 0, &[self.terrain.buffer], &[0]);
            dev.cmd_bind_index_buffer(c, self.indices.buffer, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(c, self.index_count, 1, 0, 0, 0);
            if let Some((b, n)) = &self.meshes {
                dev.cmd_bind_vertex_buffers(c, 0, &[b.buffer], &[0]);
                dev.cmd_draw(c, *n, 1, 0, 0);
            }
            dev.cmd_end_render_pass(c);
        }
    }

    /// The first `bytes` of each buffer, copied to the host in one submission.
    fn copy_out(
        &self,
        ctx: &Context,
        shots: &OneShot,
        parts: &[(&Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>> {
        let total: u64 = parts.iter().map(|p| p.1.div_ceil(16) * 16).sum();
        let result = Buffer::new(
            ctx,
            "bundle lists readback",
            total.max(16),
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        shots.run(ctx, |c| {
            // SAFETY: recording; each source holds its `bytes`, the result all of them.
            unsafe {
                global_barrier(&ctx.device, c);
                let mut at = 0;
                for (src, bytes) in parts.iter().filter(|p| p.1 > 0) {
                    let copy = vk::BufferCopy {
                        src_offset: 0,
                        dst_offset: at,
                        size: *bytes,
                    };
                    ctx.device
                        .cmd_copy_buffer(c, src.buffer, result.buffer, &[copy]);
                    at += bytes.div_ceil(16) * 16;
                }
                host_barrier(&ctx.device, c);
            }
        })?;
        let raw = result
            .mapped()
            .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
        let mut at = 0usize;
        Ok(parts
            .iter()
            .map(|(_, bytes)| {
                let part = raw[at..at + *bytes as usize].to_vec();
                at += (*bytes as usize).div_ceil(16) * 16;
                part
            })
            .collect())
    }

    /// The total per id and the counter (nodes, overflowing fragments, long lists,
    /// pairs).
    fn read_back(&self, ctx: &Context, shots: &OneShot) -> Result<(Vec<[f32; 3]>, [u32; 8])> {
        let out = self.copy_out(
            ctx,
            shots,
            &[
                (&self.buffers[TOTAL], self.ids as u64 * 16),
                (&self.counter, COUNTER_BYTES),
            ],
        )?;
        let total: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&out[0]);
        let light = total.iter().map(|c| [c[0], c[1], c[2]]).collect();
        Ok((light, bytemuck::pod_read_unaligned(&out[1])))
    }
}

/// The first bounce's source per id (E_0, with the terrain's suns taken out where a
/// sun map holds them) and the sun map as vec4s.
fn first_light(input: &BounceInput) -> (Vec<[f32; 4]>, Option<Vec<[f32; 4]>>) {
    let mut first = vec4s(&input.light);
    let Some(m) = &input.sun_map else {
        return (first, None);
    };
    for (f, r) in first.iter_mut().zip(&m.rest) {
        *f = [r[0], r[1], r[2], 0.0];
    }
    (first, Some(vec4s(&m.fine)))
}

/// RGB values as the shaders' vec4s (w unused).
fn vec4s(v: &[[f32; 3]]) -> Vec<[f32; 4]> {
    v.iter().map(|c| [c[0], c[1], c[2], 0.0]).collect()
}

/// Nodes one direction may need: every surface's area in pixels (a surface seen
/// face-on covers area / pixel² of them, edge-on fewer) with a fifth more, two a
/// triangle for the small ones, and some room.
fn node_capacity(input: &BounceInput) -> u64 {
    let pixel = input.pitch * input.pitch;
    let t = input.terrain;
    let terrain: f64 = crate::geometry::terrain::patch_areas(t, input.size[0], input.size[1])
        .iter()
        .sum();
    let tri_area = |w: &[Vec3; 3]| 0.5 * (w[1] - w[0]).cross(w[2] - w[0]).length() as f64;
    let atlas = input.atlas.map_or(0.0, |a| {
        a.triangles.iter().map(|x| tri_area(&x.world)).sum()
    });
    let blockers: f64 = input.blockers.iter().map(tri_area).sum();
    let triangles = input.atlas.map_or(0, |a| a.triangles.len()) + input.blockers.len();
    ((terrain + atlas + blockers) * 1.2 / pixel) as u64 + 2 * triangles as u64 + 65536
}

/// The terrain grid as x, y, z, −1, 0 per vertex, and its triangles' indices (wound
/// as the light pass's: front faces clockwise in the camera's framebuffer).
fn terrain_vertices(t: &Terrain) -> (Vec<f32>, Vec<u32>) {
    let g = super::plan::TerrainGeometry::new(t);
    let surface = (t.cells_x() + 1) * (t.cells_z() + 1);
    let v = g.points[..surface]
        .iter()
        .flat_map(|p| [p.x, p.y, p.z, -1.0, 0.0])
        .collect();
    (v, g.indices[..g.surface_indices as usize].to_vec())
}

/// Mesh triangles: the atlas's with their texel coordinates, the blockers' at −2.
fn mesh_vertices(input: &BounceInput) -> Vec<f32> {
    let mut v = input
        .atlas
        .map(super::light_pass::object_vertices)
        .unwrap_or_default();
    for t in &input.blockers {
        for p in t {
            v.extend([p.x, p.y, p.z, -2.0, 0.0]);
        }
    }
    v
}

/// Dispatches `n` invocations in groups of 64, spread over x and y.
///
/// # Safety
/// `c` is recording with a compute pipeline bound.
unsafe fn dispatch(dev: &ash::Device, c: vk::CommandBuffer, n: u32) {
    let groups = n.div_ceil(64).max(1);
    let x = groups.min(65535);
    // SAFETY: per the function's contract.
    unsafe { dev.cmd_dispatch(c, x, groups.div_ceil(x), 1) };
}

/// Copies `parts` to their buffers and zeroes `zeroed`, in one submission.
fn upload(
    ctx: &Context,
    shots: &OneShot,
    parts: &[(&[u8], &Buffer)],
    zeroed: &[&Buffer],
) -> Result<()> {
    let bytes: Vec<&[u8]> = parts.iter().map(|p| p.0).collect();
    let staging = Staging::new(ctx, &bytes)?;
    shots.run(ctx, |c| {
        // SAFETY: recording; each part fits its buffer; all handles live.
        unsafe {
            for (k, (_, dst)) in parts.iter().enumerate() {
                staging.copy_to_buffer(&ctx.device, c, k, dst);
            }
            for b in zeroed {
                ctx.device
                    .cmd_fill_buffer(c, b.buffer, 0, vk::WHOLE_SIZE, 0);
            }
            global_barrier(&ctx.device, c);
        }
    })?;
    Ok(())
}

/// One subpass, one R32_UINT colour attachment nothing is kept of (the lists are the
/// output), no depth: every fragment runs.
fn render_pass(ctx: &Context) -> Result<RenderPass<'_>, GpuError> {
    let attachments = [vk::AttachmentDescription::default()
        .format(vk::Format::R32_UINT)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::DONT_CARE)
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::UNDEFINED)
        .final_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)];
    let color = [vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let subpass = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color)];
    RenderPass::create(
        ctx,
        &vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpass),
    )
}
