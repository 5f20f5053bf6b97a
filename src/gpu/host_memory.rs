//! How the C allocator keeps the memory a software device frees.
//!
//! lavapipe (Mesa's software Vulkan) does a render pass's work in host memory it
//! allocates and frees as the pass runs; with glibc's default, adaptive thresholds a
//! block freed at the end of one light direction goes back to the kernel and the next
//! direction faults it in again, page by page. Measured (canyon, 256², `normal`,
//! `lumel bake scenes/canyon.ini -o c.exr --backend vulkan`, /usr/bin/time, this 2-core
//! VM): 1.8 M minor page faults, 6–8 s of system time and 18–21 s wall in most runs;
//! with the thresholds below 26 000 faults, 1.1–1.4 s of system time and 13.5–14.5 s.
//! The cost is that freed memory stays with the process until it exits (its peak is
//! what it was); a bake is one process that ends.

/// Keeps freed memory in the process for a CPU device's driver (lavapipe). On other
/// devices, and where the C library is not glibc, it does nothing.
pub(super) fn keep_freed_memory(device_type: &str) {
    if device_type == "cpu" {
        tune();
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune() {
    // 32 MiB, glibc's largest mmap threshold (larger values are ignored): blocks below
    // it come from the heap and are reused rather than mapped and unmapped each time.
    const MMAP_THRESHOLD: libc::c_int = 32 << 20;
    // Never trim the heap's top back to the kernel, and grow it 64 MiB at a time.
    const TRIM_THRESHOLD: libc::c_int = libc::c_int::MAX;
    const TOP_PAD: libc::c_int = 64 << 20;
    // SAFETY: mallopt only sets the allocator's parameters (it takes the arena lock);
    // any value is accepted or refused by its return value, which is ignored: a refused
    // one leaves glibc's default, which is correct, only slower.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
        libc::mallopt(libc::M_TOP_PAD, TOP_PAD);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune() {}
