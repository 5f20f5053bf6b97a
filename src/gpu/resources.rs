//! Vulkan objects that free themselves: each borrows the [`Context`] that made it.

use super::{Context, GpuError, VkCall};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

/// A buffer and its memory.
pub struct Buffer<'c> {
    ctx: &'c Context,
    /// The buffer handle.
    pub buffer: vk::Buffer,
    allocation: Option<Allocation>,
    /// Size in bytes.
    pub size: u64,
}

impl<'c> Buffer<'c> {
    /// A buffer of `size` bytes for `usage` in `location`.
    pub fn new(
        ctx: &'c Context,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self, GpuError> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid device and create info.
        let buffer = unsafe { ctx.device.create_buffer(&info, None) }.call("vkCreateBuffer")?;
        let mut this = Buffer {
            ctx,
            buffer,
            allocation: None,
            size,
        };
        // SAFETY: the buffer was created on this device.
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(buffer) };
        let allocation = ctx
            .allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| GpuError::Alloc {
                what: format!("buffer `{name}` ({size} bytes)"),
                source,
            })?;
        // SAFETY: the memory handle is only used to bind this buffer, while the
        // allocation (owned by `this` from here on) lives.
        let (memory, offset) = (unsafe { allocation.memory() }, allocation.offset());
        // Owned before binding, so a failed bind frees it with the buffer (Drop).
        this.allocation = Some(allocation);
        // SAFETY: the allocation satisfies the buffer's requirements and is unbound.
        unsafe { ctx.device.bind_buffer_memory(buffer, memory, offset) }
            .call("vkBindBufferMemory")?;
        Ok(this)
    }

    /// The host-visible bytes, if the memory is mapped.
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..self.size as usize])
    }

    /// The host-visible bytes for writing, if mapped.
    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        let size = self.size as usize;
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .map(|s| &mut s[..size])
    }
}

impl Drop for Buffer<'_> {
    fn drop(&mut self) {
        // SAFETY: callers wait for the device before dropping resources in use.
        unsafe { self.ctx.device.destroy_buffer(self.buffer, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
    }
}

/// A 2D image, its memory and a view of it.
pub struct Image<'c> {
    ctx: &'c Context,
    /// The image handle.
    pub image: vk::Image,
    /// A view of the whole image.
    pub view: vk::ImageView,
    allocation: Option<Allocation>,
    /// Size in pixels.
    pub extent: [u32; 2],
}

impl<'c> Image<'c> {
    /// A device-local 2D image of one mip level and one sample a pixel.
    pub fn new(
        ctx: &'c Context,
        name: &str,
        extent: [u32; 2],
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> Result<Self, GpuError> {
        Self::with_samples(
            ctx,
            name,
            extent,
            format,
            usage,
            aspect,
            vk::SampleCountFlags::TYPE_1,
        )
    }

    /// A device-local 2D image of one mip level with `samples` samples a pixel.
    pub fn with_samples(
        ctx: &'c Context,
        name: &str,
        extent: [u32; 2],
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
        samples: vk::SampleCountFlags,
    ) -> Result<Self, GpuError> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent[0],
                height: extent[1],
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info.
        let image = unsafe { ctx.device.create_image(&info, None) }.call("vkCreateImage")?;
        let mut this = Image {
            ctx,
            image,
            view: vk::ImageView::null(),
            allocation: None,
            extent,
        };
        // SAFETY: image created on this device.
        let requirements = unsafe { ctx.device.get_image_memory_requirements(image) };
        let allocation = ctx
            .allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| GpuError::Alloc {
                what: format!("image `{name}` ({}x{})", extent[0], extent[1]),
                source,
            })?;
        // SAFETY: the memory handle is only used to bind this image, while the
        // allocation (owned by `this` from here on) lives.
        let (memory, offset) = (unsafe { allocation.memory() }, allocation.offset());
        // Owned before binding, so a failed bind frees it with the image (Drop).
        this.allocation = Some(allocation);
        // SAFETY: unbound image, suitable allocation.
        unsafe { ctx.device.bind_image_memory(image, memory, offset) }.call("vkBindImageMemory")?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(subresource(aspect));
        // SAFETY: the image is bound to memory.
        this.view =
            unsafe { ctx.device.create_image_view(&view_info, None) }.call("vkCreateImageView")?;
        Ok(this)
    }
}

impl Drop for Image<'_> {
    fn drop(&mut self) {
        // SAFETY: not in use any more (callers wait idle first).
        unsafe {
            if self.view != vk::ImageView::null() {
                self.ctx.device.destroy_image_view(self.view, None);
            }
            self.ctx.device.destroy_image(self.image, None);
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
    }
}

/// The whole of a one-level, one-layer image.
pub fn subresource(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}

/// Declares an RAII wrapper for a handle destroyed by one `ash::Device` call.
/// A handle that destroys itself. Safe code makes one only through `create`, which
/// creates the handle from its create info on the context's device, so no safe call can
/// hand it a handle someone else owns (and would then free twice).
macro_rules! owned_handle {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $info:ty, $create:ident, $call:literal, $destroy:ident) => {
        $(#[$doc])*
        pub struct $name<'c> {
            ctx: &'c Context,
            /// The raw handle.
            pub raw: $ty,
        }

        impl<'c> $name<'c> {
            /// Creates the handle on `ctx`'s device from `info`.
            pub fn create(ctx: &'c Context, info: &$info) -> Result<Self, GpuError> {
                // SAFETY: valid device; `info` and what it points at outlive the call.
                let raw = unsafe { ctx.device.$create(info, None) }.call($call)?;
                Ok($name { ctx, raw })
            }
        }

        impl Drop for $name<'_> {
            fn drop(&mut self) {
                // SAFETY: the handle was created on this device by `create` and is no
                // longer in use (callers wait on fences before dropping).
                unsafe { self.ctx.device.$destroy(self.raw, None) };
            }
        }
    };
}

owned_handle!(
    /// A render pass.
    RenderPass, vk::RenderPass, vk::RenderPassCreateInfo, create_render_pass,
    "vkCreateRenderPass", destroy_render_pass
);
owned_handle!(
    /// A framebuffer.
    Framebuffer, vk::Framebuffer, vk::FramebufferCreateInfo, create_framebuffer,
    "vkCreateFramebuffer", destroy_framebuffer
);
impl<'c> Framebuffer<'c> {
    /// A one-layer framebuffer of `extent` over `views` for `render_pass`.
    pub fn of_views(
        ctx: &'c Context,
        render_pass: &RenderPass,
        views: &[vk::ImageView],
        extent: [u32; 2],
    ) -> Result<Self, GpuError> {
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(render_pass.raw)
            .attachments(views)
            .width(extent[0])
            .height(extent[1])
            .layers(1);
        Self::create(ctx, &info)
    }
}

owned_handle!(
    /// A pipeline layout.
    PipelineLayout, vk::PipelineLayout, vk::PipelineLayoutCreateInfo, create_pipeline_layout,
    "vkCreatePipelineLayout", destroy_pipeline_layout
);
owned_handle!(
    /// A descriptor-set layout.
    DescriptorSetLayout, vk::DescriptorSetLayout, vk::DescriptorSetLayoutCreateInfo,
    create_descriptor_set_layout, "vkCreateDescriptorSetLayout", destroy_descriptor_set_layout
);
owned_handle!(
    /// A descriptor pool (its sets go with it).
    DescriptorPool, vk::DescriptorPool, vk::DescriptorPoolCreateInfo, create_descriptor_pool,
    "vkCreateDescriptorPool", destroy_descriptor_pool
);
owned_handle!(
    /// A sampler.
    Sampler, vk::Sampler, vk::SamplerCreateInfo, create_sampler, "vkCreateSampler",
    destroy_sampler
);
owned_handle!(
    /// A shader module.
    ShaderModule, vk::ShaderModule, vk::ShaderModuleCreateInfo, create_shader_module,
    "vkCreateShaderModule", destroy_shader_module
);
owned_handle!(
    /// A query pool.
    QueryPool, vk::QueryPool, vk::QueryPoolCreateInfo, create_query_pool,
    "vkCreateQueryPool", destroy_query_pool
);
owned_handle!(
    /// A fence.
    Fence, vk::Fence, vk::FenceCreateInfo, create_fence, "vkCreateFence", destroy_fence
);

/// A graphics or compute pipeline. Pipelines are created in batches
/// (`vkCreate*Pipelines`), so this one is made by [`Pipeline::graphics`] and
/// [`Pipeline::compute`], one pipeline each.
pub struct Pipeline<'c> {
    ctx: &'c Context,
    /// The raw handle.
    pub raw: vk::Pipeline,
}

impl<'c> Pipeline<'c> {
    /// Creates one graphics pipeline from `info`.
    pub fn graphics(
        ctx: &'c Context,
        info: &vk::GraphicsPipelineCreateInfo,
    ) -> Result<Self, GpuError> {
        // SAFETY: valid device and cache; `info`'s state outlives the call.
        let raw = unsafe {
            ctx.device.create_graphics_pipelines(
                ctx.pipeline_cache,
                std::slice::from_ref(info),
                None,
            )
        }
        .map_err(|(_, r)| r)
        .call("vkCreateGraphicsPipelines")?[0];
        Ok(Pipeline { ctx, raw })
    }

    /// Creates one compute pipeline from `info`.
    pub fn compute(
        ctx: &'c Context,
        info: &vk::ComputePipelineCreateInfo,
    ) -> Result<Self, GpuError> {
        // SAFETY: as for `graphics`.
        let raw = unsafe {
            ctx.device.create_compute_pipelines(
                ctx.pipeline_cache,
                std::slice::from_ref(info),
                None,
            )
        }
        .map_err(|(_, r)| r)
        .call("vkCreateComputePipelines")?[0];
        Ok(Pipeline { ctx, raw })
    }
}

impl Drop for Pipeline<'_> {
    fn drop(&mut self) {
        // SAFETY: created on this device by `graphics`/`compute`; no longer in use.
        unsafe { self.ctx.device.destroy_pipeline(self.raw, None) };
    }
}

/// A primary command buffer from the context's pool, freed on drop.
pub struct CommandBuffer<'c> {
    ctx: &'c Context,
    /// The raw handle.
    pub raw: vk::CommandBuffer,
}

impl<'c> CommandBuffer<'c> {
    /// Allocates one primary command buffer.
    pub fn new(ctx: &'c Context) -> Result<Self, GpuError> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(ctx.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: valid pool on this device.
        let raw = unsafe { ctx.device.allocate_command_buffers(&info) }
            .call("vkAllocateCommandBuffers")?[0];
        Ok(CommandBuffer { ctx, raw })
    }
}

impl Drop for CommandBuffer<'_> {
    fn drop(&mut self) {
        // SAFETY: not pending (callers wait on fences before dropping).
        unsafe {
            self.ctx
                .device
                .free_command_buffers(self.ctx.command_pool, &[self.raw])
        };
    }
}
