//! Counting each lumel's depth-tested pixels, behind one interface: on the device
//! (`--reduce gpu`: each tile's index image copied into a device buffer and counted by
//! `glsl/count.comp`, all tiles and the accumulation in one submission) or on the host
//! (`--reduce readback`, the 2007 method: every tile copied back, counted on the CPU,
//! the counts uploaded for the accumulation).

use super::accumulation::Accumulation;
use super::light_pass::LightPass;
use super::plan::Frame;
use super::timer::{DevicePhase, Timer};
use super::Reduce;
use crate::error::Result;
use crate::gpu::commands::{copy_frame, global_barrier, host_barrier, OneShot};
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::pipelines::{compute_pipeline, pipeline_layout};
use crate::gpu::push::CountPush;
use crate::gpu::resources::{Buffer, Pipeline, PipelineLayout};
use crate::gpu::{shaders, unsupported, Context};
use crate::progress::ms_since;
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::time::Instant;

/// A direction's colour weight and how its sky counts (see `Accumulation::record`).
pub(super) type Weight = ([f32; 3], crate::scene::lighting::Measure);

/// What the reduction of the directions so far moved and spent.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Tally {
    /// Framebuffer pixels counted.
    pub(super) pixels: u64,
    /// Bytes copied from the device to the host.
    pub(super) bytes_read_back: u64,
    /// Host milliseconds spent counting.
    pub(super) host_ms: f64,
}

/// The stages one direction goes through, borrowed for its reduction.
pub(super) struct Stages<'a, 'c> {
    pub(super) ctx: &'c Context,
    pub(super) shots: &'a OneShot<'c>,
    pub(super) timer: &'a mut Timer<'c>,
    pub(super) light: &'a LightPass<'c>,
    pub(super) accumulation: &'a Accumulation<'c>,
    /// Lumels in the lightmap.
    pub(super) lumels: u32,
}

/// Where pixels are counted.
pub(super) enum Reduction<'c> {
    /// `--reduce gpu`.
    OnDevice(OnDevice<'c>),
    /// `--reduce readback`.
    Readback(Readback<'c>),
}

impl<'c> Reduction<'c> {
    /// The reduction `reduce` for `framebuffer`-sized tiles and `lumels` lumels, counting
    /// into `counts`.
    pub(super) fn new(
        ctx: &'c Context,
        reduce: Reduce,
        framebuffer: [u32; 2],
        lumels: usize,
        counts: &Buffer,
    ) -> Result<Self> {
        let frame_bytes = framebuffer[0] as u64 * framebuffer[1] as u64 * 4;
        Ok(match reduce {
            Reduce::Gpu => Reduction::OnDevice(OnDevice::new(ctx, frame_bytes, counts)?),
            Reduce::Readback => Reduction::Readback(Readback::new(ctx, frame_bytes, lumels)?),
        })
    }

    /// Draws every frame of one light (a direction's tiles and passes, or a lamp's cube
    /// faces), counts their pixels together and accumulates the light with colour
    /// `weight`.
    pub(super) fn light(
        &mut self,
        s: &mut Stages<'_, 'c>,
        frames: &[Frame],
        weight: Weight,
        tally: &mut Tally,
    ) -> Result<()> {
        match self {
            Reduction::OnDevice(r) => r.light(s, frames, weight, tally),
            Reduction::Readback(r) => r.light(s, frames, weight, tally),
        }
    }
}

/// The count shader and the device-local copy of a tile's index image it reads.
pub(super) struct OnDevice<'c> {
    // Measured on lavapipe (hills, 256², normal, 4–5 runs of `lumel profile
    // scenes/hills.ini --runs 5 --backends gpu,readback`): the evaluate phase was
    // 135–158 ms with the count shader reading the storage image (atomics or not: with
    // its atomics removed it was the same), 85–98 ms with plain loads from this buffer
    // after a device-side copy; the host's count is 53–58.
    frame: Buffer<'c>,
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    pipeline: Pipeline<'c>,
}

impl<'c> OnDevice<'c> {
    fn new(ctx: &'c Context, frame_bytes: u64, counts: &Buffer) -> Result<Self> {
        let frame = Buffer::new(
            ctx,
            "index frame (device)",
            frame_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let stage = vk::ShaderStageFlags::COMPUTE;
        let set = DescriptorSet::new(ctx, &[(vk::DescriptorType::STORAGE_BUFFER, stage); 2])?;
        set.write_storage_buffers(ctx, 0, &[&frame, counts]);
        let layout = pipeline_layout::<CountPush>(ctx, &set.layout, stage)?;
        let pipeline = compute_pipeline(ctx, &shaders::COUNT, &layout)?;
        Ok(OnDevice {
            frame,
            set,
            layout,
            pipeline,
        })
    }

    fn light(
        &self,
        s: &mut Stages<'_, 'c>,
        frames: &[Frame],
        weight: Weight,
        tally: &mut Tally,
    ) -> Result<()> {
        let (ctx, light, acc, lumels) = (s.ctx, s.light, s.accumulation, s.lumels);
        s.timer.submit(ctx, s.shots, |c, timer| {
            // SAFETY: recording state.
            unsafe { global_barrier(&ctx.device, c) };
            for frame in frames {
                let ext = timer.span(ctx, c, DevicePhase::Render, || {
                    // SAFETY: recording outside a render pass; the barrier before the
                    // loop and the pass's external dependency order earlier readers.
                    unsafe { light.record(ctx, c, frame) }
                });
                tally.pixels += ext[0] as u64 * ext[1] as u64;
                timer.span(ctx, c, DevicePhase::Evaluate, || {
                    // SAFETY: the render pass left the image in GENERAL; the copy fits
                    // the buffer (tile ≤ framebuffer) and the barrier makes it visible
                    // to the count shader.
                    unsafe { self.count(ctx, c, light.color.image, frame.offset, ext, lumels) }
                });
            }
            // SAFETY: recording state.
            unsafe { global_barrier(&ctx.device, c) };
            timer.span(ctx, c, DevicePhase::Evaluate, || {
                // SAFETY: the counts are complete and visible (barrier above).
                unsafe { acc.record(ctx, c, weight.0, weight.1) }
            });
        })?;
        Ok(())
    }

    /// # Safety
    /// `c` is recording outside a render pass; `image` is in GENERAL and holds `ext`
    /// pixels from `offset`.
    unsafe fn count(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        image: vk::Image,
        offset: [u32; 2],
        ext: [u32; 2],
        lumels: u32,
    ) {
        let dev = &ctx.device;
        let push = CountPush {
            extent: ext,
            lumels,
        };
        // SAFETY: per the function's contract.
        unsafe {
            copy_frame(dev, c, image, self.frame.buffer, offset, ext);
            global_barrier(dev, c);
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.pipeline.raw);
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::COMPUTE,
                self.layout.raw,
                0,
                &[self.set.raw],
                &[],
            );
            dev.cmd_push_constants(
                c,
                self.layout.raw,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&push),
            );
            // count.comp: 64 invocations a group, 16 pixels each, one row.
            dev.cmd_dispatch(c, ext[0].div_ceil(16 * 64), ext[1], 1);
        }
    }
}

/// A host buffer for one tile's index image, the host's counts and their upload.
pub(super) struct Readback<'c> {
    frame: Buffer<'c>,
    upload: Buffer<'c>,
    counts: Vec<u32>,
}

impl<'c> Readback<'c> {
    fn new(ctx: &'c Context, frame_bytes: u64, lumels: usize) -> Result<Self> {
        Ok(Readback {
            frame: Buffer::new(
                ctx,
                "frame readback",
                frame_bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            upload: Buffer::new(
                ctx,
                "counts upload",
                (lumels * 4) as u64,
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
            )?,
            counts: vec![0; lumels],
        })
    }

    fn light(
        &mut self,
        s: &mut Stages<'_, 'c>,
        frames: &[Frame],
        weight: Weight,
        tally: &mut Tally,
    ) -> Result<()> {
        for frame in frames {
            let ext = self.read_frame(s, frame)?;
            let n = ext[0] as usize * ext[1] as usize;
            tally.pixels += n as u64;
            tally.bytes_read_back += n as u64 * 4;
            let t = Instant::now();
            self.count(s.ctx, n)?;
            tally.host_ms += ms_since(t);
        }
        self.upload_and_accumulate(s, weight)
    }

    /// Draws one frame and copies its index image to the host; returns its extent.
    fn read_frame(&self, s: &mut Stages<'_, 'c>, frame: &Frame) -> Result<[u32; 2]> {
        let (ctx, light) = (s.ctx, s.light);
        let mut ext = [0, 0];
        s.timer.submit(ctx, s.shots, |c, timer| {
            // SAFETY: recording state.
            unsafe { global_barrier(&ctx.device, c) };
            ext = timer.span(ctx, c, DevicePhase::Render, || {
                // SAFETY: outside a render pass; ordered after earlier readers.
                unsafe { light.record(ctx, c, frame) }
            });
            timer.span(ctx, c, DevicePhase::Transfer, || {
                // SAFETY: the index image is in GENERAL after the render pass; the
                // region fits the buffer (tile ≤ framebuffer).
                unsafe {
                    copy_frame(
                        &ctx.device,
                        c,
                        light.color.image,
                        self.frame.buffer,
                        frame.offset,
                        ext,
                    );
                    host_barrier(&ctx.device, c);
                }
            });
        })?;
        Ok(ext)
    }

    /// Adds the first `n` pixels of the read-back frame to the host's counts.
    fn count(&mut self, ctx: &Context, n: usize) -> Result<()> {
        let bytes = self
            .frame
            .mapped()
            .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
        let lumels = self.counts.len();
        for px in bytes[..n * 4].chunks_exact(4) {
            let index = u32::from_ne_bytes([px[0], px[1], px[2], px[3]]) as usize;
            if index != 0 && index <= lumels {
                self.counts[index - 1] += 1;
            }
        }
        Ok(())
    }

    /// Uploads the host's counts (then zeroes them) and accumulates with `weight`.
    fn upload_and_accumulate(&mut self, s: &mut Stages<'_, 'c>, weight: Weight) -> Result<()> {
        let ctx = s.ctx;
        self.upload
            .mapped_mut()
            .ok_or_else(|| unsupported(ctx, "upload memory is not host-visible"))?
            .copy_from_slice(bytemuck::cast_slice(&self.counts));
        self.counts.iter_mut().for_each(|c| *c = 0);
        let (upload, acc) = (&self.upload, s.accumulation);
        s.timer.submit(ctx, s.shots, |c, timer| {
            // SAFETY: recording state; the upload buffer was written by the host before
            // the submission.
            unsafe { global_barrier(&ctx.device, c) };
            timer.span(ctx, c, DevicePhase::Transfer, || {
                let region = vk::BufferCopy {
                    src_offset: 0,
                    dst_offset: 0,
                    size: upload.size,
                };
                // SAFETY: both buffers hold `size` bytes.
                unsafe {
                    ctx.device
                        .cmd_copy_buffer(c, upload.buffer, acc.counts.buffer, &[region])
                };
            });
            // SAFETY: recording state.
            unsafe { global_barrier(&ctx.device, c) };
            timer.span(ctx, c, DevicePhase::Evaluate, || {
                // SAFETY: the counts are in place and visible.
                unsafe { acc.record(ctx, c, weight.0, weight.1) }
            });
        })?;
        Ok(())
    }
}
