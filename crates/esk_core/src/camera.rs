//! A pinhole camera: how pointer positions in pixels become world points on the view plane
//! (DESIGN §5). The studio's orbit camera and scripted performances share it.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A perspective camera looking from `eye` at `target`, with pixel coordinates that grow right
/// and down from the viewport's top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Where the camera is, world space.
    pub eye: DVec3,
    /// The point it looks at, world space.
    pub target: DVec3,
    /// Which way is up on screen, world space (need not be orthogonal to the view).
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
    /// Viewport size in pixels.
    pub viewport_px: DVec2,
}

impl Camera {
    /// Unit view direction.
    pub fn forward(&self) -> DVec3 {
        (self.target - self.eye).normalize()
    }

    /// The unit directions right and up on screen and forward into it, world space.
    pub fn screen_axes(&self) -> (DVec3, DVec3, DVec3) {
        self.basis()
    }

    fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let forward = self.forward();
        let right = forward.cross(self.up).normalize();
        (right, right.cross(forward), forward)
    }

    fn focal_px(&self) -> f64 {
        0.5 * self.viewport_px.y / (0.5 * self.fov_y_deg.to_radians()).tan()
    }

    /// Whether the camera is usable: finite, eye ≠ target, up not along the view, a positive
    /// viewport and a field of view in (0°, 180°).
    pub fn is_valid(&self) -> bool {
        let finite = self.eye.is_finite() && self.target.is_finite() && self.up.is_finite();
        let along = self.target - self.eye;
        finite
            && along.length() > 0.0
            && along.cross(self.up).length() > 1e-12 * along.length() * self.up.length()
            && self.fov_y_deg > 0.0
            && self.fov_y_deg < 180.0
            && self.viewport_px.x > 0.0
            && self.viewport_px.y > 0.0
    }

    /// The pixel where `world` appears, or `None` behind the camera.
    pub fn project(&self, world: DVec3) -> Option<DVec2> {
        let (right, up, forward) = self.basis();
        let v = world - self.eye;
        let depth = v.dot(forward);
        if depth <= 0.0 {
            return None;
        }
        let f = self.focal_px() / depth;
        Some(0.5 * self.viewport_px + DVec2::new(v.dot(right) * f, -v.dot(up) * f))
    }

    /// The world-space ray (origin, unit direction) through pixel `px`.
    pub fn ray(&self, px: DVec2) -> (DVec3, DVec3) {
        let (right, up, forward) = self.basis();
        let d = px - 0.5 * self.viewport_px;
        let direction = forward * self.focal_px() + right * d.x - up * d.y;
        (self.eye, direction.normalize())
    }

    /// The point under pixel `px` on the view plane through `through` (the plane facing the
    /// camera at that point's depth): where a dragged controller goes.
    pub fn unproject_on_view_plane(&self, px: DVec2, through: DVec3) -> DVec3 {
        let (origin, direction) = self.ray(px);
        let forward = self.forward();
        let depth = (through - origin).dot(forward);
        origin + direction * (depth / direction.dot(forward))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: DVec3::new(0.0, 1.0, 5.0),
            target: DVec3::new(0.0, 1.0, 0.0),
            up: DVec3::Y,
            fov_y_deg: 90.0,
            viewport_px: DVec2::new(800.0, 600.0),
        }
    }

    #[test]
    fn projection_by_hand() {
        let c = camera();
        assert!(c.is_valid());
        // Centre of view maps to the viewport centre; at depth 5 with a 90° field of view the
        // half-height 300 px spans 5 units, so (1, 2, 0) is 60 px right and 60 px up.
        assert_eq!(c.project(DVec3::new(0.0, 1.0, 0.0)), Some(DVec2::new(400.0, 300.0)));
        let p = c.project(DVec3::new(1.0, 2.0, 0.0)).unwrap();
        assert!(p.distance(DVec2::new(460.0, 240.0)) < 1e-9);
        assert_eq!(c.project(DVec3::new(0.0, 1.0, 6.0)), None);
    }

    #[test]
    fn unprojection_inverts_projection_on_the_view_plane() {
        let c = camera();
        let through = DVec3::new(0.3, 0.5, -1.0);
        for px in [DVec2::new(10.0, 20.0), DVec2::new(400.0, 300.0), DVec2::new(790.0, 555.5)] {
            let world = c.unproject_on_view_plane(px, through);
            assert!((world - through).dot(c.forward()).abs() < 1e-12, "on the plane");
            assert!(c.project(world).unwrap().distance(px) < 1e-9);
        }
    }
}
