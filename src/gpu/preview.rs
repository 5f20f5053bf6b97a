//! The Vulkan preview: the terrain (material × lightmap) and its meshes (flat-shaded)
//! drawn with perspective into a 4× multisampled sRGB colour attachment and a depth
//! buffer, resolved, and read back once. The rules are [`crate::preview`]'s.

use super::commands::{host_barrier, OneShot};
use super::descriptors::DescriptorSet;
use super::mesh_geometry::MeshGeometry;
use super::pipelines::{graphics_pipeline, pipeline_layout, GraphicsDesc};
use super::push::PreviewPush;
use super::resources::{Buffer, Framebuffer, Image, Pipeline, PipelineLayout, RenderPass, Sampler};
use super::shaders;
use super::staging::Staging;
use super::{unsupported, Context, GpuError};
use crate::error::Result;
use crate::geometry::terrain_mesh::{terrain_indices, terrain_points};
use crate::preview::camera::Camera;
use crate::preview::{PreviewScene, SKY};
use crate::scene::Scene;
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

/// The colour format: sRGB-encoded on write and on resolve, linear in the shaders.
const COLOR: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// Renders the preview of `scene` (prepared as `p`) from `cam`; returns sRGB RGB8 rows.
pub fn render(ctx: &Context, scene: &Scene, p: &PreviewScene, cam: &Camera) -> Result<Vec<u8>> {
    let out = run(ctx, scene, p, cam);
    // SAFETY: the resources made in `run` are dropped; the device goes idle before the
    // context is dropped by the caller.
    unsafe {
        let _ = ctx.device.device_wait_idle();
    }
    out
}

fn run(ctx: &Context, scene: &Scene, p: &PreviewScene, cam: &Camera) -> Result<Vec<u8>> {
    let dev = &ctx.device;
    let (w, h) = (cam.width, cam.height);
    let max = ctx.info.max_image_dimension_2d;
    if w > max || h > max {
        return Err(unsupported(
            ctx,
            &format!("a {w}x{h} preview exceeds maxImageDimension2D {max}"),
        ));
    }
    // SAFETY: a valid physical device of this instance.
    let limits = unsafe { ctx.instance.get_physical_device_properties(ctx.physical) }.limits;
    let samples = if limits
        .framebuffer_color_sample_counts
        .contains(vk::SampleCountFlags::TYPE_4)
        && limits
            .framebuffer_depth_sample_counts
            .contains(vk::SampleCountFlags::TYPE_4)
    {
        vk::SampleCountFlags::TYPE_4
    } else {
        vk::SampleCountFlags::TYPE_1
    };

    // Geometry: the terrain grid (as in the bake) and the meshes, instanced.
    let t = &p.terrain;
    let vertices: Vec<f32> = terrain_points(t)
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .collect();
    let indices = terrain_indices(t);
    let meshes = MeshGeometry::new(scene);
    let (lo, hi) = t.height_range();
    let mut bounds: Vec<Vec3> =
        crate::geometry::box_corners(Vec3::new(0.0, lo, 0.0), Vec3::new(t.size, hi, t.size))
            .to_vec();
    bounds.extend_from_slice(&meshes.corners);
    let (near, far) = cam.depth_range(&bounds);
    let clip = cam.clip_matrix(near, far);

    // Textures: the material as sRGB RGBA8, the lightmap as RGBA16F (linear filtering
    // of 16-bit floats is required of every device; of 32-bit floats it is not).
    let lm = &p.lightmap;
    let lm_texels: Vec<u16> = lm
        .data
        .iter()
        .flat_map(|c| [c[0], c[1], c[2], 1.0].map(|v| half::f16::from_f32(v).to_bits()))
        .collect();
    let mat = &p.material;
    let vb = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
    let vertex_buf = Buffer::new(
        ctx,
        "preview vertices",
        std::mem::size_of_val(&vertices[..]) as u64,
        vb,
        MemoryLocation::GpuOnly,
    )?;
    let index_buf = Buffer::new(
        ctx,
        "preview indices",
        std::mem::size_of_val(&indices[..]) as u64,
        vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    let mesh_bufs = meshes.buffers(ctx)?;
    let sampled = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    let color_aspect = vk::ImageAspectFlags::COLOR;
    let material_img = Image::new(
        ctx,
        "material",
        [mat.width, mat.height],
        vk::Format::R8G8B8A8_SRGB,
        sampled,
        color_aspect,
    )?;
    let lightmap_img = Image::new(
        ctx,
        "lightmap",
        [lm.width, lm.height],
        vk::Format::R16G16B16A16_SFLOAT,
        sampled,
        color_aspect,
    )?;
    let color_ms = Image::with_samples(
        ctx,
        "preview colour (multisampled)",
        [w, h],
        COLOR,
        vk::ImageUsageFlags::COLOR_ATTACHMENT,
        color_aspect,
        samples,
    )?;
    let depth_ms = Image::with_samples(
        ctx,
        "preview depth",
        [w, h],
        vk::Format::D32_SFLOAT,
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
        vk::ImageAspectFlags::DEPTH,
        samples,
    )?;
    let resolved = Image::new(
        ctx,
        "preview colour",
        [w, h],
        COLOR,
        vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
        color_aspect,
    )?;
    let readback = Buffer::new(
        ctx,
        "preview readback",
        w as u64 * h as u64 * 4,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    let shots = OneShot::new(ctx)?;

    // Upload.
    let mut copies: Vec<(&[u8], &Buffer)> = vec![
        (bytemuck::cast_slice(&vertices), &vertex_buf),
        (bytemuck::cast_slice(&indices), &index_buf),
    ];
    if let Some(bufs) = &mesh_bufs {
        copies.extend(meshes.uploads(bufs));
    }
    let images: [(&[u8], &Image); 2] = [
        (&mat.rgba, &material_img),
        (bytemuck::cast_slice(&lm_texels), &lightmap_img),
    ];
    let parts: Vec<&[u8]> = copies
        .iter()
        .map(|c| c.0)
        .chain(images.iter().map(|c| c.0))
        .collect();
    let staging = Staging::new(ctx, &parts)?;

    // Render pass: multisampled colour and depth, resolved into `resolved`.
    let attachments = [
        vk::AttachmentDescription::default()
            .format(COLOR)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
        vk::AttachmentDescription::default()
            .format(vk::Format::D32_SFLOAT)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
        vk::AttachmentDescription::default()
            .format(COLOR)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL),
    ];
    let single = samples == vk::SampleCountFlags::TYPE_1;
    let color_ref = [vk::AttachmentReference {
        attachment: if single { 2 } else { 0 },
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let resolve_ref = [vk::AttachmentReference {
        attachment: 2,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let depth_ref = vk::AttachmentReference {
        attachment: 1,
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    let mut subpass = vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_ref)
        .depth_stencil_attachment(&depth_ref);
    if !single {
        subpass = subpass.resolve_attachments(&resolve_ref);
    }
    let subpasses = [subpass];
    let fragment_tests =
        vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let deps = [
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .dst_access_mask(
                vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
            .dst_stage_mask(vk::PipelineStageFlags::TRANSFER)
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
            .dst_access_mask(vk::AccessFlags::TRANSFER_READ),
    ];
    // With one sample the colour is drawn straight into `resolved` (attachment 2) and
    // attachment 0 goes unused; a render pass may list an attachment no subpass uses.
    let rp_info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses)
        .dependencies(&deps);
    let render_pass = RenderPass::create(ctx, &rp_info)?;
    let views = [color_ms.view, depth_ms.view, resolved.view];
    let fb_info = vk::FramebufferCreateInfo::default()
        .render_pass(render_pass.raw)
        .attachments(&views)
        .width(w)
        .height(h)
        .layers(1);
    let framebuffer = Framebuffer::create(ctx, &fb_info)?;

    // Samplers and the descriptor set.
    let sampler = |mode: vk::SamplerAddressMode| -> Result<Sampler<'_>, GpuError> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(mode)
            .address_mode_v(mode)
            .address_mode_w(mode)
            .max_lod(0.0);
        Sampler::create(ctx, &info)
    };
    let material_sampler = sampler(vk::SamplerAddressMode::REPEAT)?;
    let lightmap_sampler = sampler(vk::SamplerAddressMode::CLAMP_TO_EDGE)?;
    let frag = vk::ShaderStageFlags::FRAGMENT;
    let set = DescriptorSet::new(
        ctx,
        &[
            (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
            (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
        ],
    )?;
    set.write_sampled_image(ctx, 0, material_sampler.raw, material_img.view);
    set.write_sampled_image(ctx, 1, lightmap_sampler.raw, lightmap_img.view);
    let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    let layout = pipeline_layout::<PreviewPush>(ctx, &set.layout, stages)?;
    let terrain_pipe = pipeline(ctx, &render_pass, &layout, samples, false)?;
    let mesh_pipe = match mesh_bufs {
        Some(_) => Some(pipeline(ctx, &render_pass, &layout, samples, true)?),
        None => None,
    };

    // Push constants: clip matrix, (material repetitions, 1/S), ambient, sun.
    let (sun_dir, sun_color) = p.sun.unwrap_or((Vec3::Y, [0.0; 3]));
    let push = PreviewPush {
        clip_from_world: clip.to_cols_array(),
        params: [p.material_scale, 1.0 / t.size, 0.0, 0.0],
        ambient: [p.ambient[0], p.ambient[1], p.ambient[2], 0.0],
        sun_dir: [sun_dir.x, sun_dir.y, sun_dir.z, 0.0],
        sun_color: [sun_color[0], sun_color[1], sun_color[2], 0.0],
    };

    shots.run(ctx, |c| {
        // SAFETY: recording state; every handle is live; regions lie inside the
        // buffers and images.
        unsafe {
            for (n, (_, dst)) in copies.iter().enumerate() {
                staging.copy_to_buffer(dev, c, n, dst);
            }
            for (k, (_, img)) in images.iter().enumerate() {
                staging.copy_to_image(dev, c, copies.len() + k, img);
            }
            // The vertex and index copies are visible to the draws.
            let b = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(
                    vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ,
                );
            dev.cmd_pipeline_barrier(
                c,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::VERTEX_INPUT,
                vk::DependencyFlags::empty(),
                &[b],
                &[],
                &[],
            );
            let clear = [
                vk::ClearValue {
                    color: vk::ClearColorValue {
                        float32: [SKY[0], SKY[1], SKY[2], 1.0],
                    },
                },
                vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue {
                        depth: 1.0,
                        stencil: 0,
                    },
                },
                vk::ClearValue {
                    color: vk::ClearColorValue {
                        float32: [SKY[0], SKY[1], SKY[2], 1.0],
                    },
                },
            ];
            let area = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D {
                    width: w,
                    height: h,
                },
            };
            let begin = vk::RenderPassBeginInfo::default()
                .render_pass(render_pass.raw)
                .framebuffer(framebuffer.raw)
                .render_area(area)
                .clear_values(&clear);
            dev.cmd_begin_render_pass(c, &begin, vk::SubpassContents::INLINE);
            dev.cmd_set_viewport(
                c,
                0,
                &[vk::Viewport {
                    x: 0.0,
                    y: 0.0,
                    width: w as f32,
                    height: h as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            dev.cmd_set_scissor(c, 0, &[area]);
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::GRAPHICS,
                layout.raw,
                0,
                &[set.raw],
                &[],
            );
            dev.cmd_push_constants(c, layout.raw, stages, 0, bytemuck::bytes_of(&push));
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, terrain_pipe.raw);
            dev.cmd_bind_vertex_buffers(c, 0, &[vertex_buf.buffer], &[0]);
            dev.cmd_bind_index_buffer(c, index_buf.buffer, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(c, indices.len() as u32, 1, 0, 0, 0);
            if let (Some(pipe), Some(bufs)) = (&mesh_pipe, &mesh_bufs) {
                meshes.draw(dev, c, pipe, bufs);
            }
            dev.cmd_end_render_pass(c);
            dev.cmd_copy_image_to_buffer(
                c,
                resolved.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                readback.buffer,
                &[vk::BufferImageCopy {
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
                        width: w,
                        height: h,
                        depth: 1,
                    },
                }],
            );
            host_barrier(dev, c);
        }
    })?;
    let bytes = readback
        .mapped()
        .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
    Ok(bytes
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect())
}

/// The terrain pipeline (world positions) or the mesh pipeline (positions plus a
/// per-instance placement); both depth-tested, no culling, `samples` samples a pixel.
fn pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    samples: vk::SampleCountFlags,
    mesh: bool,
) -> Result<Pipeline<'c>, GpuError> {
    let sources = if mesh {
        [&shaders::PREVIEW_MESH_VERT, &shaders::PREVIEW_MESH_FRAG]
    } else {
        [
            &shaders::PREVIEW_TERRAIN_VERT,
            &shaders::PREVIEW_TERRAIN_FRAG,
        ]
    };
    graphics_pipeline(
        ctx,
        render_pass,
        layout,
        sources,
        &GraphicsDesc {
            instanced: mesh,
            cull: vk::CullModeFlags::NONE,
            samples,
            color_mask: vk::ColorComponentFlags::RGBA,
        },
    )
}

/// Renders the preview on `ctx` (the one the run's bake used, if it baked). Returns the
/// image and the device's name; with validation on, any validation message is an error.
pub fn render_on_device(
    ctx: &Context,
    scene: &Scene,
    p: &PreviewScene,
    cam: &Camera,
) -> Result<(Vec<u8>, String)> {
    let img = render(ctx, scene, p, cam)?;
    if ctx.validation && ctx.validation_messages() > 0 {
        return Err(unsupported(
            ctx,
            &format!(
                "the validation layer reported {} messages",
                ctx.validation_messages()
            ),
        ));
    }
    Ok((img, ctx.info.name.clone()))
}
