//! The Vulkan texel-mapping baker (method B). All `ash` calls live in this module.
#![allow(unsafe_code)]

/// Errors of the Vulkan baker.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan loader could be opened.
    #[error("no Vulkan loader found ({0}); install one, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` for lavapipe")]
    NoLoader(String),
    /// A Vulkan call failed.
    #[error("{call} failed: {result}")]
    Vk {
        /// The call.
        call: &'static str,
        /// Its result.
        result: ash::vk::Result,
    },
}

impl GpuError {
    /// True for errors caused by the user's choices (exit status 2).
    pub fn is_input(&self) -> bool {
        false
    }
}
