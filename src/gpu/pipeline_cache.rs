//! A `VkPipelineCache` kept on disk between runs, one file per device and driver build
//! (named by its pipelineCacheUUID), so a second bake skips the driver's shader
//! compilation. Reading or writing it may fail (read-only home, full disk): the cache is
//! an optimisation, so a failure only means an empty cache or one not saved.
//!
//! Where: [`crate::env::cache_dir`] (`LUMEL_CACHE_DIR=off` turns it off).

use ash::vk;
use std::path::PathBuf;

/// The file for a device whose [`super::DeviceInfo::cache_key`] is `key`, if caching
/// is on.
pub(super) fn path_for(key: &str) -> Option<PathBuf> {
    Some(crate::env::cache_dir()?.join(format!("pipelines-{key}.bin")))
}

/// The saved data at `path` if its header names this device's cache UUID
/// (VkPipelineCacheHeaderVersionOne: the UUID is bytes 16..32); drivers check it too,
/// this only avoids handing them another device's file.
pub(super) fn load(path: &std::path::Path, uuid: &[u8; 16]) -> Vec<u8> {
    match std::fs::read(path) {
        Ok(data) if data.len() >= 32 && data[16..32] == uuid[..] => data,
        _ => Vec::new(),
    }
}

/// Creates the cache, seeded with `initial` (which may be empty).
pub(super) fn create(
    device: &ash::Device,
    initial: &[u8],
) -> Result<vk::PipelineCache, vk::Result> {
    let info = vk::PipelineCacheCreateInfo::default().initial_data(initial);
    // SAFETY: valid device; `initial` outlives the call and the driver validates it.
    match unsafe { device.create_pipeline_cache(&info, None) } {
        Ok(c) => Ok(c),
        // Data the driver refuses: start empty instead.
        Err(_) if !initial.is_empty() => create(device, &[]),
        Err(e) => Err(e),
    }
}

/// Writes the cache's data to `path` (temporary file, then rename) when it grew past
/// what was loaded.
pub(super) fn save(
    device: &ash::Device,
    cache: vk::PipelineCache,
    path: &std::path::Path,
    loaded: usize,
) {
    // SAFETY: valid device and cache, no pipeline creation in flight (called from Drop).
    let Ok(data) = (unsafe { device.get_pipeline_cache_data(cache) }) else {
        return;
    };
    if data.len() <= loaded {
        return;
    }
    let Some(dir) = path.parent() else { return };
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    if std::fs::write(&tmp, &data).is_ok() && std::fs::rename(&tmp, path).is_ok() {
        return;
    }
    let _ = std::fs::remove_file(&tmp);
}
