//! The timeline's geometry: which frame lies under a point of the strip or the plot, and the
//! colours of the frame kinds. Pure functions, tested without a window.

use egui::Color32;
use hymesh::FrameKind;

/// Colour of a frame kind on the strip and in the plot.
pub fn kind_color(kind: FrameKind) -> Color32 {
    match kind {
        FrameKind::Key => Color32::from_rgb(240, 160, 40),
        FrameKind::Octree => Color32::from_rgb(70, 140, 230),
        FrameKind::Delta => Color32::from_rgb(90, 190, 110),
        FrameKind::Predict => Color32::from_rgb(180, 110, 220),
    }
}

/// The frame under horizontal position `x` on a strip from `left` of width `width` showing
/// `frame_count` equal cells; `None` outside the strip.
pub fn frame_at(x: f32, left: f32, width: f32, frame_count: usize) -> Option<usize> {
    let inside = (left..=left + width).contains(&x);
    if frame_count == 0 || width.is_nan() || width <= 0.0 || !inside {
        return None;
    }
    let f = ((x - left) / width * frame_count as f32).floor() as usize;
    Some(f.min(frame_count - 1))
}

/// Left and right edge of frame `f`'s cell on the strip.
pub fn frame_span(f: usize, left: f32, width: f32, frame_count: usize) -> (f32, f32) {
    let w = width / frame_count.max(1) as f32;
    (left + f as f32 * w, left + (f + 1) as f32 * w)
}

/// Runs of equal kind: `(first frame, end frame (exclusive), kind)`, to draw the strip with one
/// rectangle per run instead of per frame.
pub fn kind_runs(kinds: &[FrameKind]) -> Vec<(usize, usize, FrameKind)> {
    let mut runs: Vec<(usize, usize, FrameKind)> = Vec::new();
    for (f, &k) in kinds.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == k && r.1 == f => r.1 = f + 1,
            _ => runs.push((f, f + 1, k)),
        }
    }
    runs
}

/// The timeline's rows, one above the other in `area`: the kind strip, the error plot (when there
/// is one) and the bytes plot. They share one x range, so that a frame lies at the same x in every
/// row and their current-frame lines align; a margin on the left holds the rows' labels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimelineRows {
    pub strip: egui::Rect,
    pub errors: Option<egui::Rect>,
    pub bytes: egui::Rect,
}

/// Points left of the rows for their labels.
pub const LABEL_WIDTH: f32 = 64.0;
/// Heights of the strip (with the cached-frames bar), the error plot and the bytes plot.
pub const STRIP_HEIGHT: f32 = 22.0;
pub const ERROR_HEIGHT: f32 = 64.0;
pub const BYTES_HEIGHT: f32 = 64.0;
const GAP: f32 = 4.0;

/// Total height of the rows.
pub fn timeline_height(with_errors: bool) -> f32 {
    STRIP_HEIGHT + GAP + BYTES_HEIGHT + if with_errors { ERROR_HEIGHT + GAP } else { 0.0 }
}

/// Lays the rows out in `area` (see [`TimelineRows`]).
pub fn timeline_rows(area: egui::Rect, with_errors: bool) -> TimelineRows {
    let x = (area.left() + LABEL_WIDTH).min(area.right())..=area.right();
    let mut y = area.top();
    let mut row = |h: f32| {
        let r = egui::Rect::from_x_y_ranges(x.clone(), y..=y + h);
        y += h + GAP;
        r
    };
    let strip = row(STRIP_HEIGHT);
    let errors = with_errors.then(|| row(ERROR_HEIGHT));
    let bytes = row(BYTES_HEIGHT);
    TimelineRows { strip, errors, bytes }
}

/// Screen y of `value` in a plot row `rect` whose top is `top` (0 at the bottom).
pub fn plot_y(rect: egui::Rect, value: f64, top: f64) -> f32 {
    let t = if top > 0.0 && value.is_finite() { (value / top).clamp(0.0, 1.0) } else { 0.0 };
    rect.bottom() - t as f32 * rect.height()
}

/// What hovering frame `f` of the timeline (any row) shows: its kind and bytes, whether it is lost,
/// and its errors when measured.
pub fn frame_tooltip(
    f: usize,
    kind: FrameKind,
    bytes: u32,
    lost: Option<&std::ops::Range<usize>>,
    errors: Option<(f64, f64)>,
    unit: &str,
) -> String {
    let mut tip = format!("frame {f}: {}, {bytes} bytes", kind.name());
    if let Some(r) = lost {
        tip.push_str(&format!("\nlost (frames {}–{} are damaged or depend on damage)", r.start, r.end - 1));
    }
    if let Some((m, rms)) = errors {
        tip.push_str(&format!(
            "\nmax error {} {unit}, RMS {} {unit}",
            crate::colormap::format_distance(m),
            crate::colormap::format_distance(rms)
        ));
    }
    tip
}

/// Rows of the bytes-per-frame picture: its vertical resolution.
pub const BYTES_IMAGE_ROWS: usize = 128;

/// The bytes-per-frame bar chart as one picture, drawn once per stream and shown by the plot as a
/// single textured quad: hundreds of bars redrawn every frame cost a software rasterizer more than
/// the rest of the timeline. One column per frame (at most `max_columns`; beyond that each column
/// shows the largest of the frames it covers, in that frame's colour), [`BYTES_IMAGE_ROWS`] rows,
/// bottom row = 0 bytes, top row = the largest frame. Returns `(width, rgba pixels, largest frame)`;
/// unfilled pixels are transparent.
pub fn bytes_image(frames: &[(FrameKind, usize)], max_columns: usize) -> (usize, Vec<Color32>, usize) {
    let n = frames.len();
    let cols = n.min(max_columns.max(1)).max(1);
    let rows = BYTES_IMAGE_ROWS;
    let top = frames.iter().map(|f| f.1).max().unwrap_or(0);
    let mut px = vec![Color32::TRANSPARENT; cols * rows];
    if n == 0 || top == 0 {
        return (cols, px, top);
    }
    for c in 0..cols {
        let (a, b) = (c * n / cols, ((c + 1) * n / cols).max(c * n / cols + 1));
        let Some(&(kind, len)) = frames[a..b.min(n)].iter().max_by_key(|f| f.1) else { continue };
        // Round up, so that every non-empty frame shows at least one row.
        let h = (len * rows).div_ceil(top).min(rows);
        for r in rows - h..rows {
            px[r * cols + c] = kind_color(kind);
        }
    }
    (cols, px, top)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_image_draws_one_column_per_frame_to_scale() {
        let frames = [(FrameKind::Key, 1000), (FrameKind::Predict, 500), (FrameKind::Octree, 0), (FrameKind::Delta, 1)];
        let (w, px, top) = bytes_image(&frames, 4096);
        assert_eq!((w, top, px.len()), (4, 1000, 4 * BYTES_IMAGE_ROWS));
        let filled = |c: usize| (0..BYTES_IMAGE_ROWS).filter(|r| px[r * w + c] != Color32::TRANSPARENT).count();
        assert_eq!([filled(0), filled(1), filled(2), filled(3)], [BYTES_IMAGE_ROWS, BYTES_IMAGE_ROWS / 2, 0, 1]);
        // Filled from the bottom, in the frame's colour.
        assert_eq!(px[(BYTES_IMAGE_ROWS - 1) * w + 1], kind_color(FrameKind::Predict));
        assert_eq!(px[w + 1], Color32::TRANSPARENT);
        assert_eq!(px[(BYTES_IMAGE_ROWS - 1) * w + 3], kind_color(FrameKind::Delta));
    }

    #[test]
    fn bytes_image_keeps_the_largest_frame_of_each_column() {
        let mut frames = vec![(FrameKind::Predict, 10); 10];
        frames[7] = (FrameKind::Key, 100);
        let (w, px, _) = bytes_image(&frames, 5);
        assert_eq!(w, 5);
        // Column 3 covers frames 6 and 7: it shows the key frame, full height.
        assert_eq!(px[3], kind_color(FrameKind::Key));
        assert_eq!(px[2], Color32::TRANSPARENT);
        assert!(bytes_image(&[], 10).1.iter().all(|&c| c == Color32::TRANSPARENT));
    }

    #[test]
    fn hit_testing_maps_cells_to_frames() {
        // 4 frames over [100, 500]: cells of 100 px.
        assert_eq!(frame_at(100.0, 100.0, 400.0, 4), Some(0));
        assert_eq!(frame_at(199.9, 100.0, 400.0, 4), Some(0));
        assert_eq!(frame_at(200.0, 100.0, 400.0, 4), Some(1));
        assert_eq!(frame_at(450.0, 100.0, 400.0, 4), Some(3));
        assert_eq!(frame_at(500.0, 100.0, 400.0, 4), Some(3), "right edge belongs to the last frame");
        assert_eq!(frame_at(99.0, 100.0, 400.0, 4), None);
        assert_eq!(frame_at(501.0, 100.0, 400.0, 4), None);
        assert_eq!(frame_at(f32::NAN, 100.0, 400.0, 4), None);
        assert_eq!(frame_at(150.0, 100.0, 0.0, 4), None);
        assert_eq!(frame_at(150.0, 100.0, 400.0, 0), None);
    }

    #[test]
    fn cell_centres_hit_their_own_frame() {
        for n in [1usize, 7, 400, 5000] {
            for f in (0..n).step_by((n / 50).max(1)) {
                let (a, b) = frame_span(f, 12.0, 997.0, n);
                assert!(b > a);
                assert_eq!(frame_at((a + b) / 2.0, 12.0, 997.0, n), Some(f), "n {n} f {f}");
            }
        }
    }

    #[test]
    fn every_row_maps_frames_to_the_same_x() {
        let area = egui::Rect::from_min_size(egui::pos2(10.0, 500.0), egui::vec2(900.0, 300.0));
        for with_errors in [false, true] {
            let rows = timeline_rows(area, with_errors);
            assert_eq!(rows.strip.x_range(), rows.bytes.x_range());
            assert_eq!(rows.errors.is_some(), with_errors);
            if let Some(e) = rows.errors {
                assert_eq!(e.x_range(), rows.strip.x_range());
                assert!(e.top() >= rows.strip.bottom() && e.bottom() <= rows.bytes.top());
            }
            assert!(rows.bytes.bottom() <= area.top() + timeline_height(with_errors) + 0.01);
            // Frame 123 of 400 has one span, whichever row it is drawn in.
            let s = frame_span(123, rows.strip.left(), rows.strip.width(), 400);
            let b = frame_span(123, rows.bytes.left(), rows.bytes.width(), 400);
            assert_eq!(s, b);
        }
        let r = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(10.0, 100.0));
        assert_eq!(plot_y(r, 0.0, 2.0), 100.0);
        assert_eq!(plot_y(r, 2.0, 2.0), 0.0);
        assert_eq!(plot_y(r, 5.0, 2.0), 0.0);
        assert_eq!(plot_y(r, f64::NAN, 2.0), 100.0);
    }

    #[test]
    fn hovering_a_frame_shows_its_figures() {
        let t = frame_tooltip(7, FrameKind::Predict, 312, None, Some((0.0125, 0.004)), "units");
        assert!(t.contains("frame 7") && t.contains("312 bytes") && t.contains("0.0125 units"), "{t}");
        let t = frame_tooltip(9, FrameKind::Delta, 0, Some(&(8..12)), None, "m");
        assert!(t.contains("lost (frames 8–11") && !t.contains("error"), "{t}");
    }

    #[test]
    fn runs_cover_every_frame_once() {
        use FrameKind::*;
        let kinds = [Key, Octree, Octree, Delta, Key, Delta, Delta];
        let runs = kind_runs(&kinds);
        assert_eq!(runs, vec![(0, 1, Key), (1, 3, Octree), (3, 4, Delta), (4, 5, Key), (5, 7, Delta)]);
        assert!(kind_runs(&[]).is_empty());
        assert_ne!(kind_color(Key), kind_color(Octree));
        assert_ne!(kind_color(Octree), kind_color(Delta));
    }
}
