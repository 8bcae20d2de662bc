//! The pinhole camera.
//!
//! `right = normalize(forward × up)`, image up = `right × forward`, pixel (0, 0) is the top-left
//! pixel, and a film point is given in continuous pixel coordinates: pixel (x, y) covers
//! [x, x+1) × [y, y+1), so a box filter over the pixel is a uniform film point in that square.

use crate::error::{Error, Result};
use crate::geometry::Ray;
use glam::{Vec2, Vec3};

/// Where the camera is and how it looks, independent of film resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up vector (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_degrees: f32,
}

/// A pinhole camera for a film of `width × height` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// tan(fov_y / 2).
    tan_half_y: f32,
    width: u32,
    height: u32,
}

impl Camera {
    /// The camera of `desc` over a `width × height` film.
    ///
    /// # Errors
    /// A non-finite vector, `eye == target`, `up` parallel to the view direction, a field of view
    /// outside (0°, 180°), or an empty film.
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Result<Self> {
        let finite = desc.eye.is_finite() && desc.target.is_finite() && desc.up.is_finite();
        if !finite {
            return Err(Error::Settings(
                "camera eye, target and up must be finite".into(),
            ));
        }
        let forward = (desc.target - desc.eye).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(Error::Settings("camera eye and target coincide".into()));
        }
        let right = forward.cross(desc.up).normalize_or_zero();
        if right == Vec3::ZERO || !right.is_finite() {
            return Err(Error::Settings(
                "camera up is parallel to the view direction (or zero)".into(),
            ));
        }
        if !(desc.fov_y_degrees > 0.0 && desc.fov_y_degrees < 180.0) {
            return Err(Error::Settings(format!(
                "camera fov_y = {} degrees; expected a value in (0, 180)",
                desc.fov_y_degrees
            )));
        }
        if width == 0 || height == 0 {
            return Err(Error::Settings(format!(
                "film is {width}x{height}; both sides must be at least 1"
            )));
        }
        let up = right.cross(forward);
        let tan_half_y = (desc.fov_y_degrees.to_radians() * 0.5).tan();
        Ok(Camera {
            eye: desc.eye,
            forward,
            right,
            up,
            tan_half_y,
            width,
            height,
        })
    }

    /// Film size in pixels.
    pub fn resolution(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Eye position.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// Primary ray through continuous film point `film` (pixel units, (0,0) = top-left corner).
    /// The direction is unit length.
    #[inline]
    pub fn generate_ray(&self, film: Vec2) -> Ray {
        let aspect = self.width as f32 / self.height as f32;
        let ndc_x = 2.0 * film.x / self.width as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * film.y / self.height as f32;
        let d = self.forward
            + self.right * (ndc_x * self.tan_half_y * aspect)
            + self.up * (ndc_y * self.tan_half_y);
        Ray::new(self.eye, d.normalize())
    }
}

impl Camera {
    /// Where the point `p` appears on the film, for light tracing: the continuous film point
    /// and the pinhole's importance toward `p` per unit *area at p* (without the cosine at p),
    ///
    ///   W(p) = 1 / (A_pixel · cos³θ · d²),
    ///
    /// with A_pixel the pixel's area on the image plane at unit distance, θ the angle between the
    /// view axis and the direction to p, and d the distance. A light-path vertex of weight α that
    /// reflects f_s toward the eye then adds α f_s |cos θ_p| W(p) to its pixel's value, which
    /// is the pixel's mean radiance (box filter) — the same measurement as `generate_ray`. `None`
    /// when p is behind the camera or outside the film.
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        let dist2 = d.length_squared();
        if !(z > 0.0) || !(dist2 > 0.0) || !dist2.is_finite() {
            return None;
        }
        let aspect = self.width as f32 / self.height as f32;
        let ndc_x = d.dot(self.right) / z / (self.tan_half_y * aspect);
        let ndc_y = d.dot(self.up) / z / self.tan_half_y;
        let film = Vec2::new(
            (ndc_x + 1.0) * 0.5 * self.width as f32,
            (1.0 - ndc_y) * 0.5 * self.height as f32,
        );
        if !(film.x >= 0.0
            && film.y >= 0.0
            && film.x < self.width as f32
            && film.y < self.height as f32)
        {
            return None;
        }
        let cos = z / dist2.sqrt();
        let pixel_side = 2.0 * self.tan_half_y / self.height as f32;
        let importance = 1.0 / (pixel_side * pixel_side * cos * cos * cos * dist2);
        Some((film, importance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cornell() -> CameraDesc {
        CameraDesc {
            eye: Vec3::new(278.0, 273.0, -800.0),
            target: Vec3::new(278.0, 273.0, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 39.3077,
        }
    }

    #[test]
    fn right_is_forward_cross_up_and_top_left_is_pixel_zero() {
        let cam = Camera::new(&cornell(), 256, 256).unwrap();
        // Looking along +z with +y up, right = z × y = −x: the red wall (x ≈ 550) is on the left.
        let left = cam.generate_ray(Vec2::new(0.0, 128.0));
        assert!(left.dir.x > 0.0);
        let top = cam.generate_ray(Vec2::new(128.0, 0.0));
        assert!(top.dir.y > 0.0);
        let centre = cam.generate_ray(Vec2::new(128.0, 128.0));
        assert!((centre.dir - Vec3::Z).length() < 1e-6);
        // The vertical half-angle is fov/2.
        let cos = top.dir.dot(Vec3::Z);
        assert!((cos.acos().to_degrees() - 39.3077 / 2.0).abs() < 1e-3);
    }

    #[test]
    fn projection_inverts_generate_ray_and_importance_integrates_to_one_pixel() {
        let cam = Camera::new(&cornell(), 64, 48).unwrap();
        for film in [
            Vec2::new(10.25, 7.5),
            Vec2::new(63.9, 0.1),
            Vec2::new(32.0, 24.0),
        ] {
            let r = cam.generate_ray(film);
            let (back, _) = cam.project(r.at(700.0)).unwrap();
            assert!((back - film).length() < 1e-3, "{film} -> {back}");
        }
        assert!(
            cam.project(Vec3::new(278.0, 273.0, -900.0)).is_none(),
            "behind"
        );
        // ∫ W(p) |cos θ_p| dA over the patch a pixel sees on a plane facing the camera is 1:
        // sum W·cos·dA over a fine grid on a wall at z = 0 inside pixel (40, 30).
        let (n, mut sum) = (64, 0.0f64);
        let corner = |u: f32, v: f32| {
            let r = cam.generate_ray(Vec2::new(40.0 + u, 30.0 + v));
            r.at(-r.origin.z / r.dir.z)
        };
        let (p00, p10, p01) = (corner(0.0, 0.0), corner(1.0, 0.0), corner(0.0, 1.0));
        let da = ((p10 - p00).length() * (p01 - p00).length()) as f64 / (n * n) as f64;
        for i in 0..n {
            for j in 0..n {
                let p = corner((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let (_, w) = cam.project(p).unwrap();
                let cos_p = (cam.eye() - p).normalize().dot(-Vec3::Z).abs();
                sum += (w * cos_p) as f64 * da;
            }
        }
        assert!((sum - 1.0).abs() < 1e-3, "{sum}");
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let mut d = cornell();
        d.target = d.eye;
        assert!(Camera::new(&d, 8, 8).is_err());
        let mut d = cornell();
        d.up = Vec3::Z;
        assert!(Camera::new(&d, 8, 8).is_err());
        let mut d = cornell();
        d.fov_y_degrees = 180.0;
        assert!(Camera::new(&d, 8, 8).is_err());
        assert!(Camera::new(&cornell(), 0, 8).is_err());
        let mut d = cornell();
        d.eye.x = f32::NAN;
        assert!(Camera::new(&d, 8, 8).is_err());
    }
}
