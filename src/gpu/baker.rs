//! The texel-mapping bake: light passes into an R32_UINT index image, counted per
//! lumel on the device (`--reduce gpu`) or on the host after a readback of every pass
//! (`--reduce readback`, the 2007 method), then turned into light on the device.

use super::resources::{
    subresource, Buffer, CommandBuffer, DescriptorPool, DescriptorSetLayout, Fence, Framebuffer,
    Image, Pipeline, PipelineLayout, QueryPool, RenderPass, Sampler, ShaderModule,
};
use super::shaders;
use super::{Context, GpuError, VkCall};
use crate::bake::{ms_since, BakeOptions, BakeOutput, BakeStats, Reduce};
use crate::error::{Error, Result};
use crate::light_camera::{jitter, terrain_indices, terrain_points, terrain_skirts, LightView};
use crate::lighting::{sky_directions, sky_weight, LightKind};
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use crate::quality::VulkanSampling;
use crate::scene::Scene;
use crate::terrain::{PatchFacets, Terrain};
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use std::time::Instant;

/// With an explicit `--pixels-per-lumel P` (the sky's), how many times finer a sun is
/// rasterised. A sun weighs as much as the whole sky set together, and one direction's
/// counting error does not average out over K directions, so it gets the finer grid.
/// Without the flag the quality level sets both (see [`crate::quality`]).
pub const SUN_RESOLUTION_FACTOR: f64 = 4.0;

/// How many times the ground's own height in pixels a sky direction's view may grow
/// where relief stands up along a low direction (see [`LightView::fit`]).
pub const SKY_VIEW_BUDGET: f64 = 2.0;

/// The same for suns, which weigh as much as the whole sky set.
pub const SUN_VIEW_BUDGET: f64 = 4.0;

/// The largest tile side: a tile's index and depth images are 8 bytes a pixel, so
/// 4096² keeps them at 128 MiB.
pub const DEFAULT_TILE_MAX: u32 = 4096;

/// One light direction to rasterise.
#[derive(Debug, Clone, Copy)]
struct Direction {
    /// Travel direction of the light.
    travel: Vec3,
    /// Colour weight: the sun's colour, or ambient · 2/K for a sky direction.
    weight: [f32; 3],
    /// Pixels along a lumel side in this direction's light camera.
    pixels_per_lumel: f64,
    /// How tall its view may grow (see [`LightView::fit`]).
    budget: f64,
}

/// One instanced draw: a mesh file's triangles at every placement of it.
#[derive(Debug, Clone, Copy)]
pub(super) struct MeshDraw {
    pub(super) index_count: u32,
    pub(super) first_index: u32,
    pub(super) vertex_offset: i32,
    pub(super) first_instance: u32,
    pub(super) instance_count: u32,
}

/// The scene's meshes laid out for instanced drawing: each distinct file's vertices and
/// indices once, one local → world transform (three rows of an affine 3×4) per
/// placement, grouped by file in order of first appearance.
#[derive(Debug, Default)]
pub(super) struct MeshGeometry {
    pub(super) vertices: Vec<f32>,
    pub(super) indices: Vec<u32>,
    pub(super) instances: Vec<f32>,
    pub(super) draws: Vec<MeshDraw>,
    /// World-space corners of every placement's bounds, for the light views' depth.
    pub(super) corners: Vec<Vec3>,
}

impl MeshGeometry {
    /// Device buffers for the vertices, indices and placements (to be filled by a
    /// copy); None without meshes, since Vulkan has no empty buffers.
    pub(super) fn buffers<'c>(
        &self,
        ctx: &'c Context,
    ) -> Result<Option<[Buffer<'c>; 3]>, GpuError> {
        if self.draws.is_empty() {
            return Ok(None);
        }
        let vb = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let ib = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let buf = |name: &str, bytes: &[u8], usage| {
            Buffer::new(
                ctx,
                name,
                bytes.len() as u64,
                usage,
                MemoryLocation::GpuOnly,
            )
        };
        Ok(Some([
            buf("mesh vertices", bytes_of(&self.vertices), vb)?,
            buf("mesh indices", bytes_of(&self.indices), ib)?,
            buf("mesh placements", bytes_of(&self.instances), vb)?,
        ]))
    }

    /// What to copy into [`MeshGeometry::buffers`]: (bytes, destination) pairs.
    pub(super) fn uploads<'a, 'c>(
        &'a self,
        bufs: &'a [Buffer<'c>; 3],
    ) -> [(&'a [u8], &'a Buffer<'c>); 3] {
        [
            (bytes_of(&self.vertices), &bufs[0]),
            (bytes_of(&self.indices), &bufs[1]),
            (bytes_of(&self.instances), &bufs[2]),
        ]
    }

    /// Records one instanced draw per mesh file, every placement of it at once.
    ///
    /// # Safety
    /// `c` must be recording inside a render pass compatible with `pipe`, with the
    /// pipeline's push constants and descriptor sets bound; `bufs` filled.
    pub(super) unsafe fn draw(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        pipe: &Pipeline,
        bufs: &[Buffer; 3],
    ) {
        // SAFETY: per the function's contract.
        unsafe {
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, pipe.raw);
            dev.cmd_bind_vertex_buffers(c, 0, &[bufs[0].buffer, bufs[2].buffer], &[0, 0]);
            dev.cmd_bind_index_buffer(c, bufs[1].buffer, 0, vk::IndexType::UINT32);
            for d in &self.draws {
                dev.cmd_draw_indexed(
                    c,
                    d.index_count,
                    d.instance_count,
                    d.first_index,
                    d.vertex_offset,
                    d.first_instance,
                );
            }
        }
    }

    pub(super) fn new(scene: &Scene) -> Self {
        let mut g = MeshGeometry::default();
        let mut files: Vec<*const crate::mesh::MeshData> = Vec::new();
        for m in &scene.meshes {
            let key = std::sync::Arc::as_ptr(&m.mesh);
            if !files.contains(&key) {
                files.push(key);
            }
        }
        for key in files {
            let placed: Vec<_> = scene
                .meshes
                .iter()
                .filter(|m| std::sync::Arc::as_ptr(&m.mesh) == key)
                .collect();
            let mesh = &placed[0].mesh;
            let draw = MeshDraw {
                index_count: mesh.triangles.len() as u32 * 3,
                first_index: g.indices.len() as u32,
                vertex_offset: (g.vertices.len() / 3) as i32,
                first_instance: (g.instances.len() / 12) as u32,
                instance_count: placed.len() as u32,
            };
            g.vertices
                .extend(mesh.positions.iter().flat_map(|p| [p.x, p.y, p.z]));
            g.indices.extend(mesh.triangles.iter().flatten());
            for m in placed {
                let t = m.transform;
                let (x, y, z, w) = (
                    t.matrix3.x_axis,
                    t.matrix3.y_axis,
                    t.matrix3.z_axis,
                    t.translation,
                );
                g.instances.extend_from_slice(&[
                    x.x, y.x, z.x, w.x, x.y, y.y, z.y, w.y, x.z, y.z, z.z, w.z,
                ]);
                g.corners.extend(m.world_corners());
            }
            g.draws.push(draw);
        }
        g
    }
}

/// Milliseconds the device spent in each phase, from timestamps.
#[derive(Debug, Default, Clone, Copy)]
struct DeviceTimes {
    render: f64,
    transfer: f64,
    evaluate: f64,
}

/// Which phase a timestamp pair measures.
#[derive(Debug, Clone, Copy)]
enum Phase {
    Render,
    Transfer,
    Evaluate,
}

/// Writes timestamp pairs into a query pool and sums them per phase once the
/// command buffer has finished.
struct Timer<'a> {
    pool: Option<&'a QueryPool<'a>>,
    used: Vec<Phase>,
}

impl Timer<'_> {
    fn begin(&mut self, ctx: &Context, cmd: vk::CommandBuffer, capacity: u32) {
        self.used.clear();
        if let Some(pool) = self.pool {
            // SAFETY: outside a render pass, pool sized for `capacity` queries.
            unsafe { ctx.device.cmd_reset_query_pool(cmd, pool.raw, 0, capacity) };
        }
    }

    fn mark(&mut self, ctx: &Context, cmd: vk::CommandBuffer, phase: Phase, end: bool) {
        if let Some(pool) = self.pool {
            let q = (self.used.len() * 2 + end as usize) as u32;
            let stage = if end {
                vk::PipelineStageFlags::BOTTOM_OF_PIPE
            } else {
                vk::PipelineStageFlags::TOP_OF_PIPE
            };
            // SAFETY: q < capacity by construction of the recording loops.
            unsafe { ctx.device.cmd_write_timestamp(cmd, stage, pool.raw, q) };
            if end {
                self.used.push(phase);
            }
        }
    }

    fn collect(&self, ctx: &Context, into: &mut DeviceTimes) -> Result<(), GpuError> {
        let Some(pool) = self.pool else { return Ok(()) };
        if self.used.is_empty() {
            return Ok(());
        }
        let mut ticks = vec![0u64; self.used.len() * 2];
        // SAFETY: all queries were written by a command buffer whose fence has signalled.
        unsafe {
            ctx.device.get_query_pool_results(
                pool.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .call("vkGetQueryPoolResults")?;
        let bits = ctx.info.timestamp_valid_bits;
        let mask = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        let period_ms = ctx.info.timestamp_period as f64 * 1e-6;
        for (k, phase) in self.used.iter().enumerate() {
            let dt = (ticks[2 * k + 1].wrapping_sub(ticks[2 * k]) & mask) as f64 * period_ms;
            match phase {
                Phase::Render => into.render += dt,
                Phase::Transfer => into.transfer += dt,
                Phase::Evaluate => into.evaluate += dt,
            }
        }
        Ok(())
    }
}

/// Bakes `scene` with the Vulkan texel-mapping baker.
pub fn bake(
    scene: &Scene,
    opts: &BakeOptions,
    load_ms: f64,
    progress: &dyn Progress,
) -> Result<BakeOutput> {
    let start = Instant::now();
    let t = Instant::now();
    let ctx = Context::new(opts.device.as_deref(), opts.validate)?;
    let init_ms = ms_since(t);
    bake_on(&ctx, scene, opts, progress, load_ms, init_ms, start)
}

/// Bakes on a context that is already up (`auto` starts one to look at the device);
/// `init_ms` is what starting it took, `start` when the bake began.
pub fn bake_on(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    progress: &dyn Progress,
    load_ms: f64,
    init_ms: f64,
    start: Instant,
) -> Result<BakeOutput> {
    let result = run(ctx, scene, opts, progress, load_ms, init_ms, start);
    // SAFETY: idle wait before resources (already dropped inside `run`) and context go.
    unsafe {
        let _ = ctx.device.device_wait_idle();
    }
    let mut out = result?;
    out.stats.validation_messages = ctx.validation.then(|| ctx.validation_messages());
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn run(
    ctx: &Context,
    scene: &Scene,
    opts: &BakeOptions,
    progress: &dyn Progress,
    load_ms: f64,
    init_ms: f64,
    start: Instant,
) -> Result<BakeOutput> {
    let t_prepare = Instant::now();
    let (w, h) = opts.size;
    let lumels = w as usize * h as usize;
    let dev = &ctx.device;
    let max_dim = ctx.info.max_image_dimension_2d;
    if w > max_dim || h > max_dim {
        return Err(GpuError::Unsupported {
            device: ctx.info.name.clone(),
            what: format!("a {w}x{h} index texture exceeds maxImageDimension2D {max_dim}"),
        }
        .into());
    }
    let terrain = Terrain::from_spec(&scene.terrain);

    // Light directions: suns, then the K sky directions.
    let sampling = vulkan_sampling(opts, scene)?;
    let ppl = sampling.sky_pixels_per_lumel;
    let mut ambient = [0.0f32; 3];
    let mut directions = Vec::new();
    for l in &scene.lights {
        match l.kind {
            LightKind::Ambient => (0..3).for_each(|c| ambient[c] += l.color[c]),
            LightKind::Directional { .. } => {
                if let Some(s) = l.toward_light() {
                    directions.push(Direction {
                        travel: -s,
                        weight: l.color,
                        pixels_per_lumel: sampling.sun_pixels_per_lumel,
                        budget: SUN_VIEW_BUDGET,
                    });
                }
            }
        }
    }
    let has_ambient = scene.lights.iter().any(|l| l.kind == LightKind::Ambient);
    let k = opts.sky_samples;
    if has_ambient && k > 0 {
        let sw = sky_weight(k);
        // A direction's counting error per lumel goes as weight / (pixels per side)²
        // and the weight as 1/K: resolution ∝ √(32/K) keeps the sky's error and its
        // pixel count about the same for any K (clamped to ½..4 times the base).
        let sky_ppl = ppl * (32.0 / k as f64).sqrt().clamp(0.5, 4.0);
        for omega in sky_directions(k) {
            directions.push(Direction {
                travel: -omega,
                weight: ambient.map(|c| c * sw),
                pixels_per_lumel: sky_ppl,
                budget: SKY_VIEW_BUDGET,
            });
        }
    }
    // K = 0: plain ambient, A = 1 everywhere; added to the read-back lightmap.
    let flat_ambient = if has_ambient && k == 0 {
        ambient
    } else {
        [0.0; 3]
    };

    let passes = sampling.passes.max(1);
    let lumel_side = (terrain.size as f64 / w as f64).min(terrain.size as f64 / h as f64);
    let tile_max = opts
        .tile_max
        .unwrap_or(DEFAULT_TILE_MAX)
        .min(max_dim)
        .max(16);
    let mut points = terrain_points(&terrain);
    let surface_vertices = points.len() as u32;
    let (skirt_points, skirt_indices) = terrain_skirts(&terrain);
    points.extend_from_slice(&skirt_points);
    let meshes = MeshGeometry::new(scene);
    let views: Vec<LightView> = directions
        .iter()
        .map(|d| {
            LightView::fit(
                d.travel,
                &points,
                &meshes.corners,
                lumel_side,
                d.pixels_per_lumel,
                d.budget,
                tile_max,
            )
        })
        .collect();
    let fb = views.iter().fold([1u32, 1u32], |a, v| {
        [a[0].max(v.tile_size[0]), a[1].max(v.tile_size[1])]
    });

    // Geometry: the vertex grid and two triangles a cell, diagonal (i, j)–(i+1, j+1),
    // wound (i,j), (i+1,j), (i+1,j+1) and (i,j), (i+1,j+1), (i,j+1): clockwise in the
    // light camera's framebuffer for faces that face the light.
    let vertices: Vec<f32> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let mut indices = terrain_indices(&terrain);
    let surface_indices = indices.len() as u32;
    indices.extend(skirt_indices.iter().map(|i| i + surface_vertices));
    let occluder_indices = indices.len() as u32 - surface_indices;
    let index_texels: Vec<u32> = (1..=lumels as u32).collect();
    let facets = PatchFacets::new(&terrain, w, h);

    let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
    let vertex_buf = Buffer::new(
        ctx,
        "vertices",
        bytes_of(&vertices).len() as u64,
        vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    let index_buf = Buffer::new(
        ctx,
        "indices",
        bytes_of(&indices).len() as u64,
        vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    // Mesh buffers exist only with meshes (Vulkan has no empty buffers).
    let mesh_bufs = meshes.buffers(ctx)?;
    // Each direction's facing fractions, written by the host before its submission.
    let mut facing_buf = Buffer::new(
        ctx,
        "facing fractions",
        (lumels * 4) as u64,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    let all_counts_buf = Buffer::new(
        ctx,
        "all-fragment counts",
        (lumels * 4) as u64,
        storage,
        MemoryLocation::GpuOnly,
    )?;
    // `--reduce gpu`: each tile's index image is copied into this device-local buffer
    // and counted from there. Measured on lavapipe (hills, 256², normal, 4–5 runs):
    // the evaluate phase was 135–158 ms with the count shader reading the storage image
    // (atomics or not: with its atomics removed it was the same), 85–98 ms with plain
    // loads from this buffer after a device-side copy; the host's count is 53–58.
    let frame_dev = Buffer::new(
        ctx,
        "index frame (device)",
        if opts.reduce == Reduce::Gpu {
            fb[0] as u64 * fb[1] as u64 * 4
        } else {
            4
        },
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    let counts_buf = Buffer::new(
        ctx,
        "counts",
        (lumels * 4) as u64,
        storage,
        MemoryLocation::GpuOnly,
    )?;
    // One buffer per colour channel: each stays within maxStorageBufferRange (at
    // least 128 MiB by the spec, so 4096² lumels fit everywhere).
    let plane_bytes = (lumels * 4) as u64;
    if plane_bytes > ctx.info.max_storage_buffer_range as u64 {
        return Err(GpuError::Unsupported {
            device: ctx.info.name.clone(),
            what: format!(
                "{w}x{h} lumels need {plane_bytes}-byte storage buffers; maxStorageBufferRange is {}",
                ctx.info.max_storage_buffer_range
            ),
        }
        .into());
    }
    let light_bufs = ["light red", "light green", "light blue"]
        .iter()
        .map(|name| {
            Buffer::new(
                ctx,
                name,
                plane_bytes,
                storage | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let index_tex = Image::new(
        ctx,
        "lumel index texture",
        [w, h],
        vk::Format::R32_UINT,
        vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        vk::ImageAspectFlags::COLOR,
    )?;
    let color = Image::new(
        ctx,
        "index image",
        fb,
        vk::Format::R32_UINT,
        vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::TRANSFER_SRC,
        vk::ImageAspectFlags::COLOR,
    )?;
    let depth = Image::new(
        ctx,
        "depth",
        fb,
        vk::Format::D32_SFLOAT,
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
        vk::ImageAspectFlags::DEPTH,
    )?;
    let fence = new_fence(ctx)?;
    let cmd = CommandBuffer::new(ctx)?;

    // Upload through one staging buffer.
    {
        // Buffer contents and where they go; the index texels (last) go to the image.
        let mut copies: Vec<(&[u8], &Buffer)> = vec![
            (bytes_of(&vertices), &vertex_buf),
            (bytes_of(&indices), &index_buf),
        ];
        if let Some(bufs) = &mesh_bufs {
            copies.extend(meshes.uploads(bufs));
        }
        let mut parts: Vec<&[u8]> = copies.iter().map(|c| c.0).collect();
        parts.push(bytes_of(&index_texels));
        let staging = Staging::new(ctx, &parts)?;
        record(ctx, &cmd, |c| {
            // SAFETY: all handles are live; each part fits its destination.
            unsafe {
                for (n, (_, dst)) in copies.iter().enumerate() {
                    staging.copy_to_buffer(dev, c, n, dst);
                }
                dev.cmd_fill_buffer(c, counts_buf.buffer, 0, vk::WHOLE_SIZE, 0);
                dev.cmd_fill_buffer(c, all_counts_buf.buffer, 0, vk::WHOLE_SIZE, 0);
                for b in &light_bufs {
                    dev.cmd_fill_buffer(c, b.buffer, 0, vk::WHOLE_SIZE, 0);
                }
                staging.copy_to_image(dev, c, parts.len() - 1, &index_tex);
                global_barrier(dev, c);
            }
        })?;
        submit_and_wait(ctx, &cmd, &fence)?;
    }

    // Pipelines.
    let render_pass = create_render_pass(ctx)?;
    let attachments = [color.view, depth.view];
    let fb_info = vk::FramebufferCreateInfo::default()
        .render_pass(render_pass.raw)
        .attachments(&attachments)
        .width(fb[0])
        .height(fb[1])
        .layers(1);
    let framebuffer = Framebuffer::new(
        ctx,
        unsafe_call(
            || unsafe { dev.create_framebuffer(&fb_info, None) },
            "vkCreateFramebuffer",
        )?,
    );
    let sampler_info = vk::SamplerCreateInfo::default()
        .mag_filter(vk::Filter::NEAREST)
        .min_filter(vk::Filter::NEAREST)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .max_lod(0.0);
    let sampler = Sampler::new(
        ctx,
        unsafe_call(
            || unsafe { dev.create_sampler(&sampler_info, None) },
            "vkCreateSampler",
        )?,
    );

    let light_set_layout = set_layout(
        ctx,
        &[
            (
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                vk::ShaderStageFlags::FRAGMENT,
            ),
            (
                vk::DescriptorType::STORAGE_BUFFER,
                vk::ShaderStageFlags::FRAGMENT,
            ),
        ],
    )?;
    let count_set_layout = set_layout(
        ctx,
        &[
            (
                vk::DescriptorType::STORAGE_BUFFER,
                vk::ShaderStageFlags::COMPUTE,
            ),
            (
                vk::DescriptorType::STORAGE_BUFFER,
                vk::ShaderStageFlags::COMPUTE,
            ),
        ],
    )?;
    // counts, all-fragment counts, facing fractions, light red, green, blue.
    let acc_set_layout = set_layout(
        ctx,
        &[(
            vk::DescriptorType::STORAGE_BUFFER,
            vk::ShaderStageFlags::COMPUTE,
        ); 6],
    )?;
    let light_layout = pipeline_layout(ctx, &light_set_layout, vk::ShaderStageFlags::VERTEX, 68)?;
    let count_layout = pipeline_layout(ctx, &count_set_layout, vk::ShaderStageFlags::COMPUTE, 12)?;
    let acc_layout = pipeline_layout(ctx, &acc_set_layout, vk::ShaderStageFlags::COMPUTE, 24)?;

    let pool_sizes = [
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            descriptor_count: 1,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: 9,
        },
    ];
    let pool_info = vk::DescriptorPoolCreateInfo::default()
        .max_sets(3)
        .pool_sizes(&pool_sizes);
    let desc_pool = DescriptorPool::new(
        ctx,
        unsafe_call(
            || unsafe { dev.create_descriptor_pool(&pool_info, None) },
            "vkCreateDescriptorPool",
        )?,
    );
    let layouts = [
        light_set_layout.raw,
        count_set_layout.raw,
        acc_set_layout.raw,
    ];
    let alloc_info = vk::DescriptorSetAllocateInfo::default()
        .descriptor_pool(desc_pool.raw)
        .set_layouts(&layouts);
    let sets = unsafe_call(
        || unsafe { dev.allocate_descriptor_sets(&alloc_info) },
        "vkAllocateDescriptorSets",
    )?;
    let (light_set, count_set, acc_set) = (sets[0], sets[1], sets[2]);
    {
        let tex_info = [vk::DescriptorImageInfo {
            sampler: sampler.raw,
            image_view: index_tex.view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }];
        let buf = |b: &Buffer| {
            [vk::DescriptorBufferInfo {
                buffer: b.buffer,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }]
        };
        let (counts_info, all_info, facing_info, frame_info) = (
            buf(&counts_buf),
            buf(&all_counts_buf),
            buf(&facing_buf),
            buf(&frame_dev),
        );
        let light_info = [
            buf(&light_bufs[0]),
            buf(&light_bufs[1]),
            buf(&light_bufs[2]),
        ];
        let write = |set, binding, ty| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(binding)
                .descriptor_type(ty)
        };
        let writes = [
            write(light_set, 0, vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&tex_info),
            write(light_set, 1, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&all_info),
            write(count_set, 0, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&frame_info),
            write(count_set, 1, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&counts_info),
            write(acc_set, 0, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&counts_info),
            write(acc_set, 1, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&all_info),
            write(acc_set, 2, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&facing_info),
            write(acc_set, 3, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&light_info[0]),
            write(acc_set, 4, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&light_info[1]),
            write(acc_set, 5, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&light_info[2]),
        ];
        // SAFETY: every referenced handle is live.
        unsafe { dev.update_descriptor_sets(&writes, &[]) };
    }
    let light_pipeline = create_light_pipeline(
        ctx,
        &render_pass,
        &light_layout,
        [&shaders::LIGHT_VERT, &shaders::LIGHT_FRAG],
        Geometry::Terrain,
    )?;
    let occluder_pipeline = create_light_pipeline(
        ctx,
        &render_pass,
        &light_layout,
        [&shaders::OCCLUDER_VERT, &shaders::OCCLUDER_FRAG],
        Geometry::Terrain,
    )?;
    let mesh_pipeline = match mesh_bufs {
        Some(_) => Some(create_light_pipeline(
            ctx,
            &render_pass,
            &light_layout,
            [&shaders::MESH_VERT, &shaders::OCCLUDER_FRAG],
            Geometry::Mesh,
        )?),
        None => None,
    };
    let count_pipeline = create_compute_pipeline(ctx, &shaders::COUNT, &count_layout)?;
    let acc_pipeline = create_compute_pipeline(ctx, &shaders::ACCUMULATE, &acc_layout)?;

    let max_tiles = views
        .iter()
        .map(|v| v.tiles[0] * v.tiles[1])
        .max()
        .unwrap_or(1);
    let query_capacity = (passes * max_tiles * 4 + 4).max(8);
    let query_pool = if ctx.info.timestamps {
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(query_capacity);
        Some(QueryPool::new(
            ctx,
            unsafe_call(
                || unsafe { dev.create_query_pool(&info, None) },
                "vkCreateQueryPool",
            )?,
        ))
    } else {
        None
    };
    let mut timer = Timer {
        pool: query_pool.as_ref(),
        used: Vec::new(),
    };

    // Readback path: a host buffer for one tile's index image and one for counts.
    let readback = opts.reduce == Reduce::Readback;
    let frame_buf = if readback {
        Some(Buffer::new(
            ctx,
            "frame readback",
            fb[0] as u64 * fb[1] as u64 * 4,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?)
    } else {
        None
    };
    let mut counts_upload = if readback {
        Some(Buffer::new(
            ctx,
            "counts upload",
            (lumels * 4) as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?)
    } else {
        None
    };
    let prepare_ms = ms_since(t_prepare);

    // The bake.
    let mut times = DeviceTimes::default();
    let mut host_evaluate_ms = 0.0;
    let mut pixels = 0u64;
    let mut bytes_read_back = 0u64;
    let mut host_counts = vec![0u32; if readback { lumels } else { 0 }];
    let inv_size = 1.0 / terrain.size;
    let t_bake = Instant::now();
    progress.set_total(directions.len() as u64);

    let draw = |c: vk::CommandBuffer, view: &LightView, tx: u32, ty: u32, p: u32| {
        let ext = view.tile_extent(tx, ty);
        let m = view.clip_matrix(tx, ty, view.tile_size, jitter(p, passes));
        let mut push = [0u8; 68];
        push[..64].copy_from_slice(bytes_of(&m.to_cols_array()));
        push[64..].copy_from_slice(&inv_size.to_ne_bytes());
        let clear = [
            vk::ClearValue {
                color: vk::ClearColorValue { uint32: [0; 4] },
            },
            vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 1.0,
                    stencil: 0,
                },
            },
        ];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(render_pass.raw)
            .framebuffer(framebuffer.raw)
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D {
                    width: fb[0],
                    height: fb[1],
                },
            })
            .clear_values(&clear);
        // SAFETY: recording into a command buffer in the recording state; all handles live.
        unsafe {
            dev.cmd_begin_render_pass(c, &begin, vk::SubpassContents::INLINE);
            dev.cmd_set_viewport(
                c,
                0,
                &[vk::Viewport {
                    x: 0.0,
                    y: 0.0,
                    width: view.tile_size[0] as f32,
                    height: view.tile_size[1] as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            dev.cmd_set_scissor(
                c,
                0,
                &[vk::Rect2D {
                    offset: vk::Offset2D::default(),
                    extent: vk::Extent2D {
                        width: ext[0],
                        height: ext[1],
                    },
                }],
            );
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, light_pipeline.raw);
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::GRAPHICS,
                light_layout.raw,
                0,
                &[light_set],
                &[],
            );
            dev.cmd_push_constants(c, light_layout.raw, vk::ShaderStageFlags::VERTEX, 0, &push);
            dev.cmd_bind_vertex_buffers(c, 0, &[vertex_buf.buffer], &[0]);
            dev.cmd_bind_index_buffer(c, index_buf.buffer, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(c, surface_indices, 1, 0, 0, 0);
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, occluder_pipeline.raw);
            dev.cmd_draw_indexed(c, occluder_indices, 1, surface_indices, 0, 0);
            if let (Some(pipe), Some(bufs)) = (&mesh_pipeline, &mesh_bufs) {
                meshes.draw(dev, c, pipe, bufs);
            }
            dev.cmd_end_render_pass(c);
        }
        ext
    };
    let accumulate = |c: vk::CommandBuffer, d: &Direction| {
        let mut push = [0u8; 24];
        push[..16].copy_from_slice(bytes_of(&[d.weight[0], d.weight[1], d.weight[2], 0.0f32]));
        push[16..20].copy_from_slice(&(lumels as u32).to_ne_bytes());
        push[20..].copy_from_slice(&w.to_ne_bytes());
        // SAFETY: recording state; handles live.
        unsafe {
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, acc_pipeline.raw);
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::COMPUTE,
                acc_layout.raw,
                0,
                &[acc_set],
                &[],
            );
            dev.cmd_push_constants(c, acc_layout.raw, vk::ShaderStageFlags::COMPUTE, 0, &push);
            let (gx, gy) = accumulate_groups(lumels as u32);
            dev.cmd_dispatch(c, gx, gy, 1);
            // The shader reads neighbours' counts, so they are cleared after it.
            global_barrier(dev, c);
            dev.cmd_fill_buffer(c, counts_buf.buffer, 0, vk::WHOLE_SIZE, 0);
            dev.cmd_fill_buffer(c, all_counts_buf.buffer, 0, vk::WHOLE_SIZE, 0);
        }
    };

    for (d, view) in directions.iter().zip(&views) {
        let t = Instant::now();
        write_facing(ctx, &mut facing_buf, &facets, -d.travel)?;
        host_evaluate_ms += ms_since(t);
        if readback {
            for p in 0..passes {
                for ty in 0..view.tiles[1] {
                    for tx in 0..view.tiles[0] {
                        let frame = frame_buf.as_ref().expect("readback buffer");
                        let mut ext = [0, 0];
                        record(ctx, &cmd, |c| {
                            timer.begin(ctx, c, query_capacity);
                            // SAFETY: recording state.
                            unsafe { global_barrier(dev, c) };
                            timer.mark(ctx, c, Phase::Render, false);
                            ext = draw(c, view, tx, ty, p);
                            timer.mark(ctx, c, Phase::Render, true);
                            timer.mark(ctx, c, Phase::Transfer, false);
                            // SAFETY: the index image is in GENERAL after the render pass;
                            // the region fits the buffer (tile ≤ framebuffer).
                            unsafe {
                                copy_frame(dev, c, color.image, frame.buffer, ext);
                                host_barrier(dev, c);
                            }
                            timer.mark(ctx, c, Phase::Transfer, true);
                        })?;
                        submit_and_wait(ctx, &cmd, &fence)?;
                        timer.collect(ctx, &mut times)?;
                        let n = ext[0] as usize * ext[1] as usize;
                        pixels += n as u64;
                        bytes_read_back += n as u64 * 4;
                        let t = Instant::now();
                        let bytes = frame.mapped().ok_or_else(|| {
                            unsupported(ctx, "readback memory is not host-visible")
                        })?;
                        for px in bytes[..n * 4].chunks_exact(4) {
                            let index = u32::from_ne_bytes([px[0], px[1], px[2], px[3]]) as usize;
                            if index != 0 && index <= lumels {
                                host_counts[index - 1] += 1;
                            }
                        }
                        host_evaluate_ms += ms_since(t);
                    }
                }
            }
            let upload = counts_upload.as_mut().expect("upload buffer");
            upload
                .mapped_mut()
                .ok_or_else(|| unsupported(ctx, "upload memory is not host-visible"))?
                .copy_from_slice(bytes_of(&host_counts));
            host_counts.iter_mut().for_each(|c| *c = 0);
            let upload = &*upload;
            record(ctx, &cmd, |c| {
                timer.begin(ctx, c, query_capacity);
                // SAFETY: recording state; the upload buffer was written by the host before submit.
                unsafe {
                    global_barrier(dev, c);
                    timer.mark(ctx, c, Phase::Transfer, false);
                    dev.cmd_copy_buffer(
                        c,
                        upload.buffer,
                        counts_buf.buffer,
                        &[vk::BufferCopy {
                            src_offset: 0,
                            dst_offset: 0,
                            size: (lumels * 4) as u64,
                        }],
                    );
                    timer.mark(ctx, c, Phase::Transfer, true);
                    global_barrier(dev, c);
                }
                timer.mark(ctx, c, Phase::Evaluate, false);
                accumulate(c, d);
                timer.mark(ctx, c, Phase::Evaluate, true);
            })?;
            submit_and_wait(ctx, &cmd, &fence)?;
            timer.collect(ctx, &mut times)?;
        } else {
            record(ctx, &cmd, |c| {
                timer.begin(ctx, c, query_capacity);
                // SAFETY: recording state.
                unsafe { global_barrier(dev, c) };
                for p in 0..passes {
                    for ty in 0..view.tiles[1] {
                        for tx in 0..view.tiles[0] {
                            timer.mark(ctx, c, Phase::Render, false);
                            let ext = draw(c, view, tx, ty, p);
                            timer.mark(ctx, c, Phase::Render, true);
                            pixels += ext[0] as u64 * ext[1] as u64;
                            let mut push = [0u8; 12];
                            push.copy_from_slice(bytes_of(&[ext[0], ext[1], lumels as u32]));
                            timer.mark(ctx, c, Phase::Evaluate, false);
                            // SAFETY: recording state; the render pass left the image in
                            // GENERAL; the copy fits the buffer (tile ≤ framebuffer) and
                            // the barrier makes it visible to the count shader.
                            unsafe {
                                copy_frame(dev, c, color.image, frame_dev.buffer, ext);
                                global_barrier(dev, c);
                                dev.cmd_bind_pipeline(
                                    c,
                                    vk::PipelineBindPoint::COMPUTE,
                                    count_pipeline.raw,
                                );
                                dev.cmd_bind_descriptor_sets(
                                    c,
                                    vk::PipelineBindPoint::COMPUTE,
                                    count_layout.raw,
                                    0,
                                    &[count_set],
                                    &[],
                                );
                                dev.cmd_push_constants(
                                    c,
                                    count_layout.raw,
                                    vk::ShaderStageFlags::COMPUTE,
                                    0,
                                    &push,
                                );
                                // count.comp: 64 invocations a group, 16 pixels each, one row.
                                dev.cmd_dispatch(c, ext[0].div_ceil(16 * 64), ext[1], 1);
                            }
                            timer.mark(ctx, c, Phase::Evaluate, true);
                        }
                    }
                }
                // SAFETY: recording state.
                unsafe { global_barrier(dev, c) };
                timer.mark(ctx, c, Phase::Evaluate, false);
                accumulate(c, d);
                timer.mark(ctx, c, Phase::Evaluate, true);
            })?;
            submit_and_wait(ctx, &cmd, &fence)?;
            timer.collect(ctx, &mut times)?;
        }
        progress.inc(1);
    }

    // The one readback of the finished lightmap.
    let result_buf = Buffer::new(
        ctx,
        "lightmap readback",
        (lumels * 12) as u64,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    record(ctx, &cmd, |c| {
        timer.begin(ctx, c, query_capacity);
        // SAFETY: recording state; buffers live and large enough.
        unsafe {
            global_barrier(dev, c);
            timer.mark(ctx, c, Phase::Transfer, false);
            for (k, b) in light_bufs.iter().enumerate() {
                dev.cmd_copy_buffer(
                    c,
                    b.buffer,
                    result_buf.buffer,
                    &[vk::BufferCopy {
                        src_offset: 0,
                        dst_offset: k as u64 * plane_bytes,
                        size: plane_bytes,
                    }],
                );
            }
            timer.mark(ctx, c, Phase::Transfer, true);
            host_barrier(dev, c);
        }
    })?;
    submit_and_wait(ctx, &cmd, &fence)?;
    timer.collect(ctx, &mut times)?;
    bytes_read_back += (lumels * 12) as u64;
    let raw = result_buf
        .mapped()
        .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
    // Planar red, green, blue → interleaved RGB.
    let plane = |k: usize, i: usize| {
        let o = k * lumels * 4 + i * 4;
        f32::from_ne_bytes([raw[o], raw[o + 1], raw[o + 2], raw[o + 3]]) + flat_ambient[k]
    };
    let data: Vec<[f32; 3]> = (0..lumels)
        .map(|i| [plane(0, i), plane(1, i), plane(2, i)])
        .collect();
    let bake_wall_ms = ms_since(t_bake);
    let mut lightmap = Lightmap {
        width: w,
        height: h,
        data,
    };
    let t_blur = Instant::now();
    lightmap.blur(opts.blur);
    let blur_ms = ms_since(t_blur);

    if ctx.info.timestamps {
        times.evaluate += host_evaluate_ms;
    } else {
        // Without timestamps the device's share cannot be split: the wall time of the
        // submissions counts as render, host counting as evaluate.
        times = DeviceTimes {
            render: bake_wall_ms - host_evaluate_ms,
            transfer: 0.0,
            evaluate: host_evaluate_ms,
        };
    }
    let mut stats = BakeStats::new("vulkan", opts);
    stats.device = Some(ctx.info.name.clone());
    stats.meshes = scene.meshes.len();
    stats.mesh_triangles = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as u64)
        .sum();
    stats.phase("load", load_ms);
    stats.phase("init", init_ms);
    stats.phase("prepare", prepare_ms);
    stats.phase("render", times.render);
    stats.phase("transfer", times.transfer);
    stats.phase("evaluate", times.evaluate);
    stats.phase("blur", blur_ms);
    stats.pixels = Some(pixels);
    stats.passes = Some(passes);
    stats.framebuffer = Some(fb);
    stats.tiles = Some(max_tiles);
    stats.directions = Some(directions.len() as u32);
    stats.bytes_read_back = Some(bytes_read_back);
    stats.reduce = Some(opts.reduce);
    stats.bake_wall_ms = Some(bake_wall_ms);
    stats.total_ms = load_ms + ms_since(start);
    Ok(BakeOutput { lightmap, stats })
}

/// Records the copy of a tile's `ext` pixels of the index image (left in GENERAL by the
/// light pass) into the tightly packed buffer `dst`, with the barrier before it.
///
/// # Safety
/// `c` is recording outside a render pass; `dst` holds at least ext[0]·ext[1]·4 bytes.
unsafe fn copy_frame(
    dev: &ash::Device,
    c: vk::CommandBuffer,
    image: vk::Image,
    dst: vk::Buffer,
    ext: [u32; 2],
) {
    let region = vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D {
            width: ext[0],
            height: ext[1],
            depth: 1,
        },
    };
    // SAFETY: per the function's contract.
    unsafe {
        image_barrier(
            dev,
            c,
            image,
            vk::ImageLayout::GENERAL,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
            vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
            vk::PipelineStageFlags::TRANSFER,
            vk::AccessFlags::TRANSFER_READ,
        );
        dev.cmd_copy_image_to_buffer(
            c,
            image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            dst,
            &[region],
        );
    }
}

/// Fills the mapped facing buffer with every lumel's [`PatchFacets::facing`] toward `s`.
fn write_facing(ctx: &Context, buf: &mut Buffer, facets: &PatchFacets, s: Vec3) -> Result<()> {
    let bytes = buf
        .mapped_mut()
        .ok_or_else(|| unsupported(ctx, "upload memory is not host-visible"))?;
    for (k, out) in bytes.chunks_exact_mut(4).enumerate() {
        out.copy_from_slice(&facets.facing(k, s).to_ne_bytes());
    }
    Ok(())
}

/// The resolution and passes for `opts` on `scene`: the quality's (scaled by
/// [`crate::quality::cells_per_lumel`]), with explicit flags on top. `reference` is a usage error: only the cpu gives it.
pub fn vulkan_sampling(opts: &BakeOptions, scene: &Scene) -> Result<VulkanSampling> {
    let mut s = opts
        .quality
        .vulkan_sampling(crate::quality::small_meshes(scene, opts.size))
        .ok_or_else(|| {
            Error::Usage(
            "--quality reference is the cpu baker's converged bake; use --backend cpu (or auto)"
                .into(),
        )
        })?;
    let k = crate::quality::cells_per_lumel(scene, opts.size);
    s.sky_pixels_per_lumel *= k;
    s.sun_pixels_per_lumel *= k;
    if let Some(p) = opts.pixels_per_lumel {
        s.sky_pixels_per_lumel = p;
        s.sun_pixels_per_lumel = p * SUN_RESOLUTION_FACTOR;
    }
    if let Some(p) = opts.passes {
        s.passes = p;
    }
    Ok(s)
}

/// Workgroups for the accumulate shader (256 lumels each), spread over x and y so that
/// neither exceeds the 65 535 every device supports.
fn accumulate_groups(lumels: u32) -> (u32, u32) {
    let groups = lumels.div_ceil(256);
    let gx = groups.min(32768);
    (gx, groups.div_ceil(gx))
}

pub(super) fn unsupported(ctx: &Context, what: &str) -> Error {
    GpuError::Unsupported {
        device: ctx.info.name.clone(),
        what: what.into(),
    }
    .into()
}

/// Runs one raw Vulkan call, naming it in the error.
pub(super) fn unsafe_call<T>(
    f: impl FnOnce() -> Result<T, vk::Result>,
    name: &'static str,
) -> Result<T, GpuError> {
    f().call(name)
}

/// Views a slice of plain numbers as bytes.
pub(super) fn bytes_of<T: bytemuck::Pod>(v: &[T]) -> &[u8] {
    // Pod: no padding, every bit pattern valid, so the bytes are defined.
    bytemuck::cast_slice(v)
}

/// Host data packed into one host-visible staging buffer, each part on a 16-byte
/// boundary (image copies need offsets that are multiples of the texel size).
pub(super) struct Staging<'c> {
    buffer: Buffer<'c>,
    offsets: Vec<u64>,
    sizes: Vec<u64>,
}

impl<'c> Staging<'c> {
    /// Copies `parts` into a new staging buffer.
    pub(super) fn new(ctx: &'c Context, parts: &[&[u8]]) -> Result<Self> {
        let total: usize = parts.iter().map(|p| p.len().div_ceil(16) * 16).sum();
        let mut buffer = Buffer::new(
            ctx,
            "staging",
            total.max(16) as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        let map = buffer
            .mapped_mut()
            .ok_or_else(|| unsupported(ctx, "staging memory is not host-visible"))?;
        let mut offsets = Vec::with_capacity(parts.len());
        let mut at = 0usize;
        for p in parts {
            map[at..at + p.len()].copy_from_slice(p);
            offsets.push(at as u64);
            at += p.len().div_ceil(16) * 16;
        }
        Ok(Staging {
            buffer,
            offsets,
            sizes: parts.iter().map(|p| p.len() as u64).collect(),
        })
    }

    /// Records the copy of part `k` to the start of `dst`.
    ///
    /// # Safety
    /// `c` must be recording, outside a render pass; `dst` must hold the part.
    pub(super) unsafe fn copy_to_buffer(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        k: usize,
        dst: &Buffer,
    ) {
        let region = vk::BufferCopy {
            src_offset: self.offsets[k],
            dst_offset: 0,
            size: self.sizes[k],
        };
        // SAFETY: per the function's contract.
        unsafe { dev.cmd_copy_buffer(c, self.buffer.buffer, dst.buffer, &[region]) };
    }

    /// Records the upload of part `k` (tightly packed texels) into the whole of `img`,
    /// leaving it SHADER_READ_ONLY_OPTIMAL for fragment shaders.
    ///
    /// # Safety
    /// As [`Staging::copy_to_buffer`]; the part must hold `img`'s texels.
    pub(super) unsafe fn copy_to_image(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        k: usize,
        img: &Image,
    ) {
        let region = vk::BufferImageCopy {
            buffer_offset: self.offsets[k],
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: img.extent[0],
                height: img.extent[1],
                depth: 1,
            },
        };
        // SAFETY: per the function's contract.
        unsafe {
            image_barrier(
                dev,
                c,
                img.image,
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::AccessFlags::empty(),
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
            );
            dev.cmd_copy_buffer_to_image(
                c,
                self.buffer.buffer,
                img.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            );
            image_barrier(
                dev,
                c,
                img.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ,
            );
        }
    }
}

/// An unsignalled fence.
pub(super) fn new_fence(ctx: &Context) -> Result<Fence<'_>, GpuError> {
    // SAFETY: valid device.
    let raw = unsafe {
        ctx.device
            .create_fence(&vk::FenceCreateInfo::default(), None)
    }
    .call("vkCreateFence")?;
    Ok(Fence::new(ctx, raw))
}

/// Records `f` into `cmd` as a one-time-submit command buffer.
pub(super) fn record(
    ctx: &Context,
    cmd: &CommandBuffer,
    f: impl FnOnce(vk::CommandBuffer),
) -> Result<(), GpuError> {
    let dev = &ctx.device;
    // SAFETY: the command buffer is not pending (each submit is waited for).
    unsafe {
        dev.reset_command_buffer(cmd.raw, vk::CommandBufferResetFlags::empty())
            .call("vkResetCommandBuffer")?;
        dev.begin_command_buffer(
            cmd.raw,
            &vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
        )
        .call("vkBeginCommandBuffer")?;
    }
    f(cmd.raw);
    // SAFETY: recording state.
    unsafe { dev.end_command_buffer(cmd.raw) }.call("vkEndCommandBuffer")
}

/// Submits `cmd` and waits for it (device loss and timeouts surface as errors).
pub(super) fn submit_and_wait(
    ctx: &Context,
    cmd: &CommandBuffer,
    fence: &Fence,
) -> Result<(), GpuError> {
    let cmds = [cmd.raw];
    let submit = vk::SubmitInfo::default().command_buffers(&cmds);
    // SAFETY: executable command buffer, unsignalled fence, valid queue.
    unsafe {
        ctx.device
            .queue_submit(ctx.queue, &[submit], fence.raw)
            .call("vkQueueSubmit")?;
        ctx.device
            .wait_for_fences(&[fence.raw], true, u64::MAX)
            .call("vkWaitForFences")?;
        ctx.device.reset_fences(&[fence.raw]).call("vkResetFences")
    }
}

/// Makes every earlier write visible to every later access (between submissions and
/// between the count and accumulate dispatches).
///
/// # Safety
/// `c` must be in the recording state, outside a render pass.
unsafe fn global_barrier(dev: &ash::Device, c: vk::CommandBuffer) {
    let b = vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
        .dst_access_mask(vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE);
    // SAFETY: per the function's contract.
    unsafe {
        dev.cmd_pipeline_barrier(
            c,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::DependencyFlags::empty(),
            &[b],
            &[],
            &[],
        );
    }
}

/// Makes transfer writes visible to the host.
///
/// # Safety
/// As [`global_barrier`].
pub(super) unsafe fn host_barrier(dev: &ash::Device, c: vk::CommandBuffer) {
    let b = vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ);
    // SAFETY: per the function's contract.
    unsafe {
        dev.cmd_pipeline_barrier(
            c,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST,
            vk::DependencyFlags::empty(),
            &[b],
            &[],
            &[],
        );
    }
}

/// A layout transition of a colour image.
///
/// # Safety
/// As [`global_barrier`].
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn image_barrier(
    dev: &ash::Device,
    c: vk::CommandBuffer,
    image: vk::Image,
    old: vk::ImageLayout,
    new: vk::ImageLayout,
    src_stage: vk::PipelineStageFlags,
    src_access: vk::AccessFlags,
    dst_stage: vk::PipelineStageFlags,
    dst_access: vk::AccessFlags,
) {
    let b = vk::ImageMemoryBarrier::default()
        .old_layout(old)
        .new_layout(new)
        .src_access_mask(src_access)
        .dst_access_mask(dst_access)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(subresource(vk::ImageAspectFlags::COLOR));
    // SAFETY: per the function's contract.
    unsafe {
        dev.cmd_pipeline_barrier(
            c,
            src_stage,
            dst_stage,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[b],
        )
    };
}

/// The light pass: an R32_UINT colour attachment left in GENERAL for the count shader
/// and the readback copy, and a D32 depth attachment.
fn create_render_pass(ctx: &Context) -> Result<RenderPass<'_>, GpuError> {
    let attachments = [
        vk::AttachmentDescription::default()
            .format(vk::Format::R32_UINT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::GENERAL),
        vk::AttachmentDescription::default()
            .format(vk::Format::D32_SFLOAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
    ];
    let color_ref = [vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let depth_ref = vk::AttachmentReference {
        attachment: 1,
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    let subpass = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_ref)
        .depth_stencil_attachment(&depth_ref)];
    let fragment_tests =
        vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let deps = [
        // Earlier count dispatches and copies read the image before it is cleared
        // again; earlier depth writes finish before the next clear.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(
                vk::PipelineStageFlags::COMPUTE_SHADER
                    | vk::PipelineStageFlags::TRANSFER
                    | fragment_tests,
            )
            .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .src_access_mask(vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_access_mask(
                vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
        // The pass's indices are visible to the count shader and the copy.
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
            .dst_stage_mask(
                vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
            )
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
            .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::TRANSFER_READ),
    ];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpass)
        .dependencies(&deps);
    // SAFETY: valid device; the info points at locals.
    let raw = unsafe { ctx.device.create_render_pass(&info, None) }.call("vkCreateRenderPass")?;
    Ok(RenderPass::new(ctx, raw))
}

pub(super) fn set_layout<'c>(
    ctx: &'c Context,
    bindings: &[(vk::DescriptorType, vk::ShaderStageFlags)],
) -> Result<DescriptorSetLayout<'c>, GpuError> {
    let b: Vec<vk::DescriptorSetLayoutBinding> = bindings
        .iter()
        .enumerate()
        .map(|(i, (ty, stage))| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(i as u32)
                .descriptor_type(*ty)
                .descriptor_count(1)
                .stage_flags(*stage)
        })
        .collect();
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&b);
    // SAFETY: valid device.
    let raw = unsafe { ctx.device.create_descriptor_set_layout(&info, None) }
        .call("vkCreateDescriptorSetLayout")?;
    Ok(DescriptorSetLayout::new(ctx, raw))
}

pub(super) fn pipeline_layout<'c>(
    ctx: &'c Context,
    set: &DescriptorSetLayout,
    stage: vk::ShaderStageFlags,
    push_bytes: u32,
) -> Result<PipelineLayout<'c>, GpuError> {
    let sets = [set.raw];
    let ranges = [vk::PushConstantRange {
        stage_flags: stage,
        offset: 0,
        size: push_bytes,
    }];
    let info = vk::PipelineLayoutCreateInfo::default()
        .set_layouts(&sets)
        .push_constant_ranges(&ranges);
    // SAFETY: valid device.
    let raw =
        unsafe { ctx.device.create_pipeline_layout(&info, None) }.call("vkCreatePipelineLayout")?;
    Ok(PipelineLayout::new(ctx, raw))
}

pub(super) fn shader_module<'c>(
    ctx: &'c Context,
    src: &shaders::Source,
) -> Result<ShaderModule<'c>, GpuError> {
    let words = shaders::words(src)?;
    let info = vk::ShaderModuleCreateInfo::default().code(&words);
    // SAFETY: `words` is SPIR-V from shaderc.
    let raw =
        unsafe { ctx.device.create_shader_module(&info, None) }.call("vkCreateShaderModule")?;
    Ok(ShaderModule::new(ctx, raw))
}

fn create_compute_pipeline<'c>(
    ctx: &'c Context,
    src: &shaders::Source,
    layout: &PipelineLayout,
) -> Result<Pipeline<'c>, GpuError> {
    let module = shader_module(ctx, src)?;
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module.raw)
        .name(c"main");
    let info = vk::ComputePipelineCreateInfo::default()
        .stage(stage)
        .layout(layout.raw);
    // SAFETY: valid module and layout.
    let raw = unsafe {
        ctx.device
            .create_compute_pipelines(ctx.pipeline_cache, &[info], None)
    }
    .map_err(|(_, r)| r)
    .call("vkCreateComputePipelines")?[0];
    Ok(Pipeline::new(ctx, raw))
}

/// What a light-pass pipeline draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Geometry {
    /// World-space positions (terrain, skirts); faces away from the light are culled,
    /// which is the max(0, N·s) of the estimator.
    Terrain,
    /// Mesh positions plus a per-instance placement; both sides drawn, since a mesh
    /// occludes whichever way its triangles are wound (as in the ray tracer).
    Mesh,
}

fn create_light_pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    sources: [&shaders::Source; 2],
    geometry: Geometry,
) -> Result<Pipeline<'c>, GpuError> {
    graphics_pipeline(
        ctx,
        render_pass,
        layout,
        sources,
        &GraphicsDesc {
            instanced: geometry == Geometry::Mesh,
            cull: match geometry {
                Geometry::Terrain => vk::CullModeFlags::BACK,
                Geometry::Mesh => vk::CullModeFlags::NONE,
            },
            samples: vk::SampleCountFlags::TYPE_1,
            color_mask: vk::ColorComponentFlags::R,
        },
    )
}

/// The state a light-pass or preview pipeline varies; everything else is shared:
/// triangle lists, positions (vec3) at binding 0, depth test LESS with writes, no
/// blending, dynamic viewport and scissor, clockwise front faces.
pub(super) struct GraphicsDesc {
    /// Adds a per-instance affine 3×4 (locations 1–3) at binding 1.
    pub(super) instanced: bool,
    /// Which faces are culled.
    pub(super) cull: vk::CullModeFlags,
    /// Rasterisation samples.
    pub(super) samples: vk::SampleCountFlags,
    /// Channels written.
    pub(super) color_mask: vk::ColorComponentFlags,
}

/// Builds a graphics pipeline for subpass 0 of `render_pass`.
pub(super) fn graphics_pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    sources: [&shaders::Source; 2],
    desc: &GraphicsDesc,
) -> Result<Pipeline<'c>, GpuError> {
    let vert = shader_module(ctx, sources[0])?;
    let frag = shader_module(ctx, sources[1])?;
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert.raw)
            .name(c"main"),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag.raw)
            .name(c"main"),
    ];
    let mut bindings = vec![vk::VertexInputBindingDescription {
        binding: 0,
        stride: 12,
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let mut attrs = vec![vk::VertexInputAttributeDescription {
        location: 0,
        binding: 0,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 0,
    }];
    if desc.instanced {
        bindings.push(vk::VertexInputBindingDescription {
            binding: 1,
            stride: 48,
            input_rate: vk::VertexInputRate::INSTANCE,
        });
        attrs.extend((0..3).map(|r| vk::VertexInputAttributeDescription {
            location: 1 + r,
            binding: 1,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 16 * r,
        }));
    }
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attrs);
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(desc.cull)
        .front_face(vk::FrontFace::CLOCKWISE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(desc.samples);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(vk::CompareOp::LESS);
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(desc.color_mask)];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout.raw)
        .render_pass(render_pass.raw)
        .subpass(0);
    // SAFETY: all referenced state lives until the call returns.
    let raw = unsafe {
        ctx.device
            .create_graphics_pipelines(ctx.pipeline_cache, &[info], None)
    }
    .map_err(|(_, r)| r)
    .call("vkCreateGraphicsPipelines")?[0];
    Ok(Pipeline::new(ctx, raw))
}
