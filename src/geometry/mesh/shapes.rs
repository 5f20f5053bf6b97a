//! Meshes made from numbers: a box, a UV sphere, and the tree and rock that
//! `lumel generate --trees/--rocks` scatters (deterministic for a seed).

use super::MeshData;
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// An axis-aligned box `size` big, standing on y = 0, centred on x = z = 0.
pub fn cuboid(size: Vec3) -> MeshData {
    let h = size * Vec3::new(0.5, 1.0, 0.5);
    let positions = crate::geometry::box_corners(Vec3::new(-h.x, 0.0, -h.z), h).to_vec();
    // Six faces as quads of corner indices, each split in two triangles.
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let triangles = quads
        .iter()
        // Counter-clockwise seen from outside: (b − a) × (c − a) points out.
        .flat_map(|q| [[q[0], q[2], q[1]], [q[0], q[3], q[2]]])
        .collect();
    MeshData::new(positions, triangles)
}

/// A UV sphere of `radius` about the origin, `segments` around and `rings` pole to pole.
pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> MeshData {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut positions = vec![Vec3::new(0.0, radius, 0.0)];
    for r in 1..rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = TAU * s as f32 / segments as f32;
            positions.push(
                Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                ) * radius,
            );
        }
    }
    positions.push(Vec3::new(0.0, -radius, 0.0));
    let bottom = positions.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut triangles = Vec::new();
    for s in 0..segments {
        triangles.push([0, ring(1, s + 1), ring(1, s)]);
        triangles.push([bottom, ring(rings - 1, s), ring(rings - 1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    MeshData::new(positions, triangles)
}

/// A small pseudo-random generator (SplitMix64), so shapes and scatterings are the
/// same on every machine for a seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// The next value, uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// Appends a closed cone or frustum: a ring of `n` at height `y0`, radius `r0`, to a ring
/// (or apex, `r1` = 0) at `y1`.
fn frustum(m: &mut MeshData, n: u32, y0: f32, r0: f32, y1: f32, r1: f32, wobble: &mut Rng) {
    let base = m.positions.len() as u32;
    for s in 0..n {
        let phi = TAU * s as f32 / n as f32;
        let r = r0 * wobble.range(0.85, 1.15);
        m.positions
            .push(Vec3::new(r * phi.cos(), y0, r * phi.sin()));
    }
    let top = if r1 > 0.0 {
        for s in 0..n {
            let phi = TAU * s as f32 / n as f32;
            m.positions
                .push(Vec3::new(r1 * phi.cos(), y1, r1 * phi.sin()));
        }
        None
    } else {
        m.positions.push(Vec3::new(0.0, y1, 0.0));
        Some(base + n)
    };
    let centre = m.positions.len() as u32;
    m.positions.push(Vec3::new(0.0, y0, 0.0));
    for s in 0..n {
        let (a, b) = (base + s, base + (s + 1) % n);
        m.triangles.push([centre, a, b]);
        match top {
            Some(apex) => m.triangles.push([a, apex, b]),
            None => {
                let (c, d) = (a + n, b + n);
                m.triangles.push([a, c, d]);
                m.triangles.push([a, d, b]);
            }
        }
    }
    if top.is_none() {
        let cap = m.positions.len() as u32;
        m.positions.push(Vec3::new(0.0, y1, 0.0));
        for s in 0..n {
            m.triangles
                .push([cap, base + n + (s + 1) % n, base + n + s]);
        }
    }
}

/// A conifer about 1 unit tall standing on y = 0: a trunk and three stacked cones
/// (152 triangles).
pub fn tree(seed: u64) -> MeshData {
    let mut rng = Rng::new(seed);
    let mut m = MeshData::new(Vec::new(), Vec::new());
    frustum(&mut m, 8, -0.05, 0.045, 0.3, 0.035, &mut rng);
    for (y0, r, y1) in [(0.2, 0.32, 0.62), (0.42, 0.25, 0.82), (0.62, 0.17, 1.0)] {
        frustum(&mut m, 20, y0, r, y1, 0.0, &mut rng);
    }
    m
}

/// A boulder about 1 unit across, resting on y = 0 (sunk a little): an icosphere twice
/// subdivided (320 triangles), squashed and roughened.
pub fn rock(seed: u64) -> MeshData {
    let mut rng = Rng::new(seed);
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..2 {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(triangles.len() * 4);
        let mut midpoint = |a: u32, b: u32, p: &mut Vec<Vec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) * 0.5).normalize());
                p.len() as u32 - 1
            })
        };
        for [a, b, c] in triangles {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let squash = Vec3::new(
        rng.range(0.45, 0.6),
        rng.range(0.28, 0.4),
        rng.range(0.4, 0.55),
    );
    for p in &mut positions {
        *p = *p * squash * rng.range(0.88, 1.1) + Vec3::new(0.0, squash.y * 0.7, 0.0);
    }
    MeshData::new(positions, triangles)
}

#[cfg(test)]
mod tests {
    /// Every face's (b − a) × (c − a) points away from the shape's inside (docs/objects.md:
    /// the front is the outside), checked against each shape's own axis or centre.
    #[test]
    fn shapes_are_wound_outward() {
        let outward = |m: &super::MeshData, inside: &dyn Fn(glam::Vec3) -> glam::Vec3| {
            m.triangles.iter().all(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                let n = (b - a).cross(c - a);
                n.length() < 1e-9 || n.dot((a + b + c) / 3.0 - inside((a + b + c) / 3.0)) > 0.0
            })
        };
        let centre = |_: glam::Vec3| glam::Vec3::ZERO;
        assert!(outward(
            &super::cuboid(glam::Vec3::new(1.0, 2.0, 3.0)),
            &|_| glam::Vec3::Y
        ));
        assert!(outward(&super::uv_sphere(1.0, 12, 8), &centre));
        assert!(outward(&super::rock(3), &centre));
    }

    use super::*;

    #[test]
    fn shapes_are_valid_and_sized() {
        for m in [
            cuboid(Vec3::new(2.0, 3.0, 4.0)),
            uv_sphere(1.5, 32, 16),
            tree(1),
            rock(2),
        ] {
            m.check().unwrap();
        }
        let (lo, hi) = cuboid(Vec3::new(2.0, 3.0, 4.0)).bounds();
        assert_eq!(
            (lo, hi),
            (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(1.0, 3.0, 2.0))
        );
        assert_eq!(uv_sphere(1.0, 32, 16).triangles.len(), 2 * 32 * 15);
        let t = tree(1);
        assert!(
            (150..300).contains(&t.triangles.len()),
            "{}",
            t.triangles.len()
        );
        assert_eq!(rock(2).triangles.len(), 320);
        assert_eq!(tree(5), tree(5));
    }
}
