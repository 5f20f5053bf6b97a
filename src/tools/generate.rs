//! `lumel generate`: deterministic fractal heightmaps and ready-to-bake scene files.

use crate::error::{Error, Result};
use noise::{Fbm, MultiFractal, NoiseFn, Perlin, RidgedMulti, SuperSimplex};
use std::path::Path;

/// The look of a generated terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Style {
    /// fBm Perlin noise: rolling hills.
    Hills,
    /// Ridged multifractal noise: sharp ridges and deep valleys.
    Ridged,
    /// fBm quantised to flat steps: terraces with vertical risers.
    Terraces,
}

/// Grey values in [0, 1], `w × h`, row-major; the same for the same arguments. The
/// noise's features are sized by the longer side, so a rectangle is a window of the
/// square of that side, not a stretched square.
pub fn heights(w: usize, h: usize, seed: u32, style: Style) -> Vec<f32> {
    // Features per terrain side and octaves, chosen by eye for each style.
    let (features, octaves) = match style {
        Style::Hills => (3.0, 5),
        Style::Ridged => (2.0, 5),
        Style::Terraces => (2.0, 3),
    };
    let freq = features / w.max(h) as f64;
    let raw: Vec<f64> = match style {
        Style::Hills | Style::Terraces => {
            let f = Fbm::<Perlin>::new(seed)
                .set_octaves(octaves)
                .set_persistence(0.45);
            sample(w, h, freq, |p| f.get(p))
        }
        Style::Ridged => {
            let f = RidgedMulti::<SuperSimplex>::new(seed).set_octaves(octaves);
            sample(w, h, freq, |p| f.get(p))
        }
    };
    let (lo, hi) = raw
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = (hi - lo).max(1e-12);
    raw.into_iter()
        .map(|v| {
            let t = (v - lo) / span;
            match style {
                Style::Terraces => ((t * 6.0).floor().min(5.0) / 5.0) as f32,
                _ => t as f32,
            }
        })
        .collect()
}

fn sample(w: usize, h: usize, freq: f64, f: impl Fn([f64; 2]) -> f64) -> Vec<f64> {
    (0..w * h)
        .map(|k| f([(k % w) as f64 * freq, (k / w) as f64 * freq]))
        .collect()
}

/// Writes `values` (`w × h`, 0..1) as a 16-bit grey PNG, whole or not at all.
pub fn write_heightmap(path: &Path, w: usize, h: usize, values: &[f32]) -> Result<()> {
    let raw: Vec<u16> = values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w as u32, h as u32, raw)
        .ok_or_else(|| Error::input(path, 0, "the heightmap does not match its size"))?;
    crate::lightmap::files::write_atomic(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|source| Error::Encode {
                path: tmp.to_path_buf(),
                cause: source,
            })
    })
}

/// A scene file text for a generated `dims` heightmap: the longer side
/// [`SCENE_SIZE`] (square cells), height [`SCENE_HEIGHT`], a lightmap of 256 lumels
/// along the longer side (the other in proportion, docs/lumels.md), sky and a 30° sun; with
/// `material`, its `material` line.
pub fn scene_text(
    heightmap: &str,
    dims: [usize; 2],
    lightmap: &str,
    material: Option<&str>,
) -> String {
    let [sx, sz] = scene_size(dims);
    // A square scene names its lightmap size as it always did; a rectangle takes the
    // proportional default.
    let (size, lightmap_size) = if sx == sz {
        (format!("{sx}"), "lightmapsize = 256\n")
    } else {
        (format!("{sx}, {sz}"), "")
    };
    let material = material
        .map(|m| format!("material = {m}\n"))
        .unwrap_or_default();
    format!(
        "; made by `lumel generate`\n\
         [terrain]\n\
         size = {size}\n\
         height = 64\n\
         heightmap = {heightmap}\n\
         {material}\
         lightmap = {lightmap}\n\
         {lightmap_size}\
         \n\
         [light]\n\
         name = sky\n\
         type = 1\n\
         red = 70\n\
         green = 80\n\
         blue = 100\n\
         \n\
         [light]\n\
         name = sun\n\
         type = 2\n\
         pitch = 30\n\
         yaw = 60\n\
         red = 255\n\
         green = 240\n\
         blue = 215\n"
    )
}

/// Side S of a generated scene's terrain (world units; the longer side).
pub const SCENE_SIZE: f32 = 256.0;

/// (SX, SZ) of a generated scene over a `dims` heightmap: square cells, the longer
/// side [`SCENE_SIZE`].
pub fn scene_size(dims: [usize; 2]) -> [f32; 2] {
    let cells = [dims[0].max(2) - 1, dims[1].max(2) - 1];
    let longest = cells[0].max(cells[1]) as f32;
    cells.map(|c| SCENE_SIZE * c as f32 / longest)
}
/// Height H of a generated scene's terrain.
pub const SCENE_HEIGHT: f32 = 64.0;

/// What the generator scatters over a terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prop {
    /// A conifer ([`crate::geometry::mesh::shapes::tree`]), written as glTF binary.
    Tree,
    /// A boulder ([`crate::geometry::mesh::shapes::rock`]), written as Blitz3D.
    Rock,
}

impl Prop {
    /// The mesh file's name beside a scene called `stem`.
    pub fn file_name(self, stem: &str) -> String {
        match self {
            Prop::Tree => format!("{stem}-tree.glb"),
            Prop::Rock => format!("{stem}-rock.b3d"),
        }
    }
}

/// One scattered mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// Which mesh.
    pub prop: Prop,
    /// Where its local origin goes.
    pub position: glam::Vec3,
    /// Turn about y in degrees.
    pub yaw: f32,
    /// Uniform scale (the meshes are about one unit big).
    pub scale: f32,
}

/// Scatters `trees` trees (6–12 units tall) and `rocks` rocks (1.5–4 across) over a
/// generated terrain (`values`, `dims`, sides [`scene_size`], height [`SCENE_HEIGHT`]),
/// each set on the lowest point of the ground under its footprint; the same for the
/// same arguments.
pub fn scatter(values: &[f32], dims: [usize; 2], trees: u32, rocks: u32, seed: u64) -> Vec<Placed> {
    scatter_on(
        values,
        dims,
        scene_size(dims),
        SCENE_HEIGHT,
        trees,
        rocks,
        seed,
    )
}

/// [`scatter`] over any heightmap: `values` is `dims[0] × dims[1]` grey values of a
/// terrain of side `size` and height scale `height`.
pub fn scatter_on(
    values: &[f32],
    dims: [usize; 2],
    size: [f32; 2],
    height: f32,
    trees: u32,
    rocks: u32,
    seed: u64,
) -> Vec<Placed> {
    let mut rng = crate::geometry::mesh::shapes::Rng::new(seed);
    let terrain = crate::geometry::terrain::Terrain::from_heights_rect(
        dims[0],
        dims[1],
        size,
        values.iter().map(|v| v * height).collect(),
    );
    let mut out = Vec::with_capacity((trees + rocks) as usize);
    for k in 0..trees + rocks {
        let prop = if k < trees { Prop::Tree } else { Prop::Rock };
        let scale = match prop {
            Prop::Tree => rng.range(6.0, 12.0),
            Prop::Rock => rng.range(1.5, 4.0),
        };
        let x = rng.range(0.04, 0.96) * size[0];
        let z = rng.range(0.04, 0.96) * size[1];
        let r = 0.4 * scale;
        let ground = [(0.0, 0.0), (r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)]
            .iter()
            .map(|(dx, dz)| terrain.height_at(x + dx, z + dz))
            .fold(f32::INFINITY, f32::min);
        out.push(Placed {
            prop,
            position: glam::Vec3::new(x, ground, z),
            yaw: rng.range(0.0, 360.0),
            scale,
        });
    }
    out
}

/// Writes the tree (`.glb`) and rock (`.b3d`) meshes beside a scene called `stem` in `dir`.
pub fn write_props(dir: &Path, stem: &str) -> Result<()> {
    use crate::geometry::mesh::{shapes, write};
    crate::lightmap::files::write_bytes(
        &dir.join(Prop::Tree.file_name(stem)),
        &write::to_glb(&shapes::tree(1)),
    )?;
    crate::lightmap::files::write_bytes(
        &dir.join(Prop::Rock.file_name(stem)),
        &write::to_b3d(&shapes::rock(2)),
    )
}

/// `[mesh]` sections for `placed`, naming the files [`write_props`] writes.
pub fn mesh_sections(placed: &[Placed], stem: &str) -> String {
    let mut s = String::new();
    // Each kind numbered from 0: tree0, tree1, …, rock0, rock1, …
    let mut counts = [0usize; 2];
    for p in placed {
        let (name, slot) = match p.prop {
            Prop::Tree => ("tree", 0),
            Prop::Rock => ("rock", 1),
        };
        let k = counts[slot];
        counts[slot] += 1;
        s.push_str(&format!(
            "\n[mesh]\nname = {name}{k}\nfile = {}\nx = {:.3}\ny = {:.3}\nz = {:.3}\nyaw = {:.1}\nscale = {:.3}\n",
            p.prop.file_name(stem),
            p.position.x,
            p.position.y,
            p.position.z,
            p.yaw,
            p.scale
        ));
    }
    s
}
