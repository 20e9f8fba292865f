//! The 3D view: camera input, the comparison modes (decoded, original, split, ghost), the
//! renderer's paint callbacks, hover picking, and the overlays (frame, axis gizmo).

use std::sync::Arc;

use egui::{Color32, PointerButton, Rect, Sense, Vec2};
use glam::Vec3;

use super::{Framing, ViewerApp};
use crate::colormap::format_distance;
use crate::renderer::{SceneFrame, ViewCallback, ViewParams, BACKGROUND, SLOT_MAIN, SLOT_ORIGINAL};
use crate::scene::scene_frame;
use crate::settings::Compare;

/// Frame ids of the original's frames in a renderer slot (apart from the decoded frames' ids).
const ORIGINAL_FRAME_ID: u64 = 1 << 40;
/// Points around the pointer within which a vertex is picked.
const PICK_RADIUS: f32 = 8.0;

impl ViewerApp {
    pub(super) fn view_3d(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        ui.allocate_rect(rect, Sense::hover());
        // The view takes input everywhere but at its right edge, where the side panel's resize
        // handle reaches into it: a drag there resizes the panel instead of orbiting.
        let grab = ui.style().interaction.resize_grab_radius_side + 1.0;
        let input_rect = if self.settings.side_panel { rect.with_max_x(rect.max.x - grab) } else { rect };
        let resp = ui.interact(input_rect, egui::Id::unique("hymesh-viewer 3d view"), Sense::click_and_drag());
        if !self.has_renderer {
            // With a renderer, the paint callback draws the background itself (far cheaper).
            ui.painter().rect_filled(rect, 0.0, Color32::from_rgb(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]));
        }
        // The original's frame only when a comparison shows it (it is copied for the renderer).
        let original = if self.settings.compare == Compare::Decoded { None } else { self.original_frame() };
        let compare = if original.is_some() { self.settings.compare } else { Compare::Decoded };
        let views: Vec<Rect> = if compare == Compare::Split {
            let mid = rect.center().x;
            vec![rect.with_max_x(mid - 1.0), rect.with_min_x(mid + 1.0)]
        } else {
            vec![rect]
        };
        let aspect = views[0].width() / views[0].height().max(1.0);
        let cam = &mut self.settings.camera;
        let shift = ui.input(|i| i.modifiers.shift);
        let d = resp.drag_delta();
        if resp.dragged_by(PointerButton::Secondary)
            || resp.dragged_by(PointerButton::Middle)
            || (shift && resp.dragged_by(PointerButton::Primary))
        {
            cam.pan(d.x, d.y, rect.height());
        } else if resp.dragged_by(PointerButton::Primary) {
            cam.orbit(d.x, d.y);
        }
        if resp.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            if scroll != 0.0 {
                cam.zoom((-scroll * 0.0025).exp());
            }
            if zoom != 1.0 {
                cam.zoom(1.0 / zoom);
            }
        }
        if resp.double_clicked() {
            self.frame_pending = Framing::Current;
        }
        self.apply_framing(aspect);
        self.apply_follow();

        let scene = match (&self.doc, &self.shown, &self.colors) {
            (Some(doc), Some(f), Some(c)) => Some(scene_frame(&doc.info, doc.mesh_id, f, c.id, Arc::clone(&c.colors))),
            _ => None,
        };
        let view = ViewParams {
            flat: self.settings.flat,
            ..ViewParams::from_camera(&self.settings.camera, aspect, self.settings.wireframe)
        };
        if self.has_renderer {
            let p = ui.painter();
            match (compare, &original) {
                (Compare::Original, Some(o)) => {
                    p.add(egui_wgpu::Callback::new_paint_callback(
                        rect,
                        ViewCallback { slot: SLOT_MAIN, scene: Some(o.clone()), view, ghost: None },
                    ));
                }
                (Compare::Split, Some(o)) => {
                    p.add(egui_wgpu::Callback::new_paint_callback(
                        views[0],
                        ViewCallback { slot: SLOT_MAIN, scene, view, ghost: None },
                    ));
                    p.add(egui_wgpu::Callback::new_paint_callback(
                        views[1],
                        ViewCallback { slot: SLOT_ORIGINAL, scene: Some(o.clone()), view, ghost: None },
                    ));
                }
                (Compare::Ghost, Some(o)) => {
                    p.add(egui_wgpu::Callback::new_paint_callback(
                        rect,
                        ViewCallback { slot: SLOT_MAIN, scene, view, ghost: Some((SLOT_ORIGINAL, o.clone())) },
                    ));
                }
                _ => {
                    p.add(egui_wgpu::Callback::new_paint_callback(
                        rect,
                        ViewCallback { slot: SLOT_MAIN, scene, view, ghost: None },
                    ));
                }
            }
        }
        self.hover_vertex(ui, &resp, views[0]);
        self.overlays(ui, rect, &views, compare);
    }

    /// The original's frame under the playhead as a scene (for A/B, split and ghost), when the
    /// original is loaded and matches; its normals are computed once per frame.
    fn original_frame(&mut self) -> Option<SceneFrame> {
        let (anim, id) = self.matching_original().ok().map(|(a, id)| (Arc::clone(a), id))?;
        let doc = self.doc.as_ref()?;
        let colors = self.colors.as_ref()?;
        let f = self.shown.as_ref()?.index;
        let positions = Arc::new(anim.frames[f].clone());
        let normals = match &self.original_normals {
            Some((oid, of, n)) if *oid == id && *of == f => Arc::clone(n),
            _ => {
                let n = Arc::new(crate::mesh::vertex_normals(&positions, &doc.info.triangles));
                self.original_normals = Some((id, f, Arc::clone(&n)));
                n
            }
        };
        Some(SceneFrame {
            mesh_id: doc.mesh_id,
            triangles: Arc::clone(&doc.info.triangles),
            edges: Arc::clone(&doc.info.edges),
            frame_id: ORIGINAL_FRAME_ID | f as u64,
            positions,
            normals,
            color_id: colors.id,
            colors: Arc::clone(&colors.colors),
        })
    }

    /// Frames what was asked for: the current frame, or every frame's bounds.
    fn apply_framing(&mut self, aspect: f32) {
        match self.frame_pending {
            Framing::None => {}
            Framing::Current => {
                // The frame under the playhead (not a stale one still on screen while it decodes).
                let current = self.shown.as_ref().filter(|f| self.playback.playing || f.index == self.playback.frame());
                if let Some((c, r)) = current.and_then(|f| crate::mesh::bounding_sphere(&f.positions)) {
                    self.settings.camera.frame(c, r, aspect);
                    self.frame_pending = Framing::None;
                    self.follow_center = Some(c);
                }
            }
            Framing::Animation => {
                // The original has every frame at hand; otherwise the series' decoded bounds.
                let bounds = match self.matching_original() {
                    Ok((a, _)) => a
                        .frames
                        .iter()
                        .filter_map(|f| crate::mesh::bounds(f))
                        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1))),
                    Err(_) => self.errors.as_ref().filter(|e| e.complete()).and_then(|e| e.animation_bounds()),
                };
                if let Some((lo, hi)) = bounds {
                    self.settings.camera.frame((lo + hi) * 0.5, ((hi - lo) * 0.5).length(), aspect);
                    self.frame_pending = Framing::None;
                    self.follow_center = None;
                }
            }
        }
    }

    /// Follow mode: the camera's target moves with the centre of the frame's bounds.
    fn apply_follow(&mut self) {
        if !self.settings.follow {
            self.follow_center = None;
            return;
        }
        let Some(c) = self.shown.as_ref().and_then(|f| crate::mesh::bounds(&f.positions)).map(|(a, b)| (a + b) * 0.5)
        else {
            return;
        };
        if let Some(prev) = self.follow_center {
            self.settings.camera.follow(prev, c);
        }
        self.follow_center = Some(c);
    }

    /// The vertex under the pointer and its error, shown beside the pointer.
    fn hover_vertex(&mut self, ui: &egui::Ui, resp: &egui::Response, view: Rect) {
        self.hover = None;
        let Some(pos) = resp.hover_pos().filter(|p| view.contains(*p) && !resp.dragged()) else { return };
        let Some(shown) = self.shown.clone() else { return };
        let Ok((anim, _)) = self.matching_original() else { return };
        let Some(v) = crate::camera::pick_vertex(
            &self.settings.camera,
            &shown.positions,
            [pos.x, pos.y],
            [view.min.x, view.min.y],
            [view.width(), view.height()],
            PICK_RADIUS,
        ) else {
            return;
        };
        let e = (Vec3::from(shown.positions[v]) - Vec3::from(anim.frames[shown.index][v])).length() as f64;
        self.hover = Some((v, e));
        let t = self.doc.as_ref().map_or(f64::NAN, |d| d.info.threshold());
        let unit = self.unit_name();
        let text = format!("vertex {v}\nerror {} {unit} ({:.0} % of T)", format_distance(e), 100.0 * e / t);
        let p = ui.painter();
        p.circle_stroke(pos, 3.0, egui::Stroke::new(1.5, Color32::WHITE));
        p.text(
            pos + Vec2::new(12.0, -4.0),
            egui::Align2::LEFT_BOTTOM,
            text,
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
    }

    fn overlays(&self, ui: &egui::Ui, rect: Rect, views: &[Rect], compare: Compare) {
        let p = ui.painter();
        let font = egui::FontId::proportional(15.0);
        let Some(text) = self.overlay_text() else {
            p.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "open a .hym stream",
                egui::FontId::proportional(20.0),
                Color32::from_gray(160),
            );
            return;
        };
        p.text(
            rect.left_top() + Vec2::new(10.0, 8.0),
            egui::Align2::LEFT_TOP,
            text,
            font.clone(),
            Color32::from_gray(230),
        );
        let f = self.playback.frame();
        if let Some(e) = self.doc.as_ref().and_then(|d| d.source.error(f)) {
            p.text(
                rect.left_top() + Vec2::new(10.0, 30.0),
                egui::Align2::LEFT_TOP,
                format!("frame {f} cannot be shown: {e}"),
                font.clone(),
                Color32::from_rgb(255, 110, 100),
            );
        }
        let tag = |r: Rect, s: &str| {
            p.text(
                // At the bottom, clear of the frame overlay at the top left.
                r.center_bottom() - Vec2::new(0.0, 12.0),
                egui::Align2::CENTER_BOTTOM,
                s,
                egui::FontId::proportional(17.0),
                Color32::from_rgb(255, 220, 120),
            );
        };
        match compare {
            Compare::Original => tag(rect, "ORIGINAL  (O: back to decoded)"),
            Compare::Split => {
                tag(views[0], "decoded");
                tag(views[1], "original");
                p.line_segment(
                    [views[0].right_top(), views[0].right_bottom()],
                    egui::Stroke::new(2.0, Color32::from_gray(90)),
                );
            }
            Compare::Ghost => tag(rect, "decoded, original's edges in cyan"),
            Compare::Decoded => {}
        }
        if self.settings.grid {
            for v in views {
                self.axis_gizmo(p, *v);
            }
        }
    }

    /// The world axes as the camera sees them, in the view's bottom-left corner: X red, Y green,
    /// Z blue.
    fn axis_gizmo(&self, p: &egui::Painter, view: Rect) {
        let (right, up) = self.settings.camera.right_up();
        let origin = view.left_bottom() + Vec2::new(40.0, -40.0);
        let len = 28.0;
        for (axis, color, name) in [
            (Vec3::X, Color32::from_rgb(230, 80, 80), "X"),
            (Vec3::Y, Color32::from_rgb(90, 210, 90), "Y"),
            (Vec3::Z, Color32::from_rgb(90, 140, 250), "Z"),
        ] {
            let tip = origin + Vec2::new(axis.dot(right), -axis.dot(up)) * len;
            p.line_segment([origin, tip], egui::Stroke::new(2.0, color));
            p.text(tip, egui::Align2::CENTER_CENTER, name, egui::FontId::proportional(12.0), color);
        }
    }
}
