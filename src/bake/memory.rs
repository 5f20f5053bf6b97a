//! What a bake will need, estimated before it starts, so that a bake that cannot fit is
//! refused up front (exit 2, the estimate, the limit and what to lower) instead of
//! failing half-way when an allocation fails.
//!
//! Host: the lightmap in f32 RGB three times over (the bake, the blur's two passes, the
//! encoder), the surface and its max-mip pyramid, the BVH (about 100 bytes a mesh
//! triangle), and for Vulkan the patch facets (about 64 bytes a lumel), host counts and
//! a frame readback. Device: the lumel index texture, seven lumel-sized buffers
//! (counts, all counts, facing, three light planes, the result readback), the index and
//! depth images and the device copy of a frame (12 bytes a framebuffer pixel), vertices
//! and indices. The limits: the host's MemAvailable (`/proc/meminfo`), the device's
//! largest device-local heap (lavapipe has no VK_EXT_memory_budget); either can be set
//! lower with `LUMEL_MEMORY_LIMIT` / `LUMEL_DEVICE_MEMORY_LIMIT` (bytes, or with a K, M
//! or G suffix), for shared machines.

use super::BakeOptions;
use crate::error::{Error, Result};
use crate::scene::Scene;

/// Bytes a bake is expected to need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Estimate {
    /// Host memory.
    pub host: u64,
    /// Device memory (Vulkan only).
    pub device: u64,
}

/// The estimate for `opts` on `scene`; `framebuffer` is the Vulkan tile's pixels (0 for
/// the cpu).
pub fn estimate(scene: &Scene, opts: &BakeOptions, vulkan: bool, framebuffer: u64) -> Estimate {
    let lumels = opts.size.0 as u64 * opts.size.1 as u64;
    let hm = &scene.terrain.heightmap;
    let vertices = hm.width as u64 * hm.height as u64;
    let triangles: u64 = scene
        .meshes
        .iter()
        .map(|m| m.mesh.triangles.len() as u64)
        .sum();
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let directions = (set.suns.len() + set.lamps.len()) as u64 + opts.sky_directions(scene) as u64;
    // Each light direction is held a few times (its light, the baker's plan or class:
    // about 256 bytes).
    let common = 3 * 12 * lumels + vertices * 4 * 3 + triangles * 100 + directions * 256;
    if !vulkan {
        // The cpu's lattice: per worker thread, one byte per lattice point of a row of
        // lumels and light direction of a class ((C+1)·(W·C+1) points).
        let [x, z] = crate::bake::quality::cells_per_lumel_axes(scene, opts.size);
        let c = opts.quality.cpu_sampling().sun.coarse as u64;
        let (cx, cz) = (c * x.ceil() as u64, c * z.ceil() as u64);
        let threads = rayon::current_num_threads() as u64;
        let lattice = (cz + 1) * (opts.size.0 as u64 * cx + 1) * directions * threads;
        return Estimate {
            host: common + lattice,
            device: 0,
        };
    }
    Estimate {
        host: common + 64 * lumels + 4 * lumels + 4 * framebuffer + 12 * lumels,
        device: 4 * lumels
            + 7 * 4 * lumels
            + 12 * framebuffer
            + vertices * (12 + 24)
            + triangles * 60,
    }
}

/// Parses `1234`, `64K`, `512M`, `2G`.
fn bytes(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mul) = match s.chars().last()?.to_ascii_uppercase() {
        'K' => (&s[..s.len() - 1], 1u64 << 10),
        'M' => (&s[..s.len() - 1], 1 << 20),
        'G' => (&s[..s.len() - 1], 1 << 30),
        _ => (s, 1),
    };
    num.trim().parse::<u64>().ok()?.checked_mul(mul)
}

/// How much memory a bake may use, and where that figure comes from (MemAvailable,
/// VK_EXT_memory_budget, a heap's size, an env var): the device's own type, which the
/// host's and the variables' limits share.
pub use crate::gpu::context::MemoryLimit as Limit;

/// The smaller of what the system reports and what `var` sets (a set but unparsable
/// `var` is a usage error).
fn smaller(reported: Option<Limit>, var: &'static str) -> Result<Option<Limit>> {
    let set =
        crate::env::parsed(var, "bytes, or a number with a K, M or G suffix", bytes)?.map(|b| {
            Limit {
                bytes: b,
                source: var,
            }
        });
    Ok(match (reported, set) {
        (Some(r), Some(s)) => Some(if s.bytes < r.bytes { s } else { r }),
        (r, s) => r.or(s),
    })
}

/// MemAvailable, or `LUMEL_MEMORY_LIMIT` when set (and smaller).
pub fn host_limit() -> Result<Option<Limit>> {
    let avail = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map(|kb| Limit {
                bytes: kb * 1024,
                source: "MemAvailable in /proc/meminfo",
            })
    });
    smaller(avail, "LUMEL_MEMORY_LIMIT")
}

/// What the device reports (its memory budget, else its largest device-local heap),
/// or `LUMEL_DEVICE_MEMORY_LIMIT` when set (and smaller).
pub fn device_limit(reported: Option<Limit>) -> Result<Option<Limit>> {
    smaller(reported, "LUMEL_DEVICE_MEMORY_LIMIT")
}

fn mib(b: u64) -> String {
    format!("{:.0} MiB", b as f64 / (1u64 << 20) as f64)
}

/// Refuses `need` bytes of `what` memory over `limit`, saying what to lower.
pub fn check(need: u64, limit: Option<Limit>, what: &str) -> Result<()> {
    match limit {
        Some(l) if need > l.bytes => Err(Error::Usage(format!(
            "this bake needs about {} of {what} memory and {} is available ({}); lower --size (the lightmap: 12 bytes a lumel several times over){}",
            mib(need),
            mib(l.bytes),
            l.source,
            if what == "device" { ", or --tile-max and --pixels-per-lumel (the light views), or use --backend cpu" } else { "" }
        ))),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_suffixes() {
        assert_eq!(bytes("1234"), Some(1234));
        assert_eq!(bytes("64K"), Some(65536));
        assert_eq!(bytes("2g"), Some(2 << 30));
        assert_eq!(bytes("x"), None);
        let five = Some(Limit {
            bytes: 5,
            source: "test",
        });
        let err = check(10, five, "host").unwrap_err().to_string();
        assert!(err.contains("available (test)"), "{err}");
        assert!(check(5, five, "host").is_ok() && check(5, None, "host").is_ok());
    }
}
