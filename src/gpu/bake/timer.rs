//! Device time per phase from timestamp queries, and the submissions that carry them.

use crate::gpu::commands::OneShot;
use crate::gpu::resources::QueryPool;
use crate::gpu::{Context, GpuError, VkCall};
use ash::vk;

/// Milliseconds the device spent in each phase, from timestamps.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct DeviceTimes {
    pub(super) render: f64,
    pub(super) transfer: f64,
    pub(super) evaluate: f64,
}

/// Which device phase a timestamp pair measures.
#[derive(Debug, Clone, Copy)]
pub(super) enum DevicePhase {
    Render,
    Transfer,
    Evaluate,
}

/// Writes timestamp pairs into a query pool (when the queue has timestamps) and sums
/// them per phase once each submission has finished.
pub(super) struct Timer<'c> {
    pool: Option<QueryPool<'c>>,
    capacity: u32,
    used: Vec<DevicePhase>,
    /// What the finished submissions measured.
    pub(super) times: DeviceTimes,
}

impl<'c> Timer<'c> {
    /// A timer for submissions of at most `capacity / 2` timed spans.
    pub(super) fn new(ctx: &'c Context, capacity: u32) -> Result<Self, GpuError> {
        let pool = if ctx.info.timestamps {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(capacity);
            Some(QueryPool::create(ctx, &info)?)
        } else {
            None
        };
        Ok(Timer {
            pool,
            capacity,
            used: Vec::new(),
            times: DeviceTimes::default(),
        })
    }

    /// Records `f` (which marks its spans on this timer), submits it, waits and adds what
    /// its timestamps measured.
    pub(super) fn submit(
        &mut self,
        ctx: &Context,
        shots: &OneShot,
        f: impl FnOnce(vk::CommandBuffer, &mut Self),
    ) -> Result<(), GpuError> {
        shots.run(ctx, |c| {
            self.begin(ctx, c);
            f(c, self)
        })?;
        self.collect(ctx)
    }

    fn begin(&mut self, ctx: &Context, cmd: vk::CommandBuffer) {
        self.used.clear();
        if let Some(pool) = &self.pool {
            // SAFETY: outside a render pass, pool sized for `capacity` queries.
            unsafe {
                ctx.device
                    .cmd_reset_query_pool(cmd, pool.raw, 0, self.capacity)
            };
        }
    }

    /// Writes the start (`end` false) or end of a span of `phase`.
    pub(super) fn mark(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        phase: DevicePhase,
        end: bool,
    ) {
        if let Some(pool) = &self.pool {
            let q = (self.used.len() * 2 + end as usize) as u32;
            let stage = if end {
                vk::PipelineStageFlags::BOTTOM_OF_PIPE
            } else {
                vk::PipelineStageFlags::TOP_OF_PIPE
            };
            // SAFETY: q < capacity by construction of the recording loops.
            unsafe { ctx.device.cmd_write_timestamp(cmd, stage, pool.raw, q) };
            if end {
                self.used.push(phase);
            }
        }
    }

    /// Times `f` as one span of `phase`.
    pub(super) fn span<R>(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        phase: DevicePhase,
        f: impl FnOnce() -> R,
    ) -> R {
        self.mark(ctx, cmd, phase, false);
        let r = f();
        self.mark(ctx, cmd, phase, true);
        r
    }

    fn collect(&mut self, ctx: &Context) -> Result<(), GpuError> {
        let Some(pool) = &self.pool else {
            return Ok(());
        };
        if self.used.is_empty() {
            return Ok(());
        }
        let mut ticks = vec![0u64; self.used.len() * 2];
        // SAFETY: all queries were written by a command buffer whose fence has signalled.
        unsafe {
            ctx.device.get_query_pool_results(
                pool.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .call("vkGetQueryPoolResults")?;
        let bits = ctx.info.timestamp_valid_bits;
        let mask = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        let period_ms = ctx.info.timestamp_period as f64 * 1e-6;
        for (k, phase) in self.used.iter().enumerate() {
            let dt = (ticks[2 * k + 1].wrapping_sub(ticks[2 * k]) & mask) as f64 * period_ms;
            let into = &mut self.times;
            match phase {
                DevicePhase::Render => into.render += dt,
                DevicePhase::Transfer => into.transfer += dt,
                DevicePhase::Evaluate => into.evaluate += dt,
            }
        }
        Ok(())
    }
}
