//! Meshes (docs/scene-format.md `[mesh]`): triangle lists read from `.obj`, `.gltf`/`.glb` and `.b3d`
//! files, and their placement in the world. The bakers need the triangles' positions
//! and, for object lightmaps (docs/objects.md), the file's own lightmap UV set where it
//! has one (glTF `TEXCOORD_1`, a B3D's second set); normals and materials are not kept.

mod b3d;
mod gltf_file;
mod gltf_texture;
mod obj;
pub mod shapes;
pub mod write;

use glam::{Affine3A, Mat3, Vec2, Vec3};
use std::path::Path;

/// One mesh file's triangles, in the file's own coordinates (node transforms inside the
/// file already applied).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`. A triangle's front is the side
    /// (b − a) × (c − a) points to: counter-clockwise seen from the front in glTF's and
    /// OBJ's right-handed frame, clockwise in Blitz3D's left-handed one, the same
    /// numbers either way.
    pub triangles: Vec<[u32; 3]>,
    /// The file's own lightmap UVs, one per vertex, when every part of it has them.
    pub lightmap_uvs: Option<FileUvs>,
    /// The file's own diffuse colour, linear RGB, area-weighted over its triangles
    /// (glTF's base colour factor × its texture's mean, OBJ's `Kd`); None when the file
    /// gives none.
    pub albedo: Option<[f32; 3]>,
}

/// Checks a colour a mesh file gives a material (glTF's `baseColorFactor`, OBJ's `Kd`,
/// a B3D brush's colour): an albedo, so each channel finite and from 0 to 1 as the
/// formats define it, like the scene's `albedo` key. The error names `what` (the material) and the values.
pub(crate) fn check_albedo(what: &str, key: &str, c: &[f32]) -> Result<(), String> {
    if c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)) {
        return Ok(());
    }
    let shown: Vec<String> = c.iter().map(|v| format!("{v}")).collect();
    Err(format!(
        "{what}: `{key}` is [{}]; expected each channel from 0 to 1 (an albedo)",
        shown.join(", ")
    ))
}

/// A mesh file's own lightmap UV set.
#[derive(Debug, Clone, PartialEq)]
pub struct FileUvs {
    /// One UV per vertex of [`MeshData::positions`].
    pub uvs: Vec<Vec2>,
    /// Which set it is, as `OUT-objects.json` names it: "TEXCOORD_1" or "b3d-set-1".
    pub set: &'static str,
}

impl MeshData {
    /// Reads and checks a mesh file, choosing the format by its extension. The error is
    /// a message saying what is wrong (the caller names the file and the scene line).
    pub fn load(path: &Path) -> Result<MeshData, String> {
        Self::load_confined(path, &crate::scene::paths::Confinement::anywhere())
    }

    /// [`MeshData::load`], with every file the mesh file names (a glTF's buffers) held
    /// to `confinement`.
    pub fn load_confined(
        path: &Path,
        confinement: &crate::scene::paths::Confinement,
    ) -> Result<MeshData, String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        let mesh = match ext.as_str() {
            "obj" => obj::load(path, confinement)?,
            "gltf" | "glb" => gltf_file::load(path, confinement)?,
            "b3d" => {
                let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
                b3d::parse(&bytes)?
            }
            _ => {
                return Err(format!(
                    "unknown mesh format `.{ext}`; expected .obj, .gltf, .glb or .b3d"
                ))
            }
        };
        let mut mesh = mesh;
        if mesh
            .lightmap_uvs
            .as_ref()
            .is_some_and(|u| u.uvs.len() != mesh.positions.len())
        {
            mesh.missing_uvs();
        }
        mesh.check()?;
        Ok(mesh)
    }

    /// A mesh of these triangles with no UV set of its own.
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        MeshData {
            positions,
            triangles,
            lightmap_uvs: None,
            albedo: None,
        }
    }

    /// An empty mesh whose loader collects the UV set `set` (dropped by
    /// [`MeshData::missing_uvs`] at the first part without it).
    pub(crate) fn collecting(set: &'static str) -> Self {
        MeshData {
            lightmap_uvs: Some(FileUvs {
                uvs: Vec::new(),
                set,
            }),
            ..MeshData::new(Vec::new(), Vec::new())
        }
    }

    /// A part of the file without the lightmap UV set: the file has none as a whole.
    pub(crate) fn missing_uvs(&mut self) {
        self.lightmap_uvs = None;
    }

    /// The area-weighted mean of the colours given to triangle ranges `parts`
    /// (`(first, end, colour)`); None without parts.
    pub(crate) fn mean_colour(&self, parts: &[(usize, usize, [f32; 3])]) -> Option<[f32; 3]> {
        let (mut sum, mut area) = ([0.0f64; 3], 0.0f64);
        for &(a, b, c) in parts {
            for t in self.triangles.get(a..b).unwrap_or(&[]) {
                // In f64: huge coordinates (1e25) overflow an f32 cross product to
                // infinity, and the mean to NaN (found by lumel-fuzz's `colours`).
                let [p, q, r] = t.map(|i| self.positions[i as usize].as_dvec3());
                let w = (q - p).cross(r - p).length();
                area += w;
                for k in 0..3 {
                    sum[k] += c[k] as f64 * w;
                }
            }
        }
        (area > 0.0).then(|| sum.map(|s| (s / area) as f32))
    }

    /// Checks what every loader must guarantee: at least one triangle, every index in
    /// range, every position finite.
    pub fn check(&self) -> Result<(), String> {
        if self.triangles.is_empty() {
            return Err("the file holds no triangles; expected at least one".into());
        }
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(format!(
                    "triangle {t} uses vertex {i}, but the mesh has {n} vertices"
                ));
            }
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(format!(
                "vertex {i} is {:?}; expected finite coordinates",
                self.positions[i]
            ));
        }
        let has_area = self.triangles.iter().any(|t| {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            (b - a).cross(c - a).length_squared() > 0.0
        });
        if !has_area {
            return Err(format!(
                "all {} triangles have zero area; expected at least one with a surface",
                self.triangles.len()
            ));
        }
        Ok(())
    }

    /// The axis-aligned bounds (min, max) of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
    }
}

/// The rotation of `pitch yaw roll` (degrees), in the order Blitz3D applied them (the
/// 2007 program's engine): roll about z first, then pitch about x, then yaw about y.
/// Yaw 90 turns +z toward −x and pitch 90 turns +z toward −y (down), as the light angles
/// of docs/lights.md do; roll 90 turns +x toward +y.
pub fn rotation(pitch_deg: f32, yaw_deg: f32, roll_deg: f32) -> Mat3 {
    Mat3::from_rotation_y(-yaw_deg.to_radians())
        * Mat3::from_rotation_x(pitch_deg.to_radians())
        * Mat3::from_rotation_z(roll_deg.to_radians())
}

/// The world transform of a placed mesh: scale per axis, then [`rotation`], then move
/// to `position`: `world = position + R · (scale ⊙ local)`.
pub fn placement(position: Vec3, rotation_deg: Vec3, scale: Vec3) -> Affine3A {
    let r = rotation(rotation_deg.x, rotation_deg.y, rotation_deg.z);
    Affine3A::from_mat3_translation(r * Mat3::from_diagonal(scale), position)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn angles_follow_the_light_convention() {
        // docs/lights.md: yaw 90 travels toward −x, pitch 90 straight down.
        assert!(close(rotation(0.0, 90.0, 0.0) * Vec3::Z, -Vec3::X));
        assert!(close(rotation(90.0, 0.0, 0.0) * Vec3::Z, -Vec3::Y));
        assert!(close(rotation(0.0, 0.0, 90.0) * Vec3::X, Vec3::Y));
        // The light's own direction formula, for an arbitrary pitch and yaw.
        let (p, y) = (30f32.to_radians(), 40f32.to_radians());
        let d = Vec3::new(-y.sin() * p.cos(), -p.sin(), y.cos() * p.cos());
        assert!(close(rotation(30.0, 40.0, 0.0) * Vec3::Z, d));
    }

    #[test]
    fn placement_scales_then_rotates_then_moves() {
        let m = placement(
            Vec3::new(10.0, 2.0, 5.0),
            Vec3::new(0.0, 90.0, 0.0),
            Vec3::new(2.0, 3.0, 4.0),
        );
        // Local +z·1 → scaled to 4 → yaw 90 → −x·4 → moved.
        assert!(close(m.transform_point3(Vec3::Z), Vec3::new(6.0, 2.0, 5.0)));
        assert!(close(
            m.transform_point3(Vec3::Y),
            Vec3::new(10.0, 5.0, 5.0)
        ));
    }

    #[test]
    fn check_rejects_bad_meshes() {
        let mut m = MeshData::new(vec![Vec3::ZERO, Vec3::X, Vec3::Z], vec![[0, 1, 2]]);
        assert!(m.check().is_ok());
        m.triangles.push([0, 1, 3]);
        assert!(m.check().unwrap_err().contains("vertex 3"));
        m.triangles.clear();
        assert!(m.check().unwrap_err().contains("no triangles"));
        m.triangles.push([0, 1, 2]);
        m.positions[1].x = f32::NAN;
        assert!(m.check().unwrap_err().contains("finite"));
    }
}
