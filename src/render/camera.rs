//! The camera: a pinhole, or a thin lens when the aperture is non-zero.

use glam::{Vec2, Vec3};

use super::sampling::concentric_disk;

/// A camera that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("the camera's `look_at` equals its `position`")]
    LookAtPosition,
    #[error("the camera's `up` is parallel to its viewing direction")]
    UpParallel,
    #[error("the camera's `fov` must be between 0 and 180 degrees, not {0}")]
    Fov(f32),
}

#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub position: Vec3,
    /// Unit vectors of the image plane's axes and the viewing direction.
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    /// tan(fov / 2) along the horizontal and vertical image axes.
    pub tan_half_x: f32,
    pub tan_half_y: f32,
    /// Thin lens: radius of the aperture (0: pinhole) and distance of the plane in focus.
    pub aperture: f32,
    pub focus_distance: f32,
}

impl Camera {
    /// `fov_degrees` is the full angle on the smaller image axis.
    pub fn new(position: Vec3, look_at: Vec3, up: Vec3, fov_degrees: f32, width: u32, height: u32, aperture: f32, focus_distance: f32) -> Result<Camera, CameraError> {
        let forward = (look_at - position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(CameraError::LookAtPosition);
        }
        let right = forward.cross(up).normalize_or_zero();
        if right == Vec3::ZERO {
            return Err(CameraError::UpParallel);
        }
        if !(fov_degrees > 0.0 && fov_degrees < 180.0) {
            return Err(CameraError::Fov(fov_degrees));
        }
        let true_up = right.cross(forward);
        let t = (fov_degrees.to_radians() / 2.0).tan();
        let (w, h) = (width as f32, height as f32);
        let (tan_half_x, tan_half_y) = if w <= h { (t, t * h / w) } else { (t * w / h, t) };
        Ok(Camera { position, right, up: true_up, forward, tan_half_x, tan_half_y, aperture, focus_distance })
    }

    /// Whether rays need a lens sample (depth of field is on).
    pub fn has_lens(&self) -> bool {
        self.aperture > 0.0
    }

    /// The ray through film position `film` in [0,1]^2 (u left to right, v top to bottom),
    /// through lens sample `lens` in [0,1]^2 when the lens is on. Returns origin, direction.
    pub fn ray(&self, film: Vec2, lens: Vec2) -> (Vec3, Vec3) {
        let x = (2.0 * film.x - 1.0) * self.tan_half_x;
        let y = (1.0 - 2.0 * film.y) * self.tan_half_y;
        let dir = (self.right * x + self.up * y + self.forward).normalize();
        if !self.has_lens() {
            return (self.position, dir);
        }
        // Thin lens: the point in focus lies on the plane at focus_distance along forward.
        let focus = self.position + dir * (self.focus_distance / dir.dot(self.forward));
        let d = concentric_disk(lens) * self.aperture;
        let origin = self.position + self.right * d.x + self.up * d.y;
        (origin, (focus - origin).normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cornell_camera_matches_the_spec() {
        let c = Camera::new(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, 39.3077, 256, 256, 0.0, 1.0).unwrap();
        assert!((c.tan_half_x - 0.357143368).abs() < 1e-6);
        let (o, d) = c.ray(Vec2::new(0.25, 0.75), Vec2::ZERO);
        let want = Vec3::new(-0.5 * 0.357143368, -0.5 * 0.357143368, -1.0).normalize();
        assert_eq!(o, Vec3::new(0.0, 0.0, 3.9));
        assert!((d - want).length() < 1e-6, "{d:?}");
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focus_plane() {
        let c = Camera::new(Vec3::ZERO, -Vec3::Z, Vec3::Y, 40.0, 64, 32, 0.2, 5.0).unwrap();
        let film = Vec2::new(0.3, 0.6);
        let (o0, d0) = c.ray(film, Vec2::new(0.5, 0.5));
        for lens in [Vec2::new(0.1, 0.9), Vec2::new(0.8, 0.2)] {
            let (o, d) = c.ray(film, lens);
            let p = o + d * ((-5.0 - o.z) / d.z);
            let p0 = o0 + d0 * ((-5.0 - o0.z) / d0.z);
            assert!((p - p0).length() < 1e-4);
        }
    }
}
