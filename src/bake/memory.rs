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
//! and indices. Object texels and bounces add their own (below). The limits: the
//! host's MemAvailable (`/proc/meminfo`), the device's largest device-local heap
//! (lavapipe has no VK_EXT_memory_budget); either can be set lower with
//! `LUMEL_MEMORY_LIMIT` / `LUMEL_DEVICE_MEMORY_LIMIT` (bytes, or with a K, M or G
//! suffix), for shared machines.

use super::BakeOptions;
use crate::error::{Error, Result};
use crate::geometry::objects::ObjectAtlas;
use crate::scene::Scene;

/// Bytes a bake is expected to need.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Estimate {
    /// Host memory.
    pub host: u64,
    /// Device memory (Vulkan only).
    pub device: u64,
}

/// What a bake's memory grows with: its lumels, the heightmap's vertices, the meshes'
/// triangles.
#[derive(Debug, Clone, Copy)]
pub struct Sizes {
    /// Lumels of the lightmap.
    pub lumels: u64,
    /// Heightmap vertices.
    pub vertices: u64,
    /// Mesh triangles, every placement counted.
    pub triangles: u64,
}

impl Sizes {
    /// The sizes of a bake of `scene` with `opts`.
    pub fn of(scene: &Scene, opts: &BakeOptions) -> Self {
        let hm = &scene.terrain.heightmap;
        Sizes {
            lumels: opts.size.0 as u64 * opts.size.1 as u64,
            vertices: hm.width as u64 * hm.height as u64,
            triangles: scene
                .meshes
                .iter()
                .map(|m| m.mesh.triangles.len() as u64)
                .sum(),
        }
    }
}

/// The estimate for `opts` on `scene`; `framebuffer` is the Vulkan tile's pixels (0 for
/// the cpu); `atlas` the object atlas where the bake has one (laid out before the check:
/// it takes milliseconds, and its texels can be most of a bake's memory).
pub fn estimate(
    scene: &Scene,
    opts: &BakeOptions,
    vulkan: bool,
    framebuffer: u64,
    atlas: Option<&ObjectAtlas>,
) -> Estimate {
    let Sizes {
        lumels,
        vertices,
        triangles,
    } = Sizes::of(scene, opts);
    let set = crate::scene::lighting::LightSet::new(&scene.lights);
    let directions = (set.suns.len() + set.lamps.len()) as u64 + opts.sky_directions(scene) as u64;
    // Each light direction is held a few times (its light, the baker's plan or class:
    // about 256 bytes).
    let common = 3 * 12 * lumels + vertices * 4 * 3 + triangles * 100 + directions * 256;
    let texels = atlas.map_or(Texels::default(), Texels::of);
    let baker = match vulkan {
        false => cpu(scene, opts, directions),
        true => Estimate {
            host: 64 * lumels + 4 * lumels + 4 * framebuffer + 12 * lumels,
            device: 4 * lumels
                + 7 * 4 * lumels
                + 12 * framebuffer
                + vertices * (12 + 24)
                + triangles * 60,
        },
    };
    let bounces = match opts.bounces {
        0 => Estimate::default(),
        _ => bounces(lumels, texels, vulkan),
    };
    let cover = cover(scene, opts, vulkan, texels.all);
    Estimate {
        host: common + baker.host + texels.host(vulkan) + bounces.host + cover.host,
        device: baker.device + texels.device(vulkan) + bounces.device + cover.device,
    }
}

/// SPEC §2's cover map (`cpu::cover::CoverMap`), with meshes: a share and an empty mask
/// a lumel (28 bytes), and a 24×24 mask (576 bytes) for each lumel a mesh's outline
/// crosses, at most the ring round each instance's horizontal bounds; Vulkan also holds
/// the lenders (4 bytes a lumel and texel) on the device.
fn cover(scene: &Scene, opts: &BakeOptions, vulkan: bool, texels: u64) -> Estimate {
    if scene.meshes.is_empty() {
        return Estimate::default();
    }
    let lumels = opts.size.0 as u64 * opts.size.1 as u64;
    let (lu, lv) = (
        opts.size.0 as f32 / scene.terrain.size[0],
        opts.size.1 as f32 / scene.terrain.size[1],
    );
    let rings: u64 = scene
        .meshes
        .iter()
        .map(|m| {
            let c = m.world_corners();
            let (lo, hi) = c
                .iter()
                .fold((c[0], c[0]), |(a, b), p| (a.min(*p), b.max(*p)));
            let (du, dv) = ((hi.x - lo.x) * lu, (hi.z - lo.z) * lv);
            2 * (du.ceil() as u64 + dv.ceil() as u64 + 4)
        })
        .sum();
    Estimate {
        host: 28 * lumels + 576 * rings.min(lumels),
        device: if vulkan { 4 * (lumels + texels) } else { 0 },
    }
}

/// The cpu's lattice: per worker thread, one byte per lattice point of a row of lumels
/// and light direction of a class ((C+1)·(W·C+1) points).
fn cpu(scene: &Scene, opts: &BakeOptions, directions: u64) -> Estimate {
    let [x, z] = crate::bake::quality::cells_per_lumel_axes(scene, opts.size);
    let c = opts.quality.cpu_sampling().sun.coarse as u64;
    let (cx, cz) = (c * x.ceil() as u64, c * z.ceil() as u64);
    let threads = rayon::current_num_threads() as u64;
    Estimate {
        host: (cz + 1) * (opts.size.0 as u64 * cx + 1) * directions * threads,
        device: 0,
    }
}

/// The object atlas's size in what costs memory (docs/objects.md).
#[derive(Debug, Clone, Copy, Default)]
struct Texels {
    /// Every texel, padding included.
    all: u64,
    /// Texels some triangle maps to.
    mapped: u64,
    /// Triangle pieces over all texels.
    pieces: u64,
    /// Mapped triangles.
    triangles: u64,
}

impl Texels {
    fn of(atlas: &ObjectAtlas) -> Texels {
        Texels {
            all: atlas.texel_count() as u64,
            mapped: atlas.mapped_count() as u64,
            pieces: atlas.texels.piece_count() as u64,
            triangles: atlas.triangles.len() as u64,
        }
    }

    /// Host bytes. Both bakers: the layout (a 20-byte piece, a 4-byte offset a texel,
    /// about 100 bytes a triangle), every texel's value three times over (the bake, the
    /// dilated atlas, the encoder) and which texels are mapped. The Vulkan baker holds a
    /// second copy of the layout (its accumulation's), each mapped texel's normals for
    /// the facing terms, and its chart and instance (the groups).
    fn host(self, vulkan: bool) -> u64 {
        let layout = self.pieces * 20 + self.all * 4 + self.triangles * 100;
        let both = layout + self.all * (3 * 12 + 1);
        match vulkan {
            false => both,
            true => both + layout + self.mapped * 24 + self.all * 8,
        }
    }

    /// Device bytes (Vulkan): the seven lumel-sized buffers and the groups, a texel
    /// being one more lumel there, and the meshes' vertices with atlas coordinates.
    fn device(self, vulkan: bool) -> u64 {
        match vulkan {
            false => 0,
            true => self.all * (7 * 4 + 8) + self.triangles * 3 * 20,
        }
    }
}

/// Bounced light (docs/bounces.md). The cpu: E_{k−1}, E_k, the total and the albedo of
/// every lumel and texel. Vulkan: the ray bundles' buffers, about 136 bytes a lumel or
/// texel (previous bounce, albedo, sums, total, facets), the per-pixel lists (20 bytes a
/// node, about 4.8 nodes a lumel or mapped texel at half a lumel a pixel) and their
/// heads (4 bytes a pixel of a raster about 8 pixels a lumel).
fn bounces(lumels: u64, texels: Texels, vulkan: bool) -> Estimate {
    let ids = lumels + texels.all;
    if !vulkan {
        return Estimate {
            host: ids * 4 * 12,
            device: 0,
        };
    }
    let nodes = (4.8 * (lumels + texels.mapped) as f64) as u64 + 65_536;
    Estimate {
        host: ids * 12 * 2,
        device: ids * 136 + nodes * 20 + lumels * 8 * 4,
    }
}

/// The process's peak resident memory in bytes (`VmHWM` in /proc/self/status), where
/// the system reports it.
pub fn peak_host_bytes() -> Option<u64> {
    kib_field("/proc/self/status", "VmHWM:")
}

/// The `key` line of a /proc file such as /proc/meminfo (`Key:   1234 kB`), in bytes.
fn kib_field(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let kb = text.lines().find_map(|l| l.strip_prefix(key))?;
    let kb = kb
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse::<u64>()
        .ok()?;
    Some(kb * 1024)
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
    let avail = kib_field("/proc/meminfo", "MemAvailable:").map(|bytes| Limit {
        bytes,
        source: "MemAvailable in /proc/meminfo",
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
