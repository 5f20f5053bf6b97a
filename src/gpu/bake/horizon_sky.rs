//! The terrain's sky on the device (docs/lumels.md, "The sky on the device"): the cpu
//! baker's horizon estimator — its sectors, rotations, lattice and refinement
//! (src/cpu/adaptive.rs's `HorizonField`, src/cpu/sky.rs) — as two compute shaders over
//! bands of lumel rows: `glsl/horizons.comp` walks every sky-lattice point's horizons
//! over the max-mip pyramid of the heightmap, `glsl/horizon_cells.comp` integrates them
//! per coarse cell and stratum in closed form (under an image sky from the sectors'
//! moments) and adds the sky's light to the same light planes the counts accumulate
//! into. Texel mapping keeps the suns and lamps; no sky direction is rasterised.
//!
//! The lattice's origins and rotations are the cpu's own (computed on the host, a
//! point each); the strata's jitter and the refined strata's rotations are its
//! SplitMix64 hashes, on 32-bit words in the shader.

use crate::cpu::adaptive::lattice_point;
use crate::cpu::maxmip::MaxMip;
use crate::cpu::sky::{HorizonSky, Measure};
use crate::error::Result;
use crate::geometry::terrain::Terrain;
use crate::gpu::commands::{global_barrier, host_barrier, workgroups, OneShot};
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::pipelines::{compute_pipeline, pipeline_layout};
use crate::gpu::push::HorizonPush;
use crate::gpu::resources::{Buffer, Pipeline, PipelineLayout};
use crate::gpu::staging::Staging;
use crate::gpu::{shaders, unsupported, Context};
use ash::vk;
use gpu_allocator::MemoryLocation;
use rayon::prelude::*;

/// The sky a bake takes from horizons on the device: the cpu's [`HorizonSky`] (its
/// sectors, rotations, refinement and, under an image sky, moments) on the cpu's sky
/// lattice, and the sky's colour.
pub struct SkyByHorizons {
    /// The sectors, rotations, measure, refinement and moments.
    pub sky: HorizonSky,
    /// Coarse cells along a lumel's x and z sides (the cpu's sky grid's C times its
    /// stretch).
    pub coarse: [u32; 2],
    /// Strata along a coarse cell's side (the cpu's sky grid's F).
    pub fine: u32,
    /// The sky's colour ([1, 1, 1] under an image sky, whose moments carry it).
    pub ambient: [f32; 3],
}

/// The most bytes one band's buffers take (its horizons, cells and refined strata):
/// bands of lumel rows keep each within every device's storage-buffer range (128 MiB
/// at least).
const BAND_BYTES: u64 = 64 << 20;

/// The most refined walks one round of `horizon_walks.comp` makes (4 bytes each).
const ROUND_WALKS: u64 = 4 << 20;

/// The shaders in the order a band runs them.
const SHADERS: [&shaders::Source; 6] = [
    &shaders::HORIZONS,
    &shaders::HORIZON_SUMS,
    &shaders::HORIZON_CELLS,
    &shaders::HORIZON_WALKS,
    &shaders::HORIZON_STRATA,
    &shaders::HORIZON_LUMELS,
];

/// The buffers, the descriptor set and the pipelines of the device's horizon sky.
pub(super) struct HorizonStage<'c> {
    /// Every buffer the set points at but the count (kept alive).
    _buffers: Vec<Buffer<'c>>,
    /// How many cells a band refined, read by the host between its submissions.
    refined_count: Buffer<'c>,
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    /// [`SHADERS`]' pipelines.
    pipelines: Vec<Pipeline<'c>>,
    /// The push constants every band shares.
    push: HorizonPush,
    /// The lumel rows the sky is added to.
    rows: std::ops::Range<u32>,
    /// Lumel rows a band.
    band: u32,
    /// Refined cells a round of refined walks.
    round: u32,
}

/// What the shaders index by, for a lightmap `size` wide with coarse cells `[cx, cz]` a
/// lumel, F strata a side and n sectors: per lumel row, the horizons' and the cells'
/// bytes.
fn row_bytes(width: u32, [cx, cz]: [u32; 2], f: u32, n: u32) -> u64 {
    let lw = (width * cx + 1) as u64;
    let cells = (width * cx * cz) as u64;
    cz as u64 * lw * (n as u64 * 4 + 48) + cells * (16 + 4 + 4 + (f * f) as u64 * 16)
}

impl<'c> HorizonStage<'c> {
    /// Uploads `terrain`, its max-mip pyramid, the sky's sectors and moments and the
    /// lattice of the lumel `rows` of a `size` lightmap; the shaders add to `light`.
    pub(super) fn new(
        ctx: &'c Context,
        shots: &OneShot,
        terrain: &Terrain,
        sky: &SkyByHorizons,
        size: [u32; 2],
        rows: std::ops::Range<u32>,
        light: &[Buffer<'c>; 3],
    ) -> Result<Self> {
        let hs = &sky.sky;
        let n = hs.n as u32;
        let [cx, cz] = sky.coarse.map(|c| c.max(1));
        let f = sky.fine.max(1);
        let lw = size[0] * cx + 1;
        let mip = MaxMip::build(terrain);
        let (maxima, levels) = mip.levels();
        let lattice = lattice(terrain, size, [cx, cz], lw, &rows);
        let (elev, moments) = hs
            .radiance_table()
            .map_or((0, vec![0.0f32; 4]), |t| t.flat());
        let sectors: Vec<[f32; 2]> = hs.sectors.iter().map(|&(c, s)| [c, s]).collect();
        let per_row = row_bytes(size[0], [cx, cz], f, n);
        let band = ((BAND_BYTES / per_row.max(1)) as u32).clamp(1, rows.len().max(1) as u32);
        let cells = (band * cz * size[0] * cx) as u64;
        let round = (ROUND_WALKS / (f * f * n) as u64).clamp(1, cells) as u32;
        let parts: [&[u8]; 6] = [
            bytemuck::cast_slice(&terrain.heights),
            bytemuck::cast_slice(maxima),
            bytemuck::cast_slice(&levels),
            bytemuck::cast_slice(&sectors),
            bytemuck::cast_slice(&lattice),
            bytemuck::cast_slice(&moments),
        ];
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let make = |name: &str, bytes: u64| {
            Buffer::new(ctx, name, bytes.max(16), usage, MemoryLocation::GpuOnly)
        };
        let names = [
            "heights",
            "max-mip",
            "max-mip levels",
            "sectors",
            "sky lattice",
            "sky moments",
        ];
        let mut b = Vec::with_capacity(13);
        for (name, part) in names.iter().zip(parts) {
            b.push(make(name, part.len() as u64)?);
        }
        let staging = Staging::new(ctx, &parts)?;
        shots.run(ctx, |c| {
            for (k, buffer) in b.iter().enumerate() {
                // SAFETY: recording, outside a render pass; each part fits its buffer.
                unsafe { staging.copy_to_buffer(&ctx.device, c, k, buffer) };
            }
            // SAFETY: as above.
            unsafe { global_barrier(&ctx.device, c) };
        })?;
        let gammas = (band * cz + 1) as u64 * lw as u64 * n as u64 * 4;
        b.push(make("horizons", gammas)?);
        b.push(make("sky cells", cells * 16)?);
        b.push(make("refined marks", cells * 4)?);
        b.push(make("refined cells", cells * 4)?);
        b.push(make(
            "refined horizons",
            round as u64 * (f * f * n) as u64 * 4,
        )?);
        b.push(make("refined strata", cells * (f * f) as u64 * 16)?);
        b.push(make("point sums", gammas / (n as u64 * 4) * 48)?);
        let refined_count = Buffer::new(ctx, "refined count", 16, usage, MemoryLocation::GpuToCpu)?;
        let stage = vk::ShaderStageFlags::COMPUTE;
        let set = DescriptorSet::new(ctx, &[(vk::DescriptorType::STORAGE_BUFFER, stage); 17])?;
        // Bindings 0–6: the uploads (moments last) with the horizons at 5; 7–12 the
        // cells and strata; 13–15 the light planes; 16 the points' sums.
        let order = [0, 1, 2, 3, 4, 6, 5, 7, 8, 9];
        let mut bound: Vec<&Buffer> = order.iter().map(|&k| &b[k]).collect();
        bound.push(&refined_count);
        bound.extend([&b[10], &b[11], &light[0], &light[1], &light[2], &b[12]]);
        set.write_storage_buffers(ctx, 0, &bound);
        let layout = pipeline_layout::<HorizonPush>(ctx, &set.layout, stage)?;
        let pipelines = SHADERS
            .iter()
            .map(|s| compute_pipeline(ctx, s, &layout))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let scale = hs.scale.map(|s| s as f32);
        let flags = (hs.measure == Measure::SolidAngle) as u32
            | ((hs.radiance_table().is_some() as u32) << 1);
        let push = HorizonPush {
            cells: [terrain.cells_x() as u32, terrain.cells_z() as u32],
            levels: levels.len() as u32,
            n,
            cell: [terrain.inv_dx, terrain.inv_dz, terrain.dx, terrain.dz],
            lw,
            cx,
            cz,
            f,
            width: size[0],
            flags,
            elev: elev as u32,
            su_sv_eps_refine: [
                terrain.sx / size[0] as f32,
                terrain.sz / size[1] as f32,
                crate::cpu::lift(terrain),
                hs.refine,
            ],
            amb: [sky.ambient[0], sky.ambient[1], sky.ambient[2], 0.0],
            scale: [scale[0], scale[1], scale[2], 0.0],
            ..HorizonPush::default()
        };
        Ok(HorizonStage {
            _buffers: b,
            refined_count,
            set,
            layout,
            pipelines,
            push,
            rows,
            band,
            round,
        })
    }

    /// Adds the sky to every lumel of the stage's rows, band by band: the lattice's
    /// horizons and the cells in one submission, then the refined cells' rounds and the
    /// lumels in another (the stage's wall time is the bake's `sky` phase). The horizon walks made.
    pub(super) fn run(&self, ctx: &Context, shots: &OneShot) -> Result<u64> {
        let mut walks = 0u64;
        let mut v0 = self.rows.start;
        while v0 < self.rows.end {
            let rows = self.band.min(self.rows.end - v0);
            let push = HorizonPush {
                lattice_row0: (v0 - self.rows.start) * self.push.cz,
                lumel_row0: v0,
                lumel_rows: rows,
                ..self.push
            };
            walks += self.band_cells(ctx, shots, &push)?;
            let refined = self.refined(ctx)?;
            walks += self.band_refined(ctx, shots, &push, refined)?;
            v0 += rows;
        }
        Ok(walks)
    }

    /// The band's lattice horizons and its cells; the walks made.
    fn band_cells(&self, ctx: &Context, shots: &OneShot, push: &HorizonPush) -> Result<u64> {
        let points = (push.lumel_rows * push.cz + 1) * push.lw;
        let cells = push.width * push.cx * push.lumel_rows * push.cz;
        shots.run(ctx, |c| {
            let dev = &ctx.device;
            // SAFETY: recording outside a render pass; the set's buffers are live and
            // the light planes were made visible by the caller's barrier.
            unsafe {
                dev.cmd_fill_buffer(c, self.refined_count.buffer, 0, vk::WHOLE_SIZE, 0);
                global_barrier(dev, c);
                self.dispatch(ctx, c, 0, push, points * push.n);
                global_barrier(dev, c);
                self.dispatch(ctx, c, 1, push, points);
                global_barrier(dev, c);
                self.dispatch(ctx, c, 2, push, cells);
                host_barrier(dev, c);
            }
        })?;
        Ok(points as u64 * push.n as u64)
    }

    /// How many cells the last band's cells refined.
    fn refined(&self, ctx: &Context) -> Result<u32> {
        let raw = self
            .refined_count
            .mapped()
            .ok_or_else(|| unsupported(ctx, "the refined count is not host-visible"))?;
        Ok(u32::from_ne_bytes([raw[0], raw[1], raw[2], raw[3]]))
    }

    /// The band's `refined` cells' own horizons, round by round, and its lumels; the
    /// walks made.
    fn band_refined(
        &self,
        ctx: &Context,
        shots: &OneShot,
        push: &HorizonPush,
        refined: u32,
    ) -> Result<u64> {
        let strata = push.f * push.f;
        shots.run(ctx, |c| {
            let dev = &ctx.device;
            // SAFETY: as in `band_cells`.
            unsafe {
                let mut chunk = 0;
                while chunk < refined {
                    let round = HorizonPush {
                        chunk,
                        chunk_cells: self.round.min(refined - chunk),
                        ..*push
                    };
                    self.dispatch(ctx, c, 3, &round, round.chunk_cells * strata * push.n);
                    global_barrier(dev, c);
                    self.dispatch(ctx, c, 4, &round, round.chunk_cells * strata);
                    global_barrier(dev, c);
                    chunk += round.chunk_cells;
                }
                self.dispatch(ctx, c, 5, push, push.lumel_rows * push.width);
                global_barrier(dev, c);
            }
        })?;
        Ok(refined as u64 * (strata * push.n) as u64)
    }

    /// Binds pipeline `k` of [`SHADERS`] and dispatches it over `count` invocations.
    ///
    /// # Safety
    /// `c` is recording outside a render pass.
    unsafe fn dispatch(
        &self,
        ctx: &Context,
        c: vk::CommandBuffer,
        k: usize,
        push: &HorizonPush,
        count: u32,
    ) {
        let (gx, gy) = workgroups(count, 64);
        let dev = &ctx.device;
        // SAFETY: per the function's contract; handles live.
        unsafe {
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::COMPUTE, self.pipelines[k].raw);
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
                bytemuck::bytes_of(push),
            );
            dev.cmd_dispatch(c, gx, gy, 1);
        }
    }
}

/// The sky lattice over lumel `rows`: lattice rows `rows.start·C_z ..= rows.end·C_z`,
/// `lw` points each, every point's ray origin and rotation (as the cpu's
/// `HorizonField` places them).
fn lattice(
    t: &Terrain,
    size: [u32; 2],
    [cx, cz]: [u32; 2],
    lw: u32,
    rows: &std::ops::Range<u32>,
) -> Vec<[f32; 4]> {
    let su = t.sx / size[0] as f32;
    let sv = t.sz / size[1] as f32;
    let eps = crate::cpu::lift(t);
    let first = rows.start * cz;
    let count = rows.len() as u32 * cz + 1;
    (first..first + count)
        .into_par_iter()
        .flat_map_iter(|row| {
            let z = row as f32 / cz as f32 * sv;
            (0..lw).map(move |a| {
                let x = a as f32 / cx as f32 * su;
                let (o, _) = lattice_point(t, x, z, eps);
                let r = HorizonSky::rotation(a as u64, row as u64);
                [o.x, o.y, o.z, r as f32]
            })
        })
        .collect()
}
