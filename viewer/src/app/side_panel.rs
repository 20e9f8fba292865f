//! The side panel: the stream's figures, the error section with its legend, the view options.

use egui::{Color32, Rect, Sense, Stroke, Vec2};

use super::{Framing, ViewerApp};
use crate::camera::View;
use crate::colormap::{format_distance, legend_ticks, ColorMap};
use crate::settings::Compare;

impl ViewerApp {
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Stream");
            if let Some(doc) = &self.doc {
                let i = &doc.info;
                let (k, o, d, p) = i.kind_counts();
                let st = doc.source.stats();
                egui::Grid::new("stats").num_columns(2).striped(true).show(ui, |ui| {
                    let name = i
                        .path
                        .as_ref()
                        .and_then(|p| p.file_name())
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    ui.label("file");
                    ui.label(name);
                    ui.end_row();
                    ui.label("vertices");
                    ui.label(i.vertex_count().to_string());
                    ui.end_row();
                    ui.label("triangles");
                    ui.label(i.triangles.len().to_string());
                    ui.end_row();
                    ui.label("frames");
                    ui.label(format!("{}  (key {k}, octree {o}, delta {d}, predict {p})", i.frame_count()));
                    ui.end_row();
                    ui.label("frame rate");
                    match i.header.frame_rate {
                        Some(r) if (r as f64 - i.frame_rate()).abs() < 1e-6 => ui.label(format!("{r:.2} fps")),
                        Some(r) => ui
                            .label(format!("{:.0} fps (stream says {r:.2}: not a playback rate)", i.frame_rate()))
                            .on_hover_text(
                                "PC2 caches store the sample interval in frames, which the stream keeps as 1/interval",
                            ),
                        None => ui.label(format!("{:.0} fps (assumed)", i.frame_rate())),
                    };
                    ui.end_row();
                    ui.label("threshold T");
                    ui.label(format!("{}  ({:.3} % of extent)", format_distance(i.threshold()), i.threshold_percent()));
                    ui.end_row();
                    ui.label("file size");
                    ui.label(format_bytes(i.stream_len));
                    ui.end_row();
                    ui.label("ratio");
                    ui.label(format!("{:.1} : 1", i.ratio()));
                    ui.end_row();
                    ui.label("bits / vertex / frame");
                    ui.label(format!("{:.3}", i.bits_per_vertex_frame()));
                    ui.end_row();
                    ui.label("decode speed");
                    if st.frames > 0 {
                        let fps = st.frames_per_second();
                        ui.label(format!(
                            "{fps:.0} frames/s, {:.1} Mvert/s ({} seeks)",
                            fps * i.vertex_count() as f64 / 1e6,
                            st.seeks
                        ));
                    } else {
                        ui.label("–");
                    }
                    ui.end_row();
                    // Always present, so that the layout does not shift when playback starts.
                    ui.label("display");
                    if self.playback.playing {
                        ui.label(format!("{:.0} fps", self.ui_fps));
                    } else {
                        ui.label("– (paused)");
                    }
                    ui.end_row();
                    ui.label("played");
                    if self.meter.due > 0 {
                        let m = &self.meter;
                        ui.label(format!("{} due: {} on time, {} late", m.due, m.on_time, m.late()))
                            .on_hover_text(m.summary());
                    } else {
                        ui.label("–");
                    }
                    ui.end_row();
                    let (have, want) = doc.source.snapshots();
                    ui.label("seek cache");
                    ui.label(format!(
                        "{}/{} frames, {}/{} snapshots",
                        doc.source.stored(),
                        i.frame_count(),
                        have.len(),
                        want.len()
                    ))
                    .on_hover_text(
                        "frames kept decoded (a seek to one decodes nothing), and decoders parked through the \
                         stream (a seek decodes from the nearest one before it)",
                    );
                    ui.end_row();
                    let lost: usize = doc.source.lost().iter().map(|r| r.len()).sum();
                    if lost > 0 {
                        ui.label("lost frames");
                        ui.colored_label(Color32::from_rgb(230, 60, 60), format!("{lost} (red on the timeline)"));
                        ui.end_row();
                    }
                });
            } else {
                ui.label("No stream open. Give a .hym on the command line, type its path above, or drop it here.");
            }

            ui.separator();
            ui.heading("Error");
            self.error_section(ui);

            ui.separator();
            ui.heading("View");
            ui.horizontal_wrapped(|ui| {
                ui.checkbox(&mut self.settings.wireframe, "wireframe (W)");
                ui.checkbox(&mut self.settings.flat, "flat shading (L)");
                ui.checkbox(&mut self.settings.grid, "grid and axes (G)");
            });
            ui.checkbox(&mut self.settings.follow, "follow the mesh (C)")
                .on_hover_text("the camera moves with the mesh's centre, keeping your orbit and zoom");
            ui.horizontal_wrapped(|ui| {
                if ui.button("frame the mesh (F)").clicked() {
                    self.frame_pending = Framing::Current;
                }
                if ui.button("frame the animation (A)").clicked() {
                    self.frame_pending = Framing::Animation;
                }
            });
            ui.horizontal(|ui| {
                for (label, v) in [("front (1)", View::Front), ("side (3)", View::Side), ("top (7)", View::Top)] {
                    if ui.button(label).clicked() {
                        self.settings.camera.set_view(v);
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                if ui.button("screenshot…").on_hover_text("save the window as PNG").clicked() {
                    self.save_screenshot(ui.ctx());
                }
                let can_export = self.shown.is_some();
                if ui
                    .add_enabled(can_export, egui::Button::new("export frame as OBJ…"))
                    .on_hover_text("the decoded frame on screen, with the stream's triangles")
                    .clicked()
                {
                    self.export_obj();
                }
            });
            ui.add_space(6.0);
            ui.label(egui::RichText::new("? or F1: every key").weak());
        });
    }

    fn error_section(&mut self, ui: &mut egui::Ui) {
        let Some(doc) = &self.doc else {
            ui.label("–");
            return;
        };
        let t = doc.info.threshold();
        if self.matching_original().is_err() {
            ui.label("Load the original (--original INPUT, the field above, or drop it) to see each vertex's error.");
            return;
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("compare");
            for c in Compare::ALL {
                let key = match c {
                    Compare::Decoded => "",
                    Compare::Original => " (O)",
                    Compare::Split => " (S)",
                    Compare::Ghost => " (Y)",
                };
                ui.selectable_value(&mut self.settings.compare, c, format!("{}{key}", c.name()));
            }
        });
        ui.checkbox(&mut self.settings.heatmap, "heatmap (H)");
        egui::ComboBox::from_label("colour map").selected_text(self.settings.colormap.name()).show_ui(ui, |ui| {
            for m in ColorMap::ALL {
                ui.selectable_value(&mut self.settings.colormap, m, m.name());
            }
        });
        let unit = self.unit_name();
        ui.label(format!("per-vertex error, in {unit}"));
        legend(ui, self.settings.colormap, t);
        if let Some((v, e)) = self.hover {
            ui.label(format!("vertex {v}: error {} {unit} ({:.0} % of T)", format_distance(e), 100.0 * e / t));
        } else {
            ui.label(egui::RichText::new("hover the mesh to read a vertex's error").weak());
        }
        if let Some(s) = self.colors.as_ref().and_then(|c| c.summary) {
            let f = self.playback.frame();
            let of = self.colors.as_ref().map(|c| c.key.frame).unwrap_or(f);
            if of != f {
                // The frame under the playhead is not decoded (or lost): these are another frame's.
                ui.colored_label(Color32::from_rgb(255, 170, 80), format!("figures of frame {of}, not {f}"));
            }
            egui::Grid::new("errors").num_columns(2).show(ui, |ui| {
                ui.label("max error");
                ui.label(format!("{} {unit}  ({:.1} % of T)", format_distance(s.max), 100.0 * s.max / t));
                ui.end_row();
                ui.label("RMS error");
                ui.label(format!("{} {unit}  ({:.1} % of T)", format_distance(s.rms), 100.0 * s.rms / t));
                ui.end_row();
                ui.label("above T");
                if s.above_threshold == 0 {
                    ui.label("none (as guaranteed)");
                } else {
                    ui.colored_label(Color32::from_rgb(255, 110, 100), format!("{} vertices!", s.above_threshold));
                }
                ui.end_row();
            });
            ui.checkbox(&mut self.settings.highlight, "highlight vertices above");
            ui.add(egui::Slider::new(&mut self.settings.highlight_fraction, 0.0..=1.0).text("× T"));
            ui.label(format!(
                "{} of {} vertices above {} ({:.0} % of T)",
                s.above_fraction,
                doc.info.vertex_count(),
                format_distance(self.settings.highlight_fraction as f64 * t),
                100.0 * self.settings.highlight_fraction
            ));
        }
    }
}

/// The colour bar with ticks in the data's units.
fn legend(ui: &mut egui::Ui, map: ColorMap, threshold: f64) {
    let w = ui.available_width().min(300.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(w, 34.0), Sense::hover());
    let p = ui.painter_at(rect.expand(2.0));
    let bar = Rect::from_min_size(rect.min + Vec2::new(6.0, 0.0), Vec2::new(w - 24.0, 14.0));
    let steps = 64;
    for i in 0..steps {
        let c = map.sample((i as f32 + 0.5) / steps as f32);
        let x0 = bar.left() + bar.width() * i as f32 / steps as f32;
        let x1 = bar.left() + bar.width() * (i + 1) as f32 / steps as f32 + 0.5;
        p.rect_filled(Rect::from_x_y_ranges(x0..=x1, bar.y_range()), 0.0, Color32::from_rgb(c[0], c[1], c[2]));
    }
    for (i, v) in legend_ticks(threshold, 4).into_iter().enumerate() {
        let x = bar.left() + bar.width() * i as f32 / 4.0;
        p.line_segment(
            [egui::pos2(x, bar.bottom()), egui::pos2(x, bar.bottom() + 4.0)],
            Stroke::new(1.0, Color32::GRAY),
        );
        let label = if i == 4 { format!("{} = T", format_distance(v)) } else { format_distance(v) };
        let align = if i == 4 { egui::Align2::RIGHT_TOP } else { egui::Align2::CENTER_TOP };
        let x = if i == 4 { x + 14.0 } else { x };
        p.text(
            egui::pos2(x, bar.bottom() + 5.0),
            align,
            label,
            egui::FontId::proportional(11.0),
            ui.visuals().text_color(),
        );
    }
}

fn format_bytes(n: usize) -> String {
    match n {
        n if n >= 1 << 20 => format!("{:.2} MiB ({n} B)", n as f64 / (1 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB ({n} B)", n as f64 / 1024.0),
        n => format!("{n} B"),
    }
}
