//! The top bar: the stream and original fields, their buttons, recent files, and the loading state.

use std::path::PathBuf;

use egui::{Color32, Key};

use super::{Pick, ViewerApp};

/// Width of the path fields: they shrink with the window, so that the buttons stay on screen.
fn field_width(ui: &egui::Ui) -> f32 {
    (ui.available_width() * 0.28).clamp(120.0, 320.0)
}

impl ViewerApp {
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        // Wrapped: on a narrow window the Original group moves to a second row instead of falling
        // off the right edge.
        ui.horizontal_wrapped(|ui| {
            let free = self.dialog.is_none();
            ui.horizontal(|ui| {
                ui.label("Stream");
                let r = ui.add(
                    egui::TextEdit::singleline(&mut self.stream_text)
                        .hint_text("path to a .hym file")
                        .desired_width(field_width(ui)),
                );
                let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
                if ui.button("Open").clicked() || enter {
                    let p = PathBuf::from(self.stream_text.trim());
                    self.open_stream(&p);
                }
                if ui.add_enabled(free, egui::Button::new("Browse…")).on_hover_text("choose a .hym file").clicked() {
                    self.browse(Pick::Stream);
                }
                let recent = self.settings.recent.clone();
                ui.add_enabled_ui(!recent.is_empty(), |ui| {
                    ui.menu_button("Recent", |ui| {
                        for p in recent {
                            if ui.button(p.display().to_string()).clicked() {
                                self.open_recent(&p);
                                ui.close();
                            }
                        }
                    })
                    .response
                    .on_hover_text("streams and originals opened before");
                });
            });
            ui.separator();
            ui.horizontal(|ui| {
                ui.label("Original");
                let r = ui.add(
                    egui::TextEdit::singleline(&mut self.original_text)
                        .hint_text(".pc2 (NAME.obj beside it) or OBJ folder")
                        .desired_width(field_width(ui)),
                );
                let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
                if ui.button("Load").clicked() || enter {
                    let p = PathBuf::from(self.original_text.trim());
                    self.load_original(&p);
                }
                if ui
                    .add_enabled(free, egui::Button::new("Browse…"))
                    .on_hover_text("choose a .pc2, .obj, .gltf or .glb file")
                    .clicked()
                {
                    self.browse(Pick::Original);
                }
                if self.has_original() && ui.button("Clear").clicked() {
                    self.original.clear();
                    self.errors = None;
                    self.original_normals = None;
                }
            });
            if !free {
                ui.spinner();
                ui.label("choosing a file…");
            }
            ui.toggle_value(&mut self.settings.side_panel, "side panel")
                .on_hover_text("show / hide the side panel (P)");
            if ui.button("? keys").on_hover_text("every key (? or F1)").clicked() {
                self.show_help = !self.show_help;
            }
        });
        if let Some(e) = &self.open_error {
            ui.colored_label(Color32::from_rgb(255, 110, 100), e);
        }
        if let Some((path, _)) = &self.original.loading {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("reading {}", path.display()));
            });
        }
        if let Some(e) = &self.original.error {
            ui.colored_label(Color32::from_rgb(255, 110, 100), e);
        }
        if let Some(l) = &self.original.loaded {
            match self.matching_original() {
                Err(e) if !e.is_empty() => {
                    ui.colored_label(Color32::from_rgb(255, 110, 100), format!("original {}: {e}", l.path.display()));
                }
                _ => {
                    ui.label(
                        egui::RichText::new(format!(
                            "original {}: {} vertices × {} frames",
                            l.path.display(),
                            l.anim.vertex_count(),
                            l.anim.frame_count()
                        ))
                        .weak(),
                    );
                }
            }
        }
        if let Some(s) = &self.status {
            ui.label(egui::RichText::new(s).color(Color32::from_rgb(150, 200, 255)));
        }
    }

    /// Opens a recent file: a `.hym` as the stream, anything else as the original.
    fn open_recent(&mut self, p: &std::path::Path) {
        if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("hym")) {
            self.open_stream(p);
        } else {
            self.load_original(p);
        }
    }
}
