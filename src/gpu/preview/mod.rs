//! The Vulkan preview: the terrain (material × lightmap) and its meshes (lit from
//! their object atlas, else flat-shaded clay) drawn with perspective into a 4× multisampled sRGB colour attachment and a depth
//! buffer, resolved, and read back once, in one submission. The rules are
//! [`crate::preview`]'s; [`target`](self) holds the attachments, `inputs` the geometry
//! and textures, `shading` the pipelines.

mod inputs;
mod shading;
mod target;

use super::commands::OneShot;
use super::push::PreviewPush;
use super::{unsupported, Context};
use crate::error::Result;
use crate::preview::camera::Camera;
use crate::preview::PreviewScene;
use crate::scene::Scene;
use ash::vk;
use glam::Vec3;
use inputs::Inputs;
use shading::Shading;
use target::Target;

/// The colour format: sRGB-encoded on write and on resolve, linear in the shaders.
const COLOR: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// Renders the preview of `scene` (prepared as `p`) from `cam`; returns sRGB RGB8 rows.
pub fn render(ctx: &Context, scene: &Scene, p: &PreviewScene, cam: &Camera) -> Result<Vec<u8>> {
    let out = run(ctx, scene, p, cam);
    // SAFETY: the resources made in `run` are dropped; the device goes idle before the
    // context is dropped by the caller.
    unsafe {
        let _ = ctx.device.device_wait_idle();
    }
    out
}

fn run(ctx: &Context, scene: &Scene, p: &PreviewScene, cam: &Camera) -> Result<Vec<u8>> {
    let (w, h) = (cam.width, cam.height);
    let max = ctx.info.max_image_dimension_2d;
    if w > max || h > max {
        return Err(unsupported(
            ctx,
            &format!("a {w}x{h} preview exceeds maxImageDimension2D {max}"),
        ));
    }
    let inputs = Inputs::new(ctx, scene, p)?;
    let target = Target::new(ctx, [w, h])?;
    let shading = Shading::new(ctx, &target, &inputs)?;
    let corners: Vec<Vec3> = scene
        .meshes
        .iter()
        .flat_map(|m| m.world_corners())
        .collect();
    let push = push_block(p, cam, &corners);
    let shots = OneShot::new(ctx)?;
    let dev = &ctx.device;
    shots.run(ctx, |c| {
        // SAFETY: recording outside a render pass to begin with; every handle is live;
        // the draws follow the upload's barrier inside the render pass.
        unsafe {
            inputs.record_upload(dev, c);
            target.begin(dev, c);
            shading.bind(dev, c, &push);
            let (mesh, object) = (shading.mesh.as_ref(), shading.object.as_ref());
            inputs.draw(dev, c, &shading.terrain, mesh, object);
            target.end_and_read_back(dev, c);
        }
    })?;
    target.rgb(ctx)
}

/// The push block: the clip matrix (its depth range fitted to the terrain's box and the
/// meshes' corners), (material repetitions, 1/SX, 1/SZ), ambient and the first sun.
fn push_block(p: &PreviewScene, cam: &Camera, mesh_corners: &[Vec3]) -> PreviewPush {
    let t = &p.terrain;
    let (lo, hi) = t.height_range();
    let mut bounds: Vec<Vec3> =
        crate::geometry::box_corners(Vec3::new(0.0, lo, 0.0), Vec3::new(t.sx, hi, t.sz)).to_vec();
    bounds.extend_from_slice(mesh_corners);
    let (near, far) = cam.depth_range(&bounds);
    let (sun_dir, sun_color) = p.sun.unwrap_or((Vec3::Y, [0.0; 3]));
    PreviewPush {
        clip_from_world: cam.clip_matrix(near, far).to_cols_array(),
        params: [p.material_scale, 1.0 / t.sx, 1.0 / t.sz, 0.0],
        ambient: [p.ambient[0], p.ambient[1], p.ambient[2], 0.0],
        sun_dir: [sun_dir.x, sun_dir.y, sun_dir.z, 0.0],
        sun_color: [sun_color[0], sun_color[1], sun_color[2], 0.0],
    }
}

/// Renders the preview on `ctx` (the one the run's bake used, if it baked). Returns the
/// image and the device's name; with validation on, any validation message is an error.
pub fn render_on_device(
    ctx: &Context,
    scene: &Scene,
    p: &PreviewScene,
    cam: &Camera,
) -> Result<(Vec<u8>, String)> {
    let img = render(ctx, scene, p, cam)?;
    if ctx.validation() && ctx.validation_messages() > 0 {
        return Err(unsupported(
            ctx,
            &format!(
                "the validation layer reported {} messages",
                ctx.validation_messages()
            ),
        ));
    }
    Ok((img, ctx.info.name.clone()))
}
