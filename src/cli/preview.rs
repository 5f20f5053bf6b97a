//! `lumel preview`: a picture of the lit terrain from a camera.

use super::options::{validation, vec3_arg, Overrides};
use super::{check_output, load_scene};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::ProgressBar;
use lumel::bake::backend;
use lumel::bake::{ms_since, Backend};
use lumel::lightmap::files;
use lumel::preview::camera::Camera;
use lumel::preview::objects::LitObjects;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct PreviewArgs {
    /// The scene file.
    scene: PathBuf,
    /// The lightmap to show [default: bake the scene first].
    #[arg(long, value_name = "LM.png|LM.exr")]
    lightmap: Option<PathBuf>,
    /// The object atlas of the same bake, which lights the meshes [default: with
    /// --lightmap LM, LM-objects.<ext> beside it when it is there; without --lightmap,
    /// the bake's own when objects are on; meshes without texels are drawn as clay].
    #[arg(long, value_name = "ATLAS", requires = "lightmap")]
    objects: Option<PathBuf>,
    /// The picture to write (PNG, sRGB).
    #[arg(short, long, value_name = "VIEW.png")]
    output: PathBuf,
    /// Where the camera stands [default: a three-quarter view above the terrain].
    #[arg(long, value_name = "X,Y,Z", value_parser = vec3_arg, allow_hyphen_values = true)]
    camera: Option<glam::Vec3>,
    /// The point the camera looks at [default: the default view's aim, where the terrain
    /// and its meshes fill the picture].
    #[arg(long, value_name = "X,Y,Z", value_parser = vec3_arg, allow_hyphen_values = true)]
    look_at: Option<glam::Vec3>,
    /// Vertical field of view, degrees.
    #[arg(long, default_value_t = lumel::preview::camera::DEFAULT_FOV)]
    fov: f32,
    /// Picture width in pixels.
    #[arg(long, default_value_t = 960)]
    width: u32,
    /// Picture height in pixels.
    #[arg(long, default_value_t = 600)]
    height: u32,
    /// Who renders (and bakes, without --lightmap): cpu, vulkan, or vulkan when there is
    /// a device.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Vulkan device index or name.
    #[arg(long)]
    device: Option<String>,
    /// Enable the Vulkan validation layer.
    #[arg(long)]
    validate: bool,
    /// No notes on stderr (errors still print).
    #[arg(short, long)]
    quiet: bool,
}

/// Renders and writes the picture.
pub fn run(args: PreviewArgs) -> Result<bool> {
    let start = Instant::now();
    let scene = load_scene(&args.scene, args.quiet)?;
    if args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        != Some("png".into())
    {
        return Err(lumel::Error::Usage(format!(
            "{}: the preview is written as PNG; expected a .png path",
            args.output.display()
        ))
        .into());
    }
    check_output(&args.output)?;
    match &args.lightmap {
        Some(lm) => {
            let atlas = super::atlas_beside(args.objects.as_deref(), lm);
            super::refuse_overwriting(&args.output, &scene, lm, atlas.as_deref())?;
        }
        None => lumel::lightmap::output::not_inputs(&[("-o", &args.output)], &scene.inputs)?,
    }
    let terrain = lumel::geometry::terrain::Terrain::from_spec(&scene.terrain);
    let cam = camera(&args, &scene, &terrain)?;
    let note = |msg: String| {
        if !args.quiet {
            eprintln!("note: {msg}");
        }
    };
    // One Vulkan start for the bake (without --lightmap) and the render.
    let started = backend::start(
        args.backend,
        args.device.as_deref(),
        validation(args.validate)?,
        true,
    )
    .context("starting vulkan")?;
    let (lightmap, objects) = match &args.lightmap {
        Some(p) => given_lightmaps(&args, &scene, p)?,
        None => {
            let opts = Overrides {
                backend: Some(args.backend),
                device: args.device.clone(),
                validate: args.validate,
                ..Overrides::default()
            }
            .options(&scene)?;
            let out = backend::bake(&scene, &opts, &started, 0.0, &ProgressBar::hidden(), &note)
                .context("baking")?;
            note(format!(
                "baked the lightmap{} with the {} baker in {:.0} ms (--lightmap to show a baked one)",
                if out.objects.is_some() { " and the objects" } else { "" },
                out.stats.backend_name(),
                out.stats.total_ms
            ));
            let objects = out
                .objects
                .map(|o| LitObjects::new(&scene, &o.atlas, &o.lightmap));
            (out.lightmap, objects)
        }
    };
    let prepared = lumel::preview::PreviewScene::new(&scene, terrain, lightmap, objects)
        .context("preparing the preview")?;
    let (rgb, by) = match &started.ctx {
        Some(ctx) => lumel::gpu::preview::render_on_device(ctx, &scene, &prepared, &cam)
            .context("rendering with vulkan")?,
        None => {
            if let Some(why) = &started.fallback {
                note(format!("rendering on the cpu: {why}"));
            }
            let rgb = lumel::preview::render_cpu(&prepared, &scene.mesh_triangles(), &cam);
            (rgb, "cpu".to_string())
        }
    };
    let img =
        image::RgbImage::from_raw(cam.width, cam.height, rgb).context("assembling the picture")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the picture")?;
    files::write_bytes(&args.output, &png).context("writing the picture")?;
    outln!(
        "{}: {}x{} preview, rendered by {by}, {:.0} ms",
        args.output.display(),
        cam.width,
        cam.height,
        ms_since(start)
    );
    Ok(true)
}

/// The lightmap `path` and the object atlas of the same bake: `--objects`, else the
/// one beside the lightmap when it is there.
fn given_lightmaps(
    args: &PreviewArgs,
    scene: &lumel::scene::Scene,
    path: &std::path::Path,
) -> Result<(lumel::lightmap::Lightmap, Option<LitObjects>)> {
    let lightmap = super::read_lightmap(path)?;
    let atlas = super::atlas_beside(args.objects.as_deref(), path);
    let objects = match atlas {
        Some(p) => {
            let (atlas, image) = super::read_atlas(scene, &p, &lightmap)?;
            Some(LitObjects::new(scene, &atlas, &image))
        }
        None => None,
    };
    Ok((lightmap, objects))
}

/// The default camera for the scene, with `--camera`, `--look-at`, `--fov` and the
/// picture size on top; refused when it cannot see the terrain.
fn camera(
    args: &PreviewArgs,
    scene: &lumel::scene::Scene,
    terrain: &lumel::geometry::terrain::Terrain,
) -> Result<Camera> {
    let mesh_points: Vec<glam::Vec3> = scene
        .meshes
        .iter()
        .flat_map(|m| m.world_corners())
        .collect();
    let mut cam = Camera::default_for(
        terrain,
        &mesh_points,
        args.width.max(1),
        args.height.max(1),
        args.fov,
    );
    cam.width = args.width;
    cam.height = args.height;
    if let Some(t) = args.look_at {
        cam.target = t;
    }
    if let Some(e) = args.camera {
        cam.eye = e;
    }
    cam.check(terrain).map_err(lumel::Error::Usage)?;
    Ok(cam)
}
