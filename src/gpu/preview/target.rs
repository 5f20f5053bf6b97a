//! The preview's render target: a 4× multisampled sRGB colour and depth attachment
//! (one sample where the device cannot do four) resolved into a single-sample image,
//! and the host buffer it is read back into.

use super::COLOR;
use crate::error::Result;
use crate::gpu::commands::{color_copy, host_barrier};
use crate::gpu::resources::{Buffer, Framebuffer, Image, RenderPass};
use crate::gpu::{unsupported, Context, GpuError};
use crate::preview::SKY;
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Attachments, render pass, framebuffer and readback buffer of a W×H picture.
pub(super) struct Target<'c> {
    _color_ms: Image<'c>,
    _depth_ms: Image<'c>,
    resolved: Image<'c>,
    readback: Buffer<'c>,
    /// The render pass the pipelines are built for.
    pub(super) render_pass: RenderPass<'c>,
    framebuffer: Framebuffer<'c>,
    extent: [u32; 2],
    /// Samples a pixel.
    pub(super) samples: vk::SampleCountFlags,
}

impl<'c> Target<'c> {
    /// A target of `extent` pixels.
    pub(super) fn new(ctx: &'c Context, extent: [u32; 2]) -> Result<Self> {
        let samples = sample_count(ctx);
        let color_aspect = vk::ImageAspectFlags::COLOR;
        let color_ms = Image::with_samples(
            ctx,
            "preview colour (multisampled)",
            extent,
            COLOR,
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
            color_aspect,
            samples,
        )?;
        let depth_ms = Image::with_samples(
            ctx,
            "preview depth",
            extent,
            vk::Format::D32_SFLOAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
            samples,
        )?;
        let resolved = Image::new(
            ctx,
            "preview colour",
            extent,
            COLOR,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            color_aspect,
        )?;
        let readback = Buffer::new(
            ctx,
            "preview readback",
            extent[0] as u64 * extent[1] as u64 * 4,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let render_pass = create_render_pass(ctx, samples)?;
        let views = [color_ms.view, depth_ms.view, resolved.view];
        let framebuffer = Framebuffer::of_views(ctx, &render_pass, &views, extent)?;
        Ok(Target {
            _color_ms: color_ms,
            _depth_ms: depth_ms,
            resolved,
            readback,
            render_pass,
            framebuffer,
            extent,
            samples,
        })
    }

    fn area(&self) -> vk::Rect2D {
        vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D {
                width: self.extent[0],
                height: self.extent[1],
            },
        }
    }

    /// Begins the render pass, cleared to the sky colour, with the whole picture as
    /// viewport and scissor.
    ///
    /// # Safety
    /// `c` is recording outside a render pass.
    pub(super) unsafe fn begin(&self, dev: &ash::Device, c: vk::CommandBuffer) {
        let sky = vk::ClearValue {
            color: vk::ClearColorValue {
                float32: [SKY[0], SKY[1], SKY[2], 1.0],
            },
        };
        let clear = [
            sky,
            vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 1.0,
                    stencil: 0,
                },
            },
            sky,
        ];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.render_pass.raw)
            .framebuffer(self.framebuffer.raw)
            .render_area(self.area())
            .clear_values(&clear);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: self.extent[0] as f32,
            height: self.extent[1] as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: per the function's contract; the handles are live.
        unsafe {
            dev.cmd_begin_render_pass(c, &begin, vk::SubpassContents::INLINE);
            dev.cmd_set_viewport(c, 0, &[viewport]);
            dev.cmd_set_scissor(c, 0, &[self.area()]);
        }
    }

    /// Ends the render pass and copies the resolved picture to the readback buffer.
    ///
    /// # Safety
    /// `c` is recording inside the render pass [`Target::begin`] began.
    pub(super) unsafe fn end_and_read_back(&self, dev: &ash::Device, c: vk::CommandBuffer) {
        let region = color_copy(0, self.extent);
        // SAFETY: per the function's contract; the render pass leaves the resolved image
        // in TRANSFER_SRC_OPTIMAL and the buffer holds it.
        unsafe {
            dev.cmd_end_render_pass(c);
            dev.cmd_copy_image_to_buffer(
                c,
                self.resolved.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                self.readback.buffer,
                &[region],
            );
            host_barrier(dev, c);
        }
    }

    /// The read-back picture as sRGB RGB8 rows (after the submission finished).
    pub(super) fn rgb(&self, ctx: &Context) -> Result<Vec<u8>> {
        let bytes = self
            .readback
            .mapped()
            .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
        Ok(bytes
            .chunks_exact(4)
            .flat_map(|px| [px[0], px[1], px[2]])
            .collect())
    }
}

/// Four samples a pixel where colour and depth attachments allow it, else one.
fn sample_count(ctx: &Context) -> vk::SampleCountFlags {
    // SAFETY: a valid physical device of this instance.
    let limits = unsafe { ctx.instance.get_physical_device_properties(ctx.physical) }.limits;
    let four = vk::SampleCountFlags::TYPE_4;
    if limits.framebuffer_color_sample_counts.contains(four)
        && limits.framebuffer_depth_sample_counts.contains(four)
    {
        four
    } else {
        vk::SampleCountFlags::TYPE_1
    }
}

/// Multisampled colour and depth, resolved into attachment 2.
fn create_render_pass(
    ctx: &Context,
    samples: vk::SampleCountFlags,
) -> Result<RenderPass<'_>, GpuError> {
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
    RenderPass::create(ctx, &rp_info)
}
