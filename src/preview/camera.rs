//! The preview's perspective camera: where it stands, what it looks at, and the clip
//! matrix and rays that the Vulkan and cpu previews both derive from it.

use crate::geometry::terrain::Terrain;
use glam::{Mat4, Vec3};

/// A pinhole camera over the scene, framebuffer x to the right and y down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Where the camera stands.
    pub eye: Vec3,
    /// The point it looks at (the image centre).
    pub target: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// The default view's elevation above the horizon, degrees.
const DEFAULT_ELEVATION: f32 = 45.0;
/// How far round from looking straight along +z the default view is, degrees.
const DEFAULT_AZIMUTH: f32 = 20.0;
/// The default view's field of view, degrees.
pub const DEFAULT_FOV: f32 = 45.0;

impl Camera {
    /// A three-quarter view of the whole terrain from above: from the side of its
    /// (x = 0, z = 0) corner, 20° round from the z = 0 edge and 45° down, at the distance
    /// and aim where the terrain's surface and `meshes` (points: the meshes' bounds)
    /// just fill the picture.
    pub fn default_for(
        t: &Terrain,
        meshes: &[Vec3],
        width: u32,
        height: u32,
        fov_y_deg: f32,
    ) -> Camera {
        let (lo, hi) = t.height_range();
        let centre = Vec3::new(t.sx / 2.0, (lo + hi) / 2.0, t.sz / 2.0);
        let (e, a) = (DEFAULT_ELEVATION.to_radians(), DEFAULT_AZIMUTH.to_radians());
        let back = Vec3::new(-e.cos() * a.sin(), e.sin(), -e.cos() * a.cos());
        // The surface's own vertices (every one up to 256², a sample above), so the
        // fit follows the relief rather than its bounding box.
        let step = (t.nx.max(t.nz) / 256).max(1);
        let mut corners: Vec<Vec3> = Vec::new();
        for j in (0..t.nz).step_by(step).chain([t.nz - 1]) {
            for i in (0..t.nx).step_by(step).chain([t.nx - 1]) {
                corners.push(t.vertex(i, j));
            }
        }
        corners.extend_from_slice(meshes);
        let ty = (fov_y_deg.to_radians() / 2.0).tan();
        let tx = ty * width as f32 / height as f32;
        // Start far enough to hold the box's bounding sphere, then move the aim and the
        // distance (along the view direction) until the projected box is centred and
        // touches the picture's edges in one direction.
        let radius = 0.5 * Vec3::new(t.sx, hi - lo, t.sz).length();
        let mut target = centre;
        let mut dist = radius / ty.min(tx).atan().sin();
        for _ in 0..12 {
            let cam = Camera {
                eye: target + back * dist,
                target,
                fov_y_deg,
                width,
                height,
            };
            let (right, up, fwd) = cam.basis();
            let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for p in &corners {
                let q = *p - cam.eye;
                let z = q.dot(fwd).max(1e-3);
                let (x, y) = (q.dot(right) / z, q.dot(up) / z);
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
            // Re-aim at the projected box's centre (at the distance of the terrain's
            // centre), then scale the distance to the tighter of the two fits.
            let zc = (centre - cam.eye).dot(fwd);
            target += (right * (x0 + x1) / 2.0 + up * (y0 + y1) / 2.0) * zc;
            let fill = ((x1 - x0) / (2.0 * tx)).max((y1 - y0) / (2.0 * ty));
            dist *= fill.sqrt().max(0.5);
        }
        Camera {
            eye: target + back * dist * 1.02,
            target,
            fov_y_deg,
            width,
            height,
        }
    }

    /// Checks the camera against the terrain: a usage error message when the image is
    /// empty, a value is not finite, the field of view is out of range, the camera and
    /// its target coincide or the camera stands inside the ground.
    pub fn check(&self, t: &Terrain) -> Result<(), String> {
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(format!(
                "a {}x{} image; expected a width and height from 1 to 16384",
                self.width, self.height
            ));
        }
        if !(self.fov_y_deg.is_finite() && (1.0..=170.0).contains(&self.fov_y_deg)) {
            return Err(format!(
                "--fov {}: expected a field of view from 1 to 170 degrees",
                self.fov_y_deg
            ));
        }
        if !(self.eye.is_finite() && self.target.is_finite()) {
            return Err(format!(
                "camera {} looking at {}: expected finite coordinates",
                self.eye, self.target
            ));
        }
        if (self.target - self.eye).length() < 1e-6 * t.longer_side().max(1.0) {
            return Err(
                "the camera stands on the point it looks at; expected --look-at elsewhere".into(),
            );
        }
        let (x, z) = (self.eye.x, self.eye.z);
        if (0.0..=t.sx).contains(&x) && (0.0..=t.sz).contains(&z) {
            let ground = t.height_at(x, z);
            if self.eye.y <= ground {
                return Err(format!(
                    "camera {} is inside the terrain (the ground there is at y = {ground}); expected a point above it",
                    self.eye
                ));
            }
        }
        Ok(())
    }

    /// The camera's right, up and forward unit vectors (left-handed, as the world: right
    /// = world up × forward).
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let fwd = (self.target - self.eye).normalize();
        let helper = if fwd.y.abs() < 0.999 {
            Vec3::Y
        } else {
            Vec3::Z
        };
        let right = helper.cross(fwd).normalize();
        let up = fwd.cross(right);
        (right, up, fwd)
    }

    /// The direction of the ray through framebuffer position (px, py), in pixels from
    /// the top-left corner (a pixel's centre is at +0.5).
    pub fn ray(&self, px: f32, py: f32) -> Vec3 {
        let (right, up, fwd) = self.basis();
        let ty = (self.fov_y_deg.to_radians() / 2.0).tan();
        let tx = ty * self.width as f32 / self.height as f32;
        let sx = (2.0 * px / self.width as f32 - 1.0) * tx;
        let sy = (1.0 - 2.0 * py / self.height as f32) * ty;
        (fwd + right * sx + up * sy).normalize()
    }

    /// World → Vulkan clip space (x right, y down, depth 0 at `near` to 1 at `far`),
    /// matching [`Camera::ray`] pixel for pixel.
    pub fn clip_matrix(&self, near: f32, far: f32) -> Mat4 {
        let (right, up, fwd) = self.basis();
        let view = Mat4::from_cols(
            right.extend(0.0),
            up.extend(0.0),
            fwd.extend(0.0),
            Vec3::ZERO.extend(1.0),
        )
        .transpose()
            * Mat4::from_translation(-self.eye);
        let ty = (self.fov_y_deg.to_radians() / 2.0).tan();
        let tx = ty * self.width as f32 / self.height as f32;
        // x_ndc = x/(z·tx), y_ndc = −y/(z·ty) (framebuffer y runs down),
        // depth = far·(z − near)/((far − near)·z).
        let a = far / (far - near);
        let proj = Mat4::from_cols(
            glam::Vec4::new(1.0 / tx, 0.0, 0.0, 0.0),
            glam::Vec4::new(0.0, -1.0 / ty, 0.0, 0.0),
            glam::Vec4::new(0.0, 0.0, a, 1.0),
            glam::Vec4::new(0.0, 0.0, -a * near, 0.0),
        );
        proj * view
    }

    /// Near and far distances that hold `points` (the scene's bounds), with the near
    /// plane no closer than a ten-thousandth of the far one.
    pub fn depth_range(&self, points: &[Vec3]) -> (f32, f32) {
        let (_, _, fwd) = self.basis();
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        for p in points {
            let z = (*p - self.eye).dot(fwd);
            lo = lo.min(z);
            hi = hi.max(z);
        }
        let far = (hi * 1.01).max(1e-3);
        (lo.clamp(far * 1e-4, far * 0.5) * 0.99, far)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_matrix_and_rays_agree() {
        let t = Terrain::from_heights(
            3,
            3,
            10.0,
            vec![0.0, 1.0, 0.0, 2.0, 3.0, 1.0, 0.0, 0.5, 0.0],
        );
        let cam = Camera::default_for(&t, &[], 64, 48, 50.0);
        cam.check(&t).unwrap();
        let m = cam.clip_matrix(0.5, 100.0);
        for (px, py) in [(0.5, 0.5), (32.0, 24.0), (63.5, 10.25), (7.0, 47.5)] {
            let p = cam.eye + cam.ray(px, py) * 17.0;
            let c = m * p.extend(1.0);
            let (x, y) = (c.x / c.w, c.y / c.w);
            let fx = (x + 1.0) / 2.0 * 64.0;
            let fy = (y + 1.0) / 2.0 * 48.0;
            assert!(
                (fx - px).abs() < 1e-3 && (fy - py).abs() < 1e-3,
                "{fx},{fy} vs {px},{py}"
            );
            assert!((0.0..=1.0).contains(&(c.z / c.w)));
        }
        // The default view sees every terrain vertex.
        for k in 0..9 {
            let (i, j) = (k % 3, k / 3);
            let p = Vec3::new(i as f32 * 5.0, t.h(i, j), j as f32 * 5.0);
            let c = m * p.extend(1.0);
            assert!(
                (c.x / c.w).abs() <= 1.0 && (c.y / c.w).abs() <= 1.0,
                "corner {k}"
            );
        }
    }

    #[test]
    fn bad_cameras_are_refused() {
        let t = Terrain::from_heights(2, 2, 10.0, vec![1.0; 4]);
        let good = Camera::default_for(&t, &[], 32, 32, 45.0);
        let inside = Camera {
            eye: Vec3::new(5.0, 0.5, 5.0),
            ..good
        };
        assert!(inside.check(&t).unwrap_err().contains("inside the terrain"));
        let nan = Camera {
            fov_y_deg: f32::NAN,
            ..good
        };
        assert!(nan.check(&t).is_err());
        let empty = Camera { width: 0, ..good };
        assert!(empty.check(&t).is_err());
        let same = Camera {
            target: good.eye,
            ..good
        };
        assert!(same.check(&t).is_err());
    }
}
