//! The pinhole camera that turns film positions into primary rays.

use crate::film::pixel_filter::PixelFilter;
use crate::simd::vec3x8::Lanes3;
use glam::{DVec2, DVec3, Vec3};
use wide::f32x8;

/// Why a camera description cannot make rays.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    /// Origin and target coincide, so there is no viewing direction.
    #[error("camera origin and target coincide")]
    NoViewDirection,
    /// `up` is zero or parallel to the viewing direction.
    #[error("camera up vector is zero or parallel to the viewing direction")]
    DegenerateUp,
    /// The vertical field of view is not in (0°, 180°).
    #[error("vertical field of view must be in (0, 180) degrees, got {0}")]
    BadFieldOfView(f32),
    /// The film has no pixels.
    #[error("film resolution must be at least 1x1, got {0}x{1}")]
    EmptyFilm(u32, u32),
    /// A camera vector holds NaN or infinity.
    #[error("camera vectors must be finite")]
    NotFinite,
}

/// A pinhole camera: a film of `width` × `height` pixels viewed from `origin`.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    origin: Vec3,
    forward: Vec3,
    /// Right vector scaled by half the film's width at unit distance.
    right: Vec3,
    /// Up vector scaled by half the film's height at unit distance.
    up: Vec3,
    width: u32,
    height: u32,
    /// How a sample's position in its pixel is drawn.
    filter: PixelFilter,
}

impl Camera {
    /// A camera at `origin` looking at `target` with vertical field of view `vfov_degrees`.
    pub fn look_at(
        origin: Vec3,
        target: Vec3,
        up: Vec3,
        vfov_degrees: f32,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        if !(origin.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyFilm(width, height));
        }
        if !(vfov_degrees > 0.0 && vfov_degrees < 180.0) {
            return Err(CameraError::BadFieldOfView(vfov_degrees));
        }
        let forward = (target - origin)
            .try_normalize()
            .ok_or(CameraError::NoViewDirection)?;
        let right = forward
            .cross(up)
            .try_normalize()
            .ok_or(CameraError::DegenerateUp)?;
        let true_up = right.cross(forward);
        let half_height = (0.5 * vfov_degrees.to_radians()).tan();
        let half_width = half_height * width as f32 / height as f32;
        Ok(Self {
            origin,
            forward,
            right: right * half_width,
            up: true_up * half_height,
            width,
            height,
            filter: PixelFilter::Box,
        })
    }

    /// The camera with its samples' positions drawn from `filter` (a box by default).
    pub fn with_filter(self, filter: PixelFilter) -> Self {
        Self { filter, ..self }
    }

    /// How a sample's position in its pixel is drawn.
    #[inline(always)]
    pub fn filter(&self) -> &PixelFilter {
        &self.filter
    }

    /// Film width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Film height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Where rays start.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// `point` in the camera's own coordinates, in f64: (c, sx · c, sy · c) such that
    /// point − origin = c · (forward + sx · right + sy · up), the direction
    /// [`Self::direction`] builds for film coordinates sx, sy (before normalising). Solved
    /// against the basis as stored (f32, orthogonal only up to rounding), so it inverts the
    /// rays the camera really makes. c > 0 in front of the camera.
    pub fn camera_coordinates(&self, point: DVec3) -> DVec3 {
        let (f, r, u) = (
            self.forward.as_dvec3(),
            self.right.as_dvec3(),
            self.up.as_dvec3(),
        );
        // The inverse of the matrix [f r u] by cofactors: row i is (column j × column k) / det.
        let det = f.dot(r.cross(u));
        let d = point - self.origin.as_dvec3();
        DVec3::new(r.cross(u).dot(d), u.cross(f).dot(d), f.cross(r).dot(d)) / det
    }

    /// The film position (x, y in pixels) of a point given in camera coordinates with c > 0:
    /// the inverse of [`Self::direction`]'s sx = 2x/W − 1, sy = 1 − 2y/H.
    pub fn film_position(&self, camera_coordinates: DVec3) -> DVec2 {
        let p = camera_coordinates;
        let (sx, sy) = (p.y / p.x, p.z / p.x);
        DVec2::new(
            (sx + 1.0) * 0.5 * f64::from(self.width),
            (1.0 - sy) * 0.5 * f64::from(self.height),
        )
    }

    /// The unit direction through film position (`x`, `y`) in pixels, (0, 0) being the
    /// top-left corner of the image and (width, height) the bottom-right one.
    #[inline(always)]
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let sx = 2.0 * x / self.width as f32 - 1.0;
        let sy = 1.0 - 2.0 * y / self.height as f32;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }

    /// [`Self::direction`] for eight film positions at once, bit for bit: the same
    /// operations in the same order, so a lane equals the scalar call's result. The
    /// normalisation's square root and division are what a camera ray costs most, and
    /// eight lanes pay them once.
    #[inline(always)]
    pub fn directions(&self, x: f32x8, y: f32x8) -> Lanes3 {
        let sx = f32x8::splat(2.0) * x / f32x8::splat(self.width as f32) - f32x8::splat(1.0);
        let sy = f32x8::splat(1.0) - f32x8::splat(2.0) * y / f32x8::splat(self.height as f32);
        let unnormalised = Lanes3::splat(self.forward)
            + Lanes3::splat(self.right).scale(sx)
            + Lanes3::splat(self.up).scale(sy);
        // glam's `normalize`: v · (1 / |v|).
        let length = unnormalised.dot(unnormalised).sqrt();
        unnormalised.scale(f32x8::splat(1.0) / length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_target_and_edges_span_the_fov() {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 90.0, 100, 50)
            .expect("valid camera");
        assert!((cam.direction(50.0, 25.0) - Vec3::NEG_Z).length() < 1e-6);
        let top = cam.direction(50.0, 0.0);
        assert!((top.y.atan2(-top.z).to_degrees() - 45.0).abs() < 1e-4);
        assert!(
            cam.direction(100.0, 25.0).x > 0.0,
            "image right is world +x here"
        );
    }

    #[test]
    fn degenerate_cameras_are_refused() {
        let v = Vec3::ONE;
        assert_eq!(
            Camera::look_at(v, v, Vec3::Y, 40.0, 8, 8).err(),
            Some(CameraError::NoViewDirection)
        );
        assert_eq!(
            Camera::look_at(Vec3::ZERO, Vec3::Y, Vec3::Y, 40.0, 8, 8).err(),
            Some(CameraError::DegenerateUp)
        );
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 0.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 40.0, 0, 8).is_err());
    }
}
