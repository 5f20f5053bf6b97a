//! The GLSL sources in `glsl/`, compiled to SPIR-V by shaderc when a context starts.

use super::GpuError;

/// A shader stage's source.
#[derive(Debug, Clone, Copy)]
pub struct Source {
    /// File name under `glsl/`, for messages.
    pub name: &'static str,
    /// The GLSL text.
    pub text: &'static str,
    /// Which stage.
    pub kind: shaderc::ShaderKind,
}

/// Light-pass vertex shader.
pub const LIGHT_VERT: Source = Source {
    name: "light.vert",
    text: include_str!("../../glsl/light.vert"),
    kind: shaderc::ShaderKind::Vertex,
};
/// Light-pass fragment shader.
pub const LIGHT_FRAG: Source = Source {
    name: "light.frag",
    text: include_str!("../../glsl/light.frag"),
    kind: shaderc::ShaderKind::Fragment,
};
/// Occluder vertex shader.
pub const OCCLUDER_VERT: Source = Source {
    name: "occluder.vert",
    text: include_str!("../../glsl/occluder.vert"),
    kind: shaderc::ShaderKind::Vertex,
};
/// Occluder fragment shader: writes the reserved occluder value.
pub const OCCLUDER_FRAG: Source = Source {
    name: "occluder.frag",
    text: include_str!("../../glsl/occluder.frag"),
    kind: shaderc::ShaderKind::Fragment,
};
/// Mesh occluder vertex shader: instanced, placement per instance.
pub const MESH_VERT: Source = Source {
    name: "mesh.vert",
    text: include_str!("../../glsl/mesh.vert"),
    kind: shaderc::ShaderKind::Vertex,
};
/// Per-lumel pixel counting.
pub const COUNT: Source = Source {
    name: "count.comp",
    text: include_str!("../../glsl/count.comp"),
    kind: shaderc::ShaderKind::Compute,
};
/// Counts to light.
pub const ACCUMULATE: Source = Source {
    name: "accumulate.comp",
    text: include_str!("../../glsl/accumulate.comp"),
    kind: shaderc::ShaderKind::Compute,
};

/// Preview: terrain vertex shader.
pub const PREVIEW_TERRAIN_VERT: Source = Source {
    name: "preview_terrain.vert",
    text: include_str!("../../glsl/preview_terrain.vert"),
    kind: shaderc::ShaderKind::Vertex,
};
/// Preview: material × lightmap.
pub const PREVIEW_TERRAIN_FRAG: Source = Source {
    name: "preview_terrain.frag",
    text: include_str!("../../glsl/preview_terrain.frag"),
    kind: shaderc::ShaderKind::Fragment,
};
/// Preview: instanced mesh vertex shader.
pub const PREVIEW_MESH_VERT: Source = Source {
    name: "preview_mesh.vert",
    text: include_str!("../../glsl/preview_mesh.vert"),
    kind: shaderc::ShaderKind::Vertex,
};
/// Preview: flat-shaded meshes.
pub const PREVIEW_MESH_FRAG: Source = Source {
    name: "preview_mesh.frag",
    text: include_str!("../../glsl/preview_mesh.frag"),
    kind: shaderc::ShaderKind::Fragment,
};

/// Every shader lumel uses.
pub const ALL: [Source; 11] = [
    PREVIEW_TERRAIN_VERT,
    PREVIEW_TERRAIN_FRAG,
    PREVIEW_MESH_VERT,
    PREVIEW_MESH_FRAG,
    LIGHT_VERT,
    LIGHT_FRAG,
    OCCLUDER_VERT,
    OCCLUDER_FRAG,
    MESH_VERT,
    COUNT,
    ACCUMULATE,
];

/// Compiles `src` for Vulkan 1.1; errors carry the compiler's message.
pub fn compile(src: &Source) -> Result<Vec<u32>, GpuError> {
    let err = |message: String| GpuError::Shader {
        name: src.name,
        message,
    };
    let compiler = shaderc::Compiler::new().map_err(|e| err(e.to_string()))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| err(e.to_string()))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_1 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    let artifact = compiler
        .compile_into_spirv(src.text, src.kind, src.name, "main", Some(&options))
        .map_err(|e| err(e.to_string()))?;
    Ok(artifact.as_binary().to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shader_compiles() {
        for s in ALL {
            let words = compile(&s).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(words[0], 0x0723_0203, "{} is not SPIR-V", s.name);
        }
    }

    #[test]
    fn a_broken_shader_reports_the_compiler_message() {
        let bad = Source {
            name: "bad.comp",
            text: "#version 450\nvoid main() { undefined_thing = 1; }\n",
            kind: shaderc::ShaderKind::Compute,
        };
        let e = compile(&bad).unwrap_err().to_string();
        assert!(
            e.contains("bad.comp") && e.contains("undefined_thing"),
            "{e}"
        );
    }
}
