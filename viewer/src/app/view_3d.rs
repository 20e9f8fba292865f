//! The 3D view: camera input, the renderer's paint callback, and the frame overlay.

use std::sync::Arc;

use egui::{Color32, PointerButton, Sense, Vec2};

use super::ViewerApp;
use crate::renderer::{ViewCallback, ViewParams, BACKGROUND};
use crate::scene::scene_frame;

impl ViewerApp {
    pub(super) fn view_3d(&mut self, ui: &mut egui::Ui) {
        let (rect, resp) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        if !self.has_renderer {
            // With a renderer, the paint callback draws the background itself (far cheaper).
            ui.painter().rect_filled(rect, 0.0, Color32::from_rgb(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]));
        }
        let aspect = rect.width() / rect.height().max(1.0);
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
            self.frame_pending = true;
        }
        if self.frame_pending {
            // Frame the frame under the playhead (not a stale one still on screen while it decodes).
            let current = self.shown.as_ref().filter(|f| self.playback.playing || f.index == self.playback.frame());
            if let Some((c, r)) = current.and_then(|f| crate::mesh::bounding_sphere(&f.positions)) {
                self.settings.camera.frame(c, r, aspect);
                self.frame_pending = false;
            }
        }
        let scene = match (&self.doc, &self.shown, &self.colors) {
            (Some(doc), Some(f), Some(c)) => Some(scene_frame(&doc.info, doc.mesh_id, f, c.id, Arc::clone(&c.colors))),
            _ => None,
        };
        if self.has_renderer {
            let view = ViewParams::from_camera(&self.settings.camera, aspect, self.settings.wireframe);
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, ViewCallback { scene, view }));
        }
        // Overlays: frame number and kind, and any decoding error for it.
        if let Some(doc) = &self.doc {
            let f = self.playback.frame();
            let kind = doc.info.frames[f].kind;
            let mut text = format!("frame {f} / {}  ·  {}", doc.info.frame_count() - 1, kind.name());
            if self.shown.as_ref().is_some_and(|s| s.index != f) {
                text.push_str("  ·  decoding…");
            }
            ui.painter().text(
                rect.left_top() + Vec2::new(10.0, 8.0),
                egui::Align2::LEFT_TOP,
                text,
                egui::FontId::proportional(15.0),
                Color32::from_gray(230),
            );
            if let Some(e) = doc.source.error(f) {
                ui.painter().text(
                    rect.left_top() + Vec2::new(10.0, 30.0),
                    egui::Align2::LEFT_TOP,
                    format!("cannot decode frame {f}: {e}"),
                    egui::FontId::proportional(15.0),
                    Color32::from_rgb(255, 110, 100),
                );
            }
        } else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "open a .hym stream",
                egui::FontId::proportional(20.0),
                Color32::from_gray(160),
            );
        }
    }
}
