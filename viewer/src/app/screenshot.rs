//! `--screenshot`: wait until the frame is shown, save the window as PNG, and quit.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::ViewerApp;

pub(super) struct Screenshot {
    pub(super) path: PathBuf,
    pub(super) delay: f64,
    pub(super) started: Option<f64>,
    pub(super) ready_frames: u32,
    pub(super) requested: bool,
    pub(super) done: Arc<Mutex<Option<Result<(), String>>>>,
}

impl ViewerApp {
    pub(super) fn screenshot_step(&mut self, ctx: &egui::Context, now: f64) {
        let Some(s) = &mut self.screenshot else {
            return;
        };
        if let Some(res) = s.done.lock().unwrap_or_else(|e| e.into_inner()).take() {
            let failure = match res {
                Ok(()) => {
                    eprintln!("hymesh-viewer: saved screenshot {}", s.path.display());
                    None
                }
                Err(e) => Some(format!("screenshot failed: {e}")),
            };
            // A run whose stream did not open fails, even though the window (with its error) was saved.
            let failure = failure.or_else(|| self.open_error.clone().filter(|_| self.doc.is_none()));
            if let Some(f) = failure {
                eprintln!("hymesh-viewer: {f}");
                *self.failure.lock().unwrap_or_else(|e| e.into_inner()) = Some(f);
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if s.requested {
            ctx.request_repaint();
            return;
        }
        let started = *s.started.get_or_insert(now);
        let loading = self.original.loading.is_some();
        let frame_ready = match (&self.doc, &self.shown) {
            // A lost frame never arrives: what stands in for it is what there is to show.
            (Some(d), Some(f)) => {
                self.playback.playing
                    || f.index == self.playback.frame()
                    || d.source.error(self.playback.frame()).is_some()
            }
            (Some(d), None) => d.source.error(self.playback.frame()).is_some(),
            (None, _) => true,
        };
        let waited = now - started;
        let ready = !loading && frame_ready && waited >= s.delay;
        s.ready_frames = if ready { s.ready_frames + 1 } else { 0 };
        if !ready {
            // Wake up when the delay is over (loading and decoding wake the UI themselves); no
            // continuous repaint, so that a `--play` run is measured as it plays for a user.
            let wait = if waited < s.delay { s.delay - waited } else { 0.1 };
            ctx.request_repaint_after(Duration::from_secs_f64(wait.max(0.001)));
            return;
        }
        if s.ready_frames >= 3 {
            s.requested = true;
            let (done, path) = (Arc::clone(&s.done), s.path.clone());
            let ctx2 = ctx.clone();
            ctx.request_screenshot(move |img| {
                let r = save_color_image(&img, &path);
                *done.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                ctx2.request_repaint();
            });
        }
        ctx.request_repaint();
    }
}

pub(super) fn save_color_image(img: &egui::ColorImage, path: &Path) -> Result<(), String> {
    let rgba: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_srgba_unmultiplied()).collect();
    let image = crate::offscreen::Image { width: img.size[0] as u32, height: img.size[1] as u32, rgba };
    image.save_png(path)
}
