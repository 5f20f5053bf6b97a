//! A descriptor pool holding one set, and the writes that point its bindings at
//! buffers and images.

use super::pipelines::set_layout;
use super::resources::{Buffer, DescriptorPool, DescriptorSetLayout};
use super::{Context, GpuError, VkCall};
use ash::vk;

/// One descriptor set, its layout and the pool it came from (freed together).
pub(crate) struct DescriptorSet<'c> {
    _pool: DescriptorPool<'c>,
    /// The set's layout (for pipeline layouts).
    pub(crate) layout: DescriptorSetLayout<'c>,
    /// The set.
    pub(crate) raw: vk::DescriptorSet,
}

impl<'c> DescriptorSet<'c> {
    /// A set with one descriptor a binding, of `bindings`' types, numbered from 0.
    pub(crate) fn new(
        ctx: &'c Context,
        bindings: &[(vk::DescriptorType, vk::ShaderStageFlags)],
    ) -> Result<Self, GpuError> {
        let layout = set_layout(ctx, bindings)?;
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for (ty, _) in bindings {
            match sizes.iter_mut().find(|s| s.ty == *ty) {
                Some(s) => s.descriptor_count += 1,
                None => sizes.push(vk::DescriptorPoolSize {
                    ty: *ty,
                    descriptor_count: 1,
                }),
            }
        }
        let pool_info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        let pool = DescriptorPool::create(ctx, &pool_info)?;
        let layouts = [layout.raw];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool.raw)
            .set_layouts(&layouts);
        // SAFETY: the pool has room for this one set of this layout.
        let raw = unsafe { ctx.device.allocate_descriptor_sets(&alloc) }
            .call("vkAllocateDescriptorSets")?[0];
        Ok(DescriptorSet {
            _pool: pool,
            layout,
            raw,
        })
    }

    /// Points binding k at `buffers[k]` (whole buffers, storage-buffer bindings), from
    /// binding `first` on.
    pub(crate) fn write_storage_buffers(&self, ctx: &Context, first: u32, buffers: &[&Buffer]) {
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = buffers
            .iter()
            .map(|b| {
                [vk::DescriptorBufferInfo {
                    buffer: b.buffer,
                    offset: 0,
                    range: vk::WHOLE_SIZE,
                }]
            })
            .collect();
        let writes: Vec<vk::WriteDescriptorSet> = infos
            .iter()
            .enumerate()
            .map(|(k, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(self.raw)
                    .dst_binding(first + k as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(info)
            })
            .collect();
        // SAFETY: every referenced buffer is live and of a storage usage.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
    }

    /// Points `binding` at `view` through `sampler` (combined image sampler).
    pub(crate) fn write_sampled_image(
        &self,
        ctx: &Context,
        binding: u32,
        sampler: vk::Sampler,
        view: vk::ImageView,
    ) {
        let info = [vk::DescriptorImageInfo {
            sampler,
            image_view: view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }];
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.raw)
            .dst_binding(binding)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .image_info(&info);
        // SAFETY: live sampler and view; the image is in SHADER_READ_ONLY_OPTIMAL when used.
        unsafe { ctx.device.update_descriptor_sets(&[write], &[]) };
    }
}
