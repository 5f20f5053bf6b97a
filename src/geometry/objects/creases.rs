//! A mesh's creases (SPEC §8): edges whose two faces' normals differ by more than
//! `[bake] crease` degrees. Faces joined across the other edges make a *smooth group*;
//! generated charts stay inside one group (each group is unwrapped as a mesh of its
//! own), and a file's own UVs that run on across a crease draw a warning.

use crate::geometry::mesh::MeshData;
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// Two faces that meet at a crease, and the edge's two vertices (one of each face).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crease {
    /// The faces, `a < b`.
    pub faces: [usize; 2],
    /// The edge's endpoints as each face names them: `ends[f][k]` is face `faces[f]`'s
    /// vertex at the edge's k-th position.
    pub ends: [[u32; 2]; 2],
}

/// A position's bits with −0 taken as +0: vertices at the same place are the same
/// point of the surface however the file numbers them (xatlas welds them too).
fn point_key(p: Vec3) -> [u32; 3] {
    (p + Vec3::ZERO).to_array().map(f32::to_bits)
}

/// A face holding an edge, with its own vertex at each of the edge's ends.
type Side = (usize, [u32; 2]);

/// Every edge shared by two faces: for each edge (two welded points, lower first), the
/// faces holding it with their own vertex at each end.
fn shared_edges(mesh: &MeshData) -> Vec<Vec<Side>> {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let point: Vec<u32> = mesh
        .positions
        .iter()
        .map(|&p| {
            let n = ids.len() as u32;
            *ids.entry(point_key(p)).or_insert(n)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), Vec<Side>> = HashMap::new();
    for (f, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            let (pi, pj) = (point[i as usize], point[j as usize]);
            if pi == pj {
                continue;
            }
            let (key, ends) = if pi < pj {
                ((pi, pj), [i, j])
            } else {
                ((pj, pi), [j, i])
            };
            edges.entry(key).or_default().push((f, ends));
        }
    }
    let mut list: Vec<_> = edges.into_iter().filter(|(_, v)| v.len() > 1).collect();
    list.sort_unstable_by_key(|(k, _)| *k);
    list.into_iter().map(|(_, v)| v).collect()
}

/// A face's unit normal (zero for a degenerate face).
fn normal(mesh: &MeshData, t: &[u32; 3]) -> Vec3 {
    let p = |k: usize| mesh.positions[t[k] as usize];
    (p(1) - p(0)).cross(p(2) - p(0)).normalize_or_zero()
}

/// Whether the faces with normals `a` and `b` meet at a crease sharper than `cos_max`
/// (the cosine of the crease angle). A degenerate face (zero normal) is no crease.
fn sharp(a: Vec3, b: Vec3, cos_max: f32) -> bool {
    a != Vec3::ZERO && b != Vec3::ZERO && a.dot(b) < cos_max
}

/// Every pair of faces sharing an edge, with their ends of it and whether the edge is
/// sharper than `crease_deg`.
fn adjacent(mesh: &MeshData, crease_deg: f32) -> Vec<(Side, Side, bool)> {
    let cos_max = crease_deg.to_radians().cos();
    let normals: Vec<Vec3> = mesh.triangles.iter().map(|t| normal(mesh, t)).collect();
    let mut out = Vec::new();
    for faces in shared_edges(mesh) {
        for (x, &a) in faces.iter().enumerate() {
            for &b in faces[x + 1..].iter().filter(|b| b.0 != a.0) {
                out.push((a, b, sharp(normals[a.0], normals[b.0], cos_max)));
            }
        }
    }
    out
}

/// Every pair of faces that meets at an edge sharper than `crease_deg`.
pub fn creases(mesh: &MeshData, crease_deg: f32) -> Vec<Crease> {
    adjacent(mesh, crease_deg)
        .into_iter()
        .filter(|p| p.2)
        .map(|((fa, ea), (fb, eb), _)| Crease {
            faces: [fa, fb],
            ends: [ea, eb],
        })
        .collect()
}

/// Each face's smooth group, numbered by their first faces in file order: faces joined
/// through edges no sharper than `crease_deg`.
pub fn groups(mesh: &MeshData, crease_deg: f32) -> Vec<u32> {
    let mut parent: Vec<usize> = (0..mesh.triangles.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for ((fa, _), (fb, _), _) in adjacent(mesh, crease_deg).into_iter().filter(|p| !p.2) {
        let (ra, rb) = (root(&mut parent, fa), root(&mut parent, fb));
        parent[ra.max(rb)] = ra.min(rb);
    }
    let mut number: HashMap<usize, u32> = HashMap::new();
    (0..parent.len())
        .map(|f| {
            let r = root(&mut parent, f);
            let n = number.len() as u32;
            *number.entry(r).or_insert(n)
        })
        .collect()
}

/// The creases a file's own UV set runs on across (both faces give the edge's two ends
/// the same UVs): a texel along such an edge averages both faces. Returns how many and
/// the first pair of faces.
pub fn uv_joined(mesh: &MeshData, uvs: &[Vec2], crease_deg: f32) -> Option<(usize, [usize; 2])> {
    let same = |a: u32, b: u32| uvs[a as usize].distance(uvs[b as usize]) <= 1e-6;
    let joined: Vec<Crease> = creases(mesh, crease_deg)
        .into_iter()
        .filter(|c| same(c.ends[0][0], c.ends[1][0]) && same(c.ends[0][1], c.ends[1][1]))
        .collect();
    joined.first().map(|c| (joined.len(), c.faces))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::mesh::shapes;

    #[test]
    fn a_cuboid_has_six_smooth_groups_and_a_sphere_one() {
        let cube = shapes::cuboid(Vec3::new(1.0, 2.0, 3.0));
        let g = groups(&cube, 30.0);
        assert_eq!(*g.iter().max().unwrap() + 1, 6, "{g:?}");
        // Its twelve edges, each with two triangles a side: 12 creases.
        assert_eq!(creases(&cube, 30.0).len(), 12);
        // Above 90° nothing on a cuboid is a crease.
        assert_eq!(*groups(&cube, 91.0).iter().max().unwrap(), 0);
        assert!(creases(&cube, 91.0).is_empty());
        let sphere = shapes::uv_sphere(1.0, 32, 16);
        assert!(groups(&sphere, 30.0).iter().all(|&g| g == 0));
    }
}
