//! Bounced light by ray tracing (docs/bounces.md): E_k at every lumel and object texel
//! gathered over the hemisphere from E_{k−1} where each ray first meets the terrain or
//! a mesh, for k = 1 … N, and E_0 + E_1 + … + E_N returned.
//!
//! The gather: at stratified points of the lumel's patch (the texel's surface), the
//! hemisphere's cosine-distributed directions on a stratified grid, turned about the
//! normal by an angle hashed from (bounce, lumel, point) so that neighbouring lumels do
//! not share one set of directions (the correlated error the literature warns of).
//! With the cosine in the distribution, E_k(p) = (1/π)∫ρE_{k−1} cos dω is the plain
//! mean of ρ(q)·E_{k−1}(q) over the rays. A terrain hit reads E_{k−1} bilinearly between
//! lumel centres; a mesh hit reads its object texel (front faces; a ray that meets a
//! mesh's back gets nothing: it is inside or behind a closed surface).

use super::objects::texel_average;
use super::{hash_angle, lift, CpuScene};
use crate::geometry::objects::ground::exposed;
use crate::geometry::objects::ObjectAtlas;
use crate::lightmap::Lightmap;
use crate::progress::Progress;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::time::Instant;

/// How densely a bounce gathers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gather {
    /// Points per lumel side.
    pub points: u32,
    /// Points per object texel side (a texel's surface is flat pieces, a lumel's
    /// patch may span many heightmap cells).
    pub texel_points: u32,
    /// Directions per point: a `rays`×`rays` stratified grid over the hemisphere.
    pub rays: u32,
}

impl Gather {
    /// Twice the points per axis and twice the directions (√2 times the grid's side,
    /// rounded): what `reference`'s convergence is measured against.
    pub fn doubled(self) -> Gather {
        Gather {
            points: self.points * 2,
            texel_points: self.texel_points * 2,
            rays: (self.rays as f64 * std::f64::consts::SQRT_2).round() as u32,
        }
    }
}

/// What the surfaces reflect, and where a mesh hit finds its light.
#[derive(Debug, Clone)]
pub struct Reflectors<'a> {
    /// The terrain's albedo per lumel of the W×H lightmap.
    pub terrain: &'a [[f32; 3]],
    /// Every mesh surface's texels (None: a scene without meshes).
    pub atlas: Option<&'a ObjectAtlas>,
    /// The albedo of each atlas triangle.
    pub mesh: Vec<[f32; 3]>,
    /// For each triangle of the ray tracer's mesh list, its atlas triangle (or none:
    /// a mesh with `lightmap = no` shadows and reflects nothing).
    pub atlas_of: Vec<Option<u32>>,
}

impl<'a> Reflectors<'a> {
    /// The reflectors of a scene with `triangles` mesh triangles whose atlas is `atlas`.
    pub fn new(
        terrain: &'a [[f32; 3]],
        atlas: Option<&'a ObjectAtlas>,
        mesh: Vec<[f32; 3]>,
        triangles: usize,
    ) -> Self {
        let mut atlas_of = vec![None; triangles];
        for (k, t) in atlas.iter().flat_map(|a| a.triangles.iter().enumerate()) {
            if let Some(slot) = atlas_of.get_mut(t.source) {
                *slot = Some(k as u32);
            }
        }
        Reflectors {
            terrain,
            atlas,
            mesh,
            atlas_of,
        }
    }
}

/// E_0 as the first bounce reads it at a hit (docs/bounces.md, "E_0 at the hit"): the
/// suns (`type = 2`) evaluated at the hit point itself — its facet's normal, a shadow
/// ray — and the rest of E_0 (sky, lamps, sun paths: E_0 less the suns' own bake)
/// bilinearly from the map. A lumel's mean blends a ridge's sunlit and shadowed faces;
/// the face a ray meets is one of them.
#[derive(Debug, Clone)]
pub struct FirstLight {
    /// E_0 less the suns' part, per lumel.
    pub rest: Lightmap,
    /// Each sun above the horizon: (unit direction toward it, linear colour).
    pub suns: Vec<(Vec3, [f32; 3])>,
    /// Per lumel, what the suns' own bake saw there (empty: trace at every hit).
    pub seen: Vec<SunSeen>,
}

/// What the suns' own bake saw over a lumel's patch, so that a hit there needs no
/// shadow ray where the answer is known ([`SunSeen::classify`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SunSeen {
    /// Every sample lit: the suns' bake is its unshadowed value (within
    /// [`SunSeen::LIT_WITHIN`]); a hit takes c·max(0, N·s) unshadowed.
    Lit,
    /// No sample lit: a hit takes nothing from the suns.
    Dark,
    /// Some lit, some not: a hit traces its shadow ray.
    Mixed,
}

impl SunSeen {
    /// How near its unshadowed value a lumel's suns' bake must be to count as lit:
    /// the samples' quadrature of the facets is within it on fully lit patches (on
    /// canyon at 256², 52 % of the lumels are within 0.1 %, 30 % within 0.01 %), so a
    /// shadow it hides holds under 0.1 % of the lumel's sun light.
    pub const LIT_WITHIN: f32 = 1e-3;

    /// A lumel's class from its suns' bake `own` and their unshadowed value
    /// `unshadowed` (both summed over the channels).
    pub fn classify(own: f32, unshadowed: f32) -> Self {
        if own <= 0.0 {
            SunSeen::Dark
        } else if (own - unshadowed).abs() <= Self::LIT_WITHIN * unshadowed {
            SunSeen::Lit
        } else {
            SunSeen::Mixed
        }
    }
}

/// E_0 + … + E_N and what it took.
#[derive(Debug, Clone)]
pub struct Bounced {
    /// The terrain's lumels.
    pub lightmap: Lightmap,
    /// The atlas's texels (0 where unmapped; the caller dilates), when there is one.
    pub texels: Option<Vec<[f32; 3]>>,
    /// Each bounce's milliseconds.
    pub bounce_ms: Vec<f64>,
    /// Gather rays traced (each a terrain walk and a BVH query).
    pub rays: u64,
}

/// One bounce's light: the terrain's lumels and the atlas's texels.
struct Light {
    terrain: Lightmap,
    texels: Vec<[f32; 3]>,
}

/// Adds `bounces` bounces to E_0 (`lightmap`, and `texels` over `refl.atlas`).
pub fn bounce(
    scene: &CpuScene,
    lightmap: &Lightmap,
    texels: Option<&[[f32; 3]]>,
    refl: &Reflectors,
    steps: Steps,
    first: Option<&FirstLight>,
    progress: &dyn Progress,
) -> Bounced {
    let Steps {
        bounces,
        gather,
        last,
    } = steps;
    let texel_count = refl.atlas.map_or(0, |a| a.texel_count());
    let mut prev = Light {
        terrain: lightmap.clone(),
        texels: texels.map_or_else(|| vec![[0.0; 3]; texel_count], <[_]>::to_vec),
    };
    let mut total = Light {
        terrain: lightmap.clone(),
        texels: prev.texels.clone(),
    };
    let whole = Scope {
        rows: [0, lightmap.height],
        texels: true,
    };
    let atlas_rows = refl.atlas.map_or(0, |a| a.size[1] as u64);
    let rows = |s: Scope| (s.rows[1] - s.rows[0]) as u64 + if s.texels { atlas_rows } else { 0 };
    progress.set_total(rows(whole) * (bounces as u64).saturating_sub(1) + rows(last));
    let (mut bounce_ms, mut rays) = (Vec::new(), 0u64);
    for k in 1..=bounces {
        let t = Instant::now();
        let tracer = Tracer {
            scene,
            refl,
            prev: &prev,
            bounce: k,
            first: first.filter(|_| k == 1),
            eps: lift(&scene.terrain),
            scope: if k == bounces { last } else { whole },
        };
        let (next, r) = tracer.bounce(gather, progress);
        rays += r;
        for (a, b) in total.terrain.data.iter_mut().zip(&next.terrain.data) {
            add(a, *b);
        }
        for (a, b) in total.texels.iter_mut().zip(&next.texels) {
            add(a, *b);
        }
        prev = next;
        bounce_ms.push(crate::progress::ms_since(t));
    }
    Bounced {
        lightmap: total.terrain,
        texels: refl.atlas.map(|_| total.texels),
        bounce_ms,
        rays,
    }
}

fn add(a: &mut [f32; 3], b: [f32; 3]) {
    for c in 0..3 {
        a[c] += b[c];
    }
}

/// How many bounces, each gathered how, and what the last one covers.
#[derive(Debug, Clone, Copy)]
pub struct Steps {
    /// The bounce count N.
    pub bounces: u32,
    /// Points and rays a lumel.
    pub gather: Gather,
    /// What the last bounce gathers (every other bounce gathers everything).
    pub last: Scope,
}

/// What a bounce gathers: the terrain's rows `[start, end)` and, when `texels`, the
/// atlas's texels. Lumels outside it get 0 from that bounce (a part crops them away).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scope {
    /// The terrain rows gathered.
    pub rows: [u32; 2],
    /// Whether the atlas's texels are gathered.
    pub texels: bool,
}

/// One bounce's gather from the previous bounce's light.
struct Tracer<'s> {
    scene: &'s CpuScene,
    refl: &'s Reflectors<'s>,
    prev: &'s Light,
    bounce: u32,
    /// The first bounce's E_0 at a terrain hit (None: the map alone).
    first: Option<&'s FirstLight>,
    eps: f32,
    scope: Scope,
}

impl Tracer<'_> {
    fn bounce(&self, g: Gather, progress: &dyn Progress) -> (Light, u64) {
        let lm = &self.prev.terrain;
        let (w, h) = (lm.width as usize, lm.height as usize);
        let mut terrain = vec![[0.0f32; 3]; w * h];
        let mut rays: u64 = terrain
            .par_chunks_mut(w)
            .enumerate()
            .map(|(v, row)| {
                let mut rays = 0;
                if !(self.scope.rows[0] as usize..self.scope.rows[1] as usize).contains(&v) {
                    return rays;
                }
                for (u, out) in row.iter_mut().enumerate() {
                    *out = self.lumel(u, v, g, &mut rays);
                }
                progress.inc(1);
                rays
            })
            .sum();
        let mut texels = vec![[0.0f32; 3]; self.prev.texels.len()];
        if let Some(atlas) = self.refl.atlas.filter(|_| self.scope.texels) {
            let aw = atlas.size[0] as usize;
            rays += texels
                .par_chunks_mut(aw.max(1))
                .enumerate()
                .map(|(y, row)| {
                    let mut rays = 0;
                    for (x, out) in row.iter_mut().enumerate() {
                        *out = self.texel(atlas, x, y, g, &mut rays);
                    }
                    progress.inc(1);
                    rays
                })
                .sum::<u64>();
        }
        let terrain = Lightmap {
            width: lm.width,
            height: lm.height,
            data: terrain,
        };
        (Light { terrain, texels }, rays)
    }

    /// E_k of lumel (u, v): the area-weighted mean over the patch's points (each
    /// standing for the surface share / N.y of its piece, as the direct light's do).
    fn lumel(&self, u: usize, v: usize, g: Gather, rays: &mut u64) -> [f32; 3] {
        let t = &self.scene.terrain;
        let lm = &self.prev.terrain;
        let (su, sv) = (t.sx / lm.width as f32, t.sz / lm.height as f32);
        let n = g.points.max(1);
        let (mut acc, mut weight) = ([0.0f64; 3], 0.0f64);
        for b in 0..n {
            for a in 0..n {
                let x = (u as f32 + (a as f32 + 0.5) / n as f32) * su;
                let z = (v as f32 + (b as f32 + 0.5) / n as f32) * sv;
                let point =
                    (v * lm.width as usize + u) as u64 * (n * n) as u64 + (b * n + a) as u64;
                t.for_each_piece(x, z, |sp, share| {
                    let e = self.at(sp.position, sp.normal, point, g.rays, rays);
                    let wgt = share as f64 / sp.normal.y as f64;
                    weight += wgt;
                    for c in 0..3 {
                        acc[c] += e[c] as f64 * wgt;
                    }
                });
            }
        }
        acc.map(|a| (a / weight.max(f64::MIN_POSITIVE)) as f32)
    }

    /// E_k of atlas texel (x, y), times its share above the ground.
    fn texel(
        &self,
        atlas: &ObjectAtlas,
        x: usize,
        y: usize,
        g: Gather,
        rays: &mut u64,
    ) -> [f32; 3] {
        let t = y * atlas.size[0] as usize + x;
        let pieces = atlas.texels.of(t);
        if pieces.is_empty() {
            return [0.0; 3];
        }
        let corner = Vec2::new(x as f32, y as f32);
        let terrain = &self.scene.terrain;
        let share = exposed(terrain, &atlas.triangles, pieces, corner);
        if share == 0.0 {
            return [0.0; 3];
        }
        // Object points are numbered after every lumel's, so no texel shares a lumel's turn.
        let base = (self.prev.terrain.data.len() as u64 + t as u64) << 12;
        let e = texel_average(
            terrain,
            &atlas.triangles,
            pieces,
            corner,
            g.texel_points,
            |p, n, k| self.at(p, n, base + k, g.rays, rays),
        );
        e.map(|c| c * share)
    }

    /// E_k at point `p` with normal `n`: the mean of ρE_{k−1} over `m`×`m` stratified
    /// cosine-distributed directions turned by point `point`'s angle.
    fn at(&self, p: Vec3, n: Vec3, point: u64, m: u32, rays: &mut u64) -> [f32; 3] {
        let (tx, tz) = frame(n);
        let turn = hash_angle(self.bounce as u64, point, 0x6a09_e667);
        let origin = p + n * self.eps;
        let m = m.max(1);
        let mut acc = [0.0f32; 3];
        for j in 0..m {
            for i in 0..m {
                let r2 = (i as f32 + 0.5) / m as f32;
                let phi = (j as f32 + 0.5) / m as f32 * std::f32::consts::TAU + turn;
                let r = r2.sqrt();
                let (s, c) = phi.sin_cos();
                let d = (tx * (r * c) + tz * (r * s) + n * (1.0 - r2).max(0.0).sqrt()).normalize();
                *rays += 1;
                add(&mut acc, self.seen(origin, d, rays));
            }
        }
        acc.map(|a| a / (m * m) as f32)
    }

    /// ρ(q)·E_{k−1}(q) at the first surface q along the ray, 0 where it meets nothing or
    /// a mesh's back.
    fn seen(&self, origin: Vec3, d: Vec3, rays: &mut u64) -> [f32; 3] {
        let sc = self.scene;
        let ground = sc.mip.first_hit(&sc.terrain, origin, d);
        let mesh = sc.meshes.closest(origin, d);
        match (ground, mesh) {
            (g, Some((tm, tri))) if g.is_none_or(|tg| tm < tg) => {
                self.mesh_light(origin + d * tm, d, tri)
            }
            (Some(tg), _) => self.terrain_light(origin + d * tg, rays),
            _ => [0.0; 3],
        }
    }

    /// ρ(q)·E_{k−1}(q) at terrain point q: bilinearly between lumel centres, the first
    /// bounce's suns at q itself ([`FirstLight`]).
    fn terrain_light(&self, q: Vec3, rays: &mut u64) -> [f32; 3] {
        let t = &self.scene.terrain;
        let lm = self.first.map_or(&self.prev.terrain, |f| &f.rest);
        let (w, h) = (lm.width as usize, lm.height as usize);
        let fu = q.x / t.sx * w as f32;
        let fv = q.z / t.sz * h as f32;
        let k =
            (fv.clamp(0.0, h as f32 - 1.0) as usize) * w + fu.clamp(0.0, w as f32 - 1.0) as usize;
        let rho = self.refl.terrain[k];
        let mut e = bilinear(lm, fu - 0.5, fv - 0.5);
        if let Some(f) = self.first {
            let seen = f.seen.get(k).copied().unwrap_or(SunSeen::Mixed);
            add(&mut e, self.suns_at(q, &f.suns, seen, rays));
        }
        [rho[0] * e[0], rho[1] * e[1], rho[2] * e[2]]
    }

    /// The suns' E at terrain point q: c·max(0, N·s)·V over the facets q lies on,
    /// weighted by their shares (an edge's two sides half each), as the direct light
    /// takes a sample point; V traced only where its lumel was `Mixed`.
    fn suns_at(
        &self,
        q: Vec3,
        suns: &[(Vec3, [f32; 3])],
        seen: SunSeen,
        rays: &mut u64,
    ) -> [f32; 3] {
        if seen == SunSeen::Dark {
            return [0.0; 3];
        }
        let mut e = [0.0f32; 3];
        let mut weight = 0.0f32;
        self.scene.terrain.for_each_piece(q.x, q.z, |sp, share| {
            weight += share;
            for &(s, c) in suns {
                let cos = sp.normal.dot(s);
                if cos <= 0.0 {
                    continue;
                }
                let lit = seen == SunSeen::Lit || {
                    *rays += 1;
                    !self.scene.occluded(sp.position + sp.normal * self.eps, s)
                };
                if lit {
                    for ch in 0..3 {
                        e[ch] += share * c[ch] * cos;
                    }
                }
            }
        });
        e.map(|v| v / weight.max(f32::MIN_POSITIVE))
    }

    fn mesh_light(&self, q: Vec3, d: Vec3, tri: usize) -> [f32; 3] {
        let (Some(atlas), Some(Some(k))) = (self.refl.atlas, self.refl.atlas_of.get(tri)) else {
            return [0.0; 3];
        };
        let at = &atlas.triangles[*k as usize];
        if at.normal.dot(d) >= 0.0 {
            return [0.0; 3];
        }
        let uv = atlas_point(at, q);
        let x = (uv.x.floor() as i64).clamp(0, atlas.size[0] as i64 - 1) as usize;
        let y = (uv.y.floor() as i64).clamp(0, atlas.size[1] as i64 - 1) as usize;
        let e = self.prev.texels[y * atlas.size[0] as usize + x];
        let rho = self.refl.mesh[*k as usize];
        [rho[0] * e[0], rho[1] * e[1], rho[2] * e[2]]
    }
}

/// Two unit tangents completing `n` to an orthonormal frame (Duff et al. 2017).
pub(crate) fn frame(n: Vec3) -> (Vec3, Vec3) {
    let s = 1.0f32.copysign(n.z);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        Vec3::new(b, s + n.y * n.y * a, -n.y),
    )
}

/// The atlas point of world point `q` on triangle `t` (barycentric in its plane).
fn atlas_point(t: &crate::geometry::objects::AtlasTriangle, q: Vec3) -> Vec2 {
    let [a, b, c] = t.world;
    let (e1, e2, r) = (b - a, c - a, q - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (r1, r2) = (r.dot(e1), r.dot(e2));
    let den = (d11 * d22 - d12 * d12).max(f32::MIN_POSITIVE);
    let l1 = (d22 * r1 - d12 * r2) / den;
    let l2 = (d11 * r2 - d12 * r1) / den;
    t.uv[0] + (t.uv[1] - t.uv[0]) * l1 + (t.uv[2] - t.uv[0]) * l2
}

/// `lm` bilinearly between lumel centres at lumel coordinates (x, y) (centre of lumel
/// (u, v) at (u, v)), clamped at the edges.
pub fn bilinear(lm: &Lightmap, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (lm.width as i64, lm.height as i64);
    let (x, y) = (x.clamp(0.0, (w - 1) as f32), y.clamp(0.0, (h - 1) as f32));
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |i: i64, j: i64| lm.data[(j.min(h - 1) * w + i.min(w - 1)) as usize];
    let (a, b, c, d) = (
        at(x0, y0),
        at(x0 + 1, y0),
        at(x0, y0 + 1),
        at(x0 + 1, y0 + 1),
    );
    std::array::from_fn(|k| {
        (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lumel_is_lit_only_within_a_thousandth_of_its_unshadowed_light() {
        assert_eq!(SunSeen::classify(0.0, 2.0), SunSeen::Dark);
        assert_eq!(SunSeen::classify(2.0, 2.0), SunSeen::Lit);
        assert_eq!(SunSeen::classify(1.9985, 2.0), SunSeen::Lit);
        assert_eq!(SunSeen::classify(2.0015, 2.0), SunSeen::Lit);
        // A shadow over a percent of its light, or samples brighter than the facets.
        assert_eq!(SunSeen::classify(1.98, 2.0), SunSeen::Mixed);
        assert_eq!(SunSeen::classify(1.995, 2.0), SunSeen::Mixed);
        assert_eq!(SunSeen::classify(2.005, 2.0), SunSeen::Mixed);
        assert_eq!(SunSeen::classify(1e-6, 2.0), SunSeen::Mixed);
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Y,
            -Vec3::Z,
            Vec3::new(0.3, 0.8, -0.52).normalize(),
            Vec3::X,
        ] {
            let (a, b) = frame(n);
            for (p, q) in [(a, b), (a, n), (b, n)] {
                assert!(p.dot(q).abs() < 1e-5);
            }
            assert!((a.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn bilinear_is_exact_at_centres_and_linear_between() {
        let lm = Lightmap {
            width: 3,
            height: 2,
            data: (0..6).map(|k| [k as f32, 0.0, 1.0]).collect(),
        };
        assert_eq!(bilinear(&lm, 1.0, 1.0), [4.0, 0.0, 1.0]);
        assert!((bilinear(&lm, 0.5, 0.5)[0] - 2.0).abs() < 1e-6);
        assert_eq!(bilinear(&lm, -3.0, 9.0)[0], 3.0);
    }
}
