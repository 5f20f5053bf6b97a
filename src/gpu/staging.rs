//! Host data packed into one host-visible staging buffer and copied to the device.

use super::commands::{color_copy, image_barrier};
use super::resources::{Buffer, Image};
use super::Context;
use crate::error::Result;
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Host data packed into one host-visible staging buffer, each part on a 16-byte
/// boundary (image copies need offsets that are multiples of the texel size).
pub(crate) struct Staging<'c> {
    buffer: Buffer<'c>,
    offsets: Vec<u64>,
    sizes: Vec<u64>,
}

impl<'c> Staging<'c> {
    /// Copies `parts` into a new staging buffer.
    pub(crate) fn new(ctx: &'c Context, parts: &[&[u8]]) -> Result<Self> {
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
            .ok_or_else(|| super::unsupported(ctx, "staging memory is not host-visible"))?;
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
    pub(crate) unsafe fn copy_to_buffer(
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
    pub(crate) unsafe fn copy_to_image(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        k: usize,
        img: &Image,
    ) {
        let region = color_copy(self.offsets[k], img.extent);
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
