//! The Vulkan texel-mapping baker (method B). All `ash` calls of the crate live in
//! this module and its children.
//!
//! One file per Vulkan concern: [`Context`] owns the entry, instance, device, queue,
//! allocator and pipeline cache for a whole run; `resources` wraps each buffer, image
//! and handle so that it frees itself (and can only be made from a create info, never
//! from a foreign handle); `commands`, `staging`, `descriptors`, `pipelines` and
//! `push` (the `#[repr(C)]` push-constant blocks) are the shared tools; [`bake`] holds
//! the texel-mapping bake's stages and [`preview`] the preview renderer.
#![allow(unsafe_code)]

pub mod bake;
mod commands;
pub mod context;
mod descriptors;
mod host_memory;
mod mesh_geometry;
mod pipeline_cache;
mod pipelines;
pub mod preview;
mod push;
mod resources;
pub mod shaders;
mod staging;

pub use bake::bundles::{bounce, BounceInput, Bounced, SunMap};
pub use bake::{
    bake, Reduce, VulkanBaked, VulkanParams, VulkanPhases, VulkanSampling, VulkanStats,
    SUN_RESOLUTION_FACTOR,
};
pub use context::{list_devices, Context, DeviceInfo};

use ash::vk;

/// Errors of the Vulkan baker.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan loader could be opened.
    #[error("no Vulkan loader ({0}); install one and a driver, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe, software Vulkan)")]
    NoLoader(String),
    /// The loader found no device with a graphics and compute queue.
    #[error("no Vulkan device found; install a driver, e.g. `apt-get install mesa-vulkan-drivers` (lavapipe, software Vulkan)")]
    NoDevice,
    /// `--device` named no device.
    #[error("no Vulkan device matches `{wanted}`; the devices are:\n{list}")]
    NoSuchDevice {
        /// What was asked for.
        wanted: String,
        /// One line per device.
        list: String,
    },
    /// A Vulkan call failed.
    #[error("{call} failed: {result}{}", hint(*result))]
    Vk {
        /// The call.
        call: &'static str,
        /// Its result.
        result: vk::Result,
    },
    /// Memory allocation failed.
    #[error("allocating {what}: {source}")]
    Alloc {
        /// What was being allocated.
        what: String,
        /// The allocator's error.
        #[source]
        source: gpu_allocator::AllocationError,
    },
    /// A shader failed to compile.
    #[error("compiling shader {name}: {message}")]
    Shader {
        /// The shader's file name.
        name: &'static str,
        /// The compiler's message.
        message: String,
    },
    /// The device cannot do what the baker needs.
    #[error("device {device}: {what}")]
    Unsupported {
        /// The device's name.
        device: String,
        /// What is missing.
        what: String,
    },
}

fn hint(r: vk::Result) -> &'static str {
    match r {
        vk::Result::ERROR_DEVICE_LOST => " (device lost)",
        vk::Result::ERROR_OUT_OF_DEVICE_MEMORY | vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
            " (out of memory: try a smaller --size)"
        }
        _ => "",
    }
}

impl GpuError {
    /// True for errors caused by the user's choices (exit status 2).
    pub fn is_input(&self) -> bool {
        matches!(self, GpuError::NoSuchDevice { .. })
    }
}

/// A [`GpuError::Unsupported`] for `ctx`'s device, as a crate error.
pub(crate) fn unsupported(ctx: &Context, what: &str) -> crate::Error {
    GpuError::Unsupported {
        device: ctx.info.name.clone(),
        what: what.into(),
    }
    .into()
}

/// Maps a `vk::Result` error to [`GpuError::Vk`] naming the call.
pub(crate) trait VkCall<T> {
    /// Attaches the call's name.
    fn call(self, name: &'static str) -> Result<T, GpuError>;
}

impl<T> VkCall<T> for Result<T, vk::Result> {
    fn call(self, name: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::Vk { call: name, result })
    }
}
