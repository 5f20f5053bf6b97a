//! GLSL → SPIR-V with shaderc, for lumel's build script (and its tests).

/// Compiles one GLSL shader for Vulkan 1.1. `name` is the file name, which selects the
/// stage by its extension (`.vert`, `.frag`, `.comp`) and names the file in messages.
/// `#include "x.glsl"` reads `include_dir/x.glsl` (the push-constant blocks the host
/// mirrors as `#[repr(C)]` structs live there once each). The error is the compiler's
/// message.
pub fn compile(name: &str, text: &str, include_dir: &std::path::Path) -> Result<Vec<u32>, String> {
    let kind = match name.rsplit('.').next() {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        Some("comp") => shaderc::ShaderKind::Compute,
        _ => return Err(format!("{name}: expected a .vert, .frag or .comp file")),
    };
    let compiler = shaderc::Compiler::new().map_err(|e| format!("{name}: shaderc: {e}"))?;
    let mut options =
        shaderc::CompileOptions::new().map_err(|e| format!("{name}: shaderc: {e}"))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_1 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    let dir = include_dir.to_path_buf();
    options.set_include_callback(move |wanted, _kind, from, _depth| {
        let path = dir.join(wanted);
        std::fs::read_to_string(&path)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: path.display().to_string(),
                content,
            })
            .map_err(|e| format!("{from}: cannot include {}: {e}", path.display()))
    });
    let artifact = compiler
        .compile_into_spirv(text, kind, name, "main", Some(&options))
        .map_err(|e| e.to_string())?;
    Ok(artifact.as_binary().to_vec())
}
