//! From a decoded frame (and the original, when loaded) to what the renderer draws: per-vertex
//! colours and the frame's error figures.

use std::sync::Arc;

use crate::colormap::{neutral_colors, vertex_errors, ColorMap, HeatmapStyle};
use crate::renderer::SceneFrame;
use crate::stream::StreamInfo;
use crate::worker::DecodedFrame;

/// The error of one decoded frame against the original.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameErrorSummary {
    /// Largest and RMS per-vertex distance ([`hymesh::metrics::frame_errors`]).
    pub max: f64,
    pub rms: f64,
    /// Vertices whose error exceeds the highlight fraction of T.
    pub above_fraction: usize,
    /// Vertices whose error exceeds T itself (the codec guarantees none).
    pub above_threshold: usize,
}

/// How to colour the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorOptions {
    pub heatmap: bool,
    pub map: ColorMap,
    pub highlight: bool,
    pub highlight_fraction: f32,
}

/// The colours of `decoded` and, when `original` is given, its error summary.
pub fn frame_colors(
    decoded: &[[f32; 3]],
    original: Option<&[[f32; 3]]>,
    threshold: f64,
    opts: &ColorOptions,
) -> (Vec<[u8; 4]>, Option<FrameErrorSummary>) {
    let Some(orig) = original.filter(|o| o.len() == decoded.len()) else {
        return (neutral_colors(decoded.len()), None);
    };
    let errors = vertex_errors(orig, decoded);
    let (max, rms) = hymesh::metrics::frame_errors(orig, decoded);
    let frac_abs = opts.highlight_fraction as f64 * threshold;
    let summary = FrameErrorSummary {
        max,
        rms,
        above_fraction: errors.iter().filter(|&&e| e as f64 > frac_abs).count(),
        above_threshold: errors.iter().filter(|&&e| e as f64 > threshold).count(),
    };
    let colors = if opts.heatmap {
        let style = HeatmapStyle {
            map: opts.map,
            threshold,
            highlight_above: opts.highlight.then_some(opts.highlight_fraction),
        };
        style.colors(&errors)
    } else {
        neutral_colors(decoded.len())
    };
    (colors, Some(summary))
}

/// Assembles the renderer's input for a decoded frame of the stream `info` (opened as mesh
/// `mesh_id`) with colours `colors` (version `color_id`).
pub fn scene_frame(
    info: &StreamInfo,
    mesh_id: u64,
    frame: &DecodedFrame,
    color_id: u64,
    colors: Arc<Vec<[u8; 4]>>,
) -> SceneFrame {
    SceneFrame {
        mesh_id,
        triangles: Arc::clone(&info.triangles),
        edges: Arc::clone(&info.edges),
        frame_id: frame.index as u64,
        positions: Arc::clone(&frame.positions),
        normals: Arc::clone(&frame.normals),
        color_id,
        colors,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colormap::{HIGHLIGHT, NEUTRAL};

    const OPTS: ColorOptions =
        ColorOptions { heatmap: true, map: ColorMap::Viridis, highlight: false, highlight_fraction: 0.5 };

    #[test]
    fn heatmap_needs_a_matching_original() {
        let dec = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let (c, s) = frame_colors(&dec, None, 0.1, &OPTS);
        assert!(s.is_none());
        assert!(c.iter().all(|c| c[..3] == NEUTRAL));
        // Wrong vertex count: treated as no original rather than a panic.
        let (_, s) = frame_colors(&dec, Some(&[[0.0; 3]]), 0.1, &OPTS);
        assert!(s.is_none());
    }

    #[test]
    fn summary_and_colours_reflect_the_errors() {
        let orig = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        // Errors 0, 0.03, 0.06, 0.1 with T = 0.1.
        let dec = [[0.0, 0.0, 0.0], [1.0, 0.03, 0.0], [2.0, 0.0, 0.06], [3.1, 0.0, 0.0]];
        let (c, s) = frame_colors(&dec, Some(&orig), 0.1, &OPTS);
        let s = s.unwrap();
        assert!((s.max - 0.1).abs() < 1e-6, "{s:?}");
        let rms = ((0.03f64.powi(2) + 0.06f64.powi(2) + 0.1f64.powi(2)) / 4.0).sqrt();
        assert!((s.rms - rms).abs() < 1e-6);
        assert_eq!(s.above_fraction, 2);
        assert_eq!(s.above_threshold, 0);
        assert_eq!(c[0][..3], ColorMap::Viridis.sample(0.0));
        assert_eq!(c[3][..3], ColorMap::Viridis.sample(1.0));
        // Highlighting flags the two above half of T.
        let (c, _) = frame_colors(&dec, Some(&orig), 0.1, &ColorOptions { highlight: true, ..OPTS });
        let flagged: Vec<bool> = c.iter().map(|c| c[..3] == HIGHLIGHT).collect();
        assert_eq!(flagged, [false, false, true, true]);
        // Heatmap off: neutral colours, figures still there.
        let (c, s) = frame_colors(&dec, Some(&orig), 0.1, &ColorOptions { heatmap: false, ..OPTS });
        assert!(c.iter().all(|c| c[..3] == NEUTRAL) && s.is_some());
    }
}
