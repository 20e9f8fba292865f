//! The orbit camera: a target point, a direction (yaw, pitch) and a distance. Mouse drags orbit
//! and pan, the wheel zooms, and [`OrbitCamera::frame`] fits a bounding sphere in view. The camera
//! changes on input, and with the frames only in follow mode ([`OrbitCamera::follow`]).

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// Pitch stays inside ±this (radians), short of the poles where yaw is undefined.
pub const MAX_PITCH: f32 = 1.55;
/// Radians of orbit per point of mouse drag.
pub const ORBIT_PER_POINT: f32 = 0.008;

/// The standard views: looking along -Z (front), -X (side, from +X) and -Y (top, from above).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Front,
    Side,
    Top,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OrbitCamera {
    pub target: [f32; 3],
    /// Rotation about +Y, radians; 0 looks from +Z towards -Z.
    pub yaw: f32,
    /// Elevation, radians; positive looks from above.
    pub pitch: f32,
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { target: [0.0; 3], yaw: 0.5, pitch: 0.3, distance: 3.0, fov_y: 40f32.to_radians() }
    }
}

impl OrbitCamera {
    fn sanitized(&self) -> OrbitCamera {
        let d = OrbitCamera::default();
        let ok = |x: f32| x.is_finite();
        OrbitCamera {
            target: if self.target.iter().all(|&x| ok(x)) { self.target } else { d.target },
            yaw: if ok(self.yaw) { self.yaw } else { d.yaw },
            pitch: if ok(self.pitch) { self.pitch.clamp(-MAX_PITCH, MAX_PITCH) } else { d.pitch },
            distance: if ok(self.distance) && self.distance > 0.0 { self.distance } else { d.distance },
            fov_y: if ok(self.fov_y) { self.fov_y.clamp(0.1, 2.5) } else { d.fov_y },
        }
    }

    /// Unit vector from the target towards the eye.
    pub fn back(&self) -> Vec3 {
        let c = self.sanitized();
        Vec3::new(c.pitch.cos() * c.yaw.sin(), c.pitch.sin(), c.pitch.cos() * c.yaw.cos())
    }

    pub fn eye(&self) -> Vec3 {
        let c = self.sanitized();
        Vec3::from(c.target) + self.back() * c.distance
    }

    /// Camera right and up vectors in world space.
    pub fn right_up(&self) -> (Vec3, Vec3) {
        let back = self.back();
        let right = Vec3::Y.cross(back).try_normalize().unwrap_or(Vec3::X);
        (right, back.cross(right))
    }

    pub fn view(&self) -> Mat4 {
        let c = self.sanitized();
        Mat4::look_at_rh(self.eye(), Vec3::from(c.target), Vec3::Y)
    }

    /// Near and far planes: around the target, wide enough for what can be framed.
    pub fn near_far(&self) -> (f32, f32) {
        let d = self.sanitized().distance;
        (d * 0.01, d * 100.0)
    }

    /// Projection (wgpu depth range 0..1) for a viewport of aspect ratio `aspect` (width / height).
    pub fn proj(&self, aspect: f32) -> Mat4 {
        let c = self.sanitized();
        let (n, f) = self.near_far();
        let aspect = if aspect.is_finite() && aspect > 0.0 { aspect } else { 1.0 };
        Mat4::perspective_rh(c.fov_y, aspect, n, f)
    }

    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        self.proj(aspect) * self.view()
    }

    /// Orbits by a mouse drag of (`dx`, `dy`) points: right drags turn the view to the right, down
    /// drags look from higher up.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        *self = self.sanitized();
        self.yaw -= dx * ORBIT_PER_POINT;
        self.pitch = (self.pitch + dy * ORBIT_PER_POINT).clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = self.yaw.rem_euclid(std::f32::consts::TAU);
    }

    /// Pans by a drag of (`dx`, `dy`) points in a viewport `height` points tall: the point under the
    /// mouse at the target's depth follows the mouse.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        *self = self.sanitized();
        let per_point = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height.max(1.0);
        let (right, up) = self.right_up();
        let t = Vec3::from(self.target) - right * dx * per_point + up * dy * per_point;
        self.target = t.to_array();
    }

    /// Zooms: distance times `factor` (< 1 moves closer), within sane limits.
    pub fn zoom(&mut self, factor: f32) {
        *self = self.sanitized();
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-6, 1e9);
        }
    }

    /// Points the camera at `center` from the current direction, at the distance where a sphere of
    /// `radius` fits the viewport of aspect `aspect` with a small margin.
    pub fn frame(&mut self, center: Vec3, radius: f32, aspect: f32) {
        *self = self.sanitized();
        let aspect = if aspect.is_finite() && aspect > 0.0 { aspect } else { 1.0 };
        let half_y = self.fov_y * 0.5;
        let half_x = (half_y.tan() * aspect).atan();
        let half = half_y.min(half_x);
        let r = if radius.is_finite() && radius > 0.0 { radius } else { 1.0 };
        self.target = center.to_array();
        self.distance = r * 1.08 / half.sin();
    }

    /// Turns to one of the standard views, keeping target and distance.
    pub fn set_view(&mut self, view: View) {
        *self = self.sanitized();
        let (yaw, pitch) = match view {
            View::Front => (0.0, 0.0),
            View::Side => (std::f32::consts::FRAC_PI_2, 0.0),
            View::Top => (0.0, MAX_PITCH),
        };
        self.yaw = yaw;
        self.pitch = pitch;
    }

    /// Follow mode: moves the target by how far the followed point moved (`from` to `to`), so the
    /// mesh stays where it is on screen while the user's orbit, pan and zoom are kept.
    pub fn follow(&mut self, from: Vec3, to: Vec3) {
        let d = to - from;
        if d.is_finite() {
            self.target = (Vec3::from(self.target) + d).to_array();
        }
    }

    /// Projects `p` to the viewport `rect` (min, size) of aspect size.x / size.y: screen position and
    /// depth, or `None` when behind the camera.
    pub fn project(&self, p: Vec3, min: [f32; 2], size: [f32; 2]) -> Option<([f32; 2], f32)> {
        let m = self.view_proj(size[0] / size[1].max(1.0));
        let c = m * p.extend(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let n = c.truncate() / c.w;
        Some(([min[0] + (n.x + 1.0) * 0.5 * size[0], min[1] + (1.0 - n.y) * 0.5 * size[1]], n.z))
    }
}

/// The vertex of `positions` drawn nearest to `pointer` within `radius` points (the front-most of
/// equals), by `camera` in the viewport `min`, `size`.
pub fn pick_vertex(
    camera: &OrbitCamera,
    positions: &[[f32; 3]],
    pointer: [f32; 2],
    min: [f32; 2],
    size: [f32; 2],
    radius: f32,
) -> Option<usize> {
    let m = camera.view_proj(size[0] / size[1].max(1.0));
    let mut best: Option<(usize, f32, f32)> = None;
    for (i, p) in positions.iter().enumerate() {
        let c = m * Vec3::from(*p).extend(1.0);
        if c.w <= 0.0 {
            continue;
        }
        let n = c.truncate() / c.w;
        let x = min[0] + (n.x + 1.0) * 0.5 * size[0];
        let y = min[1] + (1.0 - n.y) * 0.5 * size[1];
        let d2 = (x - pointer[0]).powi(2) + (y - pointer[1]).powi(2);
        if d2 > radius * radius {
            continue;
        }
        // Nearer the camera wins among vertices under the pointer: it is the one seen.
        let better = best.is_none_or(|(_, bd, bz)| n.z < bz - 1e-4 || (n.z <= bz + 1e-4 && d2 < bd));
        if better {
            best = Some((i, d2, n.z));
        }
    }
    best.map(|b| b.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ndc(m: Mat4, p: Vec3) -> Vec3 {
        let c = m * p.extend(1.0);
        c.truncate() / c.w
    }

    #[test]
    fn framing_puts_the_whole_box_in_view() {
        for aspect in [0.5f32, 1.0, 2.4] {
            for (yaw, pitch) in [(0.0, 0.0), (1.0, 0.7), (-2.0, -1.2)] {
                let mut c = OrbitCamera { yaw, pitch, ..Default::default() };
                let (lo, hi) = (Vec3::new(-3.0, 10.0, 2.0), Vec3::new(5.0, 11.0, 7.0));
                let center = (lo + hi) * 0.5;
                c.frame(center, ((hi - lo) * 0.5).length(), aspect);
                assert_eq!(Vec3::from(c.target), center);
                let m = c.view_proj(aspect);
                let mut max_extent = 0f32;
                for i in 0..8 {
                    let p = Vec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    );
                    let q = ndc(m, p);
                    assert!(q.x.abs() <= 1.0 && q.y.abs() <= 1.0, "corner {p} at {q} (aspect {aspect})");
                    assert!(q.z > 0.0 && q.z < 1.0, "corner {p} depth {}", q.z);
                    max_extent = max_extent.max(q.x.abs()).max(q.y.abs());
                }
                assert!(max_extent > 0.3, "framed too loosely: {max_extent}");
                // The target projects to the centre.
                assert!(ndc(m, center).truncate().length() < 1e-4);
            }
        }
    }

    #[test]
    fn default_direction_looks_down_minus_z() {
        let c = OrbitCamera { yaw: 0.0, pitch: 0.0, distance: 2.0, ..Default::default() };
        assert!((c.eye() - Vec3::new(0.0, 0.0, 2.0)).length() < 1e-6);
        let (r, u) = c.right_up();
        assert!((r - Vec3::X).length() < 1e-6 && (u - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn orbit_clamps_pitch_and_keeps_distance() {
        let mut c = OrbitCamera::default();
        let d = c.eye().distance(Vec3::from(c.target));
        c.orbit(0.0, 10_000.0);
        assert_eq!(c.pitch, MAX_PITCH);
        c.orbit(0.0, -100_000.0);
        assert_eq!(c.pitch, -MAX_PITCH);
        c.orbit(123.0, 0.0);
        assert!((c.eye().distance(Vec3::from(c.target)) - d).abs() < 1e-4);
        assert!(c.view().is_finite());
    }

    #[test]
    fn pan_moves_the_target_across_the_view_only() {
        let mut c = OrbitCamera { yaw: 0.7, pitch: 0.4, ..Default::default() };
        let before = Vec3::from(c.target);
        let back = c.back();
        c.pan(30.0, -12.0, 600.0);
        let moved = Vec3::from(c.target) - before;
        assert!(moved.length() > 0.0);
        assert!(moved.dot(back).abs() < 1e-5, "pan must not move along the view axis");
        // Dragging right moves the target left (the scene follows the mouse).
        let (right, _) = c.right_up();
        assert!(moved.dot(right) < 0.0);
    }

    #[test]
    fn zoom_scales_distance_and_ignores_bad_factors() {
        let mut c = OrbitCamera::default();
        c.zoom(0.5);
        assert!((c.distance - 1.5).abs() < 1e-6);
        c.zoom(f32::NAN);
        c.zoom(-2.0);
        assert!((c.distance - 1.5).abs() < 1e-6);
    }

    #[test]
    fn standard_views_and_follow() {
        let mut c = OrbitCamera { yaw: 1.0, pitch: 0.5, distance: 4.0, ..Default::default() };
        c.set_view(View::Front);
        assert!((c.back() - Vec3::Z).length() < 1e-6);
        c.set_view(View::Side);
        assert!((c.back() - Vec3::X).length() < 1e-6);
        c.set_view(View::Top);
        assert!(c.back().y > 0.99);
        assert_eq!(c.distance, 4.0);
        let before = c.eye();
        c.follow(Vec3::new(1.0, 1.0, 1.0), Vec3::new(3.0, 1.0, 0.0));
        assert!((c.eye() - before - Vec3::new(2.0, 0.0, -1.0)).length() < 1e-5);
    }

    #[test]
    fn picking_finds_the_vertex_under_the_pointer() {
        let c = OrbitCamera { yaw: 0.0, pitch: 0.0, distance: 5.0, ..Default::default() };
        // Two vertices on the view axis (the nearer one wins) and one to the right.
        let pts = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        let (min, size) = ([0.0, 0.0], [400.0, 400.0]);
        assert_eq!(pick_vertex(&c, &pts, [200.0, 200.0], min, size, 6.0), Some(1));
        let (right, _) = c.project(Vec3::X, min, size).unwrap();
        assert!(right[0] > 250.0 && (right[1] - 200.0).abs() < 1e-3);
        assert_eq!(pick_vertex(&c, &pts, right, min, size, 6.0), Some(2));
        assert_eq!(pick_vertex(&c, &pts, [10.0, 10.0], min, size, 6.0), None);
    }

    #[test]
    fn corrupt_persisted_values_are_repaired() {
        let c = OrbitCamera { target: [f32::NAN, 0.0, 0.0], distance: -1.0, pitch: 9.0, ..Default::default() };
        assert!(c.view_proj(1.5).is_finite());
        assert!(c.eye().is_finite());
    }
}
