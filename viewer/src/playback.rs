//! The playback clock: where the playhead is, and how it moves with time and with the controls.
//! Pure logic, driven by the UI with the time elapsed since the last frame.

/// Slowest and fastest playback speed factors.
pub const SPEED_RANGE: (f64, f64) = (0.05, 8.0);
/// A tick longer than this (the window was hidden or stalled) advances only this far, so that
/// playback does not leap ahead after a hiccup.
pub const MAX_TICK: f64 = 0.25;

/// Playhead and transport state.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    frame_count: usize,
    /// The stream's frame rate in frames per second.
    pub fps: f64,
    /// Speed factor (1 = the stream's frame rate).
    speed: f64,
    pub playing: bool,
    pub looping: bool,
    /// Position in frames (fractional while playing).
    pos: f64,
}

impl Playback {
    /// A paused playhead at frame 0 of `frame_count` frames (at least 1) at `fps`.
    pub fn new(frame_count: usize, fps: f64) -> Self {
        let fps = if fps.is_finite() && fps > 0.0 { fps } else { 30.0 };
        Playback { frame_count: frame_count.max(1), fps, speed: 1.0, playing: false, looping: true, pos: 0.0 }
    }

    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// The frame under the playhead.
    pub fn frame(&self) -> usize {
        (self.pos.floor() as usize).min(self.frame_count - 1)
    }

    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Sets the speed factor, clamped to [`SPEED_RANGE`].
    pub fn set_speed(&mut self, s: f64) {
        self.speed = if s.is_finite() { s.clamp(SPEED_RANGE.0, SPEED_RANGE.1) } else { 1.0 };
    }

    /// Frames shown per second of wall time.
    pub fn effective_fps(&self) -> f64 {
        self.fps * self.speed
    }

    /// Moves the playhead to `frame` (clamped), keeping play / pause as it is.
    pub fn seek(&mut self, frame: usize) {
        self.pos = frame.min(self.frame_count - 1) as f64;
    }

    /// Starts playing; from the start when paused on the last frame without looping.
    pub fn play(&mut self) {
        if !self.looping && self.frame() == self.frame_count - 1 {
            self.pos = 0.0;
        }
        self.playing = true;
    }

    pub fn pause(&mut self) {
        self.playing = false;
    }

    pub fn toggle(&mut self) {
        if self.playing {
            self.pause()
        } else {
            self.play()
        }
    }

    /// Pauses and moves `delta` frames; wraps around the ends when looping, stops at them otherwise.
    pub fn step(&mut self, delta: i64) {
        self.playing = false;
        let n = self.frame_count as i64;
        let f = self.frame() as i64 + delta;
        let f = if self.looping { f.rem_euclid(n) } else { f.clamp(0, n - 1) };
        self.pos = f as f64;
    }

    /// Advances the clock by `dt` seconds of wall time. Returns whether the frame changed.
    pub fn tick(&mut self, dt: f64) -> bool {
        self.tick_frames(dt) > 0
    }

    /// Advances the clock by `dt` seconds of wall time. Returns how many frames the playhead
    /// passed: every one of them was due, even those it skipped over.
    pub fn tick_frames(&mut self, dt: f64) -> usize {
        if !self.playing || dt.is_nan() || dt <= 0.0 {
            return 0;
        }
        let before = self.frame();
        let n = self.frame_count as f64;
        let mut pos = self.pos + dt.min(MAX_TICK) * self.effective_fps();
        let mut passed = pos.floor() as usize - before;
        if pos >= n {
            if self.looping {
                pos %= n;
            } else {
                pos = n - 1.0;
                passed = self.frame_count - 1 - before;
                self.playing = false;
            }
        }
        self.pos = pos;
        passed
    }

    /// While playing, moves the playhead past `lost` frames (sorted, disjoint ranges) to the next
    /// intact one: wrapping when looping, stopping on the last intact frame before them otherwise.
    /// Returns whether it moved.
    pub fn skip_lost(&mut self, lost: &[std::ops::Range<usize>]) -> bool {
        if !self.playing {
            return false;
        }
        let n = self.frame_count;
        let lost_at = |f: usize| lost.iter().find(|r| r.contains(&f)).cloned();
        let Some(mut r) = lost_at(self.frame()) else { return false };
        // At most one pass over the ranges (a stream can be lost from end to end).
        for _ in 0..=lost.len() {
            let next = if r.end < n {
                r.end
            } else if self.looping {
                0
            } else {
                self.pos = r.start.saturating_sub(1) as f64;
                self.playing = false;
                return true;
            };
            match lost_at(next) {
                Some(r2) if r2 != r => r = r2,
                Some(_) => break,
                None => {
                    self.pos = next as f64;
                    return true;
                }
            }
        }
        // Every frame is lost.
        self.playing = false;
        true
    }

    /// Seconds of wall time until the frame under the playhead changes (for scheduling repaints).
    pub fn time_to_next_frame(&self) -> f64 {
        let frac = self.pos - self.pos.floor();
        (1.0 - frac) / self.effective_fps()
    }
}

/// Counts how playback keeps up: the frames that were due (every frame the playhead passed while
/// playing, including those it jumped over when the display could not keep up), those shown when
/// they were due, and those shown late (decoded only after their time, while still current). The
/// rest of the due frames were skipped: never shown.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlayMeter {
    pub due: usize,
    pub on_time: usize,
    pub shown_late: usize,
    /// Seconds played (each tick's time, capped like the clock's).
    pub seconds: f64,
    current: Option<usize>,
    waiting: bool,
}

impl PlayMeter {
    /// The playhead reached `frame` while playing, passing `passed` frames (it included; 1 when
    /// playback starts on it); `ready`: whether `frame` was decoded then.
    pub fn entered(&mut self, frame: usize, passed: usize, ready: bool) {
        self.due += passed.max(1);
        if ready {
            self.on_time += 1;
        }
        self.waiting = !ready;
        self.current = Some(frame);
    }

    /// `frame` is on screen now: if it is the current one and was not ready when due, it is late.
    pub fn shown(&mut self, frame: usize) {
        if self.waiting && self.current == Some(frame) {
            self.shown_late += 1;
            self.waiting = false;
        }
    }

    /// Whether the playhead's frame is the one last entered.
    pub fn is_current(&self, frame: usize) -> bool {
        self.current == Some(frame)
    }

    /// Playback stopped or jumped: the next frame shown starts afresh.
    pub fn interrupt(&mut self) {
        self.current = None;
        self.waiting = false;
    }

    /// Due frames not shown on time (late or skipped).
    pub fn late(&self) -> usize {
        self.due - self.on_time
    }

    /// Due frames never shown.
    pub fn skipped(&self) -> usize {
        self.due - self.on_time - self.shown_late
    }

    /// The one-line summary (`--screenshot` prints it on exit, the stats panel shows it).
    pub fn summary(&self) -> String {
        format!(
            "{} frames due: {} shown on time, {} late ({} of them skipped)",
            self.due,
            self.on_time,
            self.late(),
            self.skipped()
        )
    }
}

/// The last key frame strictly before `frame` (`keys` sorted ascending); `frame` itself when none.
pub fn prev_key(keys: &[usize], frame: usize) -> usize {
    keys.iter().rev().copied().find(|&k| k < frame).unwrap_or(frame)
}

/// The first key frame strictly after `frame`; `frame` itself when none.
pub fn next_key(keys: &[usize], frame: usize) -> usize {
    keys.iter().copied().find(|&k| k > frame).unwrap_or(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_advances_at_frame_rate_times_speed() {
        let mut p = Playback::new(100, 25.0);
        p.play();
        // 0.2 s at 25 fps: 5 frames.
        for _ in 0..20 {
            p.tick(0.01);
        }
        assert_eq!(p.frame(), 5);
        p.set_speed(2.0);
        for _ in 0..10 {
            p.tick(0.01);
        }
        assert_eq!(p.frame(), 10);
        assert!((p.effective_fps() - 50.0).abs() < 1e-12);
        // Paused: time does not move it.
        p.pause();
        assert!(!p.tick(1.0));
        assert_eq!(p.frame(), 10);
    }

    #[test]
    fn tick_reports_frame_changes() {
        let mut p = Playback::new(10, 10.0);
        p.play();
        assert!(!p.tick(0.05)); // half a frame
        assert!(p.tick(0.06)); // crosses into frame 1
        assert_eq!(p.frame(), 1);
        assert!((p.time_to_next_frame() - 0.09).abs() < 1e-9);
    }

    #[test]
    fn looping_wraps_and_not_looping_stops_on_the_last_frame() {
        let mut p = Playback::new(10, 10.0);
        p.play();
        for _ in 0..12 {
            p.tick(0.1);
        }
        assert!(p.playing);
        assert_eq!(p.frame(), 2);
        p.looping = false;
        for _ in 0..20 {
            p.tick(0.1);
        }
        assert!(!p.playing);
        assert_eq!(p.frame(), 9);
        // Play again from the end restarts.
        p.play();
        assert_eq!(p.frame(), 0);
        assert!(p.playing);
    }

    #[test]
    fn long_stalls_advance_at_most_max_tick() {
        let mut p = Playback::new(1000, 30.0);
        p.play();
        p.tick(10.0);
        assert_eq!(p.frame(), (MAX_TICK * 30.0) as usize);
        assert!(!p.tick(f64::NAN));
        assert!(!p.tick(-1.0));
    }

    #[test]
    fn seeking_and_stepping() {
        let mut p = Playback::new(10, 30.0);
        p.seek(7);
        assert_eq!(p.frame(), 7);
        p.seek(50);
        assert_eq!(p.frame(), 9);
        p.play();
        p.step(1);
        assert!(!p.playing, "stepping pauses");
        assert_eq!(p.frame(), 0, "looping wraps");
        p.step(-1);
        assert_eq!(p.frame(), 9);
        p.looping = false;
        p.step(3);
        assert_eq!(p.frame(), 9);
        p.step(-20);
        assert_eq!(p.frame(), 0);
    }

    #[test]
    fn speed_is_clamped_and_bad_rates_fall_back() {
        let mut p = Playback::new(0, f64::NAN);
        assert_eq!(p.frame_count(), 1);
        assert_eq!(p.fps, 30.0);
        p.set_speed(100.0);
        assert_eq!(p.speed(), SPEED_RANGE.1);
        p.set_speed(0.0);
        assert_eq!(p.speed(), SPEED_RANGE.0);
        p.set_speed(f64::INFINITY);
        assert_eq!(p.speed(), 1.0);
    }

    #[test]
    fn ticks_count_the_frames_they_pass() {
        let mut p = Playback::new(100, 30.0);
        p.play();
        // A slow display: 0.1 s per tick at 30 fps passes 3 frames, of which only the last is shown.
        assert_eq!(p.tick_frames(0.1), 3);
        assert_eq!(p.frame(), 3);
        assert_eq!(p.tick_frames(0.01), 0);
        // Wrapping counts through the end.
        p.seek(98);
        assert_eq!(p.tick_frames(0.1), 3);
        assert_eq!(p.frame(), 1);
        // Without looping it stops on the last frame, having passed only up to it.
        p.looping = false;
        p.seek(98);
        assert_eq!(p.tick_frames(0.2), 1);
        assert!(!p.playing);
    }

    #[test]
    fn the_meter_counts_skipped_frames_as_late() {
        // 6 s at 34 fps on a display that manages 10 fps: each shown frame stands for 3.4 due ones.
        let mut p = Playback::new(10_000, 34.0);
        let mut m = PlayMeter::default();
        p.play();
        m.entered(p.frame(), 1, true);
        for _ in 0..60 {
            let passed = p.tick_frames(0.1);
            if passed > 0 {
                m.entered(p.frame(), passed, true);
            }
        }
        assert_eq!(m.due, p.frame() + 1);
        assert!(m.due >= 200, "{m:?}");
        assert_eq!(m.on_time, 61);
        assert_eq!(m.late(), m.due - 61);
        assert_eq!(m.skipped(), m.late());
        // A frame decoded after its time is late, not skipped.
        m.entered(5000, 1, false);
        m.shown(5000);
        m.shown(5000);
        assert_eq!((m.shown_late, m.skipped()), (1, m.late() - 1));
        assert!(m.summary().contains(&format!("{} frames due", m.due)));
    }

    #[test]
    fn playing_skips_lost_frames() {
        let lost = [3..5, 5..8, 12..15];
        let mut p = Playback::new(15, 10.0);
        p.seek(3);
        assert!(!p.skip_lost(&lost), "paused: stepping onto a lost frame stays there");
        p.play();
        assert!(p.skip_lost(&lost));
        assert_eq!(p.frame(), 8);
        assert!(p.playing);
        // At the end: wraps when looping, or stops on the last intact frame.
        p.seek(13);
        assert!(p.skip_lost(&lost));
        assert_eq!(p.frame(), 0);
        p.looping = false;
        p.seek(12);
        assert!(p.skip_lost(&lost));
        assert_eq!(p.frame(), 11);
        assert!(!p.playing);
        // Everything lost: it stops.
        let mut p = Playback::new(4, 10.0);
        p.play();
        let all: Vec<std::ops::Range<usize>> = std::iter::once(0..4).collect();
        assert!(p.skip_lost(&all));
        assert!(!p.playing);
    }

    #[test]
    fn key_frame_jumps() {
        let keys = [0, 10, 20];
        assert_eq!(prev_key(&keys, 15), 10);
        assert_eq!(prev_key(&keys, 10), 0);
        assert_eq!(prev_key(&keys, 0), 0);
        assert_eq!(next_key(&keys, 0), 10);
        assert_eq!(next_key(&keys, 10), 20);
        assert_eq!(next_key(&keys, 25), 25);
        assert_eq!(next_key(&[0], 5), 5);
    }
}
