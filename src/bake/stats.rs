//! The `--stats` record (docs/command-line.md), typed: phases are a [`Phase`] enum in the order they
//! ran, and what only one backend measures lives in that backend's variant of
//! [`BackendStats`]. The JSON keeps one flat shape for both backends (every documented key is
//! there, null where the other backend measures it), so readers need not branch.

use super::quality::Quality;
use super::{BakeOptions, Reduce, VulkanStats};
use crate::scene::quantity::Quantity;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// A step of a bake, as `--stats` and `-v` name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Reading the scene, heightmap and meshes.
    Load,
    /// Starting Vulkan (vulkan).
    Init,
    /// Building the acceleration structures (cpu) or buffers and pipelines (vulkan).
    Prepare,
    /// Tracing rays (cpu).
    Trace,
    /// The light passes (vulkan).
    Render,
    /// Device → host and host → device copies (vulkan).
    Transfer,
    /// Counting and accumulating (vulkan).
    Evaluate,
    /// The terrain's sky from horizons on the device (vulkan, docs/lumels.md).
    Sky,
    /// Laying out the object atlas: xatlas's unwrap, the packing, each texel's pieces
    /// (objects on, or bounces that reflect from the meshes).
    Atlas,
    /// Baking the object atlas's texels (objects on).
    Objects,
    /// Bounce k of `bounces` (1–8, docs/bounces.md).
    Bounce(u8),
    /// The Gaussian blur.
    Blur,
    /// Writing the output file.
    Write,
}

impl Phase {
    /// The JSON key.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Load => "load",
            Phase::Init => "init",
            Phase::Prepare => "prepare",
            Phase::Trace => "trace",
            Phase::Render => "render",
            Phase::Transfer => "transfer",
            Phase::Evaluate => "evaluate",
            Phase::Sky => "sky",
            Phase::Atlas => "atlas",
            Phase::Objects => "objects",
            Phase::Bounce(k) => BOUNCE_NAMES[(k.clamp(1, 8) - 1) as usize],
            Phase::Blur => "blur",
            Phase::Write => "write",
        }
    }
}

/// The JSON keys of the bounces' phases.
const BOUNCE_NAMES: [&str; 8] = [
    "bounce1", "bounce2", "bounce3", "bounce4", "bounce5", "bounce6", "bounce7", "bounce8",
];

/// Milliseconds per phase, in the order the phases ran; serialised as a JSON object.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Phases(Vec<(Phase, f64)>);

impl Phases {
    /// Records `ms` for `phase` (replacing an earlier value).
    pub fn set(&mut self, phase: Phase, ms: f64) {
        match self.0.iter_mut().find(|(p, _)| *p == phase) {
            Some(e) => e.1 = ms,
            None => self.0.push((phase, ms)),
        }
    }

    /// Adds `ms` to `phase` (starting it at 0 when it has not run).
    pub fn add(&mut self, phase: Phase, ms: f64) {
        let before = self.get(phase).unwrap_or(0.0);
        self.set(phase, before + ms);
    }

    /// The milliseconds of `phase`, if it ran.
    pub fn get(&self, phase: Phase) -> Option<f64> {
        self.0.iter().find(|(p, _)| *p == phase).map(|e| e.1)
    }

    /// The phases in the order they ran.
    pub fn iter(&self) -> impl Iterator<Item = (Phase, f64)> + '_ {
        self.0.iter().copied()
    }
}

impl Serialize for Phases {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (p, ms) in &self.0 {
            m.serialize_entry(p.name(), ms)?;
        }
        m.end()
    }
}

/// What the cpu baker measures.
#[derive(Debug, Clone, PartialEq)]
pub struct CpuStats {
    /// Rays traced.
    pub rays: u64,
    /// Rays per second in the trace phase.
    pub rays_per_s: f64,
    /// How samples were placed ("adaptive sun CxF, sky CxF" or "plain NxN").
    pub sampling: String,
    /// N of plain sampling.
    pub supersample: Option<u32>,
    /// Horizon walks of a horizon sky (one per sky-lattice point and sector).
    pub horizon_walks: u64,
}

/// The backend's own numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum BackendStats {
    /// The cpu ray tracer's.
    Cpu(CpuStats),
    /// The Vulkan baker's.
    Vulkan(VulkanStats),
}

/// The `--stats` record.
#[derive(Debug, Clone, PartialEq)]
pub struct BakeStats {
    /// [W, H].
    pub lightmap: [u32; 2],
    /// Milliseconds per phase.
    pub phases_ms: Phases,
    /// Wall time of the whole bake in ms.
    pub total_ms: f64,
    /// Worker threads.
    pub threads: usize,
    /// K of the fixed sky set when given explicitly (None: the quality's sky).
    pub sky_samples: Option<u32>,
    /// The sky estimator this baker used, in a few words.
    pub sky: String,
    /// The quality asked for.
    pub quality: Quality,
    /// What the lumels hold (light, svf, insolation).
    pub output: Quantity,
    /// Placed meshes (`[mesh]` sections).
    pub meshes: usize,
    /// Their triangles in the world, all placements together.
    pub mesh_triangles: u64,
    /// Sun-path time samples above the horizon, every `type = 4` light together.
    pub sun_samples: usize,
    /// What only this backend measures.
    pub backend: BackendStats,
    /// Under `--backend auto`: what it picked and the times it predicted.
    pub auto: Option<AutoStats>,
    /// With objects on: the object atlas and what baking it took.
    pub objects: Option<ObjectStats>,
    /// Diffuse bounces asked for (0: none).
    pub bounces: u32,
    /// With bounces: how they were gathered.
    pub bounce: Option<BounceStats>,
    /// The memory the bake was estimated to need before it started, and the most the
    /// process held.
    pub memory: MemoryStats,
    /// Lumels with no exposed part (SPEC §2: inside meshes), filled from their
    /// neighbours.
    pub covered_lumels: u64,
    /// With objects on: mapped texels with no exposed part (under the ground or inside
    /// a mesh), filled from their chart.
    pub covered_texels: Option<u64>,
}

/// The memory estimate a bake was checked against before it started (src/bake/memory.rs)
/// and the process's peak resident memory (`VmHWM`, Linux) when the stats were taken:
/// the two side by side show how far the estimate is from what a bake holds
/// (docs/faults.md). On lavapipe the device's memory is host memory and in the peak.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct MemoryStats {
    /// Estimated host bytes.
    pub estimated_host_bytes: u64,
    /// Estimated device bytes (Vulkan; null for the cpu).
    pub estimated_device_bytes: Option<u64>,
    /// The process's peak resident bytes (null where /proc/self/status has no VmHWM).
    pub peak_host_bytes: Option<u64>,
}

/// How a bake's bounces were computed (docs/bounces.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BounceStats {
    /// Gather rays over all bounces (cpu).
    pub rays: u64,
    /// Gather points per lumel side (cpu).
    pub points: u32,
    /// Directions per gather point (cpu).
    pub directions: u32,
    /// Milliseconds per bounce, first to last.
    pub bounce_ms: Vec<f64>,
    /// Object texels lit only so that meshes reflect (objects off, meshes in the scene).
    pub hidden_texels: u64,
    /// Vulkan: the ray bundles' raster [w, h].
    pub framebuffer: Option<[u32; 2]>,
    /// Vulkan: pixel lists longer than the pairs shader keeps (their farthest
    /// surfaces dropped).
    pub long_lists: Option<u64>,
    /// Vulkan: pixel-list fragments that received from a facing neighbour, over every
    /// direction and bounce (the cpu's gathers are `rays`).
    pub pairs: Option<u64>,
    /// Vulkan: F of the sun map the first bounce reads the suns from at a hit, F times
    /// finer than the lightmap (null: E_0 from the lightmap's own map).
    pub sun_map: Option<u32>,
    /// Vulkan: milliseconds the sun map's two bakes took (counted in the first bounce's).
    pub sun_map_ms: Option<f64>,
}

/// The object atlas of a bake with objects on (docs/objects.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectStats {
    /// [W, H] texels.
    pub atlas: [u32; 2],
    /// World units a texel spans.
    pub texel: f32,
    /// Instances with texels.
    pub instances: usize,
    /// Texels some triangle maps to (the ones baked).
    pub mapped_texels: u64,
    /// Mapped over all texels.
    pub fill: f64,
    /// Milliseconds xatlas took generating UVs.
    pub unwrap_ms: f64,
    /// Milliseconds laying out the atlas and clipping triangles to texels, unwrapping
    /// included.
    pub atlas_ms: f64,
}

/// `--backend auto`'s choice, for `--stats`: `{"picked", "predicted_ms": {"cpu",
/// "vulkan"}}`, a prediction null where auto did not need it (no device, `reference`,
/// a hardware GPU, the sky-view factor), so predicted and measured times can be set
/// side by side (benches/auto.sh).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutoStats {
    /// "cpu" or "vulkan".
    pub picked: &'static str,
    /// The predicted milliseconds of each baker.
    pub predicted_ms: Predicted,
    /// Where the cost model's coefficients came from: "measured" (calibrated by this
    /// run, first use on this machine), "stored" (by an earlier run), "development"
    /// (the development VM's: nothing could be measured); null without a prediction.
    pub calibration: Option<&'static str>,
}

/// Predicted milliseconds of each baker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Predicted {
    /// The cpu baker.
    pub cpu: Option<f64>,
    /// The Vulkan baker.
    pub vulkan: Option<f64>,
}

/// What a finished bake adds to its backend's numbers: the same for both bakers, so
/// that both build their statistics here, in one shape.
pub struct Tail<'a> {
    /// Milliseconds per phase, in the order they ran.
    pub phases: Phases,
    /// With objects on: the baked atlas.
    pub objects: Option<&'a super::objects::BakedObjects>,
    /// Wall time of the whole bake (loading the scene included).
    pub total_ms: f64,
    /// The memory estimate the bake was checked against.
    pub memory: super::memory::Estimate,
}

impl Tail<'_> {
    /// The statistics of a bake of `scene` with `opts` whose backend measured `backend`.
    pub fn stats(
        self,
        opts: &BakeOptions,
        scene: &crate::scene::Scene,
        backend: BackendStats,
    ) -> BakeStats {
        let mut stats = BakeStats::new(opts, backend);
        if let BackendStats::Cpu(_) = stats.backend {
            stats.sky = opts.cpu_sky_on(scene).describe();
        }
        stats.phases_ms = self.phases;
        stats.meshes = scene.meshes.len();
        stats.mesh_triangles = scene
            .meshes
            .iter()
            .map(|m| m.mesh.triangles.len() as u64)
            .sum();
        stats.sun_samples = crate::scene::lighting::sun_path_samples(&scene.lights);
        stats.objects = self.objects.map(|o| o.stats());
        stats.total_ms = self.total_ms;
        stats.memory = MemoryStats {
            estimated_host_bytes: self.memory.host,
            estimated_device_bytes: match stats.backend {
                BackendStats::Cpu(_) => None,
                BackendStats::Vulkan(_) => Some(self.memory.device),
            },
            peak_host_bytes: super::memory::peak_host_bytes(),
        };
        stats
    }
}

impl BakeStats {
    /// Stats for `opts` with `backend`'s numbers; phases and totals are added after.
    pub fn new(opts: &BakeOptions, backend: BackendStats) -> Self {
        BakeStats {
            lightmap: [opts.size.0, opts.size.1],
            phases_ms: Phases::default(),
            total_ms: 0.0,
            threads: rayon::current_num_threads(),
            sky_samples: opts.sky_samples,
            sky: match backend {
                BackendStats::Cpu(_) => opts.cpu_sky().describe(),
                BackendStats::Vulkan(ref v) => {
                    crate::cpu::sky::Sky::Fixed(v.sky_directions).describe()
                }
            },
            quality: opts.quality,
            output: opts.output,
            meshes: 0,
            mesh_triangles: 0,
            sun_samples: 0,
            backend,
            auto: None,
            objects: None,
            bounces: opts.bounces,
            bounce: None,
            memory: MemoryStats::default(),
            covered_lumels: 0,
            covered_texels: None,
        }
    }

    /// "cpu" or "vulkan".
    pub fn backend_name(&self) -> &'static str {
        match self.backend {
            BackendStats::Cpu(_) => "cpu",
            BackendStats::Vulkan(_) => "vulkan",
        }
    }

    /// The cpu baker's numbers, if it ran.
    pub fn cpu(&self) -> Option<&CpuStats> {
        match &self.backend {
            BackendStats::Cpu(c) => Some(c),
            BackendStats::Vulkan(_) => None,
        }
    }

    /// The Vulkan baker's numbers, if it ran.
    pub fn vulkan(&self) -> Option<&VulkanStats> {
        match &self.backend {
            BackendStats::Vulkan(v) => Some(v),
            BackendStats::Cpu(_) => None,
        }
    }
}

/// The flat JSON shape: every key for both backends, null where not measured.
#[derive(Serialize)]
struct Flat<'a> {
    backend: &'static str,
    device: Option<&'a str>,
    lightmap: [u32; 2],
    phases_ms: &'a Phases,
    total_ms: f64,
    rays: Option<u64>,
    rays_per_s: Option<f64>,
    threads: usize,
    pixels: Option<u64>,
    passes: Option<u32>,
    framebuffer: Option<[u32; 2]>,
    tiles: Option<u32>,
    directions: Option<u32>,
    sky_directions: Option<u32>,
    bake_wall_ms: Option<f64>,
    bytes_read_back: Option<u64>,
    reduce: Option<Reduce>,
    sky_samples: Option<u32>,
    sky: &'a str,
    horizon_walks: Option<u64>,
    quality: Quality,
    output: Quantity,
    sampling: Option<&'a str>,
    supersample: Option<u32>,
    validation_messages: Option<u64>,
    meshes: usize,
    mesh_triangles: u64,
    sun_samples: usize,
    auto: Option<&'a AutoStats>,
    object_texels: Option<u64>,
    covered_lumels: u64,
    covered_texels: Option<u64>,
    objects: Option<&'a ObjectStats>,
    bounces: u32,
    bounce: Option<&'a BounceStats>,
    memory: &'a MemoryStats,
}

impl Serialize for BakeStats {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (c, v) = (self.cpu(), self.vulkan());
        Flat {
            backend: self.backend_name(),
            device: v.map(|v| v.device.as_str()),
            lightmap: self.lightmap,
            phases_ms: &self.phases_ms,
            total_ms: self.total_ms,
            rays: c.map(|c| c.rays),
            rays_per_s: c.map(|c| c.rays_per_s),
            threads: self.threads,
            pixels: v.map(|v| v.pixels),
            passes: v.map(|v| v.passes),
            framebuffer: v.map(|v| v.framebuffer),
            tiles: v.map(|v| v.tiles),
            directions: v.map(|v| v.directions),
            sky_directions: v.map(|v| v.sky_directions),
            bake_wall_ms: v.map(|v| v.bake_wall_ms),
            bytes_read_back: v.map(|v| v.bytes_read_back),
            reduce: v.map(|v| v.reduce),
            sky_samples: self.sky_samples,
            sky: &self.sky,
            horizon_walks: c
                .map(|c| c.horizon_walks)
                .or(v.and_then(|v| v.horizon_walks)),
            quality: self.quality,
            output: self.output,
            sampling: c.map(|c| c.sampling.as_str()),
            supersample: c.and_then(|c| c.supersample),
            validation_messages: v.and_then(|v| v.validation_messages),
            meshes: self.meshes,
            mesh_triangles: self.mesh_triangles,
            sun_samples: self.sun_samples,
            auto: self.auto.as_ref(),
            object_texels: self.objects.as_ref().map(|o| o.mapped_texels),
            covered_lumels: self.covered_lumels,
            covered_texels: self.covered_texels,
            objects: self.objects.as_ref(),
            bounces: self.bounces,
            bounce: self.bounce.as_ref(),
            memory: &self.memory,
        }
        .serialize(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> BakeOptions {
        BakeOptions {
            size: (4, 3),
            sky_samples: Some(8),
            quality: Quality::Normal,
            supersample: None,
            blur: 0.0,
            seed: None,
            backend: super::super::Backend::Cpu,
            reduce: Reduce::Gpu,
            device: None,
            passes: None,
            validate: false,
            tile_max: None,
            pixels_per_lumel: None,
            rows: None,
            region: None,
            output: crate::scene::quantity::Quantity::Light,
            objects: false,
            keep_objects: true,
            texel: None,
            bounces: 0,
            bounce_directions: None,
            bounce_gather: None,
            cell_map: None,
            suns_at_hits: None,
            last_bounce: None,
        }
    }

    #[test]
    fn both_backends_write_every_spec_key_in_one_shape() {
        let cpu = BackendStats::Cpu(CpuStats {
            rays: 7,
            rays_per_s: 1.0,
            sampling: "plain 2x2".into(),
            supersample: Some(2),
            horizon_walks: 0,
        });
        let vk = BackendStats::Vulkan(VulkanStats {
            horizon_walks: None,
            device: "dev".into(),
            pixels: 9,
            passes: 1,
            framebuffer: [4, 4],
            tiles: 1,
            directions: 3,
            sky_directions: 2,
            bake_wall_ms: 1.0,
            bytes_read_back: 12,
            reduce: Reduce::Readback,
            validation_messages: None,
        });
        let mut keys = Vec::new();
        for b in [cpu, vk] {
            let mut s = BakeStats::new(&opts(), b);
            s.phases_ms.set(Phase::Load, 1.5);
            s.phases_ms.set(Phase::Blur, 0.5);
            s.phases_ms.set(Phase::Load, 2.0);
            let j = serde_json::to_value(&s).expect("json");
            let o = j.as_object().expect("object");
            keys.push(o.keys().cloned().collect::<Vec<_>>());
            let phases: Vec<_> = j["phases_ms"]
                .as_object()
                .unwrap()
                .keys()
                .cloned()
                .collect();
            assert_eq!(phases, ["load", "blur"], "order kept, replaced in place");
            assert_eq!(j["phases_ms"]["load"], 2.0);
        }
        assert_eq!(keys[0], keys[1]);
        let j = |b| serde_json::to_value(BakeStats::new(&opts(), b)).unwrap();
        let c = j(BackendStats::Cpu(CpuStats {
            rays: 7,
            rays_per_s: 1.0,
            sampling: String::new(),
            supersample: None,
            horizon_walks: 0,
        }));
        assert_eq!(c["backend"], "cpu");
        assert_eq!(c["rays"], 7);
        assert!(c["pixels"].is_null() && c["device"].is_null() && c["reduce"].is_null());
    }
}
