//! The preview's pipelines: material × lightmap on the terrain, flat shading on the
//! meshes, sharing one descriptor set (two linear samplers) and one push block.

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
    set: DescriptorSet<'c>,
    layout: PipelineLayout<'c>,
    /// Draws the terrain.
    pub(super) terrain: Pipeline<'c>,
    /// Draws the meshes, when there are any.
    pub(super) mesh: Option<Pipeline<'c>>,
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
        let lightmap_sampler =
            Sampler::create(ctx, &linear(vk::SamplerAddressMode::CLAMP_TO_EDGE))?;
        let frag = vk::ShaderStageFlags::FRAGMENT;
        let set = DescriptorSet::new(
            ctx,
            &[
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, frag),
            ],
        )?;
        set.write_sampled_image(ctx, 0, material_sampler.raw, inputs.material.view);
        set.write_sampled_image(ctx, 1, lightmap_sampler.raw, inputs.lightmap.view);
        let layout = pipeline_layout::<PreviewPush>(ctx, &set.layout, STAGES)?;
        let pipe = |mesh| pipeline(ctx, &target.render_pass, &layout, target.samples, mesh);
        let terrain = pipe(false)?;
        let mesh = if inputs.has_meshes() {
            Some(pipe(true)?)
        } else {
            None
        };
        Ok(Shading {
            _material_sampler: material_sampler,
            _lightmap_sampler: lightmap_sampler,
            set,
            layout,
            terrain,
            mesh,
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

/// The terrain pipeline (world positions) or the mesh pipeline (positions plus a
/// per-instance placement); both depth-tested, no culling, `samples` samples a pixel.
fn pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    samples: vk::SampleCountFlags,
    mesh: bool,
) -> Result<Pipeline<'c>, GpuError> {
    let sources = if mesh {
        [&shaders::PREVIEW_MESH_VERT, &shaders::PREVIEW_MESH_FRAG]
    } else {
        [
            &shaders::PREVIEW_TERRAIN_VERT,
            &shaders::PREVIEW_TERRAIN_FRAG,
        ]
    };
    graphics_pipeline(
        ctx,
        render_pass,
        layout,
        sources,
        &GraphicsDesc {
            instanced: mesh,
            uv: false,
            cull: vk::CullModeFlags::NONE,
            samples,
            color_mask: vk::ColorComponentFlags::RGBA,
        },
    )
}
