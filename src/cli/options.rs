//! Flags → validated options in one step: the value parsers that refuse bad flags with
//! a message, and [`Overrides`], the one place a subcommand's flags are laid over the
//! scene's `[bake]` settings (flags win) to make a [`BakeOptions`].

use clap::Args;
use lumel::bake::quality::Quality;
use lumel::bake::{Backend, BakeOptions, Reduce};
use lumel::scene::quantity::Quantity;
use lumel::scene::{parse_size, Scene};

/// Insolation needs a sun path (`type = 4`): bad input naming the scene's `output`
/// line, or a usage error when `--output` asked for it.
fn check_quantity(scene: &Scene, q: Quantity, from_flag: bool) -> lumel::Result<()> {
    use lumel::scene::lighting::LightKind;
    let paths = scene
        .lights
        .iter()
        .any(|l| matches!(l.kind, LightKind::SunPath(_)));
    if !q.energy() || paths {
        return Ok(());
    }
    let what = format!(
        "output {} sums the sun paths' {}, and the scene has no [light] with `type = 4`; expected at least one sun path",
        q.name(),
        if q == Quantity::Radiation { "radiation" } else { "beam energy" }
    );
    match scene.bake.output {
        Some((_, line)) if !from_flag => Err(lumel::Error::input(&scene.path, line, what)),
        _ => Err(lumel::Error::Usage(format!(
            "{}: {what}",
            scene.path.display()
        ))),
    }
}

/// Whether the Vulkan validation layer is on: `--validate` or `LUMEL_VALIDATION=1` (the
/// one place the variable is read).
pub fn validation(flag: bool) -> lumel::Result<bool> {
    Ok(flag || lumel::env::switch("LUMEL_VALIDATION")?)
}

/// What a command line says about a bake; `None` (or false) where it says nothing, so
/// the scene's setting or the default holds.
#[derive(Debug, Default, Clone)]
pub struct Overrides {
    pub size: Option<(u32, u32)>,
    pub sky_samples: Option<u32>,
    pub quality: Option<Quality>,
    pub supersample: Option<u32>,
    pub passes: Option<u32>,
    pub device: Option<String>,
    pub blur: Option<f32>,
    pub backend: Option<Backend>,
    pub reduce: Option<Reduce>,
    pub tile_max: Option<u32>,
    pub pixels_per_lumel: Option<f64>,
    pub validate: bool,
    pub output: Option<Quantity>,
    pub objects: Option<bool>,
    pub bounces: Option<u32>,
    pub bounce_directions: Option<u32>,
}

impl Overrides {
    /// The scene's settings ([`BakeOptions::from_scene`]) with every given flag on top.
    pub fn options(&self, scene: &Scene) -> lumel::Result<BakeOptions> {
        let mut o = BakeOptions::from_scene(scene);
        let or = |flag: Option<u32>, scene: Option<u32>| flag.or(scene);
        o.size = self.size.unwrap_or(o.size);
        o.sky_samples = self.sky_samples.or(o.sky_samples);
        o.quality = self.quality.unwrap_or(o.quality);
        o.supersample = or(self.supersample, o.supersample);
        o.passes = or(self.passes, o.passes);
        o.device = self.device.clone().or(o.device);
        o.blur = self.blur.unwrap_or(o.blur);
        o.backend = self.backend.unwrap_or(o.backend);
        o.reduce = self.reduce.unwrap_or(o.reduce);
        o.tile_max = self.tile_max.or(o.tile_max);
        o.pixels_per_lumel = self.pixels_per_lumel.or(o.pixels_per_lumel);
        o.validate = validation(self.validate)?;
        o.output = self.output.unwrap_or(o.output);
        check_quantity(scene, o.output, self.output.is_some())?;
        o.objects = self.objects.unwrap_or(o.objects);
        o.bounces = self.bounces.unwrap_or(o.bounces);
        o.bounce_directions = self.bounce_directions;
        if o.bounces > 0 && o.output == Quantity::Svf {
            return Err(lumel::Error::Usage(format!(
                "{}: bounces light only light and insolation; the sky-view factor is geometry (drop --bounces or `[bake] bounces`)",
                scene.path.display()
            )));
        }
        if o.bounces > 0 && o.output == Quantity::Radiation {
            return Err(lumel::Error::Usage(format!(
                "{}: radiation's reflected band is r.sun's ground-reflected model; lumel's bounces do not apply to it (drop --bounces or `[bake] bounces`)",
                scene.path.display()
            )));
        }
        if o.objects && o.output != Quantity::Light {
            return Err(lumel::Error::Usage(format!(
                "{}: objects are lit only for `output = light`; the {} output is the terrain's alone (drop --objects or `[bake] objects`)",
                scene.path.display(),
                o.output.name()
            )));
        }
        Ok(o)
    }
}

/// Flags that set a bake's size and quality, shared by `bake` and `profile`.
#[derive(Args, Debug)]
pub struct QualityArgs {
    /// Lightmap size, N or WxH [default: the scene's `lightmapsize`, else 256].
    #[arg(long, value_parser = size_arg)]
    pub size: Option<(u32, u32)>,
    /// The sky by the fixed set (docs/lumels.md) of K directions (0 = plain ambient: A = 1), the
    /// study's way [default: [bake] skysamples, else the quality picks: cpu horizons in
    /// 8/16/32/64 sectors, Vulkan K from a pilot, at least 32/96/256 at
    /// draft/normal/high].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=4096))]
    pub sky_samples: Option<u32>,
    /// The promised error against the converged lightmap; each baker picks its
    /// samples, resolution and passes for it [default: [bake] quality, else normal].
    #[arg(long, value_enum)]
    pub quality: Option<Quality>,
    /// cpu: plain N×N samples per lumel instead of the quality's adaptive sampling
    /// [default: [bake] supersample].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub supersample: Option<u32>,
    /// vulkan: jittered passes per light direction [default: the quality's, 1].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub passes: Option<u32>,
    /// vulkan: device index or name (see `lumel devices`).
    #[arg(long)]
    pub device: Option<String>,
    /// What the lumels hold: light (RGB), svf (the sky-view factor, one band 0-1) or
    /// insolation (beam Wh/m² over the sun paths, one band; EXR or TIFF) [default:
    /// [bake] output, else light].
    #[arg(long, value_enum, value_name = "light|svf|insolation")]
    pub output: Option<Quantity>,
    /// Lightmaps for the meshes too: every [mesh] (but `lightmap = no`) gets texels in
    /// one object atlas, written as OUT-objects.<ext> with OUT-objects.json [default:
    /// [bake] objects, else off].
    #[arg(long, overrides_with = "no_objects")]
    pub objects: bool,
    /// The terrain alone, whatever `[bake] objects` says (the meshes still cast shadows).
    #[arg(long, overrides_with = "objects")]
    pub no_objects: bool,
    /// Diffuse bounces of light off the terrain and meshes, 0-8 (docs/bounces.md; both
    /// bakers) [default: [bake] bounces, else 0].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=8))]
    pub bounces: Option<u32>,
    /// vulkan: ray-bundle directions a bounce, each a line both ways (docs/bounces.md)
    /// [default: the quality's, 32/96/256 at draft/normal/high].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub bounce_directions: Option<u32>,
}

impl QualityArgs {
    /// These flags as overrides.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            size: self.size,
            sky_samples: self.sky_samples,
            quality: self.quality,
            supersample: self.supersample,
            passes: self.passes,
            device: self.device.clone(),
            output: self.output,
            objects: match (self.objects, self.no_objects) {
                (true, _) => Some(true),
                (_, true) => Some(false),
                _ => None,
            },
            bounces: self.bounces,
            bounce_directions: self.bounce_directions,
            ..Overrides::default()
        }
    }
}

pub fn vec3_arg(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| "expected X,Y,Z (three numbers)".to_string())?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(x, y, z)),
        _ => Err("expected X,Y,Z (three finite numbers)".into()),
    }
}

pub fn bound_arg(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err("expected a number ≥ 0".into()),
    }
}

pub fn ppl_arg(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.25..=64.0).contains(&v) => Ok(v),
        _ => Err("expected a number from 0.25 to 64".into()),
    }
}

pub fn size_arg(s: &str) -> Result<(u32, u32), String> {
    parse_size(s).ok_or_else(|| {
        format!(
            "expected N or WxH, whole numbers from 1 to {}",
            lumel::scene::MAX_LIGHTMAP_SIDE
        )
    })
}

pub fn sigma_arg(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (0.0..=lumel::lightmap::part::MAX_BLUR).contains(&v) => Ok(v),
        _ => Err(format!(
            "expected a blur σ from 0 to {} lumels",
            lumel::lightmap::part::MAX_BLUR
        )),
    }
}
