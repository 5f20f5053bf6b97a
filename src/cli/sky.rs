//! `lumel sky`: the Preetham clear sky as an equirectangular map for `[light] type = 5`
//! (docs/skies.md, SPEC §12).

use super::check_output;
use anyhow::{Context, Result};
use clap::Args;
use lumel::lightmap::files::{self, Format};
use lumel::lightmap::output::Outputs;
use lumel::lightmap::Lightmap;
use lumel::tools::sky::{Preetham, TURBIDITY};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SkyArgs {
    /// The map to write: OpenEXR (.exr), 32-bit float linear radiance, W × W/2.
    #[arg(short, long)]
    output: PathBuf,
    /// Atmospheric turbidity T: 2 (a clear, blue sky) to 10 (haze).
    #[arg(long)]
    turbidity: f64,
    /// The sun's pitch above the horizon in degrees, 0 to 90 (a `type = 2` light's).
    #[arg(long, allow_negative_numbers = true)]
    pitch: f64,
    /// The sun's yaw in degrees (a `type = 2` light's).
    #[arg(long, allow_negative_numbers = true)]
    yaw: f64,
    /// The map's width W in pixels, even, 8 to 8192 (its height is W/2).
    #[arg(long, default_value_t = 512)]
    size: u32,
    /// Also write a picture of the map to look at: 8-bit sRGB PNG, each channel through
    /// x/(1 + x) (not a map to light with).
    #[arg(long, value_name = "OUT.png")]
    preview: Option<PathBuf>,
}

/// The flags checked at once, before anything is written.
struct SkyOptions {
    turbidity: f64,
    sun: glam::DVec3,
    size: u32,
}

impl SkyOptions {
    fn from_args(args: &SkyArgs) -> Result<Self, lumel::Error> {
        let usage = |m: String| lumel::Error::Usage(m);
        if !TURBIDITY.contains(&args.turbidity) {
            return Err(usage(format!(
                "--turbidity {}: expected a number from 2 to 10 (the range Preetham et al. fitted)",
                args.turbidity
            )));
        }
        if !(0.0..=90.0).contains(&args.pitch) {
            return Err(usage(format!(
                "--pitch {}: expected the sun's height above the horizon, 0 to 90 degrees",
                args.pitch
            )));
        }
        if !args.yaw.is_finite() {
            return Err(usage(format!("--yaw {}: expected degrees", args.yaw)));
        }
        if !(8..=8192).contains(&args.size) || !args.size.is_multiple_of(2) {
            return Err(usage(format!(
                "--size {}: expected an even width from 8 to 8192 pixels",
                args.size
            )));
        }
        if Format::from_path(&args.output) != Some(Format::Exr) {
            return Err(usage(format!(
                "{}: lumel sky writes OpenEXR; expected a .exr path",
                args.output.display()
            )));
        }
        if let Some(p) = &args.preview {
            if Format::from_path(p) != Some(Format::Png8) {
                return Err(usage(format!(
                    "--preview {}: the picture is a PNG; expected a .png path",
                    p.display()
                )));
            }
        }
        let travel = lumel::scene::lighting::travel_from_angles(args.pitch, args.yaw);
        Ok(SkyOptions {
            turbidity: args.turbidity,
            sun: -travel.as_dvec3(),
            size: args.size,
        })
    }
}

/// The map as an 8-bit sRGB PNG through x/(1 + x).
fn write_preview(map: &Lightmap, tmp: &std::path::Path) -> lumel::error::Result<()> {
    let encode = |x: f32| {
        let t = (x / (1.0 + x)).clamp(0.0, 1.0);
        let s = if t <= 0.003_130_8 {
            12.92 * t
        } else {
            1.055 * t.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let bytes: Vec<u8> = map.data.iter().flat_map(|p| p.map(encode)).collect();
    image::save_buffer_with_format(
        tmp,
        &bytes,
        map.width,
        map.height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| lumel::Error::Internal(format!("encoding the preview: {e}")))
}

/// Writes the map (and its picture).
pub fn run(args: SkyArgs) -> Result<bool> {
    let opts = SkyOptions::from_args(&args)?;
    check_output(&args.output)?;
    if let Some(p) = &args.preview {
        check_output(p)?;
        lumel::lightmap::output::distinct(&[("-o", &args.output), ("--preview", p)])?;
    }
    let sky = Preetham::new(opts.turbidity, opts.sun);
    let map = Lightmap {
        width: opts.size,
        height: opts.size / 2,
        data: sky.map(opts.size),
    };
    let mut out = Outputs::new();
    files::stage(
        &mut out,
        &map,
        &args.output,
        Format::Exr,
        &Default::default(),
    )?;
    if let Some(p) = &args.preview {
        out.stage(p, |tmp| write_preview(&map, tmp))?;
    }
    out.commit().context("writing the sky")?;
    outln!(
        "{}: {}x{} Preetham sky, turbidity {}, sun at pitch {} yaw {}",
        args.output.display(),
        map.width,
        map.height,
        args.turbidity,
        args.pitch,
        args.yaw
    );
    Ok(true)
}
