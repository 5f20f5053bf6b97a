//! Command recording and submission: one-time command buffers, fences, barriers and
//! the copy of an index image into a buffer.

use super::resources::{CommandBuffer, Fence};
use super::{Context, GpuError, VkCall};
use ash::vk;

/// An unsignalled fence.
pub(crate) fn new_fence(ctx: &Context) -> Result<Fence<'_>, GpuError> {
    Fence::create(ctx, &vk::FenceCreateInfo::default())
}

/// Records `f` into `cmd` as a one-time-submit command buffer.
pub(crate) fn record(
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
pub(crate) fn submit_and_wait(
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

/// Workgroups of `local` invocations for `invocations` of a compute shader, spread over
/// x and y so that neither exceeds the 65 535 every device supports (the shaders fold
/// `gl_WorkGroupID.y` back into one index).
pub(crate) fn workgroups(invocations: u32, local: u32) -> (u32, u32) {
    let groups = invocations.div_ceil(local).max(1);
    let gx = groups.min(32768);
    (gx, groups.div_ceil(gx))
}

/// Makes every earlier write visible to every later access (between submissions and
/// between the count and accumulate dispatches).
///
/// # Safety
/// `c` must be in the recording state, outside a render pass.
pub(crate) unsafe fn global_barrier(dev: &ash::Device, c: vk::CommandBuffer) {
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
pub(crate) unsafe fn host_barrier(dev: &ash::Device, c: vk::CommandBuffer) {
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
pub(crate) unsafe fn image_barrier(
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
        .subresource_range(super::resources::subresource(vk::ImageAspectFlags::COLOR));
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

/// Records the copy of a tile's `ext` pixels of the index image (left in GENERAL by the
/// light pass) into the tightly packed buffer `dst`, with the barrier before it.
///
/// # Safety
/// `c` is recording outside a render pass; `dst` holds at least ext[0]·ext[1]·4 bytes.
pub(crate) unsafe fn copy_frame(
    dev: &ash::Device,
    c: vk::CommandBuffer,
    image: vk::Image,
    dst: vk::Buffer,
    offset: [u32; 2],
    ext: [u32; 2],
) {
    let region = vk::BufferImageCopy {
        image_offset: vk::Offset3D {
            x: offset[0] as i32,
            y: offset[1] as i32,
            z: 0,
        },
        ..color_copy(0, ext)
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

/// One command buffer and its fence, reused for every submission of a bake or preview:
/// each [`OneShot::run`] records, submits and waits.
pub(crate) struct OneShot<'c> {
    cmd: CommandBuffer<'c>,
    fence: Fence<'c>,
}

impl<'c> OneShot<'c> {
    /// A command buffer from the context's pool and an unsignalled fence.
    pub(crate) fn new(ctx: &'c Context) -> Result<Self, GpuError> {
        Ok(OneShot {
            cmd: CommandBuffer::new(ctx)?,
            fence: new_fence(ctx)?,
        })
    }

    /// Records `f`, submits it and waits for the device to finish it.
    pub(crate) fn run(
        &self,
        ctx: &Context,
        f: impl FnOnce(vk::CommandBuffer),
    ) -> Result<(), GpuError> {
        record(ctx, &self.cmd, f)?;
        submit_and_wait(ctx, &self.cmd, &self.fence)
    }
}

/// The copy of a tightly packed `extent` of a colour image's mip 0 from or to a buffer
/// at `offset`.
pub(crate) fn color_copy(offset: u64, extent: [u32; 2]) -> vk::BufferImageCopy {
    vk::BufferImageCopy {
        buffer_offset: offset,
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
            width: extent[0],
            height: extent[1],
            depth: 1,
        },
    }
}
