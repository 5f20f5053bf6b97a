//! GLSL → SPIR-V with shaderc, for lumel's build script (and its tests).

/// Compiles one GLSL shader for Vulkan 1.1. `name` is the file name, which selects the
/// stage by its extension (`.vert`, `.frag`, `.comp`) and names the file in messages.
/// The error is the compiler's message.
pub fn compile(name: &str, text: &str) -> Result<Vec<u32>, String> {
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
    let artifact = compiler
        .compile_into_spirv(text, kind, name, "main", Some(&options))
        .map_err(|e| e.to_string())?;
    Ok(artifact.as_binary().to_vec())
}
