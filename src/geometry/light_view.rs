//! The orthographic light camera of the texel-mapping baker: a view along the light's
//! travel direction, fitted to the scene's bounds in light space, cut into tiles.

use glam::{DVec3, Mat4, Vec3, Vec4};

/// A light-space basis: `right × up = forward`, forward = travel direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightBasis {
    /// Framebuffer x grows along this.
    pub right: DVec3,
    /// Framebuffer y grows along this.
    pub up: DVec3,
    /// The travel direction: depth grows along it, so the nearest surface to the
    /// light has the smallest depth.
    pub forward: DVec3,
}

impl LightBasis {
    /// The basis for light travelling along `travel` (any length).
    pub fn new(travel: Vec3) -> Self {
        let f = travel.as_dvec3().normalize();
        let helper = if f.y.abs() < 0.99 { DVec3::Y } else { DVec3::X };
        let right = helper.cross(f).normalize();
        let up = f.cross(right);
        LightBasis {
            right,
            up,
            forward: f,
        }
    }
}

/// One orthographic view of the whole scene along a light direction, with pixels
/// `pitch[0]` × `pitch[1]` world units (along `right` and `up`), split into tiles of at
/// most `max_tile` pixels a side.
#[derive(Debug, Clone, PartialEq)]
pub struct LightView {
    /// The light-space basis.
    pub basis: LightBasis,
    /// Pixel size in world units along `right` and `up` (perpendicular to the light).
    pub pitch: [f64; 2],
    /// Light-space x and y of the view's corner, and the depth range.
    pub origin: [f64; 2],
    /// Depth range [near, far] along `forward`.
    pub depth: [f64; 2],
    /// Pixels needed along x and y for the whole view (one pixel of margin for jitter).
    pub extent: [u32; 2],
    /// Tiles along x and y.
    pub tiles: [u32; 2],
    /// Pixels of one tile along x and y (the last tile may use fewer).
    pub tile_size: [u32; 2],
    /// Where the view is sparse (a mesh far from the terrain): the pixel boxes
    /// [x0, y0, x1, y1) that hold geometry; only tiles meeting one are drawn. Empty:
    /// every tile is.
    pub occupied: Vec<[u32; 4]>,
}

impl LightView {
    /// Fits the view along `travel` tightly around `points` (world positions: the
    /// terrain's vertices and skirts), for ground lumels of side `lumel_side` to be
    /// about `pixels_per_lumel` pixels a side. `occluders` (mesh bounds' corners) can
    /// only move the near plane toward the light: a mesh beside the terrain's footprint
    /// in light space cannot shade a lumel, but one between the light and the ground
    /// must not be cut off.
    ///
    /// Seen from a light at elevation e, horizontal ground is foreshortened by sin e
    /// along `up`; pixels are made shorter by that factor along `up`, so a lumel covers
    /// about as many pixels from a low light as from a high one and its counting error
    /// shrinks with its contribution. Where relief makes the view tall, the view is held
    /// to `budget` times the pixels along `up` that the ground alone would need.
    pub fn fit(
        travel: Vec3,
        points: &[Vec3],
        occluders: &[Vec3],
        lumel_side: f64,
        pixels_per_lumel: f64,
        budget: f64,
        max_tile: u32,
    ) -> Self {
        let along = lumel_side / pixels_per_lumel;
        let f = travel.as_dvec3().normalize();
        let basis = LightBasis::new(travel);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            let p = p.as_dvec3();
            let c = [p.dot(basis.right), p.dot(basis.up), p.dot(basis.forward)];
            for ((l, h), c) in lo.iter_mut().zip(hi.iter_mut()).zip(c) {
                *l = l.min(c);
                *h = h.max(c);
            }
        }
        // Only the near plane moves: a mesh farther from the light than every terrain
        // point shades nothing, and leaving the far plane alone keeps the terrain's
        // depth values (and so its own depth tests) the same with or without meshes.
        for p in occluders {
            lo[2] = lo[2].min(p.as_dvec3().dot(basis.forward));
        }
        let ground = points
            .iter()
            .fold(0.0f32, |m, p| m.max(p.x.abs()).max(p.z.abs())) as f64;
        let tall = (hi[1] - lo[1]) * along / (budget * ground.max(1e-9));
        let pitch = [along, (along * f.y.abs()).max(tall).min(along)];
        // One pixel of margin on every side keeps jittered passes inside the view.
        let origin = [lo[0] - pitch[0], lo[1] - pitch[1]];
        let extent = [0, 1].map(|k| (((hi[k] - lo[k]) / pitch[k]).ceil() as u32 + 2).max(1));
        let tiles = extent.map(|e| e.div_ceil(max_tile.max(1)));
        let tile_size = [0, 1].map(|k| extent[k].div_ceil(tiles[k]));
        let margin = 1e-3 * (hi[2] - lo[2]).max(1e-6);
        LightView {
            basis,
            pitch,
            origin,
            depth: [lo[2] - margin, hi[2] + margin],
            extent,
            tiles,
            tile_size,
            occupied: Vec::new(),
        }
    }

    /// The view cut to the geometry it holds when that is sparse: `groups` (the
    /// terrain's points, each lit mesh's corners) give pixel boxes, merged where they
    /// meet; when more than one stays and together they cover under a quarter of the
    /// view, the tiles shrink to the largest box (at least 16 pixels) and only those
    /// meeting a box are drawn ([`Self::used_tiles`]). A house 5 000 units beside a
    /// 64-unit terrain then costs its own pixels, not a framebuffer across the gap. The
    /// pixel grid (origin and pitch) is the same either way; only each tile's clip
    /// matrix, and so the rasteriser's rounding, changes (the probe at x = 5000: texels
    /// mean |Δ| 5e-6, max 0.0008 against the whole view). A view that is not sparse is
    /// unchanged to the bit.
    pub fn sparse(mut self, groups: &[&[Vec3]]) -> Self {
        let mut boxes: Vec<[u32; 4]> = groups
            .iter()
            .filter(|g| !g.is_empty())
            .map(|g| self.pixel_box(g))
            .collect();
        merge_boxes(&mut boxes);
        let area = |b: &[u32; 4]| (b[2] - b[0]) as f64 * (b[3] - b[1]) as f64;
        let covered: f64 = boxes.iter().map(area).sum();
        let whole = self.extent[0] as f64 * self.extent[1] as f64;
        if boxes.len() < 2 || 4.0 * covered >= whole {
            return self;
        }
        // The largest box's side, at least 16 pixels, at most the tile's.
        let side = |k: usize| {
            let largest = boxes.iter().map(|b| b[k + 2] - b[k]).max().unwrap_or(1);
            largest.max(16).min(self.tile_size[k])
        };
        self.tile_size = [side(0), side(1)];
        self.tiles = [0, 1].map(|k| self.extent[k].div_ceil(self.tile_size[k]));
        self.occupied = boxes;
        self
    }

    /// The pixel box [x0, y0, x1, y1) of `points` in this view, two pixels of margin
    /// (the jitter's and the rasteriser's) on each side, inside the view.
    fn pixel_box(&self, points: &[Vec3]) -> [u32; 4] {
        let b = &self.basis;
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in points {
            let p = p.as_dvec3();
            for (k, axis) in [b.right, b.up].into_iter().enumerate() {
                let px = (p.dot(axis) - self.origin[k]) / self.pitch[k];
                lo[k] = lo[k].min(px);
                hi[k] = hi[k].max(px);
            }
        }
        let clamp = |v: f64, k: usize| v.clamp(0.0, self.extent[k] as f64) as u32;
        [
            clamp(lo[0].floor() - 2.0, 0),
            clamp(lo[1].floor() - 2.0, 1),
            clamp(hi[0].ceil() + 2.0, 0),
            clamp(hi[1].ceil() + 2.0, 1),
        ]
    }

    /// The tiles to draw, row by row: every tile, or only those meeting an
    /// [`Self::occupied`] box.
    pub fn used_tiles(&self) -> Vec<(u32, u32)> {
        if self.occupied.is_empty() {
            return (0..self.tiles[1])
                .flat_map(|ty| (0..self.tiles[0]).map(move |tx| (tx, ty)))
                .collect();
        }
        let mut set = std::collections::BTreeSet::new();
        for b in &self.occupied {
            let t0 = [b[0] / self.tile_size[0], b[1] / self.tile_size[1]];
            let t1 = [
                (b[2].max(1) - 1) / self.tile_size[0],
                (b[3].max(1) - 1) / self.tile_size[1],
            ];
            for ty in t0[1]..=t1[1].min(self.tiles[1] - 1) {
                for tx in t0[0]..=t1[0].min(self.tiles[0] - 1) {
                    set.insert((ty, tx));
                }
            }
        }
        set.into_iter().map(|(ty, tx)| (tx, ty)).collect()
    }

    /// Pixels of tile (tx, ty) actually inside the view.
    pub fn tile_extent(&self, tx: u32, ty: u32) -> [u32; 2] {
        [
            self.tile_size[0].min(self.extent[0] - tx * self.tile_size[0]),
            self.tile_size[1].min(self.extent[1] - ty * self.tile_size[1]),
        ]
    }

    /// The clip-space matrix for tile (tx, ty) of a framebuffer `fb` pixels wide and
    /// high, with the scene shifted by `jitter` pixels (each in [−0.5, 0.5)).
    ///
    /// Framebuffer x grows with `right`, y with `up`, depth with `forward` over [0, 1].
    pub fn clip_matrix(&self, tx: u32, ty: u32, fb: [u32; 2], jitter: [f64; 2]) -> Mat4 {
        let b = &self.basis;
        let [px, py] = self.pitch;
        let x0 = self.origin[0] + (tx * self.tile_size[0]) as f64 * px + jitter[0] * px;
        let y0 = self.origin[1] + (ty * self.tile_size[1]) as f64 * py + jitter[1] * py;
        let w = fb[0] as f64 * px;
        let h = fb[1] as f64 * py;
        let (d0, d1) = (self.depth[0], self.depth[1]);
        // ndc = A·p + t per row; computed in f64, stored as f32 columns.
        from_rows([
            (b.right * (2.0 / w), -2.0 * x0 / w - 1.0),
            (b.up * (2.0 / h), -2.0 * y0 / h - 1.0),
            (b.forward / (d1 - d0), -d0 / (d1 - d0)),
            (DVec3::ZERO, 1.0),
        ])
    }
}

/// The six travel directions of a lamp's cube map: +x, −x, +y, −y, +z, −z.
pub const CUBE_FACES: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

/// The clip matrix of cube face `face` around a lamp at `q`: a 90° perspective view
/// along [`CUBE_FACES`]`[face]` with the orthographic views' conventions (framebuffer
/// x along `right`, y along `up`, depth along `forward` over [near, far] → [0, 1]), so
/// front faces keep their winding; the picture is moved by `jitter` pixels of a
/// `size`-pixel face.
pub fn cube_face_clip(
    q: Vec3,
    face: usize,
    near: f64,
    far: f64,
    jitter: [f64; 2],
    size: u32,
) -> Mat4 {
    let b = LightBasis::new(CUBE_FACES[face]);
    let q = q.as_dvec3();
    let (a, c) = (far / (far - near), -far * near / (far - near));
    let (jx, jy) = (2.0 * jitter[0] / size as f64, 2.0 * jitter[1] / size as f64);
    // Rows of clip = M·(p, 1); w = (p − q)·forward, and the jitter shifts x and y by a
    // constant in NDC (a multiple of w in clip space).
    let rows: [(DVec3, f64); 4] = [
        (b.right + b.forward * jx, -(b.right + b.forward * jx).dot(q)),
        (b.up + b.forward * jy, -(b.up + b.forward * jy).dot(q)),
        (b.forward * a, -a * b.forward.dot(q) + c),
        (b.forward, -b.forward.dot(q)),
    ];
    from_rows(rows)
}

/// The matrix whose rows are (a, t) — row·(p, 1) = a·p + t — computed in f64, stored as
/// f32 columns.
fn from_rows(rows: [(DVec3, f64); 4]) -> Mat4 {
    let col = |k: usize| -> Vec4 {
        let pick = |r: &(DVec3, f64)| -> f32 {
            (match k {
                0 => r.0.x,
                1 => r.0.y,
                2 => r.0.z,
                _ => r.1,
            }) as f32
        };
        Vec4::new(
            pick(&rows[0]),
            pick(&rows[1]),
            pick(&rows[2]),
            pick(&rows[3]),
        )
    };
    Mat4::from_cols(col(0), col(1), col(2), col(3))
}

/// The jitter of pass `p` of `passes`, in pixels, from the R2 low-discrepancy sequence
/// (Roberts 2018); pass 0 of 1 is unjittered.
pub fn jitter(p: u32, passes: u32) -> [f64; 2] {
    if passes <= 1 {
        return [0.0, 0.0];
    }
    const A: [f64; 2] = [0.754_877_666_246_692_8, 0.569_840_290_998_053_3];
    [0, 1].map(|k| (0.5 + A[k] * p as f64).fract() - 0.5)
}

/// Merges boxes that meet until none do.
fn merge_boxes(boxes: &mut Vec<[u32; 4]>) {
    let meet =
        |a: &[u32; 4], b: &[u32; 4]| a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3];
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                if meet(&boxes[i], &boxes[j]) {
                    let b = boxes.swap_remove(j);
                    let a = &mut boxes[i];
                    *a = [
                        a[0].min(b[0]),
                        a[1].min(b[1]),
                        a[2].max(b[2]),
                        a[3].max(b[3]),
                    ];
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        for d in [
            Vec3::new(0.3, -0.8, 0.2),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(-1.0, -0.01, 0.0),
        ] {
            let b = LightBasis::new(d);
            assert!((b.right.cross(b.up) - b.forward).length() < 1e-12);
            assert!(b.right.dot(b.up).abs() < 1e-12 && (b.up.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn clip_matrix_maps_the_view_onto_the_tiles() {
        let pts: Vec<Vec3> = (0..8)
            .map(|k| {
                Vec3::new(
                    (k & 1) as f32 * 10.0,
                    ((k >> 1) & 1) as f32 * 3.0,
                    ((k >> 2) & 1) as f32 * 10.0,
                )
            })
            .collect();
        let v = LightView::fit(Vec3::new(0.4, -0.7, 0.3), &pts, &[], 0.2, 4.0, 2.0, 128);
        assert!(v.tiles[0] > 1 && v.tiles[1] > 1);
        for p in &pts {
            // Find the tile holding the point and check it lands inside [-1, 1]² × [0, 1].
            let b = &v.basis;
            let q = p.as_dvec3();
            let px = (q.dot(b.right) - v.origin[0]) / v.pitch[0];
            let py = (q.dot(b.up) - v.origin[1]) / v.pitch[1];
            let (tx, ty) = ((px as u32) / v.tile_size[0], (py as u32) / v.tile_size[1]);
            let m = v.clip_matrix(tx, ty, v.tile_size, [0.0, 0.0]);
            let c = m * p.extend(1.0);
            assert!(c.x.abs() <= 1.0 + 1e-4 && c.y.abs() <= 1.0 + 1e-4, "{c:?}");
            assert!(c.z >= 0.0 && c.z <= 1.0, "{c:?}");
            let fx =
                (c.x as f64 + 1.0) / 2.0 * v.tile_size[0] as f64 + (tx * v.tile_size[0]) as f64;
            assert!((fx - px).abs() < 1e-2, "{fx} vs {px}");
        }
    }

    #[test]
    fn jitter_stays_inside_a_pixel() {
        let js: Vec<[f64; 2]> = (0..16).map(|p| jitter(p, 16)).collect();
        assert!(js.iter().flatten().all(|v| (-0.5..0.5).contains(v)));
        assert_eq!(jitter(0, 1), [0.0, 0.0]);
        // The passes spread over the pixel: every quadrant holds 2–6 of the 16 offsets
        // (a constant or one-axis jitter fills one or two), no two coincide, and their
        // mean is near the pixel centre.
        for qx in [false, true] {
            for qy in [false, true] {
                let n = js
                    .iter()
                    .filter(|j| (j[0] >= 0.0) == qx && (j[1] >= 0.0) == qy)
                    .count();
                assert!((2..=6).contains(&n), "quadrant ({qx}, {qy}) holds {n}");
            }
        }
        for (i, a) in js.iter().enumerate() {
            for b in &js[..i] {
                assert!(
                    (a[0] - b[0]).abs() + (a[1] - b[1]).abs() > 1e-3,
                    "{a:?} {b:?}"
                );
            }
        }
        for k in 0..2 {
            let mean = js.iter().map(|j| j[k]).sum::<f64>() / 16.0;
            assert!(mean.abs() < 0.125, "mean {mean}");
        }
    }

    #[test]
    fn cube_faces_project_their_axis_to_the_centre_and_cover_90_degrees() {
        let q = Vec3::new(3.0, 4.0, 5.0);
        for (f, axis) in CUBE_FACES.iter().enumerate() {
            let m = cube_face_clip(q, f, 0.1, 100.0, [0.0, 0.0], 64);
            let ndc = |p: Vec3| {
                let c = m * p.extend(1.0);
                (c.truncate() / c.w, c.w)
            };
            let (centre, w) = ndc(q + *axis * 10.0);
            assert!(
                centre.x.abs() < 1e-5 && centre.y.abs() < 1e-5 && w > 0.0,
                "{f}: {centre}"
            );
            assert!((centre.z - (100.0 / 99.9) * (1.0 - 0.1 / 10.0)).abs() < 1e-4);
            // 45° off axis, along `right`, is the face's edge.
            let b = LightBasis::new(*axis);
            let edge = q + (*axis + b.right.as_vec3()) * 10.0;
            assert!((ndc(edge).0.x - 1.0).abs() < 1e-5, "{f}");
            let top = q + (*axis + b.up.as_vec3()) * 10.0;
            assert!((ndc(top).0.y - 1.0).abs() < 1e-5, "{f}");
            // Behind the lamp: w < 0 (clipped).
            assert!(ndc(q - *axis * 10.0).1 < 0.0);
        }
        // Half a pixel of jitter moves the centre by one NDC pixel-half.
        let m = cube_face_clip(q, 0, 0.1, 100.0, [0.5, 0.0], 64);
        let c = m * (q + Vec3::X * 10.0).extend(1.0);
        assert!((c.x / c.w - 1.0 / 64.0).abs() < 1e-5);
    }
}
