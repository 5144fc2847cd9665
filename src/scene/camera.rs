//! The pinhole camera: view and Vulkan projection matrices, depth range, pixel rays.
//!
//! Conventions: right-handed world, the camera looks down its local -Z, vertical field of
//! view. The projection maps depth to [0, 1] (near to far) and flips Y, because Vulkan's
//! clip space has +Y pointing down the screen: with it, use a viewport of positive height,
//! and front faces (counter-clockwise in the world, as glTF defines them) stay
//! `VK_FRONT_FACE_COUNTER_CLOCKWISE`. Pixel (0, 0) is the top-left of the image.

use glam::{Mat4, Vec3, Vec4Swizzles};

use super::file::CameraDesc;
use super::mesh::Aabb;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
}

impl From<&CameraDesc> for Camera {
    fn from(desc: &CameraDesc) -> Self {
        Camera {
            position: desc.position,
            target: desc.target,
            up: desc.up,
            fov_y_deg: desc.fov_y_deg,
        }
    }
}

impl Camera {
    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.position).normalize()
    }

    /// World to camera space (camera at the origin looking down -Z, +Y up).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.target, self.up.normalize())
    }

    /// Camera to Vulkan clip space: depth 0 at `near`, 1 at `far`, +Y down.
    pub fn projection(&self, aspect: f32, near: f32, far: f32) -> Mat4 {
        let mut projection = Mat4::perspective_rh(self.fov_y_deg.to_radians(), aspect, near, far);
        projection.y_axis.y = -projection.y_axis.y;
        projection
    }

    /// `projection * view`.
    pub fn view_projection(&self, aspect: f32, near: f32, far: f32) -> Mat4 {
        self.projection(aspect, near, far) * self.view()
    }

    /// Near and far planes that enclose `bounds` along the view direction, with a small
    /// margin. When part of the box lies behind the camera, near becomes far / 1000 (the depth
    /// precision a 32-bit float depth buffer keeps comfortably).
    pub fn fit_depth_range(&self, bounds: &Aabb) -> (f32, f32) {
        if bounds.is_empty() {
            return (0.1, 100.0);
        }
        let forward = self.forward();
        let (nearest, farthest) = bounds.corners().iter().fold(
            (f32::INFINITY, f32::NEG_INFINITY),
            |(lo, hi), &corner| {
                let depth = (corner - self.position).dot(forward);
                (lo.min(depth), hi.max(depth))
            },
        );
        if farthest <= 0.0 {
            return (0.1, 100.0);
        }
        let far = farthest * 1.01 + 1e-3;
        let near = (nearest * 0.99).max(far * 1e-3);
        (near, far)
    }

    /// The ray through image position (`x`, `y`) in pixels of a `width` x `height` image:
    /// (0, 0) is the top-left corner, (x + 0.5, y + 0.5) the centre of pixel (x, y).
    /// Returns the origin (the camera position) and a unit direction.
    pub fn pixel_ray(&self, x: f32, y: f32, width: u32, height: u32) -> (Vec3, Vec3) {
        let ndc_x = 2.0 * x / width as f32 - 1.0;
        let ndc_y = 2.0 * y / height as f32 - 1.0;
        let tan_half = (0.5 * self.fov_y_deg.to_radians()).tan();
        let aspect = width as f32 / height as f32;
        // Camera space: +Y up, so the image's downward y becomes -Y.
        let camera_dir = Vec3::new(ndc_x * tan_half * aspect, -ndc_y * tan_half, -1.0);
        let camera_to_world = self.view().inverse();
        let dir = (camera_to_world * camera_dir.extend(0.0)).xyz().normalize();
        (self.position, dir)
    }
}
