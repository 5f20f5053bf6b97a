//! The shaders of `glsl/`, compiled to SPIR-V by shaderc in `build.rs`.

use super::GpuError;

/// A shader stage's source.
#[derive(Debug, Clone, Copy)]
pub struct Source {
    /// File name under `glsl/`, for messages.
    pub name: &'static str,
    /// Its SPIR-V, little-endian words as bytes.
    pub spirv: &'static [u8],
}

/// Light-pass vertex shader.
pub const LIGHT_VERT: Source = Source {
    name: "light.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/light.vert.spv")),
};
/// Light-pass fragment shader.
pub const LIGHT_FRAG: Source = Source {
    name: "light.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/light.frag.spv")),
};
/// Lamp cube-face fragment shader: two-sided, back faces occlude.
pub const LIGHT_LAMP_FRAG: Source = Source {
    name: "light_lamp.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/light_lamp.frag.spv")),
};
/// Occluder vertex shader.
pub const OCCLUDER_VERT: Source = Source {
    name: "occluder.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/occluder.vert.spv")),
};
/// Occluder fragment shader: writes the reserved occluder value.
pub const OCCLUDER_FRAG: Source = Source {
    name: "occluder.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/occluder.frag.spv")),
};
/// Mesh occluder vertex shader: instanced, placement per instance.
pub const MESH_VERT: Source = Source {
    name: "mesh.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/mesh.vert.spv")),
};
/// Object-lightmap vertex shader: world positions with atlas coordinates.
pub const OBJECT_VERT: Source = Source {
    name: "object.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/object.vert.spv")),
};
/// Object-lightmap fragment shader: the atlas texel's index, counted.
pub const OBJECT_FRAG: Source = Source {
    name: "object.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/object.frag.spv")),
};
/// Per-lumel pixel counting.
pub const COUNT: Source = Source {
    name: "count.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/count.comp.spv")),
};
/// Counts to light.
pub const ACCUMULATE: Source = Source {
    name: "accumulate.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/accumulate.comp.spv")),
};

/// The horizons of a band of sky-lattice points.
pub const HORIZONS: Source = Source {
    name: "horizons.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizons.comp.spv")),
};
/// Each lattice point's sums of its sectors' open terms.
pub const HORIZON_SUMS: Source = Source {
    name: "horizon_sums.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizon_sums.comp.spv")),
};
/// The coarse cells of a band from its horizons (and which are refined).
pub const HORIZON_CELLS: Source = Source {
    name: "horizon_cells.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizon_cells.comp.spv")),
};

/// The refined cells' own horizons, a round of them.
pub const HORIZON_WALKS: Source = Source {
    name: "horizon_walks.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizon_walks.comp.spv")),
};
/// The refined strata's light from their horizons.
pub const HORIZON_STRATA: Source = Source {
    name: "horizon_strata.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizon_strata.comp.spv")),
};
/// Each lumel's sky from its cells, added to the light planes.
pub const HORIZON_LUMELS: Source = Source {
    name: "horizon_lumels.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/horizon_lumels.comp.spv")),
};

/// Sums a direction's counts over each atlas chart and instance.
pub const TEXEL_GROUPS: Source = Source {
    name: "texel_groups.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/texel_groups.comp.spv")),
};

/// Preview: terrain vertex shader.
pub const PREVIEW_TERRAIN_VERT: Source = Source {
    name: "preview_terrain.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_terrain.vert.spv")),
};
/// Preview: material × lightmap.
pub const PREVIEW_TERRAIN_FRAG: Source = Source {
    name: "preview_terrain.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_terrain.frag.spv")),
};
/// Preview: instanced mesh vertex shader.
pub const PREVIEW_MESH_VERT: Source = Source {
    name: "preview_mesh.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_mesh.vert.spv")),
};
/// Preview: flat-shaded meshes.
pub const PREVIEW_MESH_FRAG: Source = Source {
    name: "preview_mesh.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_mesh.frag.spv")),
};
/// Preview: meshes with object texels, world positions and atlas UVs.
pub const PREVIEW_OBJECT_VERT: Source = Source {
    name: "preview_object.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_object.vert.spv")),
};
/// Preview: the lit object atlas.
pub const PREVIEW_OBJECT_FRAG: Source = Source {
    name: "preview_object.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/preview_object.frag.spv")),
};

/// Ray bundles: surfaces into per-pixel lists.
pub const BUNDLE_VERT: Source = Source {
    name: "bundle.vert",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/bundle.vert.spv")),
};
/// Ray bundles: a fragment joins its pixel's list.
pub const BUNDLE_FRAG: Source = Source {
    name: "bundle.frag",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/bundle.frag.spv")),
};
/// Ray bundles: each gap's two surfaces exchange light.
pub const BUNDLE_PAIRS: Source = Source {
    name: "bundle_pairs.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/bundle_pairs.comp.spv")),
};
/// Ray bundles: one direction's counts to light.
pub const BUNDLE_DIRECTION: Source = Source {
    name: "bundle_direction.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/bundle_direction.comp.spv")),
};
/// Ray bundles: a bounce's light to the total and the next bounce's source.
pub const BUNDLE_FINISH: Source = Source {
    name: "bundle_finish.comp",
    spirv: include_bytes!(concat!(env!("OUT_DIR"), "/bundle_finish.comp.spv")),
};

/// Every shader lumel uses.
pub const ALL: [Source; 22] = [
    TEXEL_GROUPS,
    BUNDLE_VERT,
    BUNDLE_FRAG,
    BUNDLE_PAIRS,
    BUNDLE_DIRECTION,
    BUNDLE_FINISH,
    PREVIEW_TERRAIN_VERT,
    PREVIEW_TERRAIN_FRAG,
    PREVIEW_MESH_VERT,
    PREVIEW_MESH_FRAG,
    PREVIEW_OBJECT_VERT,
    PREVIEW_OBJECT_FRAG,
    LIGHT_VERT,
    LIGHT_FRAG,
    LIGHT_LAMP_FRAG,
    OCCLUDER_VERT,
    OCCLUDER_FRAG,
    MESH_VERT,
    OBJECT_VERT,
    OBJECT_FRAG,
    COUNT,
    ACCUMULATE,
];

/// The SPIR-V words of `src`.
pub fn words(src: &Source) -> Result<Vec<u32>, GpuError> {
    ash::util::read_spv(&mut std::io::Cursor::new(src.spirv)).map_err(|e| GpuError::Shader {
        name: src.name,
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shader_is_spirv() {
        for s in ALL {
            let words = words(&s).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(words[0], 0x0723_0203, "{} is not SPIR-V", s.name);
        }
    }

    #[test]
    fn a_broken_shader_reports_the_compiler_message() {
        let text = "#version 450\nvoid main() { undefined_thing = 1; }\n";
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl/include");
        let e = shaderc_static::compile("bad.comp", text, &dir).unwrap_err();
        assert!(
            e.contains("bad.comp") && e.contains("undefined_thing"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_include_names_the_file() {
        let text = "#version 450\n#include \"no_such_block.glsl\"\nvoid main() {}\n";
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl/include");
        let e = shaderc_static::compile("inc.comp", text, &dir).unwrap_err();
        assert!(e.contains("no_such_block.glsl"), "{e}");
    }
}
