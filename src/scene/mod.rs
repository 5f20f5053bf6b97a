//! Scene files (docs/scene-format.md): parsing, checking and the scene model both bakers share.

pub mod ground;
pub mod heightmap;
pub mod image_sky;
pub mod ini;
pub mod inputs;
pub mod lighting;
pub mod paths;
pub mod quantity;
pub mod sky_image;
mod sun_path_keys;

use self::ini::{Entry, Section};
use crate::error::{Error, Result};
use crate::geometry::mesh::{placement, MeshData};
use crate::scene::heightmap::{Heightmap, Nodata, SampleKind};
use crate::scene::lighting::{travel_from_angles, Light, LightKind, SunPath};
use glam::{Affine3A, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The largest lightmap side accepted, in lumels.
pub const MAX_LIGHTMAP_SIDE: u32 = 16384;

/// The largest size, height or coordinate a scene may give: far beyond any terrain, and
/// small enough that sums and products of a few stay finite in f32 (whose largest value
/// is 3.4e38).
pub const MAX_COORDINATE: f64 = 1e30;

/// The narrowest heightmap cell, in world units.
pub const MIN_CELL: f64 = 1e-12;

/// The highest terrain point, in heightmap cells.
pub const MAX_RELIEF: f64 = 1e6;

/// The `[terrain]` section, with its heightmap decoded.
#[derive(Debug, Clone)]
pub struct TerrainSpec {
    /// Sides SX, SZ in world units: the terrain covers x ∈ [0, SX], z ∈ [0, SZ].
    pub size: [f32; 2],
    /// Height scale H: y = v·H (default max(SX, SZ) for grey images, 1 for elevation
    /// rasters).
    pub height: f32,
    /// The heightmap file (resolved against the scene's folder).
    pub heightmap_path: PathBuf,
    /// The decoded heightmap.
    pub heightmap: Heightmap,
    /// The material texture, if given (its header checked; decoded by `preview`).
    pub material: Option<PathBuf>,
    /// How often the material repeats across the terrain.
    pub material_scale: f32,
    /// Output path from the `lightmap` key.
    pub lightmap: Option<PathBuf>,
    /// Lightmap size W×H in lumels (default 256 along the longer side, the other in
    /// proportion).
    pub lightmap_size: (u32, u32),
    /// What the heightmap's georeferencing says of its size (`size = auto`), when it
    /// has a CRS lumel can size.
    pub ground: Option<ground::GroundSize>,
    /// `albedo` (linear RGB, docs/bounces.md); None: the material's mean over each
    /// lumel's patch, else [`DEFAULT_TERRAIN_ALBEDO`].
    pub albedo: Option<[f32; 3]>,
    /// `elevation`: the metres above sea level of height 0 (`output = radiation`'s air
    /// mass, SPEC §11; default 0).
    pub elevation: f64,
}

/// The terrain's albedo without an `albedo` key or a material.
pub const DEFAULT_TERRAIN_ALBEDO: f32 = 0.3;

/// A mesh's albedo without an `albedo` key or a colour in its file.
pub const DEFAULT_MESH_ALBEDO: f32 = 0.5;

/// The most diffuse bounces a bake may ask for.
pub const MAX_BOUNCES: u32 = 8;

impl TerrainSpec {
    /// The longer side, max(SX, SZ).
    pub fn longer_side(&self) -> f32 {
        self.size[0].max(self.size[1])
    }
}

/// The default lightmap size for sides `size`: 256 lumels along the longer side, the
/// other side in proportion (rounded, at least 1).
pub fn default_lightmap_size(size: [f32; 2]) -> (u32, u32) {
    proportional_lightmap_size(size, 256)
}

/// `n` lumels along the longer of the sides `size`, the other in proportion (rounded,
/// at least 1): what `lightmapsize = N` means, as the default does with N = 256.
pub fn proportional_lightmap_size(size: [f32; 2], n: u32) -> (u32, u32) {
    let long = size[0].max(size[1]) as f64;
    let side = |s: f32| ((n as f64 * s as f64 / long).round() as u32).clamp(1, n);
    (side(size[0]), side(size[1]))
}

/// Every key a `[terrain]` section may hold (docs/scene-format.md lists each; others warn).
pub const TERRAIN_KEYS: &[&str] = &[
    "size",
    "heightmap",
    "material",
    "materialscale",
    "lightmap",
    "height",
    "lightmapsize",
    "name",
    "nodata",
    "albedo",
    "elevation",
];

/// Every key a `[light]` section may hold.
pub const LIGHT_KEYS: &[&str] = &[
    "name",
    "x",
    "y",
    "z",
    "pitch",
    "yaw",
    "roll",
    "type",
    "red",
    "green",
    "blue",
    "direction",
    "range",
    "latitude",
    "day",
    "from",
    "to",
    "step",
    "intensity",
    "transmittance",
    "days",
    "day_step",
    "linke",
    "file",
    "rotation",
];

/// Every key a `[mesh]` section may hold.
pub const MESH_KEYS: &[&str] = &[
    "name", "x", "y", "z", "pitch", "yaw", "roll", "file", "scale", "lightmap", "albedo",
];

/// Every key a `[bake]` section may hold.
pub const BAKE_KEYS: &[&str] = &[
    "quality",
    "skysamples",
    "supersample",
    "blur",
    "seed",
    "output",
    "objects",
    "texel",
    "padding",
    "crease",
    "bounces",
];

/// One `[mesh]` section: a loaded mesh file and where it stands.
#[derive(Debug, Clone)]
pub struct MeshSpec {
    /// The `name` key.
    pub name: String,
    /// The mesh file, resolved against the scene's folder.
    pub file: PathBuf,
    /// Translation `x y z`.
    pub position: Vec3,
    /// `pitch yaw roll` in degrees.
    pub rotation_deg: Vec3,
    /// Scale per axis.
    pub scale: Vec3,
    /// Line of the `[mesh]` header.
    pub line: usize,
    /// The file's triangles, shared by every `[mesh]` that names the same file.
    pub mesh: Arc<MeshData>,
    /// Local → world: see [`crate::geometry::mesh::placement`].
    pub transform: Affine3A,
    /// `lightmap` (default yes): whether the mesh gets lumels of its own when objects
    /// are on (docs/objects.md); with `no` it only casts shadows.
    pub lightmap: bool,
    /// `albedo` (linear RGB); None: the file's own colour, else [`DEFAULT_MESH_ALBEDO`].
    pub albedo: Option<[f32; 3]>,
}

impl MeshSpec {
    /// Its albedo: `albedo`, else the file's colour, else [`DEFAULT_MESH_ALBEDO`].
    pub fn reflectance(&self) -> [f32; 3] {
        self.albedo
            .or(self.mesh.albedo)
            .unwrap_or([DEFAULT_MESH_ALBEDO; 3])
    }

    /// The eight world-space corners of the placed mesh's local bounding box.
    pub fn world_corners(&self) -> [Vec3; 8] {
        let (lo, hi) = self.mesh.bounds();
        crate::geometry::box_corners(lo, hi).map(|c| self.transform.transform_point3(c))
    }
}

impl Scene {
    /// Every mesh triangle in world space, in file order.
    pub fn mesh_triangles(&self) -> Vec<[Vec3; 3]> {
        let mut out = Vec::new();
        for m in &self.meshes {
            let world: Vec<Vec3> = m
                .mesh
                .positions
                .iter()
                .map(|p| m.transform.transform_point3(*p))
                .collect();
            out.extend(
                m.mesh
                    .triangles
                    .iter()
                    .map(|t| t.map(|i| world[i as usize])),
            );
        }
        out
    }
}

/// The `[bake]` section: defaults that command-line flags override.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeSettings {
    /// K, the number of sky directions of the fixed set (0 = plain ambient); None: the
    /// quality picks the sky estimator.
    pub sky_samples: Option<u32>,
    /// N, the cpu baker's plain N×N samples per lumel (default: the quality's sampling).
    pub supersample: Option<u32>,
    /// `quality` (default: normal).
    pub quality: Option<crate::quality::Quality>,
    /// Gaussian blur σ in lumels (default 0 = off).
    pub blur: f32,
    /// With a seed, the cpu baker rotates the sky set about y per lumel, pseudo-randomly.
    pub seed: Option<u64>,
    /// `output` (default light), with its line for errors.
    pub output: Option<(quantity::Quantity, usize)>,
    /// `objects` (default no): lightmaps for the meshes too (docs/objects.md).
    pub objects: bool,
    /// `texel`: the world size of an object-atlas texel (default: the terrain's lumel).
    pub texel: Option<f32>,
    /// `bounces` (default 0): diffuse bounces of light (docs/bounces.md).
    pub bounces: u32,
    /// `padding` (default [`DEFAULT_PADDING`]): texels between the object atlas's charts
    /// and instances (SPEC §8).
    pub padding: u32,
    /// `crease` (default [`DEFAULT_CREASE_DEG`]): degrees between two faces' normals
    /// above which a generated chart does not cross their edge (SPEC §8).
    pub crease_deg: f32,
}

/// `[bake] padding`'s default: bilinear filtering down to the second mip level (SPEC §8).
pub const DEFAULT_PADDING: u32 = 4;
/// The least `[bake] padding` lumel takes: charts closer than 2 texels would touch
/// through a corner (each chart is its 8-connected texels).
pub const MIN_PADDING: u32 = 2;
/// The most `[bake] padding` lumel takes.
pub const MAX_PADDING: u32 = 32;
/// `[bake] crease`'s default, in degrees (SPEC §8).
pub const DEFAULT_CREASE_DEG: f32 = 30.0;

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            sky_samples: None,
            supersample: None,
            quality: None,
            blur: 0.0,
            seed: None,
            output: None,
            objects: false,
            texel: None,
            bounces: 0,
            padding: DEFAULT_PADDING,
            crease_deg: DEFAULT_CREASE_DEG,
        }
    }
}

/// A loaded, checked scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file.
    pub path: PathBuf,
    /// The terrain.
    pub terrain: TerrainSpec,
    /// All lights in file order.
    pub lights: Vec<Light>,
    /// All meshes in file order.
    pub meshes: Vec<MeshSpec>,
    /// `[bake]` settings.
    pub bake: BakeSettings,
    /// Warnings (unknown keys, colour heightmaps), each starting with `file:line:`.
    pub warnings: Vec<String>,
    /// The keys only `output = radiation` reads (a sun path's `days`, `day_step`,
    /// `linke`; `[terrain] elevation`) where the file gives them, with their lines: a
    /// bake of another output warns that it ignores them.
    pub radiation_keys: Vec<(&'static str, usize)>,
    /// Values worked out from the scene once and kept (see [`Memo`]).
    pub memo: Memo,
    /// Every file the scene made lumel read, with its role (the heightmap, a mesh's
    /// buffers and textures), and the scene file itself: what no output may be.
    pub inputs: inputs::Inputs,
}

/// What a bake works out from a scene once and keeps for the next bake of it: the
/// Vulkan baker's sky directions per quality (`bake::sky_pilot`). Clones share it, so
/// whoever changes a loaded scene's terrain, meshes or lights gives it a new one.
#[derive(Debug, Clone, Default)]
pub struct Memo(std::sync::Arc<std::sync::Mutex<Vec<(String, u32)>>>);

impl Memo {
    /// The value kept under `key`, else `make()`'s, kept.
    pub fn get_or(&self, key: &str, make: impl FnOnce() -> u32) -> u32 {
        if let Some(v) = self.lock().iter().find(|(k, _)| k == key).map(|e| e.1) {
            return v;
        }
        let v = make();
        self.lock().push((key.to_string(), v));
        v
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(String, u32)>> {
        // A panic while the lock was held leaves whole entries: the data is still good.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Scene {
    /// The scene whose light is `q` (docs/gis.md): itself for light; for the sky-view
    /// factor one white sky (the bakers count it by solid angle); for insolation its
    /// sun paths alone, each sample weighing its beam energy in Wh/m². A new
    /// [`Memo`]: what was worked out for the old lights does not hold for the new.
    pub fn for_quantity(&self, q: quantity::Quantity) -> Scene {
        use quantity::Quantity;
        let lights = match q {
            // Radiation is r.sun's model over the sun paths, not a light (src/radiation).
            Quantity::Light | Quantity::Radiation => return self.clone(),
            Quantity::Svf => vec![Light {
                name: "sky-view factor".into(),
                kind: LightKind::Ambient,
                color: [1.0; 3],
            }],
            Quantity::Insolation => self
                .lights
                .iter()
                .filter_map(|l| match &l.kind {
                    LightKind::SunPath(p) => Some(Light {
                        kind: LightKind::SunPath(SunPath { beam: true, ..*p }),
                        ..l.clone()
                    }),
                    _ => None,
                })
                .collect(),
        };
        Scene {
            lights,
            memo: Memo::default(),
            ..self.clone()
        }
    }

    /// Reads, parses and checks a scene file, decoding its heightmap; every path it
    /// names must lie inside its folder ([`paths::Confinement`]).
    pub fn load(path: &Path) -> Result<Scene> {
        Self::load_with(path, false)
    }

    /// [`Scene::load`]; with `allow_outside`, paths may lead anywhere.
    pub fn load_with(path: &Path, allow_outside: bool) -> Result<Scene> {
        let bytes = inputs::read_file(path, "a scene file")?;
        Self::parse_with(path, ini::decode(path, &bytes)?, allow_outside)
    }

    /// Parses scene text as if it were the file `path` (paths resolve against its
    /// folder and must stay inside it).
    pub fn parse(path: &Path, text: &str) -> Result<Scene> {
        Self::parse_with(path, text, false)
    }

    /// [`Scene::parse`]; with `allow_outside`, paths may lead anywhere.
    pub fn parse_with(path: &Path, text: &str, allow_outside: bool) -> Result<Scene> {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let sections = ini::parse(path, text)?;
        let mut cx = Cx {
            file: path,
            dir: &dir,
            confinement: paths::Confinement::new(&dir, allow_outside),
            warnings: Vec::new(),
            mesh_files: HashMap::new(),
            missing_latitude: Vec::new(),
            radiation_keys: Vec::new(),
        };
        let mut terrain: Option<TerrainSpec> = None;
        let mut terrain_line = 0;
        let mut lights = Vec::new();
        let mut meshes = Vec::new();
        let mut bake: Option<BakeSettings> = None;
        for section in &sections {
            match section.name.as_str() {
                "terrain" => {
                    if terrain.is_some() {
                        return Err(Error::input(
                            path,
                            section.line,
                            format!(
                                "a second [terrain] section; expected exactly one (the first is on line {terrain_line})"
                            ),
                        ));
                    }
                    terrain_line = section.line;
                    terrain = Some(cx.terrain(section)?);
                }
                "light" => lights.push(cx.light(section)?),
                "mesh" => meshes.push(cx.mesh(section)?),
                "bake" => {
                    if bake.is_some() {
                        return Err(Error::input(
                            path,
                            section.line,
                            "a second [bake] section; expected at most one",
                        ));
                    }
                    bake = Some(cx.bake(section)?);
                }
                other => {
                    return Err(Error::input(
                        path,
                        section.line,
                        format!(
                        "unknown section [{other}]; expected [terrain], [light], [mesh] or [bake]"
                    ),
                    ))
                }
            }
        }
        let Some(terrain) = terrain else {
            return Err(Error::input(
                path,
                0,
                "no [terrain] section; expected exactly one",
            ));
        };
        for l in &mut lights {
            if let LightKind::Point { range, .. } = &mut l.kind {
                if *range == 0.0 {
                    *range = terrain.longer_side() / 8.0;
                }
            }
        }
        for m in &meshes {
            check_placement(path, &terrain, m)?;
        }
        let centre_latitude = terrain.ground.as_ref().and_then(|g| g.centre_latitude);
        let mut missing = cx.missing_latitude.iter();
        for l in &mut lights {
            if let LightKind::SunPath(p) = &mut l.kind {
                if p.latitude.is_nan() {
                    let line = missing.next().copied().unwrap_or(0);
                    p.latitude = centre_latitude.ok_or_else(|| {
                        Error::input(path, line, "a sun path (`type = 4`) has no `latitude`; expected a latitude in degrees between −90 and 90 (both exclusive), or a heightmap in a geographic CRS, whose centre latitude is the default")
                    })?;
                }
            }
        }
        let svf = matches!(bake, Some(b) if matches!(b.output, Some((quantity::Quantity::Svf, _))));
        if lights.is_empty() && !svf {
            // A valid scene (every lumel holds 0), but almost certainly a forgotten light.
            cx.warnings.push(format!(
                "{}: no [light] section: every lumel is 0 (black)",
                path.display()
            ));
        }
        Ok(Scene {
            path: path.to_path_buf(),
            terrain,
            lights,
            meshes,
            bake: bake.unwrap_or_default(),
            warnings: cx.warnings,
            radiation_keys: cx.radiation_keys,
            memo: Memo::default(),
            inputs: cx.confinement.read.with(&[("the scene", path)]),
        })
    }
}

/// How far from the terrain a placed mesh may reach, in terrain sizes: f32 keeps 24
/// bits, so at 1000 × the terrain's size from it a coordinate still resolves about
/// 1/16000 of the terrain's size — its cells' detail. Past that, meshes vanished or
/// blackened everything, and at `scale = 1e19` the BVH builder (obvhs) panicked.
pub const MAX_MESH_REACH: f32 = 1000.0;

/// Refuses a placement whose world coordinates leave [`MAX_MESH_REACH`] terrain sizes
/// around the terrain (or are not finite).
fn check_placement(file: &Path, terrain: &TerrainSpec, m: &MeshSpec) -> Result<()> {
    let side = terrain.longer_side();
    let limit = MAX_MESH_REACH * side;
    let centre = glam::Vec3::new(terrain.size[0] / 2.0, 0.0, terrain.size[1] / 2.0);
    let far = m
        .world_corners()
        .iter()
        .map(|c| (*c - centre).abs().max_element())
        .fold(
            0.0f32,
            |a, b| if b.is_nan() { f32::INFINITY } else { a.max(b) },
        );
    if far <= limit {
        return Ok(());
    }
    Err(Error::input(
        file,
        m.line,
        format!(
            "mesh `{}` ({}) reaches {far:e} units from the terrain's centre; expected at most {MAX_MESH_REACH} × the terrain's size ({limit:e}), where f32 coordinates still resolve the terrain (check `scale` and the position)",
            m.name,
            m.file.display()
        ),
    ))
}

/// Parsing context: the file for messages, its folder for paths, collected warnings.
struct Cx<'a> {
    file: &'a Path,
    dir: &'a Path,
    /// Where the paths it names may lead.
    confinement: paths::Confinement,
    warnings: Vec<String>,
    /// Mesh files already read, so a file placed a thousand times is read once.
    mesh_files: HashMap<PathBuf, Arc<MeshData>>,
    /// The section lines of sun paths without `latitude`, in file order.
    missing_latitude: Vec<usize>,
    /// See [`Scene::radiation_keys`].
    radiation_keys: Vec<(&'static str, usize)>,
}

impl Cx<'_> {
    fn err(&self, line: usize, message: impl Into<String>) -> Error {
        Error::input(self.file, line, message)
    }

    /// Checks that every key is known and given once; warns about unknown keys.
    fn keys<'s>(&mut self, section: &'s Section, known: &[&str]) -> Result<Keys<'s>> {
        let mut seen: Vec<&Entry> = Vec::new();
        for e in &section.entries {
            if !known.contains(&e.key.as_str()) {
                self.warnings.push(format!(
                    "{}:{}: unknown key `{}` in [{}] (ignored)",
                    self.file.display(),
                    e.line,
                    e.key,
                    section.name
                ));
                continue;
            }
            if let Some(first) = seen.iter().find(|s| s.key == e.key) {
                return Err(self.err(
                    e.line,
                    format!(
                        "key `{}` given twice in [{}]; expected it once (first on line {})",
                        e.key, section.name, first.line
                    ),
                ));
            }
            seen.push(e);
        }
        Ok(Keys(seen))
    }

    fn number(&self, e: &Entry, what: &str) -> Result<f64> {
        match e.value.parse::<f64>() {
            Ok(v) if v.is_finite() && v.abs() <= MAX_COORDINATE => Ok(v),
            Ok(v) if v.is_finite() => Err(self.err(
                e.line,
                format!(
                    "`{} = {}`: expected {what} of at most {MAX_COORDINATE:e} in magnitude (lumel computes in f32)",
                    e.key, e.value
                ),
            )),
            _ => Err(self.err(
                e.line,
                format!("`{} = {}`: expected {what}", e.key, e.value),
            )),
        }
    }

    /// `size = S` or `size = SX, SZ`, each positive and at most [`MAX_COORDINATE`].
    fn sides(&self, e: &Entry) -> Result<[f64; 2]> {
        let parts: Vec<&str> = e.value.split(',').map(str::trim).collect();
        let bad = || {
            self.err(
                e.line,
                format!(
                    "`size = {}`: expected a positive number S or two, SX, SZ (each at most {MAX_COORDINATE:e})",
                    e.value
                ),
            )
        };
        let v: Vec<f64> = parts
            .iter()
            .map(|p| p.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad())?;
        if !v
            .iter()
            .all(|&x| x.is_finite() && x > 0.0 && x <= MAX_COORDINATE)
        {
            return Err(bad());
        }
        match v[..] {
            [s] => Ok([s, s]),
            [sx, sz] => Ok([sx, sz]),
            _ => Err(bad()),
        }
    }

    fn positive(&self, e: &Entry) -> Result<f64> {
        let v = self.number(e, "a positive number")?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                e.line,
                format!("`{} = {}`: expected a positive number", e.key, e.value),
            ))
        }
    }

    fn non_negative(&self, e: &Entry) -> Result<f64> {
        let v = self.number(e, "a number ≥ 0")?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                e.line,
                format!("`{} = {}`: expected a number ≥ 0", e.key, e.value),
            ))
        }
    }

    fn integer(&self, e: &Entry, min: u64, max: u64) -> Result<u64> {
        match e.value.parse::<u64>() {
            Ok(v) if (min..=max).contains(&v) => Ok(v),
            _ => Err(self.err(
                e.line,
                format!(
                    "`{} = {}`: expected a whole number from {min} to {max}",
                    e.key, e.value
                ),
            )),
        }
    }

    fn vector(&self, e: &Entry, what: &str) -> Result<Vec<f64>> {
        e.value
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && v.abs() <= MAX_COORDINATE)
            })
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| {
                self.err(
                    e.line,
                    format!("`{} = {}`: expected {what}", e.key, e.value),
                )
            })
    }

    fn file(&self, e: &Entry, what: &str) -> Result<PathBuf> {
        if e.value.is_empty() {
            return Err(self.err(
                e.line,
                format!("`{}` is empty; expected a path to {what}", e.key),
            ));
        }
        let p = self.dir.join(&e.value);
        // Checked before it is opened: a FIFO would block the open forever.
        self.confinement
            .input(&format!("`{}` ({what})", e.key), &e.value, &p)
            .map_err(|m| self.err(e.line, format!("{m}; expected {what}")))?;
        Ok(p)
    }

    fn terrain(&mut self, s: &Section) -> Result<TerrainSpec> {
        let keys = self.keys(s, TERRAIN_KEYS)?;
        let nodata = match keys
            .get("nodata")
            .map(|e| (e, e.value.to_ascii_lowercase()))
        {
            None => Nodata::Error,
            Some((_, v)) if v == "error" => Nodata::Error,
            Some((_, v)) if v == "fill" => Nodata::Fill,
            Some((e, _)) => {
                return Err(self.err(
                    e.line,
                    format!("`nodata = {}`: expected error or fill", e.value),
                ))
            }
        };
        let hm = keys.get("heightmap").ok_or_else(|| {
            self.err(
                s.line,
                "[terrain] has no `heightmap`; expected a path to a grey image",
            )
        })?;
        let heightmap_path = self.file(hm, "a heightmap image")?;
        let heightmap = Heightmap::load(
            &heightmap_path,
            self.file,
            hm.line,
            nodata,
            &mut self.warnings,
        )?;
        let (size, ground) =
            self.terrain_size([s.line, hm.line], &keys, &heightmap_path, &heightmap)?;
        let height = match (keys.get("height"), heightmap.kind) {
            (Some(e), _) => self.non_negative(e)?,
            (None, SampleKind::Grey) => size[0].max(size[1]),
            (None, SampleKind::Elevation) => 1.0,
        };
        self.check_relief(s, &keys, hm.line, &heightmap, size, height)?;
        let material = self.material(&keys)?;
        let material_scale = match keys.get("materialscale") {
            Some(e) => self.positive(e)? as f32,
            None => 1.0,
        };
        let lightmap = match keys.get("lightmap") {
            Some(e) if e.value.is_empty() => {
                return Err(self.err(e.line, "`lightmap` is empty; expected an output path"))
            }
            Some(e) => {
                let p = self.dir.join(&e.value);
                self.confinement
                    .check(&e.value, &p)
                    .map_err(|m| self.err(e.line, m))?;
                Some(p)
            }
            None => None,
        };
        let lightmap_size = self.lightmap_size(&keys, size)?;
        Ok(TerrainSpec {
            size: [size[0] as f32, size[1] as f32],
            height: height as f32,
            heightmap_path,
            heightmap,
            material,
            material_scale,
            lightmap,
            lightmap_size,
            ground,
            albedo: keys.get("albedo").map(|e| self.albedo(e)).transpose()?,
            elevation: match keys.get("elevation") {
                Some(e) => {
                    self.radiation_keys.push(("elevation", e.line));
                    self.number(e, "the elevation of height 0 in metres")?
                }
                None => 0.0,
            },
        })
    }

    /// Heights finite in f32 once scaled, cells not too small, relief not too many
    /// cells high (lumel computes in f32).
    fn check_relief(
        &self,
        s: &Section,
        keys: &Keys,
        hm_line: usize,
        heightmap: &Heightmap,
        size: [f64; 2],
        height: f64,
    ) -> Result<()> {
        // Heights must stay finite in f32 once scaled.
        let top = heightmap
            .values
            .iter()
            .fold(0f64, |m, v| m.max(v.abs() as f64))
            * height;
        if top > MAX_COORDINATE {
            let line = keys.get("height").map_or(hm_line, |e| e.line);
            return Err(self.err(
                line,
                format!("heights reach {top:e} (height × the largest value); expected at most {MAX_COORDINATE:e}"),
            ));
        }
        // f32 squares lengths (normals, distances): cells far below 1e-12 underflow
        // them, heights a million cells high lose the cells to rounding.
        let cell = (size[0] / (heightmap.width as f64 - 1.0))
            .min(size[1] / (heightmap.height as f64 - 1.0));
        if cell < MIN_CELL {
            let line = keys.get("size").map_or(s.line, |e| e.line);
            return Err(self.err(
                line,
                format!("a heightmap cell is {cell:e} units wide; expected at least {MIN_CELL:e} (lumel computes in f32)"),
            ));
        }
        if top > MAX_RELIEF * cell {
            let line = keys.get("height").map_or(hm_line, |e| e.line);
            return Err(self.err(
                line,
                format!("heights reach {top:e}, {:.3e} cells of {cell:e}; expected at most {MAX_RELIEF:e} cells (lumel computes in f32)", top / cell),
            ));
        }
        Ok(())
    }

    /// `material`: the image's path, its header read (exit 2 naming it when broken).
    fn material(&self, keys: &Keys) -> Result<Option<PathBuf>> {
        Ok(match keys.get("material") {
            Some(e) => {
                let p = self.file(e, "a material image")?;
                image::ImageReader::open(&p)
                    .and_then(|r| r.with_guessed_format())
                    .map_err(|err| {
                        self.err(
                            e.line,
                            format!("cannot read material {}: {err}", p.display()),
                        )
                    })?
                    // The header only: a bake never uses the texture (decoding the
                    // jacksboro material was 10 of a bake's 12 ms of loading); the
                    // preview decodes it, and a body broken behind a sound header is
                    // its error (exit 2, naming the file).
                    .into_dimensions()
                    .map_err(|err| {
                        self.err(
                            e.line,
                            format!(
                                "cannot decode material {}: {err}; expected an image",
                                p.display()
                            ),
                        )
                    })?;
                Some(p)
            }
            None => None,
        })
    }

    /// `lightmapsize`: N (along the longer side) or WxH; by default 256 along the
    /// longer side.
    fn lightmap_size(&self, keys: &Keys, size: [f64; 2]) -> Result<(u32, u32)> {
        Ok(match keys.get("lightmapsize") {
            // N alone: N along the longer side, as the default 256 (a square terrain:
            // N×N); WxH as written.
            Some(e) if !e.value.contains(['x', 'X']) => {
                let (n, _) = parse_size(&e.value).ok_or_else(|| {
                    self.err(
                        e.line,
                        format!(
                            "`lightmapsize = {}`: expected N or WxH, whole numbers from 1 to {MAX_LIGHTMAP_SIDE}",
                            e.value
                        ),
                    )
                })?;
                proportional_lightmap_size([size[0] as f32, size[1] as f32], n)
            }
            Some(e) => parse_size(&e.value).ok_or_else(|| {
                self.err(
                    e.line,
                    format!(
                        "`lightmapsize = {}`: expected N or WxH, whole numbers from 1 to {MAX_LIGHTMAP_SIDE}",
                        e.value
                    ),
                )
            })?,
            None => default_lightmap_size([size[0] as f32, size[1] as f32]),
        })
    }

    /// `size = S`, `SX, SZ` or `auto` (the default for a georeferenced GeoTIFF): the
    /// sides, and what the georeferencing says of them. A given size that disagrees
    /// with the raster's by more than 1 % is a warning naming both.
    fn terrain_size(
        &mut self,
        [section_line, heightmap_line]: [usize; 2],
        keys: &Keys,
        path: &Path,
        hm: &Heightmap,
    ) -> Result<([f64; 2], Option<ground::GroundSize>)> {
        let entry = keys.get("size");
        let auto = entry.is_none_or(|e| e.value.trim().eq_ignore_ascii_case("auto"));
        let line = entry.map_or(heightmap_line, |e| e.line);
        let Some(geo) = &hm.geo else {
            return match entry {
                Some(e) if !auto => Ok((self.sides(e)?, None)),
                Some(_) => Err(self.err(
                    line,
                    format!("`size = auto`: heightmap {} has no georeferencing; expected a GeoTIFF with a CRS, or `size = S` or `SX, SZ`", path.display()),
                )),
                None => Err(self.err(
                    section_line,
                    "[terrain] has no `size`; expected a positive number (or a georeferenced GeoTIFF heightmap, for `size = auto`)",
                )),
            };
        };
        let ground = ground::ground_size(geo, hm.width, hm.height);
        match (entry, ground) {
            (Some(e), ground) if !auto => {
                let size = self.sides(e)?;
                if let Ok(g) = &ground {
                    let off = (0..2).map(|k| (size[k] / g.size[k] - 1.0).abs()).fold(0.0, f64::max);
                    if off > 0.01 {
                        self.warnings.push(format!(
                            "{}:{}: `size = {}` differs from the raster's {:.1}, {:.1} m ({}) by {:.1} %",
                            self.file.display(), e.line, e.value, g.size[0], g.size[1], g.crs, off * 100.0
                        ));
                    }
                }
                Ok((size, ground.ok()))
            }
            (_, Ok(g)) => Ok((g.size, Some(g))),
            (_, Err(why)) => Err(self.err(
                line,
                format!("`size = auto`: lumel cannot size heightmap {}: {why}; expected `size = S` or `SX, SZ`", path.display()),
            )),
        }
    }

    fn light(&mut self, s: &Section) -> Result<Light> {
        let keys = self.keys(s, LIGHT_KEYS)?;
        let mut position = [0.0f32; 3];
        for (i, k) in ["x", "y", "z", "roll"].iter().enumerate() {
            if let Some(e) = keys.get(k) {
                let v = self.number(e, "a number")?;
                if i < 3 {
                    position[i] = v as f32;
                }
            }
        }
        let ty = keys.get("type").ok_or_else(|| {
            self.err(
                s.line,
                "[light] has no `type`; expected 1 (ambient), 2 (directional), 3 (point), 4 (sun path) or 5 (image sky)",
            )
        })?;
        // `intensity` multiplies the colour (a lamp brighter than 255 is `intensity =
        // 4`); the product is taken in f64 from value/255, so `red = 100, intensity = 2`
        // is `red = 200` to the bit.
        let intensity = match keys.get("intensity") {
            Some(e) => {
                let k = self.number(e, "a number ≥ 0")?;
                if !(k >= 0.0 && k.is_finite()) {
                    return Err(self.err(
                        e.line,
                        format!("`intensity = {}`: expected a finite number ≥ 0", e.value),
                    ));
                }
                k
            }
            None => 1.0,
        };
        let mut color = [intensity as f32; 3];
        for (i, k) in ["red", "green", "blue"].iter().enumerate() {
            if let Some(e) = keys.get(k) {
                let v = self.number(e, "a colour value from 0 to 255")?;
                if !(0.0..=255.0).contains(&v) {
                    return Err(self.err(
                        e.line,
                        format!("`{k} = {}`: expected a colour value from 0 to 255", e.value),
                    ));
                }
                color[i] = (v / 255.0 * intensity) as f32;
            }
        }
        let angle = |k: &str| -> Result<f64> {
            keys.get(k)
                .map(|e| self.number(e, "an angle in degrees"))
                .unwrap_or(Ok(0.0))
        };
        let (pitch, yaw) = (angle("pitch")?, angle("yaw")?);
        let kind = match ty.value.as_str() {
            "1" => LightKind::Ambient,
            "2" => {
                let travel = match keys.get("direction") {
                    Some(e) => {
                        let v = self.vector(e, "three numbers dx, dy, dz")?;
                        let d = match v[..] {
                            [x, y, z] => Vec3::new(x as f32, y as f32, z as f32),
                            _ => {
                                return Err(self.err(
                                    e.line,
                                    format!(
                                        "`direction = {}`: expected three numbers dx, dy, dz",
                                        e.value
                                    ),
                                ))
                            }
                        };
                        if !d.is_finite() || d.length() <= 1e-12 {
                            return Err(self.err(
                                e.line,
                                format!("`direction = {}`: expected a non-zero vector", e.value),
                            ));
                        }
                        d.normalize()
                    }
                    None => travel_from_angles(pitch, yaw),
                };
                LightKind::Directional { travel }
            }
            "3" => LightKind::Point {
                position: Vec3::from(position),
                // 0 until the terrain is known: then max(SX, SZ)/8 (see `parse`).
                range: match keys.get("range") {
                    Some(e) => self.positive(e)? as f32,
                    None => 0.0,
                },
            },
            "4" => {
                let path = self.sun_path(s.line, &keys)?;
                if path.latitude.is_nan() {
                    self.missing_latitude.push(s.line);
                }
                for k in ["days", "day_step", "linke"] {
                    if let Some(e) = keys.get(k) {
                        self.radiation_keys.push((k, e.line));
                    }
                }
                LightKind::SunPath(path)
            }
            "5" => self.image_sky(s.line, &keys, color)?,
            _ => {
                return Err(self.err(
                    ty.line,
                    format!(
                    "`type = {}`: expected 1 (ambient), 2 (directional), 3 (point), 4 (sun path) or 5 (image sky)",
                    ty.value
                ),
                ))
            }
        };
        Ok(Light {
            name: keys
                .get("name")
                .map(|e| e.value.clone())
                .unwrap_or_default(),
            kind,
            color,
        })
    }

    /// A `type = 5` light's map (read now, so a bad file names its line), rotation and
    /// colour.
    fn image_sky(&mut self, line: usize, keys: &Keys, color: [f32; 3]) -> Result<LightKind> {
        let e = keys.get("file").ok_or_else(|| {
            self.err(
                line,
                "`type = 5` has no `file`; expected `file = SKY.exr` or `SKY.hdr` (an equirectangular map in the scene's folder)",
            )
        })?;
        let path = self.file(e, "an equirectangular .exr or .hdr sky map")?;
        let image = sky_image::SkyImage::load(&path).map_err(|m| self.err(e.line, m))?;
        let rotation = match keys.get("rotation") {
            Some(r) => {
                let v = self.number(r, "an angle in degrees")?;
                if !v.is_finite() || v.abs() > 1e6 {
                    return Err(self.err(
                        r.line,
                        format!("`rotation = {}`: expected an angle in degrees", r.value),
                    ));
                }
                v
            }
            None => 0.0,
        };
        Ok(LightKind::Image(image_sky::MapLight {
            image: Arc::new(image),
            rotation,
            color,
        }))
    }

    fn mesh(&mut self, s: &Section) -> Result<MeshSpec> {
        let keys = self.keys(s, MESH_KEYS)?;
        let num = |k: &str| -> Result<f32> {
            keys.get(k)
                .map(|e| self.number(e, "a number"))
                .unwrap_or(Ok(0.0))
                .map(|v| v as f32)
        };
        let position = Vec3::new(num("x")?, num("y")?, num("z")?);
        let rotation_deg = Vec3::new(num("pitch")?, num("yaw")?, num("roll")?);
        let scale = match keys.get("scale") {
            Some(e) => {
                let v = self.vector(e, "a scale s or sx, sy, sz")?;
                let s = match v[..] {
                    [s] => Vec3::splat(s as f32),
                    [x, y, z] => Vec3::new(x as f32, y as f32, z as f32),
                    _ => {
                        return Err(self.err(
                            e.line,
                            format!("`scale = {}`: expected s or sx, sy, sz", e.value),
                        ))
                    }
                };
                if s.min_element() <= 0.0 {
                    return Err(self.err(
                        e.line,
                        format!("`scale = {}`: expected positive scale factors", e.value),
                    ));
                }
                s
            }
            None => Vec3::ONE,
        };
        let f = keys
            .get("file")
            .ok_or_else(|| self.err(s.line, "[mesh] has no `file`; expected a path to a mesh"))?;
        let file = self.file(f, "a mesh file (.obj, .gltf, .glb or .b3d)")?;
        let mesh =
            match self.mesh_files.get(&file) {
                Some(m) => m.clone(),
                None => {
                    let m = Arc::new(MeshData::load_confined(&file, &self.confinement).map_err(
                        |e| self.err(f.line, format!("mesh file {}: {e}", file.display())),
                    )?);
                    self.mesh_files.insert(file.clone(), m.clone());
                    m
                }
            };
        Ok(MeshSpec {
            transform: placement(position, rotation_deg, scale),
            mesh,
            name: keys
                .get("name")
                .map(|e| e.value.clone())
                .unwrap_or_default(),
            file,
            position,
            rotation_deg,
            scale,
            line: s.line,
            lightmap: match keys.get("lightmap") {
                Some(e) => self.yes_no(e)?,
                None => true,
            },
            albedo: keys.get("albedo").map(|e| self.albedo(e)).transpose()?,
        })
    }

    /// `albedo = a` or `r, g, b`: linear reflectances, each in [0, 1].
    fn albedo(&self, e: &Entry) -> Result<[f32; 3]> {
        let bad = || {
            self.err(
                e.line,
                format!(
                    "`albedo = {}`: expected an albedo a or r, g, b, each from 0 to 1 (linear)",
                    e.value
                ),
            )
        };
        let v = self
            .vector(e, "an albedo a or r, g, b")
            .map_err(|_| bad())?;
        let rgb = match v[..] {
            [a] => [a; 3],
            [r, g, b] => [r, g, b],
            _ => return Err(bad()),
        };
        if rgb.iter().all(|c| (0.0..=1.0).contains(c)) {
            Ok(rgb.map(|c| c as f32))
        } else {
            Err(bad())
        }
    }

    /// `yes` or `no` (also `true`/`false`, `1`/`0`).
    fn yes_no(&self, e: &Entry) -> Result<bool> {
        match e.value.to_ascii_lowercase().as_str() {
            "yes" | "true" | "1" => Ok(true),
            "no" | "false" | "0" => Ok(false),
            _ => Err(self.err(
                e.line,
                format!("`{} = {}`: expected yes or no", e.key, e.value),
            )),
        }
    }

    fn bake(&mut self, s: &Section) -> Result<BakeSettings> {
        let keys = self.keys(s, BAKE_KEYS)?;
        let mut b = BakeSettings::default();
        if let Some(e) = keys.get("output") {
            let q = quantity::Quantity::parse(&e.value).ok_or_else(|| {
                self.err(
                    e.line,
                    format!("`output = {}`: expected light, svf or insolation", e.value),
                )
            })?;
            b.output = Some((q, e.line));
        }
        if let Some(e) = keys.get("skysamples") {
            b.sky_samples = Some(self.integer(e, 0, 4096)? as u32);
        }
        if let Some(e) = keys.get("supersample") {
            b.supersample = Some(self.integer(e, 1, 64)? as u32);
        }
        if let Some(e) = keys.get("quality") {
            b.quality = Some(crate::quality::Quality::parse(&e.value).ok_or_else(|| {
                self.err(
                    e.line,
                    format!(
                        "`quality = {}`: expected draft, normal, high or reference",
                        e.value
                    ),
                )
            })?);
        }
        if let Some(e) = keys.get("blur") {
            let max = crate::lightmap::part::MAX_BLUR;
            let v = self.non_negative(e)?;
            if v > max as f64 {
                return Err(self.err(
                    e.line,
                    format!(
                        "`blur = {}`: expected a blur σ from 0 to {max} lumels",
                        e.value
                    ),
                ));
            }
            b.blur = v as f32;
        }
        if let Some(e) = keys.get("seed") {
            b.seed = Some(self.integer(e, 0, u64::MAX)?);
        }
        if let Some(e) = keys.get("objects") {
            b.objects = self.yes_no(e)?;
        }
        if let Some(e) = keys.get("texel") {
            let v = self.number(e, "a texel size > 0 in world units")?;
            if v <= 0.0 {
                return Err(self.err(
                    e.line,
                    format!(
                        "`texel = {}`: expected a texel size > 0 in world units",
                        e.value
                    ),
                ));
            }
            b.texel = Some(v as f32);
        }
        if let Some(e) = keys.get("bounces") {
            b.bounces = self.integer(e, 0, MAX_BOUNCES as u64)? as u32;
        }
        if let Some(e) = keys.get("padding") {
            b.padding = self.integer(e, MIN_PADDING as u64, MAX_PADDING as u64)? as u32;
        }
        if let Some(e) = keys.get("crease") {
            let what = "a crease angle in degrees from 0 to 180";
            let v = self.number(e, what)?;
            if !(0.0..=180.0).contains(&v) {
                return Err(self.err(e.line, format!("`crease = {}`: expected {what}", e.value)));
            }
            b.crease_deg = v as f32;
        }
        Ok(b)
    }
}

/// The checked keys of one section.
struct Keys<'s>(Vec<&'s Entry>);

impl<'s> Keys<'s> {
    fn get(&self, key: &str) -> Option<&'s Entry> {
        self.0.iter().copied().find(|e| e.key == key)
    }
}

/// Parses `N` or `WxH` (each 1..=[`MAX_LIGHTMAP_SIDE`]).
pub fn parse_size(s: &str) -> Option<(u32, u32)> {
    let s = s.trim();
    let (w, h) = match s.split_once(['x', 'X']) {
        Some((w, h)) => (w.trim().parse().ok()?, h.trim().parse().ok()?),
        None => {
            let n = s.parse().ok()?;
            (n, n)
        }
    };
    let ok = |v: u32| (1..=MAX_LIGHTMAP_SIDE).contains(&v);
    (ok(w) && ok(h)).then_some((w, h))
}
