//! The per-frame series: each frame's bounds (for framing the whole animation and following the
//! mesh) and, with the original, its max and RMS error (for the error plot under the timeline and
//! "go to worst frame"). A thread of its own decodes the stream in sequence with its own decoder
//! (the playback worker keeps decoding around the playhead meanwhile) and measures each frame with
//! [`hymesh::metrics::frame_errors`].

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use glam::Vec3;
use hymesh::{Animation, Decoder, FrameKind};

/// Frames between progress notifications (each one repaints the window).
const NOTIFY_EVERY: usize = 32;

pub struct ErrorSeries {
    /// (stream mesh id, original id) it was computed for.
    pub key: (u64, u64),
    shared: Arc<Mutex<Measures>>,
    progress: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    /// The values as of the last [`ErrorSeries::poll`]: per frame (max, RMS), `None` for a lost
    /// frame, one not measured yet, or every frame without the original.
    pub values: Vec<Option<(f64, f64)>>,
    /// Per frame bounds (min, max corner), as far as measured.
    pub bounds: Vec<Option<(Vec3, Vec3)>>,
    seen: usize,
}

#[derive(Clone, Default)]
struct Measures {
    errors: Vec<Option<(f64, f64)>>,
    bounds: Vec<Option<(Vec3, Vec3)>>,
}

impl ErrorSeries {
    /// Starts measuring every frame of the stream `bytes` (`frame_count` frames), against
    /// `original` when given (with as many frames and vertices).
    pub fn spawn(
        bytes: Arc<Vec<u8>>,
        frame_count: usize,
        original: Option<Arc<Animation>>,
        key: (u64, u64),
        notify: Arc<dyn Fn() + Send + Sync>,
    ) -> ErrorSeries {
        let n = frame_count;
        let shared = Arc::new(Mutex::new(Measures { errors: vec![None; n], bounds: vec![None; n] }));
        let progress = Arc::new(AtomicUsize::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (s2, p2, c2) = (Arc::clone(&shared), Arc::clone(&progress), Arc::clone(&cancel));
        std::thread::Builder::new()
            .name("hymesh-errors".into())
            .spawn(move || {
                measure(&bytes, n, original.as_deref(), &s2, &p2, &c2, &*notify);
            })
            .expect("spawn error thread");
        ErrorSeries { key, shared, progress, cancel, values: vec![None; n], bounds: vec![None; n], seen: 0 }
    }

    /// Whether it measures errors (the original was given).
    pub fn has_errors(&self) -> bool {
        self.key.1 != 0
    }

    /// The bounds of every frame measured so far.
    pub fn animation_bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bounds.iter().flatten().copied().reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// Copies the thread's results so far.
    pub fn poll(&mut self) {
        let p = self.progress.load(Ordering::Acquire);
        if p != self.seen {
            let m = self.shared.lock().unwrap_or_else(|e| e.into_inner());
            self.values.clone_from(&m.errors);
            self.bounds.clone_from(&m.bounds);
            self.seen = p;
        }
    }

    /// Frames measured (or found lost) so far.
    pub fn done(&self) -> usize {
        self.seen
    }

    pub fn complete(&self) -> bool {
        self.seen >= self.values.len()
    }

    /// The frame with the largest max error so far: (frame, max, RMS).
    pub fn worst(&self) -> Option<(usize, f64, f64)> {
        worst_frame(&self.values)
    }

    /// The largest max error so far (the plot's scale).
    pub fn top(&self) -> f64 {
        self.values.iter().flatten().map(|v| v.0).fold(0.0, f64::max)
    }
}

impl Drop for ErrorSeries {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Release);
    }
}

/// The frame with the largest max error: (frame, max, RMS); the first of equals.
pub fn worst_frame(values: &[Option<(f64, f64)>]) -> Option<(usize, f64, f64)> {
    let mut best: Option<(usize, f64, f64)> = None;
    for (f, v) in values.iter().enumerate() {
        if let Some((m, r)) = *v {
            if best.is_none_or(|b| m > b.1) {
                best = Some((f, m, r));
            }
        }
    }
    best
}

fn measure(
    bytes: &[u8],
    frame_count: usize,
    original: Option<&Animation>,
    shared: &Mutex<Measures>,
    progress: &AtomicUsize,
    cancel: &AtomicBool,
    notify: &(dyn Fn() + Send + Sync),
) {
    let Ok(mut dec) = Decoder::new_tolerant(bytes.to_vec()) else {
        progress.store(frame_count, Ordering::Release);
        notify();
        return;
    };
    let n = dec.frame_count().min(frame_count);
    let kinds: Vec<FrameKind> = dec.frames().iter().map(|e| e.kind).collect();
    let mut f = 0;
    while f < n {
        if cancel.load(Ordering::Acquire) {
            return;
        }
        match dec.decode_frame(f) {
            Ok(p) => {
                let e = original.and_then(|o| o.frames.get(f)).map(|o| hymesh::metrics::frame_errors(o, &p));
                let b = crate::mesh::bounds(&p);
                let mut m = shared.lock().unwrap_or_else(|e| e.into_inner());
                m.errors[f] = e;
                m.bounds[f] = b;
                drop(m);
                f += 1;
            }
            // A lost frame: so are the ones after it up to the next key frame.
            Err(_) => f = (f + 1..n).find(|&g| kinds[g] == FrameKind::Key).unwrap_or(n),
        }
        progress.store(f, Ordering::Release);
        if f % NOTIFY_EVERY == 0 || f == n {
            notify();
        }
    }
    progress.store(frame_count, Ordering::Release);
    notify();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_frame_is_the_largest_max() {
        let v = [Some((0.1, 0.05)), None, Some((0.3, 0.01)), Some((0.3, 0.2)), Some((0.2, 0.1))];
        assert_eq!(worst_frame(&v), Some((2, 0.3, 0.01)));
        assert_eq!(worst_frame(&[None, None]), None);
    }
}
