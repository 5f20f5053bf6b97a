//! The light pass: the terrain (lumel indices), its skirts and the meshes (occluder
//! value) drawn from one light view's tile into an R32_UINT index image with a depth
//! buffer; the fragment shader also counts every fragment per lumel (docs/lumels.md).
//! With objects on, the meshes that have texels are drawn with their atlas texels'
//! indices instead, in the same raster (docs/objects.md).

use super::plan::{Frame, TerrainGeometry};
use crate::error::Result;
use crate::geometry::objects::ObjectAtlas;
use crate::gpu::commands::OneShot;
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::mesh_geometry::MeshGeometry;
use crate::gpu::pipelines::{graphics_pipeline, pipeline_layout, GraphicsDesc};
use crate::gpu::push::LightPush;
use crate::gpu::resources::{
    Buffer, Framebuffer, Image, Pipeline, PipelineLayout, RenderPass, Sampler,
};
use crate::gpu::staging::Staging;
use crate::gpu::{shaders, Context, GpuError};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Everything the light pass draws with and into.
pub(super) struct LightPass<'c> {
    vertices: Buffer<'c>,
    indices: Buffer<'c>,
    meshes: MeshGeometry,
    mesh_buffers: Option<[Buffer<'c>; 3]>,
    surface_indices: u32,
    occluder_indices: u32,
    inv_size: [f32; 2],
    _index_texture: Image<'c>,
    _sampler: Sampler<'c>,
    /// The index image the reductions read.
    pub(super) color: Image<'c>,
    _depth: Image<'c>,
    render_pass: RenderPass<'c>,
    framebuffer: Framebuffer<'c>,
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    terrain_pipeline: Pipeline<'c>,
    occluder_pipeline: Pipeline<'c>,
    /// Two-sided variants for lamps' cube faces.
    terrain_two_sided: Pipeline<'c>,
    occluder_two_sided: Pipeline<'c>,
    mesh_pipeline: Option<Pipeline<'c>>,
    objects: Option<ObjectDraw<'c>>,
}

/// The object meshes' triangles in world space with atlas coordinates, and the
/// pipeline that draws them with their texels' indices.
struct ObjectDraw<'c> {
    vertices: Buffer<'c>,
    count: u32,
    pipeline: Pipeline<'c>,
    /// The push block's `atlas`: index offset, width, height.
    atlas: [u32; 4],
}

/// The pass's index image (R32, what the reductions read), depth, render pass and
/// framebuffer for a `framebuffer`-sized tile.
struct Attachments<'c> {
    color: Image<'c>,
    depth: Image<'c>,
    render_pass: RenderPass<'c>,
    framebuffer: Framebuffer<'c>,
}

impl<'c> Attachments<'c> {
    fn new(ctx: &'c Context, framebuffer: [u32; 2]) -> Result<Self> {
        let color = Image::new(
            ctx,
            "index image",
            framebuffer,
            vk::Format::R32_UINT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT
                | vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
        )?;
        let depth = Image::new(
            ctx,
            "depth",
            framebuffer,
            vk::Format::D32_SFLOAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
        )?;
        let render_pass = create_render_pass(ctx)?;
        let views = [color.view, depth.view];
        let framebuffer = Framebuffer::of_views(ctx, &render_pass, &views, framebuffer)?;
        Ok(Attachments {
            color,
            depth,
            render_pass,
            framebuffer,
        })
    }
}

/// The light shaders' set: the lumel index texture (nearest) and the counts.
fn index_set<'c>(
    ctx: &'c Context,
    sampler: &Sampler,
    index_texture: &Image,
    all_counts: &Buffer,
) -> Result<DescriptorSet<'c>> {
    let set = DescriptorSet::new(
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
    set.write_sampled_image(ctx, 0, sampler.raw, index_texture.view);
    set.write_storage_buffers(ctx, 1, &[all_counts]);
    Ok(set)
}

/// Vertex data for `atlas`'s triangles: x, y, z, u, v per corner, each triangle wound
/// as the terrain's are for the same front (its (b − a) × (c − a) points to the back).
pub(super) fn object_vertices(atlas: &ObjectAtlas) -> Vec<f32> {
    atlas
        .triangles
        .iter()
        .flat_map(|t| {
            [0usize, 2, 1].into_iter().flat_map(move |k| {
                let (p, uv) = (t.world[k], t.uv[k]);
                [p.x, p.y, p.z, uv.x, uv.y]
            })
        })
        .collect()
}

impl<'c> LightPass<'c> {
    /// Uploads `geometry` and `meshes` and the lumel index texture of a `size` lightmap
    /// (texel v·W + u holds v·W + u + 1), and builds the pass for a `framebuffer`-sized
    /// tile; fragments count into `all_counts`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        ctx: &'c Context,
        shots: &OneShot,
        geometry: &TerrainGeometry,
        meshes: MeshGeometry,
        size: [u32; 2],
        framebuffer: [u32; 2],
        inv_size: [f32; 2],
        all_counts: &Buffer,
        objects: Option<&ObjectAtlas>,
    ) -> Result<Self> {
        let vertex_data = geometry.vertices();
        let object_data = objects.map(object_vertices).filter(|v| !v.is_empty());
        let index_texels: Vec<u32> = (1..=size[0] * size[1]).collect();
        let gpu_buffer = |name: &str, bytes: usize, usage| {
            Buffer::new(
                ctx,
                name,
                bytes as u64,
                usage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )
        };
        let vertices = gpu_buffer(
            "vertices",
            vertex_data.len() * 4,
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        let indices = gpu_buffer(
            "indices",
            geometry.indices.len() * 4,
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        // Mesh buffers exist only with meshes (Vulkan has no empty buffers).
        let mesh_buffers = meshes.buffers(ctx)?;
        let object_buffer = match &object_data {
            Some(v) => Some(gpu_buffer(
                "object vertices",
                v.len() * 4,
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?),
            None => None,
        };
        let mut copies: Vec<(&[u8], &Buffer)> = vec![
            (bytemuck::cast_slice(&vertex_data), &vertices),
            (bytemuck::cast_slice(&geometry.indices), &indices),
        ];
        if let (Some(v), Some(b)) = (&object_data, &object_buffer) {
            copies.push((bytemuck::cast_slice(v), b));
        }
        let index_texture = Image::new(
            ctx,
            "lumel index texture",
            size,
            vk::Format::R32_UINT,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            vk::ImageAspectFlags::COLOR,
        )?;
        upload(
            ctx,
            shots,
            &copies,
            &meshes,
            &mesh_buffers,
            (bytemuck::cast_slice(&index_texels), &index_texture),
        )?;
        let Attachments {
            color,
            depth,
            render_pass,
            framebuffer: fb,
        } = Attachments::new(ctx, framebuffer)?;
        let sampler = Sampler::create(ctx, &nearest_sampler())?;
        let set = index_set(ctx, &sampler, &index_texture, all_counts)?;
        let layout = pipeline_layout::<LightPush>(ctx, &set.layout, vk::ShaderStageFlags::VERTEX)?;
        let pipeline = |sources, geometry| {
            create_light_pipeline(ctx, &render_pass, &layout, sources, geometry)
        };
        let terrain_pipeline = pipeline(
            [&shaders::LIGHT_VERT, &shaders::LIGHT_FRAG],
            Geometry::Terrain,
        )?;
        let occluder_pipeline = pipeline(
            [&shaders::OCCLUDER_VERT, &shaders::OCCLUDER_FRAG],
            Geometry::Terrain,
        )?;
        let terrain_two_sided = pipeline(
            [&shaders::LIGHT_VERT, &shaders::LIGHT_LAMP_FRAG],
            Geometry::TwoSided,
        )?;
        let occluder_two_sided = pipeline(
            [&shaders::OCCLUDER_VERT, &shaders::OCCLUDER_FRAG],
            Geometry::TwoSided,
        )?;
        let mesh_pipeline = match mesh_buffers {
            Some(_) => Some(pipeline(
                [&shaders::MESH_VERT, &shaders::OCCLUDER_FRAG],
                Geometry::Mesh,
            )?),
            None => None,
        };
        let objects = match (object_buffer, objects, &object_data) {
            (Some(vertices), Some(a), Some(v)) => Some(ObjectDraw {
                vertices,
                count: (v.len() / 5) as u32,
                pipeline: pipeline(
                    [&shaders::OBJECT_VERT, &shaders::OBJECT_FRAG],
                    Geometry::Object,
                )?,
                atlas: [size[0] * size[1], a.size[0], a.size[1], 0],
            }),
            _ => None,
        };
        Ok(LightPass {
            vertices,
            indices,
            meshes,
            mesh_buffers,
            surface_indices: geometry.surface_indices,
            occluder_indices: geometry.occluder_indices,
            inv_size,
            _index_texture: index_texture,
            _sampler: sampler,
            color,
            _depth: depth,
            render_pass,
            framebuffer: fb,
            set,
            layout,
            terrain_pipeline,
            occluder_pipeline,
            terrain_two_sided,
            occluder_two_sided,
            mesh_pipeline,
            objects,
        })
    }

    /// Records the pass for `frame`; returns the pixels it covers.
    ///
    /// # Safety
    /// `c` is recording outside a render pass; earlier readers of the index image are
    /// ordered before it (the render pass's external dependency does that for compute
    /// and transfer).
    pub(super) unsafe fn record(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        frame: &Frame,
    ) -> [u32; 2] {
        let dev = &ctx.device;
        let ext = frame.extent;
        // Cleared, drawn and counted only inside the frame's window (a region's
        // footprint in the tile, or all of it).
        let window = rect([frame.offset[0] as i32, frame.offset[1] as i32], ext);
        let push = LightPush {
            clip_from_world: frame.clip.to_cols_array(),
            inv_size: self.inv_size,
            pad: [0.0; 2],
            atlas: self.objects.as_ref().map_or([0; 4], |o| o.atlas),
        };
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
            .render_pass(self.render_pass.raw)
            .framebuffer(self.framebuffer.raw)
            .render_area(window)
            .clear_values(&clear);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: frame.viewport[0] as f32,
            height: frame.viewport[1] as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: per the function's contract; all handles live.
        unsafe {
            dev.cmd_begin_render_pass(c, &begin, vk::SubpassContents::INLINE);
            dev.cmd_set_viewport(c, 0, &[viewport]);
            dev.cmd_set_scissor(c, 0, &[window]);
            let (terrain, occluder) = if frame.two_sided {
                (&self.terrain_two_sided, &self.occluder_two_sided)
            } else {
                (&self.terrain_pipeline, &self.occluder_pipeline)
            };
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, terrain.raw);
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout.raw,
                0,
                &[self.set.raw],
                &[],
            );
            dev.cmd_push_constants(
                c,
                self.layout.raw,
                vk::ShaderStageFlags::VERTEX,
                0,
                bytemuck::bytes_of(&push),
            );
            dev.cmd_bind_vertex_buffers(c, 0, &[self.vertices.buffer], &[0]);
            dev.cmd_bind_index_buffer(c, self.indices.buffer, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(c, self.surface_indices, 1, 0, 0, 0);
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, occluder.raw);
            dev.cmd_draw_indexed(c, self.occluder_indices, 1, self.surface_indices, 0, 0);
            if let (Some(pipe), Some(bufs)) = (&self.mesh_pipeline, &self.mesh_buffers) {
                self.meshes.draw(dev, c, pipe, bufs);
            }
            if let Some(o) = &self.objects {
                dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, o.pipeline.raw);
                dev.cmd_bind_vertex_buffers(c, 0, &[o.vertices.buffer], &[0]);
                dev.cmd_draw(c, o.count, 1, 0, 0);
            }
            dev.cmd_end_render_pass(c);
        }
        ext
    }
}

/// Copies the buffers' contents, the meshes' and the index texels through one staging
/// buffer in one submission.
fn upload(
    ctx: &Context,
    shots: &OneShot,
    buffers: &[(&[u8], &Buffer)],
    meshes: &MeshGeometry,
    mesh_buffers: &Option<[Buffer; 3]>,
    texture: (&[u8], &Image),
) -> Result<()> {
    let mut copies: Vec<(&[u8], &Buffer)> = buffers.to_vec();
    if let Some(bufs) = mesh_buffers {
        copies.extend(meshes.uploads(bufs));
    }
    let mut parts: Vec<&[u8]> = copies.iter().map(|c| c.0).collect();
    parts.push(texture.0);
    let staging = Staging::new(ctx, &parts)?;
    shots.run(ctx, |c| {
        // SAFETY: all handles are live; each part fits its destination.
        unsafe {
            for (n, (_, dst)) in copies.iter().enumerate() {
                staging.copy_to_buffer(&ctx.device, c, n, dst);
            }
            staging.copy_to_image(&ctx.device, c, parts.len() - 1, texture.1);
            crate::gpu::commands::global_barrier(&ctx.device, c);
        }
    })?;
    Ok(())
}

/// Nearest filtering, clamped: a fragment reads exactly the lumel it lies in.
fn nearest_sampler() -> vk::SamplerCreateInfo<'static> {
    vk::SamplerCreateInfo::default()
        .mag_filter(vk::Filter::NEAREST)
        .min_filter(vk::Filter::NEAREST)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .max_lod(0.0)
}

fn rect(offset: [i32; 2], extent: [u32; 2]) -> vk::Rect2D {
    vk::Rect2D {
        offset: vk::Offset2D {
            x: offset[0],
            y: offset[1],
        },
        extent: vk::Extent2D {
            width: extent[0],
            height: extent[1],
        },
    }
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
    RenderPass::create(ctx, &info)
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
    /// World-space positions, both sides drawn (a lamp's cube faces).
    TwoSided,
    /// Object triangles with atlas coordinates, both sides drawn: the fragment shader
    /// makes back faces occluders.
    Object,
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
            uv: geometry == Geometry::Object,
            cull: match geometry {
                Geometry::Terrain => vk::CullModeFlags::BACK,
                Geometry::Mesh | Geometry::TwoSided | Geometry::Object => vk::CullModeFlags::NONE,
            },
            samples: vk::SampleCountFlags::TYPE_1,
            color_mask: vk::ColorComponentFlags::R,
        },
    )
}
