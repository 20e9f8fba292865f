//! The bottom panel: transport controls, the kind strip and the bytes-per-frame plot.

use egui::{Color32, Rect, Sense, Stroke, Vec2};
use hymesh::FrameKind;

use super::{ViewerApp, PLOT_HEIGHT};
use crate::playback::{next_key, prev_key, SPEED_RANGE};
use crate::timeline::{frame_at, frame_at_plot_x, frame_span, kind_color, kind_runs};

impl ViewerApp {
    pub(super) fn transport(&mut self, ui: &mut egui::Ui) {
        let keys = self.doc.as_ref().map(|d| d.info.keys.clone()).unwrap_or_default();
        let n = self.playback.frame_count();
        ui.horizontal(|ui| {
            if ui.button("|<").on_hover_text("previous key frame (Page Up)").clicked() {
                let f = prev_key(&keys, self.playback.frame());
                self.seek(f);
            }
            if ui.button("<").on_hover_text("step back (Left)").clicked() {
                self.playback.step(-1);
            }
            let label = if self.playback.playing { "Pause" } else { " Play " };
            if ui.button(label).on_hover_text("play / pause (Space)").clicked() {
                self.playback.toggle();
            }
            if ui.button(">").on_hover_text("step forward (Right)").clicked() {
                self.playback.step(1);
            }
            if ui.button(">|").on_hover_text("next key frame (Page Down)").clicked() {
                let f = next_key(&keys, self.playback.frame());
                self.seek(f);
            }
            let mut looping = self.playback.looping;
            if ui.checkbox(&mut looping, "loop").changed() {
                self.playback.looping = looping;
                self.settings.looping = looping;
            }
            let mut speed = self.playback.speed();
            ui.label("speed");
            if ui
                .add(
                    egui::Slider::new(&mut speed, SPEED_RANGE.0..=SPEED_RANGE.1)
                        .logarithmic(true)
                        .suffix("×")
                        .max_decimals(2),
                )
                .changed()
            {
                self.playback.set_speed(speed);
                self.settings.speed = self.playback.speed();
            }
            ui.label(format!("{:.1} fps", self.playback.effective_fps()));
            ui.separator();
            let mut f = self.playback.frame();
            ui.spacing_mut().slider_width = (ui.available_width() - 90.0).max(100.0);
            if ui
                .add(egui::Slider::new(&mut f, 0..=n.saturating_sub(1)).text(format!("/ {}", n.saturating_sub(1))))
                .changed()
            {
                self.seek(f);
            }
        });
    }

    pub(super) fn timeline(&mut self, ui: &mut egui::Ui) {
        let Some(doc) = &mut self.doc else { return };
        let mut seek_to = None;
        let n = doc.info.frame_count();
        let current = self.playback.frame();
        let kinds: Vec<FrameKind> = doc.info.frames.iter().map(|e| e.kind).collect();
        let cached = doc.source.cached();

        // The kind strip, with the decoded-ahead frames underneath and the playhead.
        let width = ui.available_width();
        let (rect, resp) = ui.allocate_exact_size(Vec2::new(width, 22.0), Sense::click_and_drag());
        let p = ui.painter_at(rect);
        let strip = Rect::from_min_max(rect.min, egui::pos2(rect.max.x, rect.min.y + 16.0));
        p.rect_filled(rect, 2.0, Color32::from_gray(30));
        for (a, b, k) in kind_runs(&kinds) {
            let (x0, _) = frame_span(a, strip.left(), strip.width(), n);
            let (_, x1) = frame_span(b - 1, strip.left(), strip.width(), n);
            p.rect_filled(Rect::from_x_y_ranges(x0..=x1, strip.y_range()), 0.0, kind_color(k));
        }
        for &f in &cached {
            let (x0, x1) = frame_span(f, strip.left(), strip.width(), n);
            p.rect_filled(
                Rect::from_x_y_ranges(x0..=x1.max(x0 + 1.0), strip.bottom() + 2.0..=rect.bottom()),
                0.0,
                Color32::from_gray(150),
            );
        }
        let (x0, x1) = frame_span(current, strip.left(), strip.width(), n);
        let xc = (x0 + x1) / 2.0;
        p.line_segment([egui::pos2(xc, rect.top()), egui::pos2(xc, rect.bottom())], Stroke::new(2.0, Color32::WHITE));
        if let Some(pos) = resp.interact_pointer_pos() {
            if resp.clicked() || resp.dragged() {
                seek_to = frame_at(pos.x, strip.left(), strip.width(), n);
            }
        }
        if let Some(pos) = resp.hover_pos() {
            if let Some(f) = frame_at(pos.x, strip.left(), strip.width(), n) {
                let e = doc.info.frames[f];
                resp.on_hover_text(format!("frame {f}: {} ({} bytes)", e.kind.name(), e.len));
            }
        }

        // Bytes per frame: one picture, made once per stream.
        let (texture, top) = doc
            .bytes_plot
            .get_or_insert_with(|| {
                let frames: Vec<(FrameKind, usize)> =
                    doc.info.frames.iter().map(|e| (e.kind, e.len as usize)).collect();
                let max_side = ui.ctx().input(|i| i.max_texture_side).max(1);
                let (w, px, top) = crate::timeline::bytes_image(&frames, max_side);
                let image = egui::ColorImage::new([w, crate::timeline::BYTES_IMAGE_ROWS], px);
                (ui.ctx().load_texture("bytes per frame", image, egui::TextureOptions::NEAREST), top)
            })
            .clone();
        let top = top.max(1) as f64;
        let present: Vec<FrameKind> = [FrameKind::Key, FrameKind::Octree, FrameKind::Delta, FrameKind::Predict]
            .into_iter()
            .filter(|k| kinds.contains(k))
            .collect();
        let resp = egui_plot::Plot::new("bytes per frame")
            .height(PLOT_HEIGHT)
            .allow_zoom(false)
            .allow_drag(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .include_y(0.0)
            .include_y(top)
            .include_x(-0.5)
            .include_x(n as f64 - 0.5)
            .y_axis_label("bytes")
            .legend(egui_plot::Legend::default().position(egui_plot::Corner::RightTop))
            // No background fill: on a software rasterizer each filled area is shaded pixel by pixel.
            .show_background(false)
            .show(ui, |pu| {
                pu.image(egui_plot::PlotImage::new(
                    "",
                    texture.id(),
                    egui_plot::PlotPoint::new(n as f64 / 2.0 - 0.5, top / 2.0),
                    Vec2::new(n as f32, top as f32),
                ));
                // One invisible bar per kind, for the legend's entries.
                for k in present {
                    let bar = egui_plot::Bar::new(0.0, 0.0).width(0.0).stroke(Stroke::NONE);
                    pu.bar_chart(egui_plot::BarChart::new(k.name(), vec![bar]).color(kind_color(k)));
                }
                pu.vline(egui_plot::VLine::new("current frame", current as f64).color(Color32::WHITE).width(1.5));
                pu.pointer_coordinate()
            });
        if resp.response.clicked() || resp.response.dragged() {
            seek_to = resp.inner.and_then(|p| frame_at_plot_x(p.x, n)).or(seek_to);
        }
        if let Some(f) = seek_to {
            self.seek(f);
        }
    }
}
