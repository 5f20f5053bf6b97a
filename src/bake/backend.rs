//! The one place that turns `--backend` into a running baker: [`start`] opens Vulkan
//! once for the whole run (the bake and, for `preview`, the render share it), falling
//! back to the cpu under `auto` when there is no loader or no device; [`bake`] runs the
//! chosen baker on it, asking [`super::auto::decide`] under `auto`.

use super::auto::{decide, Choice};
use super::calibration::{self, Calibration};
use super::{bake_cpu, ms_since, Backend, BakeOptions, BakeOutput};
use crate::error::Result;
use crate::gpu::{Context, GpuError};
use crate::progress::Progress;
use crate::scene::Scene;
use std::time::Instant;

/// Vulkan as a run found it.
pub struct Started {
    /// The context, when the backend is vulkan or auto found a device.
    pub ctx: Option<Context>,
    /// Under auto without a context because Vulkan did not start: why (no loader, no
    /// device). None when it was not wanted.
    pub fallback: Option<String>,
    /// Milliseconds starting Vulkan took.
    pub init_ms: f64,
    /// When the start began (a bake's wall time counts from here).
    pub at: Instant,
}

/// Starts Vulkan for `backend`: always for vulkan (errors are errors), never for cpu;
/// for auto when `wanted`, falling back to the cpu on [`GpuError::NoLoader`] and
/// [`GpuError::NoDevice`] (other errors, such as a `--device` that matches nothing,
/// are errors; a crate error, so that a user's mistake keeps exit status 2).
pub fn start(
    backend: Backend,
    device: Option<&str>,
    validate: bool,
    wanted: bool,
) -> Result<Started> {
    let at = Instant::now();
    let (ctx, fallback) = match backend {
        Backend::Cpu => (None, None),
        Backend::Vulkan => (Some(Context::new(device, validate)?), None),
        Backend::Auto if !wanted => (None, None),
        Backend::Auto => match Context::new(device, validate) {
            Ok(ctx) => (Some(ctx), None),
            Err(e @ (GpuError::NoLoader(_) | GpuError::NoDevice)) => (None, Some(e.to_string())),
            Err(e) => return Err(e.into()),
        },
    };
    Ok(Started {
        ctx,
        fallback,
        init_ms: ms_since(at),
        at,
    })
}

/// Whether `opts` would use a device under auto (`reference` is the cpu's alone).
pub fn wants_device(opts: &BakeOptions) -> bool {
    opts.quality != super::quality::Quality::Reference
        && opts.output != crate::scene::quantity::Quantity::Svf
}

/// Bakes with `opts.backend` on what [`start`] found; under auto, `note` hears which
/// baker runs and why.
pub fn bake(
    scene: &Scene,
    opts: &BakeOptions,
    started: &Started,
    load_ms: f64,
    progress: &dyn Progress,
    note: &dyn Fn(String),
) -> Result<BakeOutput> {
    // The sky-view factor and insolation are lights of their own (docs/gis.md).
    let quantity_scene;
    let scene = match opts.output {
        crate::scene::quantity::Quantity::Light => scene,
        q => {
            quantity_scene = scene.for_quantity(q);
            &quantity_scene
        }
    };
    let vulkan = |ctx: &Context| {
        super::vulkan::bake_on(
            ctx,
            scene,
            opts,
            progress,
            [load_ms, started.init_ms],
            started.at,
        )
    };
    match (opts.backend, &started.ctx) {
        (Backend::Cpu, _) => bake_cpu(scene, opts, load_ms, progress),
        (Backend::Vulkan, Some(ctx)) => vulkan(ctx),
        (Backend::Vulkan, None) => Err(GpuError::NoDevice.into()),
        (Backend::Auto, None) if started.fallback.is_some() => {
            let why = started.fallback.clone().unwrap_or_default();
            note(format!("using the cpu baker: {why}"));
            let mut out = bake_cpu(scene, opts, load_ms + started.init_ms, progress)?;
            // Without a device nothing is predicted: no calibration is asked for.
            let none = || Calibration::development(None);
            out.stats.auto = Some(decide(scene, opts, None, none).stats());
            Ok(out)
        }
        (Backend::Auto, ctx) => {
            let calibrate = || {
                ctx.as_ref()
                    .map_or_else(|| Calibration::development(None), calibration::for_context)
            };
            let decision = decide(scene, opts, ctx.as_ref().map(|c| &c.info), calibrate);
            let mut out = match decision.choice {
                Choice::Vulkan => {
                    note(format!("auto: vulkan baker ({})", decision.reason));
                    match ctx {
                        Some(ctx) => vulkan(ctx),
                        None => Err(GpuError::NoDevice.into()),
                    }
                }
                Choice::Cpu => {
                    note(format!("auto: cpu baker ({})", decision.reason));
                    bake_cpu(scene, opts, load_ms + started.init_ms, progress)
                }
            }?;
            out.stats.auto = Some(decision.stats());
            // Only a stored calibration can be stale (one measured now is this run's).
            let stored = decision.calibration == Some(calibration::Source::Stored);
            if let (true, Some(ctx), Some(predicted)) = (stored, ctx, decision.picked_prediction())
            {
                if let Some(line) = calibration::forget_if_stale(ctx, predicted, out.stats.total_ms)
                {
                    note(line);
                }
            }
            Ok(out)
        }
    }
}
