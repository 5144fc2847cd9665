//! The window's camera: an orbit around the scene camera's target.

use glam::Vec3;

use crate::scene::Camera;

/// A camera on a sphere around its target, +Y up: yaw about +Y, pitch above the horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    pub distance: f32,
    /// Radians about +Y; 0 puts the camera on the target's +Z side.
    pub yaw: f32,
    /// Radians above the horizontal plane through the target.
    pub pitch: f32,
}

impl Orbit {
    /// Radians of rotation per pixel dragged.
    const RADIANS_PER_PIXEL: f32 = 0.01;
    /// Short of straight up or down, where yaw and the view's up vector degenerate.
    const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;
    /// Each wheel step moves the camera this fraction of the way to the target.
    const ZOOM_STEP: f32 = 0.1;
    const MIN_DISTANCE: f32 = 1e-2;

    pub fn from_camera(camera: &Camera) -> Self {
        let offset = camera.position - camera.target;
        let distance = offset.length().max(Self::MIN_DISTANCE);
        Orbit {
            target: camera.target,
            distance,
            yaw: offset.x.atan2(offset.z),
            pitch: (offset.y / distance)
                .clamp(-1.0, 1.0)
                .asin()
                .clamp(-Self::MAX_PITCH, Self::MAX_PITCH),
        }
    }

    pub fn position(&self) -> Vec3 {
        let (sin_yaw, cos_yaw) = self.yaw.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cos_pitch * sin_yaw, sin_pitch, cos_pitch * cos_yaw)
    }

    /// Dragging right turns the camera to the left around the target (the scene turns right);
    /// dragging down raises it.
    pub fn drag(&mut self, dx_pixels: f32, dy_pixels: f32) {
        self.yaw -= dx_pixels * Self::RADIANS_PER_PIXEL;
        self.pitch = (self.pitch + dy_pixels * Self::RADIANS_PER_PIXEL)
            .clamp(-Self::MAX_PITCH, Self::MAX_PITCH);
    }

    /// Positive steps move closer.
    pub fn zoom(&mut self, steps: f32) {
        self.distance =
            (self.distance * (1.0 - Self::ZOOM_STEP).powf(steps)).max(Self::MIN_DISTANCE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(0.3, 0.6, 1.6),
            target: Vec3::new(0.0, 0.35, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
        }
    }

    #[test]
    fn orbit_starts_at_the_camera() {
        let camera = camera();
        let orbit = Orbit::from_camera(&camera);
        assert!(
            (orbit.position() - camera.position).length() < 1e-5,
            "{:?}",
            orbit.position()
        );
    }

    #[test]
    fn dragging_keeps_the_distance_and_stops_short_of_the_pole() {
        let mut orbit = Orbit::from_camera(&camera());
        let distance = orbit.distance;
        orbit.drag(123.0, -10_000.0);
        let offset = orbit.position() - orbit.target;
        assert!((offset.length() - distance).abs() < 1e-4);
        assert!(offset.y < 0.0, "dragging up lowers the camera: {offset:?}");
        assert!(
            offset.x.abs() + offset.z.abs() > 1e-3,
            "stopped short of straight down: {offset:?}"
        );
    }

    #[test]
    fn zooming_in_moves_closer_but_never_onto_the_target() {
        let mut orbit = Orbit::from_camera(&camera());
        let before = orbit.distance;
        orbit.zoom(1.0);
        assert!(orbit.distance < before);
        orbit.zoom(1e4);
        assert!(orbit.distance >= Orbit::MIN_DISTANCE);
        orbit.zoom(-2.0);
        assert!(orbit.distance > Orbit::MIN_DISTANCE);
    }
}
