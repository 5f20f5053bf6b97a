//! Pipeline objects: descriptor-set and pipeline layouts (push-constant blocks checked
//! against the device's limit), shader modules, and compute and graphics pipelines.

use super::resources::{DescriptorSetLayout, Pipeline, PipelineLayout, RenderPass, ShaderModule};
use super::shaders;
use super::{Context, GpuError};
use ash::vk;

/// A descriptor-set layout of one descriptor a binding, numbered from 0.
pub(crate) fn set_layout<'c>(
    ctx: &'c Context,
    bindings: &[(vk::DescriptorType, vk::ShaderStageFlags)],
) -> Result<DescriptorSetLayout<'c>, GpuError> {
    let b: Vec<vk::DescriptorSetLayoutBinding> = bindings
        .iter()
        .enumerate()
        .map(|(i, (ty, stage))| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(i as u32)
                .descriptor_type(*ty)
                .descriptor_count(1)
                .stage_flags(*stage)
        })
        .collect();
    DescriptorSetLayout::create(
        ctx,
        &vk::DescriptorSetLayoutCreateInfo::default().bindings(&b),
    )
}

/// A layout of one descriptor set and the push-constant block `P` for `stage`.
/// Refuses a block larger than the device's `maxPushConstantsSize`.
pub(crate) fn pipeline_layout<'c, P: bytemuck::Pod>(
    ctx: &'c Context,
    set: &DescriptorSetLayout,
    stage: vk::ShaderStageFlags,
) -> Result<PipelineLayout<'c>, GpuError> {
    let size = std::mem::size_of::<P>() as u32;
    if size > ctx.info.max_push_constants_size {
        return Err(GpuError::Unsupported {
            device: ctx.info.name.clone(),
            what: format!(
                "a {size}-byte push-constant block ({}) exceeds maxPushConstantsSize {}",
                std::any::type_name::<P>(),
                ctx.info.max_push_constants_size
            ),
        });
    }
    let sets = [set.raw];
    let ranges = [vk::PushConstantRange {
        stage_flags: stage,
        offset: 0,
        size,
    }];
    let info = vk::PipelineLayoutCreateInfo::default()
        .set_layouts(&sets)
        .push_constant_ranges(&ranges);
    PipelineLayout::create(ctx, &info)
}

/// A shader module from `src`'s SPIR-V.
pub(crate) fn shader_module<'c>(
    ctx: &'c Context,
    src: &shaders::Source,
) -> Result<ShaderModule<'c>, GpuError> {
    let words = shaders::words(src)?;
    // `words` is SPIR-V from shaderc, checked for its magic number by `words`.
    ShaderModule::create(ctx, &vk::ShaderModuleCreateInfo::default().code(&words))
}

/// A compute pipeline running `src`'s `main`.
pub(crate) fn compute_pipeline<'c>(
    ctx: &'c Context,
    src: &shaders::Source,
    layout: &PipelineLayout,
) -> Result<Pipeline<'c>, GpuError> {
    let module = shader_module(ctx, src)?;
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module.raw)
        .name(c"main");
    let info = vk::ComputePipelineCreateInfo::default()
        .stage(stage)
        .layout(layout.raw);
    Pipeline::compute(ctx, &info)
}

/// The state a light-pass or preview pipeline varies; everything else is shared:
/// triangle lists, positions (vec3) at binding 0, depth test LESS with writes, no
/// blending, dynamic viewport and scissor, clockwise front faces.
pub(crate) struct GraphicsDesc {
    /// Adds a per-instance affine 3×4 (locations 1–3) at binding 1.
    pub(crate) instanced: bool,
    /// Vertices carry a vec2 after the position (location 1): atlas coordinates.
    pub(crate) uv: bool,
    /// Which faces are culled.
    pub(crate) cull: vk::CullModeFlags,
    /// Rasterisation samples.
    pub(crate) samples: vk::SampleCountFlags,
    /// Channels written.
    pub(crate) color_mask: vk::ColorComponentFlags,
}

/// Builds a graphics pipeline for subpass 0 of `render_pass`.
pub(crate) fn graphics_pipeline<'c>(
    ctx: &'c Context,
    render_pass: &RenderPass,
    layout: &PipelineLayout,
    sources: [&shaders::Source; 2],
    desc: &GraphicsDesc,
) -> Result<Pipeline<'c>, GpuError> {
    let vert = shader_module(ctx, sources[0])?;
    let frag = shader_module(ctx, sources[1])?;
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert.raw)
            .name(c"main"),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag.raw)
            .name(c"main"),
    ];
    let mut bindings = vec![vk::VertexInputBindingDescription {
        binding: 0,
        stride: if desc.uv { 20 } else { 12 },
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let mut attrs = vec![vk::VertexInputAttributeDescription {
        location: 0,
        binding: 0,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 0,
    }];
    if desc.uv {
        attrs.push(vk::VertexInputAttributeDescription {
            location: 1,
            binding: 0,
            format: vk::Format::R32G32_SFLOAT,
            offset: 12,
        });
    }
    if desc.instanced {
        bindings.push(vk::VertexInputBindingDescription {
            binding: 1,
            stride: 48,
            input_rate: vk::VertexInputRate::INSTANCE,
        });
        attrs.extend((0..3).map(|r| vk::VertexInputAttributeDescription {
            location: 1 + r,
            binding: 1,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 16 * r,
        }));
    }
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attrs);
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(desc.cull)
        .front_face(vk::FrontFace::CLOCKWISE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(desc.samples);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(vk::CompareOp::LESS);
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(desc.color_mask)];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout.raw)
        .render_pass(render_pass.raw)
        .subpass(0);
    Pipeline::graphics(ctx, &info)
}
