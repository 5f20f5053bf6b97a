//! Compiles every shader in `glsl/` to SPIR-V with shaderc at build time, so a broken
//! shader fails `cargo build` with the compiler's message and no run pays for it.

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-changed=glsl");
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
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
