//! The bottom panel: transport controls, then the timeline: the kind strip (with the lost frames
//! and the decoded-ahead ones), the per-frame error plot and the bytes-per-frame plot, all on one x
//! scale ([`crate::timeline::timeline_rows`]).

use egui::{Align2, Color32, FontId, Rect, Sense, Stroke, Vec2};
use hymesh::FrameKind;

use super::ViewerApp;
use crate::colormap::format_distance;
use crate::playback::{next_key, prev_key, SPEED_RANGE};
use crate::timeline::{
    frame_at, frame_span, frame_tooltip, kind_color, kind_runs, plot_y, timeline_height, timeline_rows,
};

/// Colour of lost frames on the strip.
const LOST: Color32 = Color32::from_rgb(230, 60, 60);
/// Colours of the error plot's max and RMS lines.
const MAX_LINE: Color32 = Color32::from_rgb(250, 200, 60);
const RMS_LINE: Color32 = Color32::from_rgb(90, 200, 230);

impl ViewerApp {
    pub(super) fn transport(&mut self, ui: &mut egui::Ui) {
        let keys = self.doc.as_ref().map(|d| d.info.keys.clone()).unwrap_or_default();
        let n = self.playback.frame_count();
        ui.horizontal_wrapped(|ui| {
            if ui.button("|< key").on_hover_text("previous key frame (Page Up)").clicked() {
                let f = prev_key(&keys, self.playback.frame());
                self.seek(f);
            }
            if ui.button("< step").on_hover_text("step back one frame (Left)").clicked() {
                self.playback.step(-1);
            }
            let label = if self.playback.playing { "Pause" } else { " Play " };
            if ui.button(label).on_hover_text("play / pause (Space)").clicked() {
                self.playback.toggle();
                self.meter.interrupt();
            }
            if ui.button("step >").on_hover_text("step forward one frame (Right)").clicked() {
                self.playback.step(1);
            }
            if ui.button("key >|").on_hover_text("next key frame (Page Down)").clicked() {
                let f = next_key(&keys, self.playback.frame());
                self.seek(f);
            }
            let worst = self.errors.as_ref().and_then(|e| e.worst());
            let tip = match worst {
                Some((f, m, _)) => format!("frame {f}: max error {} (X)", format_distance(m)),
                None => "needs the original (X)".to_owned(),
            };
            if ui.add_enabled(worst.is_some(), egui::Button::new("worst frame")).on_hover_text(tip).clicked() {
                self.go_to_worst();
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
        });
        // The scrub slider on its own row, as wide as the window allows.
        let mut f = self.playback.frame();
        ui.spacing_mut().slider_width = (ui.available_width() - 80.0).max(100.0);
        if ui
            .add(egui::Slider::new(&mut f, 0..=n.saturating_sub(1)).text(format!("/ {}", n.saturating_sub(1))))
            .changed()
        {
            self.seek(f);
        }
    }

    pub(super) fn timeline(&mut self, ui: &mut egui::Ui) {
        let unit = self.unit_name();
        let Some(doc) = &mut self.doc else { return };
        let n = doc.info.frame_count();
        let current = self.playback.frame();
        let kinds: Vec<FrameKind> = doc.info.frames.iter().map(|e| e.kind).collect();
        let cached = doc.source.cached();
        let lost = doc.source.lost();
        let series = self.errors.as_ref().filter(|e| e.key.0 == doc.mesh_id);
        let with_errors = series.is_some();

        let (area, resp) = ui.allocate_exact_size(
            Vec2::new(ui.available_width(), timeline_height(with_errors)),
            Sense::click_and_drag(),
        );
        let rows = timeline_rows(area, with_errors);
        let p = ui.painter_at(area);
        let text = ui.visuals().text_color();
        let label = |r: Rect, s: &str| {
            p.text(egui::pos2(area.left(), r.center().y), Align2::LEFT_CENTER, s, FontId::proportional(11.0), text);
        };
        let (left, width) = (rows.strip.left(), rows.strip.width());
        let span = |f: usize| frame_span(f, left, width, n);

        // The kind strip, the lost frames over it, the decoded-ahead frames underneath.
        let strip = Rect::from_x_y_ranges(rows.strip.x_range(), rows.strip.top()..=rows.strip.top() + 16.0);
        p.rect_filled(rows.strip, 2.0, Color32::from_gray(30));
        for (a, b, k) in kind_runs(&kinds) {
            let (x0, x1) = (span(a).0, span(b - 1).1);
            p.rect_filled(Rect::from_x_y_ranges(x0..=x1, strip.y_range()), 0.0, kind_color(k));
        }
        for r in &lost {
            let (x0, x1) = (span(r.start).0, span(r.end - 1).1.max(span(r.start).0 + 2.0));
            p.rect_filled(Rect::from_x_y_ranges(x0..=x1, rows.strip.y_range()), 0.0, LOST);
        }
        for &f in &cached {
            let (x0, x1) = span(f);
            p.rect_filled(
                Rect::from_x_y_ranges(x0..=x1.max(x0 + 1.0), strip.bottom() + 2.0..=rows.strip.bottom()),
                0.0,
                Color32::from_gray(150),
            );
        }
        label(rows.strip, "kind");

        // The error plot: max and RMS per frame, T dashed, the worst frame marked.
        if let (Some(r), Some(s)) = (rows.errors, series) {
            let t = doc.info.threshold();
            let top = s.top().max(t) * 1.05;
            p.rect_stroke(r, 0.0, Stroke::new(1.0, Color32::from_gray(60)), egui::StrokeKind::Inside);
            let ty = plot_y(r, t, top);
            p.add(egui::Shape::dashed_line(
                &[egui::pos2(r.left(), ty), egui::pos2(r.right(), ty)],
                Stroke::new(1.0, Color32::from_gray(140)),
                4.0,
                3.0,
            ));
            p.text(egui::pos2(r.right() - 2.0, ty), Align2::RIGHT_BOTTOM, "T", FontId::proportional(10.0), text);
            for (pick, color) in [(0usize, MAX_LINE), (1, RMS_LINE)] {
                // One polyline per run of measured frames (a lost frame breaks the line).
                let mut line: Vec<egui::Pos2> = Vec::new();
                for (f, v) in s.values.iter().enumerate() {
                    match v {
                        Some((m, rms)) => {
                            let (a, b) = span(f);
                            let y = plot_y(r, if pick == 0 { *m } else { *rms }, top);
                            line.push(egui::pos2((a + b) / 2.0, y));
                        }
                        None => {
                            if line.len() > 1 {
                                p.add(egui::Shape::line(std::mem::take(&mut line), Stroke::new(1.5, color)));
                            }
                            line.clear();
                        }
                    }
                }
                if line.len() > 1 {
                    p.add(egui::Shape::line(line, Stroke::new(1.5, color)));
                }
            }
            if let Some((f, m, _)) = s.worst() {
                let (a, b) = span(f);
                p.circle_stroke(egui::pos2((a + b) / 2.0, plot_y(r, m, top)), 4.0, Stroke::new(1.5, Color32::RED));
            }
            label(r, "error");
            p.text(
                egui::pos2(area.left(), r.top()),
                Align2::LEFT_TOP,
                format_distance(top),
                FontId::proportional(10.0),
                text,
            );
            let legend = if s.complete() {
                "max  ·  RMS".to_owned()
            } else {
                format!("max  ·  RMS  (measuring {} / {n})", s.done())
            };
            p.text(r.left_top() + Vec2::new(4.0, 2.0), Align2::LEFT_TOP, legend, FontId::proportional(10.0), MAX_LINE);
        }

        // Bytes per frame: one picture, made once per stream, stretched over the same x range.
        let (texture, top_bytes) = doc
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
        p.image(
            texture.id(),
            rows.bytes,
            Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            Color32::WHITE,
        );
        label(rows.bytes, "bytes");
        p.text(
            egui::pos2(area.left(), rows.bytes.top()),
            Align2::LEFT_TOP,
            format!("{top_bytes}"),
            FontId::proportional(10.0),
            text,
        );

        // The playhead, one line through every row.
        let (x0, x1) = span(current);
        let xc = (x0 + x1) / 2.0;
        p.line_segment(
            [egui::pos2(xc, area.top()), egui::pos2(xc, rows.bytes.bottom())],
            Stroke::new(1.5, Color32::WHITE),
        );

        if let Some(pos) = resp.interact_pointer_pos() {
            if resp.clicked() || resp.dragged() {
                if let Some(f) = frame_at(pos.x.clamp(left, left + width), left, width, n) {
                    self.playback.seek(f);
                    self.meter.interrupt();
                }
            }
        }
        if let Some(pos) = resp.hover_pos() {
            if let Some(f) = frame_at(pos.x, left, width, n) {
                let e = doc.info.frames[f];
                let errors = series.and_then(|s| s.values.get(f).copied().flatten());
                let tip = frame_tooltip(f, e.kind, e.len, lost.iter().find(|r| r.contains(&f)), errors, &unit);
                resp.on_hover_text(tip);
            }
        }
    }
}
