//! Counts to light (`glsl/accumulate.comp`, docs/lumels.md's ratio estimator): the per-lumel
//! counts the reduction fills, the all-fragment counts the light pass fills, each
//! direction's facing fractions from the host, and the three light planes, read back
//! once at the end.

use super::timer::{DevicePhase, Timer};
use crate::cpu::lamps::lamp_unshadowed;
use crate::cpu::objects::texel_average;
use crate::cpu::sky::Measure;
use crate::error::Result;
use crate::geometry::objects::ground::wholly_buried;
use crate::geometry::objects::texels::{NormalShares, TexelGroups};
use crate::geometry::objects::ObjectAtlas;
use crate::geometry::terrain::{PatchFacets, Terrain};
use crate::gpu::commands::{global_barrier, host_barrier, workgroups, OneShot};
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::pipelines::{compute_pipeline, pipeline_layout};
use crate::gpu::push::AccumulatePush;
use crate::gpu::resources::{Buffer, Pipeline, PipelineLayout};
use crate::gpu::staging::Staging;
use crate::gpu::{shaders, unsupported, Context};
use crate::scene::lighting::Lamp;
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use rayon::prelude::*;

/// The accumulation stage's buffers and pipeline.
pub(super) struct Accumulation<'c> {
    /// Depth-tested pixels per lumel, filled by the reduction.
    pub(super) counts: Buffer<'c>,
    /// Every fragment per lumel, filled by the light pass.
    pub(super) all_counts: Buffer<'c>,
    facing: Buffer<'c>,
    /// The light planes, red, green, blue (the device's horizon sky adds to them too).
    pub(super) light: [Buffer<'c>; 3],
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    pipeline: Pipeline<'c>,
    /// Each atlas texel's [chart, charts + instance] (16 bytes without an atlas).
    _groups: Buffer<'c>,
    /// Each lumel's exposed share and texel's above the ground: the wholly exposed
    /// lend their counts to neighbours without pixels.
    _lenders: Buffer<'c>,
    /// Each group's [visible, all] counts of the direction, cleared with the counts.
    group_counts: Buffer<'c>,
    group_pipeline: Pipeline<'c>,
    facets: PatchFacets,
    size: [u32; 2],
    /// The lumel indices the facing is written and light accumulated for: the
    /// region's rows (`--region`, `--tiles`), else all. A part's cost so shrinks
    /// with its rows here too, not only in the light pass.
    lumel_range: std::ops::Range<u32>,
    /// With objects on: the atlas, whose texels follow the terrain's lumels in every
    /// buffer (docs/objects.md).
    objects: Option<ObjectAtlas>,
    /// Its mapped texels' normals, for a direction's facing terms.
    normals: NormalShares,
    /// The atlas texels that face the direction (atlas indices, ascending), written by
    /// the host with the facing terms: the texel dispatches run over these alone.
    /// Measured on the forest with objects at `draft` (923 × 820 texels, 256 000
    /// mapped): a dispatch over every texel cost lavapipe about 25 ms a direction even
    /// where all but the facing ones return at once, most of the object texels'
    /// evaluate phase (`lumel bake scenes/forest.ini --objects --stats`).
    facing_texels: Buffer<'c>,
    /// How many of them the current direction has.
    facing_count: u32,
}

impl<'c> Accumulation<'c> {
    /// Buffers for a `size` lightmap over `terrain`, cleared on the device; light is
    /// accumulated for the lumels of `rows` only. `shares`: each lumel's exposed share
    /// (SPEC §2) where meshes cover some, and each texel's above the ground: only the
    /// wholly exposed lend their counts.
    pub(super) fn new(
        ctx: &'c Context,
        shots: &OneShot,
        terrain: &Terrain,
        size: [u32; 2],
        rows: std::ops::Range<u32>,
        objects: Option<ObjectAtlas>,
        shares: [Option<&[f32]>; 2],
    ) -> Result<Self> {
        let texels = objects.as_ref().map_or(0, |a| a.texel_count() as u64);
        let lumels = size[0] as u64 * size[1] as u64 + texels;
        // One buffer per colour channel: each stays within maxStorageBufferRange (at
        // least 128 MiB by the spec, so 4096² lumels fit everywhere).
        let plane_bytes = lumels * 4;
        if plane_bytes > ctx.info.max_storage_buffer_range as u64 {
            return Err(unsupported(
                ctx,
                &format!(
                    "{}x{} lumels need {plane_bytes}-byte storage buffers; maxStorageBufferRange is {}",
                    size[0], size[1], ctx.info.max_storage_buffer_range
                ),
            ));
        }
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let device_sized = |name: &str, bytes: u64, usage| {
            Buffer::new(ctx, name, bytes, usage, MemoryLocation::GpuOnly)
        };
        let device = |name: &str, usage| device_sized(name, plane_bytes, usage);
        let counts = device("counts", storage)?;
        let all_counts = device("all-fragment counts", storage)?;
        // Each direction's facing fractions, written by the host before its submission.
        let facing = Buffer::new(
            ctx,
            "facing fractions",
            plane_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let light_usage = storage | vk::BufferUsageFlags::TRANSFER_SRC;
        let light = [
            device("light red", light_usage)?,
            device("light green", light_usage)?,
            device("light blue", light_usage)?,
        ];
        let groups = objects.as_ref().map(|a| {
            let rects: Vec<[u32; 4]> = a.instances.iter().map(|i| i.rect).collect();
            TexelGroups::new(a.size, |t| a.texels.is_mapped(t), &rects)
        });
        // Vulkan has no empty buffers: 16 bytes without an atlas.
        let group_bytes = groups
            .as_ref()
            .map_or(16, |g| (g.of.len() as u64 * 8).max(16));
        let group_counts_bytes = groups
            .as_ref()
            .map_or(16, |g| (g.groups as u64 * 8).max(16));
        let groups_buffer = device_sized("texel groups", group_bytes, storage)?;
        let mapped = objects.as_ref().map_or(0, |a| a.mapped_count() as u64);
        let facing_texels = Buffer::new(
            ctx,
            "facing texels",
            (mapped * 4).max(16),
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let group_counts = device_sized("texel group counts", group_counts_bytes, storage)?;
        let lenders = device("exposed shares", storage)?;
        let share = |s: Option<&[f32]>, n: u64| -> Vec<f32> {
            (0..n as usize)
                .map(|i| s.and_then(|s| s.get(i)).copied().unwrap_or(1.0))
                .collect()
        };
        let mut lends = share(shares[0], size[0] as u64 * size[1] as u64);
        lends.extend(share(shares[1], texels));
        let staging = Staging::new(ctx, &[bytemuck::cast_slice(&lends)])?;
        shots.run(ctx, |c| {
            // SAFETY: recording, outside a render pass; the lenders fit the buffer.
            unsafe {
                staging.copy_to_buffer(&ctx.device, c, 0, &lenders);
                global_barrier(&ctx.device, c);
            }
        })?;
        if let Some(g) = &groups {
            let part: &[u8] = bytemuck::cast_slice(&g.of);
            let staging = Staging::new(ctx, &[part])?;
            shots.run(ctx, |c| {
                // SAFETY: recording, outside a render pass; the part fits the buffer.
                unsafe {
                    staging.copy_to_buffer(&ctx.device, c, 0, &groups_buffer);
                    global_barrier(&ctx.device, c);
                }
            })?;
        }
        let stage = vk::ShaderStageFlags::COMPUTE;
        // counts, all-fragment counts, facing fractions, light red, green, blue, the
        // texels' groups, the groups' counts, the texels facing the direction and the
        // exposed shares.
        let set = DescriptorSet::new(ctx, &[(vk::DescriptorType::STORAGE_BUFFER, stage); 10])?;
        set.write_storage_buffers(
            ctx,
            0,
            &[
                &counts,
                &all_counts,
                &facing,
                &light[0],
                &light[1],
                &light[2],
                &groups_buffer,
                &group_counts,
                &facing_texels,
                &lenders,
            ],
        );
        let layout = pipeline_layout::<AccumulatePush>(ctx, &set.layout, stage)?;
        let pipeline = compute_pipeline(ctx, &shaders::ACCUMULATE, &layout)?;
        let group_pipeline = compute_pipeline(ctx, &shaders::TEXEL_GROUPS, &layout)?;
        let lumel_range = rows.start * size[0]..rows.end * size[0];
        let mut this = Accumulation {
            counts,
            all_counts,
            facing,
            light,
            set,
            layout,
            pipeline,
            _groups: groups_buffer,
            _lenders: lenders,
            group_counts,
            group_pipeline,
            facets: PatchFacets::new(terrain, size[0], size[1]),
            size,
            lumel_range,
            normals: objects
                .as_ref()
                .map(|a| above_ground_shares(terrain, a))
                .unwrap_or_default(),
            objects,
            facing_texels,
            facing_count: 0,
        };
        // The atlas's unmapped texels face nothing, in every direction.
        this.write_texel_facing(ctx, |_, _| 0.0)?;
        shots.run(ctx, |c| {
            // SAFETY: recording, outside a render pass; the buffers are live.
            unsafe {
                this.clear(ctx, c);
                for b in &this.light {
                    ctx.device
                        .cmd_fill_buffer(c, b.buffer, 0, vk::WHOLE_SIZE, 0);
                }
                global_barrier(&ctx.device, c);
            }
        })?;
        Ok(this)
    }

    fn lumels(&self) -> u32 {
        self.size[0] * self.size[1]
    }

    /// The atlas's texels in every buffer: after the terrain's lumels.
    fn texel_range(&self) -> Option<std::ops::Range<u32>> {
        let a = self.objects.as_ref()?;
        Some(self.lumels()..self.lumels() + a.texel_count() as u32)
    }

    /// Writes the mapped texels' facing terms toward `s` (the unmapped ones stay 0:
    /// zeroed with the buffer, and a lamp's writes give them 0).
    fn write_mapped_facing(&mut self, ctx: &Context, s: Vec3) -> Result<()> {
        let Some(range) = self.texel_range() else {
            return Ok(());
        };
        let normals = &self.normals;
        let values: Vec<f32> = (0..normals.texels.len())
            .into_par_iter()
            .map(|k| normals.facing(k, s))
            .collect();
        let (_, bytes) = facing_in_range(ctx, &mut self.facing, &range)?;
        let mut facing = Vec::new();
        for (&t, v) in normals.texels.iter().zip(values) {
            bytes[t as usize * 4..][..4].copy_from_slice(&v.to_ne_bytes());
            if v > 0.0 {
                facing.push(t);
            }
        }
        self.write_facing_texels(ctx, &facing)
    }

    /// Writes the atlas texels `facing` the current direction (ascending, mapped ones
    /// only: the buffer holds every mapped texel) for the texel dispatches.
    fn write_facing_texels(&mut self, ctx: &Context, facing: &[u32]) -> Result<()> {
        let bytes = self
            .facing_texels
            .mapped_mut()
            .ok_or_else(|| unsupported(ctx, "upload memory is not host-visible"))?;
        bytes[..facing.len() * 4].copy_from_slice(bytemuck::cast_slice(facing));
        self.facing_count = facing.len() as u32;
        Ok(())
    }

    /// Writes every texel's facing term `g(atlas, texel)` (piece-area-weighted, exact
    /// from the triangles for a direction; from the pieces' centroids for a lamp).
    fn write_texel_facing(
        &mut self,
        ctx: &Context,
        g: impl Fn(&ObjectAtlas, usize) -> f32 + Sync,
    ) -> Result<()> {
        let (Some(range), Some(atlas)) = (self.texel_range(), self.objects.as_ref()) else {
            return Ok(());
        };
        let values: Vec<f32> = (0..range.len())
            .into_par_iter()
            .map(|t| g(atlas, t))
            .collect();
        let (_, bytes) = facing_in_range(ctx, &mut self.facing, &range)?;
        for (out, v) in bytes.chunks_exact_mut(4).zip(&values) {
            out.copy_from_slice(&v.to_ne_bytes());
        }
        // An unmapped texel's weighted term is 0, so only mapped ones can face.
        let facing: Vec<u32> = (0..values.len() as u32)
            .filter(|&t| values[t as usize] > 0.0)
            .collect();
        self.write_facing_texels(ctx, &facing)
    }

    /// Writes each accumulated lumel's [`PatchFacets::facing`] toward `s` for the next
    /// direction, by the direction's measure (for the sky-view factor, the patch's
    /// share that faces `s`: times the lit fraction, the share that sees it).
    pub(super) fn write_facing(&mut self, ctx: &Context, s: Vec3, m: Measure) -> Result<()> {
        self.write_mapped_facing(ctx, s)?;
        let (first, bytes) = facing_in_range(ctx, &mut self.facing, &self.lumel_range)?;
        let facets = &self.facets;
        // Each lumel's value from its own index: parallel and the same bytes.
        bytes
            .par_chunks_exact_mut(4)
            .enumerate()
            .for_each(|(k, out)| {
                out.copy_from_slice(&facets.facing(first + k, s, m).to_ne_bytes())
            });
        Ok(())
    }

    /// Writes every lumel's unshadowed lamp term, the patch average of
    /// max(0, N·l)·r²/(r² + d²) (8×8 stratified samples weighted by the surface area
    /// they stand for, as the cpu samples): the G of the ratio estimator for a lamp.
    pub(super) fn write_lamp_facing(
        &mut self,
        ctx: &Context,
        t: &Terrain,
        lamp: &Lamp,
    ) -> Result<()> {
        // Measured on village-night at 256², `high`, against the cpu `reference`: p99
        // |Δ| 0.0103 with 4×4 samples, 0.0082 with 8×8, 0.0055 with 16×16 (twice the
        // cube-map resolution instead: 0.0085): G's sampling, not the raster, set the
        // error. 8×8 costs about 0.3 s of host time for six lamps (`lumel profile
        // scenes/village-night.ini --sweep quality=high`).
        const M: u32 = 8;
        // A texel's G from the same M×M grid over its pieces (above the ground), as the
        // cpu baker samples it: taken at the pieces' centroids it missed the falloff's
        // curvature across a wall's texel beside a lamp (village-night at 64², `high`,
        // the lamps alone: the texels' errors did not shrink with finer cube maps).
        self.write_texel_facing(ctx, |a, k| {
            let w = a.size[0] as usize;
            let corner = glam::Vec2::new((k % w) as f32, (k / w) as f32);
            let g = texel_average(t, &a.triangles, a.texels.of(k), corner, M, |p, n, _| {
                [lamp_unshadowed(lamp, p, n) as f32; 3]
            });
            g[0]
        })?;
        let [w, h] = self.size;
        let (su, sv) = (t.sx / w as f32, t.sz / h as f32);
        let (first, bytes) = facing_in_range(ctx, &mut self.facing, &self.lumel_range)?;
        // Measured (village-night, 100 lamps, 256², normal; `bash benches/sweeps.sh
        // lamps`): 8.0 s of a 10.1 s bake in this loop on one thread; each lumel from
        // its own index, so parallel gives the same bytes.
        bytes
            .par_chunks_exact_mut(4)
            .enumerate()
            .for_each(|(k, out)| {
                let k = (first + k) as u32;
                let (u, v) = ((k % w) as f32, (k / w) as f32);
                let (mut acc, mut weight) = (0.0f64, 0.0f64);
                for b in 0..M {
                    for a in 0..M {
                        let x = (u + (a as f32 + 0.5) / M as f32) * su;
                        let z = (v + (b as f32 + 0.5) / M as f32) * sv;
                        t.for_each_piece(x, z, |sp, share| {
                            let wgt = share as f64 / sp.normal.y as f64;
                            weight += wgt;
                            let to = lamp.position - sp.position;
                            let d2 = to.length_squared();
                            if d2 > 0.0 {
                                let c = sp.normal.dot(to / d2.sqrt()).max(0.0);
                                acc += (c * lamp.falloff(d2)) as f64 * wgt;
                            }
                        });
                    }
                }
                out.copy_from_slice(&((acc / weight) as f32).to_ne_bytes());
            });
        Ok(())
    }

    /// Records one direction's accumulation with colour `weight` (counted by
    /// `measure`), then clears both counts for the next direction.
    ///
    /// # Safety
    /// `c` is recording outside a render pass; the counts are complete and visible.
    pub(super) unsafe fn record(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        weight: [f32; 3],
        measure: Measure,
    ) {
        let dev = &ctx.device;
        let reach = match measure {
            Measure::Cosine => 1,
            Measure::SolidAngle => 4,
        };
        let r = &self.lumel_range;
        let terrain = AccumulatePush {
            weight: [weight[0], weight[1], weight[2], 0.0],
            lumels: self.lumels(),
            width: self.size[0],
            first: r.start,
            count: r.end - r.start,
            reach,
            base: 0,
            groups: 0,
        };
        // The atlas as a grid of its own, after the terrain's lumels; a texel without
        // pixels in its 3×3 neighbourhood falls back to its chart, then its instance
        // (accumulate.comp).
        let texels = self.objects.as_ref().map(|a| AccumulatePush {
            groups: 1,
            lumels: a.texel_count() as u32,
            width: a.size[0],
            first: self.lumels(),
            count: self.facing_count,
            base: self.lumels(),
            ..terrain
        });
        // SAFETY: per the function's contract; handles live.
        unsafe {
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::COMPUTE,
                self.layout.raw,
                0,
                &[self.set.raw],
                &[],
            );
            // An atlas without texels (objects on, no mesh to light), or none facing the
            // direction, dispatches nothing.
            let texels = texels.filter(|p| p.count > 0);
            if let Some(push) = texels {
                dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.group_pipeline.raw);
                self.dispatch(ctx, c, &push);
                global_barrier(dev, c);
            }
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.pipeline.raw);
            for push in std::iter::once(terrain)
                .filter(|p| p.count > 0)
                .chain(texels)
            {
                self.dispatch(ctx, c, &push);
            }
            // The shader reads neighbours' counts, so they are cleared after it.
            global_barrier(dev, c);
            self.clear(ctx, c);
        }
    }

    /// Pushes `push` and dispatches the bound pipeline over its `count` lumels.
    ///
    /// # Safety
    /// `c` is recording outside a render pass, with one of this stage's pipelines and
    /// its set bound.
    unsafe fn dispatch(&self, ctx: &Context, c: vk::CommandBuffer, push: &AccumulatePush) {
        let (gx, gy) = workgroups(push.count, 256);
        // SAFETY: per the function's contract.
        unsafe {
            ctx.device.cmd_push_constants(
                c,
                self.layout.raw,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(push),
            );
            ctx.device.cmd_dispatch(c, gx, gy, 1);
        }
    }

    /// # Safety
    /// `c` is recording outside a render pass.
    unsafe fn clear(&self, ctx: &Context, c: vk::CommandBuffer) {
        for b in [&self.counts, &self.all_counts, &self.group_counts] {
            // SAFETY: per the function's contract.
            unsafe {
                ctx.device
                    .cmd_fill_buffer(c, b.buffer, 0, vk::WHOLE_SIZE, 0)
            };
        }
    }

    /// The one readback of the finished light: interleaved RGB with `flat` added, the
    /// terrain's lumels and the atlas's texels (empty without objects), and the bytes
    /// it copied.
    pub(super) fn read_back(
        &self,
        ctx: &Context,
        shots: &OneShot,
        timer: &mut Timer,
        flat: [f32; 3],
    ) -> Result<ReadBack> {
        let lumels = self.lumels() as usize + self.texel_range().map_or(0, |r| r.len());
        let plane_bytes = lumels as u64 * 4;
        let result = Buffer::new(
            ctx,
            "lightmap readback",
            plane_bytes * 3,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        timer.submit(ctx, shots, |c, timer| {
            // SAFETY: recording state; buffers live and large enough.
            unsafe { global_barrier(&ctx.device, c) };
            timer.span(ctx, c, DevicePhase::Transfer, || {
                for (k, b) in self.light.iter().enumerate() {
                    let region = vk::BufferCopy {
                        src_offset: 0,
                        dst_offset: k as u64 * plane_bytes,
                        size: plane_bytes,
                    };
                    // SAFETY: as above.
                    unsafe {
                        ctx.device
                            .cmd_copy_buffer(c, b.buffer, result.buffer, &[region])
                    };
                }
            });
            // SAFETY: as above.
            unsafe { host_barrier(&ctx.device, c) };
        })?;
        let raw = result
            .mapped()
            .ok_or_else(|| unsupported(ctx, "readback memory is not host-visible"))?;
        // Planar red, green, blue → interleaved RGB.
        let plane = |k: usize, i: usize| {
            let o = k * lumels * 4 + i * 4;
            f32::from_ne_bytes([raw[o], raw[o + 1], raw[o + 2], raw[o + 3]]) + flat[k]
        };
        let mut data: Vec<[f32; 3]> = (0..lumels)
            .map(|i| [plane(0, i), plane(1, i), plane(2, i)])
            .collect();
        let texels = data.split_off(self.lumels() as usize);
        Ok((data, texels, plane_bytes * 3))
    }
}

/// What the read-back brings: the terrain's lumels, the atlas's texels (empty without
/// objects), the bytes copied.
pub(super) type ReadBack = (Vec<[f32; 3]>, Vec<[f32; 3]>, u64);

/// The mapped facing bytes of the lumels in `range`, with the first one's index.
fn facing_in_range<'a>(
    ctx: &Context,
    facing: &'a mut Buffer<'_>,
    range: &std::ops::Range<u32>,
) -> Result<(usize, &'a mut [u8])> {
    let r = range.start as usize..range.end as usize;
    let bytes = facing
        .mapped_mut()
        .ok_or_else(|| unsupported(ctx, "upload memory is not host-visible"))?;
    Ok((r.start, &mut bytes[r.start * 4..r.end * 4]))
}

/// The atlas's normal shares, without the texels wholly under the ground (the cpu's
/// `exposed` share 0, which it leaves dark: [`wholly_buried`]). Such a texel is a sliver that no pixel
/// falls on, so the count's fallback would light it by its neighbours' lit fraction:
/// on the forest's first 40 placements at 64², `high`, the sun alone, six of them held
/// 0.06–0.89 against the cpu's 0, most of the texels' mean |Δ| of 0.00073.
fn above_ground_shares(terrain: &Terrain, a: &ObjectAtlas) -> NormalShares {
    let w = a.size[0] as usize;
    let up: Vec<bool> = (0..a.texel_count())
        .into_par_iter()
        .map(|t| {
            let pieces = a.texels.of(t);
            let corner = glam::Vec2::new((t % w) as f32, (t / w) as f32);
            pieces.is_empty() || !wholly_buried(terrain, &a.triangles, pieces, corner)
        })
        .collect();
    NormalShares::new(&a.texels, &a.triangles, |t| up[t])
}
