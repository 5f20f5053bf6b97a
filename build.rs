//! Compiles every shader in `glsl/` to SPIR-V with shaderc at build time, so a broken
//! shader fails `cargo build` with the compiler's message and no run pays for it; and
//! points the xatlas binding's four calls at the names the C++ compiler gave them.

use std::path::Path;

/// `xatlas-rs` 0.1.3 (the one Rust binding of xatlas) ships bindings generated on
/// Windows, which name the C++ functions by their MSVC-mangled symbols; its vendored
/// xatlas.cpp, compiled here by gcc, has the Itanium names. The linker is told each
/// MSVC name is the Itanium one. The ABI is the same on x86-64 Linux: the structs
/// passed by value (ChartOptions, PackOptions) are trivially copyable plain data,
/// passed as C passes them, and the binding's struct layouts hold only 32-bit
/// integers, floats, bools and pointers, laid out alike on both (tests in
/// `geometry::objects::unwrap` unwrap real meshes through them).
const XATLAS_ALIASES: [(&str, &str); 4] = [
    ("?Create@xatlas@@YAPEAUAtlas@1@XZ", "_ZN6xatlas6CreateEv"),
    ("?Destroy@xatlas@@YAXPEAUAtlas@1@@Z", "_ZN6xatlas7DestroyEPNS_5AtlasE"),
    (
        "?AddMesh@xatlas@@YA?AW4Enum@AddMeshError@1@PEAUAtlas@1@AEBUMeshDecl@1@@Z",
        "_ZN6xatlas7AddMeshEPNS_5AtlasERKNS_8MeshDeclE",
    ),
    (
        "?Generate@xatlas@@YAXPEAUAtlas@1@UChartOptions@1@P6AXPEBMPEAMIPEBII_N@ZUPackOptions@1@P6AXW4Enum@ProgressCategory@1@HPEAX@Z9@Z",
        "_ZN6xatlas8GenerateEPNS_5AtlasENS_12ChartOptionsEPFvPKfPfjPKjjbENS_11PackOptionsEPFvNS_16ProgressCategory4EnumEiPvESD_",
    ),
];

fn main() {
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        // A linker script of symbol assignments (quoted: `--defsym` cannot name a
        // symbol with `?` in it), given to the linker as one more input.
        let script: String = XATLAS_ALIASES
            .iter()
            .map(|(msvc, itanium)| format!("\"{msvc}\" = {itanium};\n"))
            .collect();
        let path = Path::new(&out).join("xatlas-aliases.ld");
        std::fs::write(&path, script).expect("OUT_DIR is writable");
        println!("cargo:rustc-link-arg={}", path.display());
    }
    println!("cargo:rerun-if-changed=glsl");
    let mut names: Vec<_> = std::fs::read_dir("glsl")
        .expect("glsl/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".vert") || n.ends_with(".frag") || n.ends_with(".comp"))
        .collect();
    names.sort();
    let include_dir = Path::new("glsl").join("include");
    for e in std::fs::read_dir(&include_dir)
        .expect("glsl/include/ exists")
        .flatten()
    {
        println!("cargo:rerun-if-changed={}", e.path().display());
    }
    let mut failed = false;
    for name in names {
        let path = Path::new("glsl").join(&name);
        println!("cargo:rerun-if-changed={}", path.display());
        let text = std::fs::read_to_string(&path).expect("readable shader");
        match shaderc_static::compile(&name, &text, &include_dir) {
            Ok(words) => {
                let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                std::fs::write(Path::new(&out).join(format!("{name}.spv")), bytes)
                    .expect("OUT_DIR is writable");
            }
            Err(message) => {
                eprintln!("{message}");
                failed = true;
            }
        }
    }
    if failed {
        panic!("a shader in glsl/ failed to compile (the compiler's message is above)");
    }
}
