//! The preview's pipelines: material × lightmap on the terrain, the lit atlas on the
//! meshes with object texels, flat shading on the others, sharing one descriptor set
//! (three linear samplers) and one push block.

use super::inputs::Inputs;
use super::target::Target;
use crate::gpu::descriptors::DescriptorSet;
use crate::gpu::pipelines::{graphics_pipeline, pipeline_layout, GraphicsDesc};
use crate::gpu::push::PreviewPush;
use crate::gpu::resources::{Pipeline, PipelineLayout, RenderPass, Sampler};
use crate::gpu::{shaders, Context, GpuError};
use ash::vk;

/// Samplers, descriptor set, layout and pipelines.
pub(super) struct Shading<'c> {
    _material_sampler: Sampler<'c>,
    _lightmap_sampler: Sampler<'c>,
    _objects_sampler: Sampler<'c>,
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    /// Draws the terrain.
    pub(super) terrain: Pipeline<'c>,
    /// Draws the clay meshes, when there are any.
    pub(super) mesh: Option<Pipeline<'c>>,
    /// Draws the meshes with object texels, when there are any.
    pub(super) object: Option<Pipeline<'c>>,
}

/// Both stages read the push block.
const STAGES: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::VERTEX.as_raw() | vk::ShaderStageFlags::FRAGMENT.as_raw(),
);

impl<'c> Shading<'c> {
    /// Pipelines for `target` reading `inputs`' textures.
    pub(super) fn new(
        ctx: &'c Context,
        target: &Target,
        inputs: &Inputs,
    ) -> Result<Self, GpuError> {
        let material_sampler = Sampler::create(ctx, &linear(vk::SamplerAddressMode::REPEAT))?;
        let clamped = linear(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        let lightmap_sampler = Sampler::create(ctx, &clamped)?;
        let objects_sampler = Sampler::create(ctx, &clamped)?;
        let frag = vk::ShaderStageFlags::FRAGMENT;
        let set = DescriptorSet::new(
            ctx,
            &[
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
            ],
        )?;
        set.write_sampled_image(ctx, 0, material_sampler.raw, inputs.material.view);
        set.write_sampled_image(ctx, 1, lightmap_sampler.raw, inputs.lightmap.view);
        set.write_sampled_image(ctx, 2, objects_sampler.raw, inputs.lit_objects.view);
        let layout = pipeline_layout::<PreviewPush>(ctx, &set.layout, STAGES)?;
        let pipe = |mesh| pipeline(ctx, &target.render_pass, &layout, target.samples, mesh);
        let terrain = pipe(Drawn::Terrain)?;
        let mesh = inputs.has_meshes().then(|| pipe(Drawn::Clay)).transpose()?;
        let object = inputs.has_objects().then(|| pipe(Drawn::Lit)).transpose()?;
        Ok(Shading {
            _material_sampler: material_sampler,
            _lightmap_sampler: lightmap_sampler,
            _objects_sampler: objects_sampler,
            set,
            layout,
            terrain,
            mesh,
            object,
        })
    }

    /// Binds the descriptor set and pushes `push`.
    ///
    /// # Safety
    /// `c` is recording inside a render pass compatible with the pipelines.
    pub(super) unsafe fn bind(&self, dev: &ash::Device, c: vk::CommandBuffer, push: &PreviewPush) {
        // SAFETY: per the function's contract; the handles are live.
        unsafe {
            dev.cmd_bind_descriptor_sets(
                c,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout.raw,
                0,
                &[self.set.raw],
                &[],
            );
            dev.cmd_push_constants(c, self.layout.raw, STAGES, 0, bytemuck::bytes_of(push));
        }
    }
}

/// Linear filtering, addressed by `mode`.
fn linear(mode: vk::SamplerAddressMode) -> vk::SamplerCreateInfo<'static> {
    vk::SamplerCreateInfo::default()
        .mag_filter(vk::Filter::LINEAR)
        .min_filter(vk::Filter::LINEAR)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(mode)
        .address_mode_v(mode)
        .address_mode_w(mode)
        .max_lod(0.0)
}

/// What a preview pipeline draws.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drawn {
    /// The terrain: world positions.
    Terrain,
    /// Meshes without texels: positions plus a per-instance placement.
    Clay,
    /// Meshes with texels: world positions and atlas UVs.
    Lit,
}

/// The pipeline for `drawn`, depth-tested, no culling, `samples` samples a pixel.
fn pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    samples: vk::SampleCountFlags,
    drawn: Drawn,
) -> Result<Pipeline<'c>, GpuError> {
    let sources = match drawn {
        Drawn::Terrain => [
            &shaders::PREVIEW_TERRAIN_VERT,
            &shaders::PREVIEW_TERRAIN_FRAG,
        ],
        Drawn::Clay => [&shaders::PREVIEW_MESH_VERT, &shaders::PREVIEW_MESH_FRAG],
        Drawn::Lit => [&shaders::PREVIEW_OBJECT_VERT, &shaders::PREVIEW_OBJECT_FRAG],
    };
    graphics_pipeline(
        ctx,
        render_pass,
        layout,
        sources,
        &GraphicsDesc {
            instanced: drawn == Drawn::Clay,
            uv: drawn == Drawn::Lit,
            cull: vk::CullModeFlags::NONE,
            samples,
            color_mask: vk::ColorComponentFlags::RGBA,
        },
    )
}
