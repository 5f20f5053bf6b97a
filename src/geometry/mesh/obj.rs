//! Wavefront `.obj` through `tobj`: every object and group, polygons triangulated.

use super::MeshData;
use crate::scene::paths::Confinement;
use glam::Vec3;
use std::path::Path;

/// Reads every model of an `.obj` file into one triangle list, and its materials' `Kd`
/// as the mesh's albedo (a `.mtl` that is missing, or lies outside `confinement`, is
/// passed over: the albedo then falls back to the default, docs/bounces.md).
pub fn load(path: &Path, confinement: &Confinement) -> Result<MeshData, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut reader = std::io::BufReader::new(file);
    let base = path.parent().unwrap_or(Path::new("."));
    // A material library that is there but bad (no regular file: a FIFO would block
    // the open forever; a colour line tobj would panic on) is bad input; one that is
    // missing or outside is passed over.
    let refused = std::cell::RefCell::new(None);
    let (models, materials) = tobj::load_obj_buf(&mut reader, &opts, |mtl| {
        let named = mtl.to_string_lossy();
        let full = base.join(mtl);
        if confinement.check(&named, &full).is_err() || !full.exists() {
            return Err(tobj::LoadError::OpenFileFailed);
        }
        match library(confinement, &named, &full) {
            Ok(bytes) => tobj::load_mtl_buf(&mut &bytes[..]),
            Err(m) => {
                *refused.borrow_mut() = Some(m);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    })
    .map_err(|e| format!("not a readable OBJ file: {e}"))?;
    if let Some(m) = refused.into_inner() {
        return Err(format!("its material library: {m}"));
    }
    let materials = materials.unwrap_or_default();
    let mut parts = Vec::new();
    let mut out = MeshData::new(Vec::new(), Vec::new());
    for m in &models {
        let first_vertex = out.positions.len() as u32;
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
        let first = out.triangles.len();
        out.triangles
            .extend(m.mesh.indices.chunks_exact(3).map(|t| {
                [
                    first_vertex + t[0],
                    first_vertex + t[1],
                    first_vertex + t[2],
                ]
            }));
        let material = m.mesh.material_id.and_then(|k| materials.get(k));
        let kd = material.and_then(|mat| mat.diffuse);
        if let (Some(kd), Some(mat)) = (kd, material) {
            super::check_albedo(&format!("material `{}`", mat.name), "Kd", &kd)?;
            parts.push((first, out.triangles.len(), kd));
        }
    }
    out.albedo = out.mean_colour(&parts);
    Ok(out)
}

/// The material library `full` (as `named` in the OBJ), read once: a regular file
/// inside `confinement`, every colour line (`Ka`, `Kd`, `Ks`, `Ke`) with three values
/// (tobj 4.0 panics on fewer: found by lumel-fuzz's `colours` target, `Kd 0 0.2`).
fn library(confinement: &Confinement, named: &str, full: &Path) -> Result<Vec<u8>, String> {
    confinement
        .input("its material library", named, full)
        .map_err(|m| format!("{m}; expected a .mtl file"))?;
    let bytes = std::fs::read(full).map_err(|e| format!("cannot read {}: {e}", full.display()))?;
    for (k, line) in String::from_utf8_lossy(&bytes).lines().enumerate() {
        let mut words = line.split_whitespace();
        if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke")) = words.next() {
            if words.count() < 3 {
                return Err(format!(
                    "{} line {}: `{key}` has fewer than three values; expected r g b",
                    full.display(),
                    k + 1
                ));
            }
        }
    }
    Ok(bytes)
}
