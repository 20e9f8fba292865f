//! The top bar: the stream and original fields, their buttons, and the loading state.

use std::path::PathBuf;

use egui::{Color32, Key};

use super::{Original, Pick, ViewerApp};

impl ViewerApp {
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("Stream");
            let r = ui.add(
                egui::TextEdit::singleline(&mut self.stream_text).hint_text("path to a .hym file").desired_width(320.0),
            );
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            if ui.button("Open").clicked() || enter {
                let p = PathBuf::from(self.stream_text.trim());
                self.open_stream(&p);
            }
            let free = self.dialog.is_none();
            if ui.add_enabled(free, egui::Button::new("Browse…")).on_hover_text("choose a .hym file").clicked() {
                self.browse(Pick::Stream);
            }
            ui.separator();
            ui.label("Original");
            let r = ui.add(
                egui::TextEdit::singleline(&mut self.original_text)
                    .hint_text(".pc2 (NAME.obj beside it) or OBJ folder")
                    .desired_width(320.0),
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
            if !free {
                ui.spinner();
                ui.label("choosing a file…");
            }
            if !matches!(self.original, Original::None) && ui.button("Clear").clicked() {
                self.original = Original::None;
            }
            ui.label(egui::RichText::new("or drop files on the window").weak());
        });
        if let Some(e) = &self.open_error {
            ui.colored_label(Color32::from_rgb(255, 110, 100), e);
        }
        match &self.original {
            Original::Loading { path, .. } => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("reading {}", path.display()));
                });
            }
            Original::Failed { path, error } => {
                ui.colored_label(Color32::from_rgb(255, 110, 100), format!("original {}: {error}", path.display()));
            }
            Original::Loaded { path, anim, .. } => match self.matching_original() {
                Err(e) if !e.is_empty() => {
                    ui.colored_label(Color32::from_rgb(255, 110, 100), format!("original {}: {e}", path.display()));
                }
                _ => {
                    ui.label(
                        egui::RichText::new(format!(
                            "original {}: {} vertices × {} frames",
                            path.display(),
                            anim.vertex_count(),
                            anim.frame_count()
                        ))
                        .weak(),
                    );
                }
            },
            Original::None => {}
        }
    }
}
