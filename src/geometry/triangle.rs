//! The one ray–triangle intersection (two-sided Möller–Trumbore), for the terrain's
//! exact ray walk and for the brute-force reference the mesh BVH is tested against.

use glam::Vec3;

/// Barycentric slack of the terrain walk: a ray through a shared edge or vertex of two
/// terrain triangles hits at least one of them despite rounding.
pub const TERRAIN_EDGE_SLACK: f32 = 1e-6;

/// The ray `o + t·d`'s t ≥ 0 at triangle `[a, b, c]`, either side, if it hits. Points
/// within `slack` (in barycentric units) outside an edge count as hits.
pub fn ray_triangle(o: Vec3, d: Vec3, [a, b, c]: [Vec3; 3], slack: f32) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= -slack && v >= -slack && u + v <= 1.0 + slack && t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_misses_outside_either_side() {
        let tri = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
        ];
        let down = Vec3::new(0.0, -1.0, 0.0);
        let t = ray_triangle(Vec3::new(0.5, 3.0, 0.5), down, tri, 0.0);
        assert!((t.unwrap() - 3.0).abs() < 1e-6);
        // From below, going up: two-sided.
        assert!(ray_triangle(Vec3::new(0.5, -1.0, 0.5), -down, tri, 0.0).is_some());
        // Behind the origin: no hit.
        assert!(ray_triangle(Vec3::new(0.5, 3.0, 0.5), -down, tri, 0.0).is_none());
        // Beyond the hypotenuse (u + v = 1.1).
        assert!(ray_triangle(Vec3::new(1.1, 3.0, 1.1), down, tri, 0.0).is_none());
        // Parallel to the plane.
        assert!(ray_triangle(Vec3::new(0.5, 0.0, -1.0), Vec3::Z, tri, 0.0).is_none());
        // Just outside an edge: a miss without slack, a hit with it.
        let o = Vec3::new(-1e-7, 1.0, 0.5);
        assert!(ray_triangle(o, down, tri, 0.0).is_none());
        assert!(ray_triangle(o, down, tri, TERRAIN_EDGE_SLACK).is_some());
    }
}
