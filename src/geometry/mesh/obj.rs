//! Wavefront `.obj` through `tobj`: every object and group, polygons triangulated.

use super::MeshData;
use glam::Vec3;
use std::path::Path;

/// Reads every model of an `.obj` file into one triangle list. Materials are not read
/// (a missing `.mtl` does not matter: meshes only occlude).
pub fn load(path: &Path) -> Result<MeshData, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut reader = std::io::BufReader::new(file);
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| format!("not a readable OBJ file: {e}"))?;
    let mut out = MeshData::new(Vec::new(), Vec::new());
    for m in &models {
        let base = out.positions.len() as u32;
        if !m.mesh.positions.len().is_multiple_of(3) || !m.mesh.indices.len().is_multiple_of(3) {
            return Err(format!(
                "object `{}` has {} coordinates and {} indices; expected whole vertices and triangles",
                m.name,
                m.mesh.positions.len(),
                m.mesh.indices.len()
            ));
        }
        out.positions.extend(
            m.mesh
                .positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        out.triangles.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    Ok(out)
}
