//! Perceptual colour maps for the error heatmap, as 256-entry lookup tables built from published
//! polynomial fits: viridis (matplotlib's default map, degree-6 fit) and turbo (Google's improved
//! rainbow, in its author's published polynomial approximation, which is darker than the table at
//! the very ends). Lookups interpolate linearly between entries.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

/// Entries in each lookup table.
pub const LUT_SIZE: usize = 256;

/// Colour of vertices above the highlight fraction when highlighting is on: magenta, which neither
/// viridis nor turbo contains.
pub const HIGHLIGHT: [u8; 3] = [255, 0, 255];

/// Colour of the mesh when no heatmap is shown.
pub const NEUTRAL: [u8; 3] = [178, 184, 196];

/// Which colour map the heatmap uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ColorMap {
    /// Perceptually uniform, monotonic in lightness: dark purple (0) to yellow (1).
    #[default]
    Viridis,
    /// High-contrast rainbow: dark blue (0) through green to dark red (1).
    Turbo,
}

impl ColorMap {
    pub const ALL: [ColorMap; 2] = [ColorMap::Viridis, ColorMap::Turbo];

    pub fn name(self) -> &'static str {
        match self {
            ColorMap::Viridis => "viridis",
            ColorMap::Turbo => "turbo",
        }
    }

    /// The lookup table of this map.
    pub fn lut(self) -> &'static [[u8; 3]; LUT_SIZE] {
        static VIRIDIS: OnceLock<[[u8; 3]; LUT_SIZE]> = OnceLock::new();
        static TURBO: OnceLock<[[u8; 3]; LUT_SIZE]> = OnceLock::new();
        match self {
            ColorMap::Viridis => VIRIDIS.get_or_init(|| build_lut(viridis_poly)),
            ColorMap::Turbo => TURBO.get_or_init(|| build_lut(turbo_poly)),
        }
    }

    /// The colour at `t` in [0, 1] (clamped; NaN maps to 0), sRGB bytes.
    pub fn sample(self, t: f32) -> [u8; 3] {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let lut = self.lut();
        let x = t * (LUT_SIZE - 1) as f32;
        let i = (x.floor() as usize).min(LUT_SIZE - 2);
        let f = x - i as f32;
        let (a, b) = (lut[i], lut[i + 1]);
        std::array::from_fn(|c| (a[c] as f32 + (b[c] as f32 - a[c] as f32) * f).round() as u8)
    }
}

fn build_lut(poly: fn(f32) -> [f32; 3]) -> [[u8; 3]; LUT_SIZE] {
    std::array::from_fn(|i| {
        let rgb = poly(i as f32 / (LUT_SIZE - 1) as f32);
        rgb.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
    })
}

/// Degree-6 polynomial fit of matplotlib's viridis.
fn viridis_poly(t: f32) -> [f32; 3] {
    const C: [[f32; 3]; 7] = [
        [0.277_727_33, 0.005_407_344_5, 0.334_099_8],
        [0.105_093_04, 1.404_613_5, 1.384_590_2],
        [-0.330_861_83, 0.214_847_56, 0.095_095_16],
        [-4.634_230_5, -5.799_101, -19.332_441],
        [6.228_27, 14.179_933, 56.690_55],
        [4.776_385, -13.745_145, -65.353_035],
        [-5.435_456, 4.645_852_6, 26.312_435],
    ];
    std::array::from_fn(|c| C.iter().rev().fold(0.0, |acc, k| acc * t + k[c]))
}

/// Polynomial approximation of turbo (degree 5).
fn turbo_poly(t: f32) -> [f32; 3] {
    const R: [f32; 6] = [0.135_721_38, 4.615_392_6, -42.660_32, 132.131_08, -152.942_4, 59.286_38];
    const G: [f32; 6] = [0.091_402_61, 2.194_188_4, 4.842_966_6, -14.185_033, 4.277_298_6, 2.829_566];
    const B: [f32; 6] = [0.106_673_3, 12.641_946, -60.582_05, 110.362_77, -89.903_11, 27.348_25];
    let eval = |k: &[f32; 6]| k.iter().rev().fold(0.0, |acc, c| acc * t + c);
    [eval(&R), eval(&G), eval(&B)]
}

/// Relative luminance (Rec. 709 weights on linearised sRGB) of a colour, 0..1.
pub fn luminance(rgb: [u8; 3]) -> f32 {
    let lin = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(rgb[0]) + 0.7152 * lin(rgb[1]) + 0.0722 * lin(rgb[2])
}

/// How the per-vertex colours of a frame are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatmapStyle {
    pub map: ColorMap,
    /// The guaranteed maximum error T: errors are shown as error / T.
    pub threshold: f64,
    /// When set, vertices whose error exceeds this fraction of T are drawn in [`HIGHLIGHT`] and the
    /// others are dimmed, so the ones above stand out.
    pub highlight_above: Option<f32>,
}

impl HeatmapStyle {
    /// The colour of a vertex with error `err` (in the data's units).
    pub fn color(&self, err: f32) -> [u8; 4] {
        let t = (err as f64 / self.threshold) as f32;
        let [r, g, b] = match self.highlight_above {
            Some(frac) if t > frac => HIGHLIGHT,
            Some(_) => self.map.sample(t).map(|c| (c as f32 * 0.45).round() as u8),
            None => self.map.sample(t),
        };
        [r, g, b, 255]
    }

    /// Colours of every vertex.
    pub fn colors(&self, errors: &[f32]) -> Vec<[u8; 4]> {
        errors.iter().map(|&e| self.color(e)).collect()
    }
}

/// The neutral colour for every one of `n` vertices (no heatmap).
pub fn neutral_colors(n: usize) -> Vec<[u8; 4]> {
    vec![[NEUTRAL[0], NEUTRAL[1], NEUTRAL[2], 255]; n]
}

/// Per-vertex Euclidean distance between the original and the decoded positions.
pub fn vertex_errors(original: &[[f32; 3]], decoded: &[[f32; 3]]) -> Vec<f32> {
    original
        .iter()
        .zip(decoded)
        .map(|(o, d)| ((0..3).map(|a| (d[a] as f64 - o[a] as f64).powi(2)).sum::<f64>()).sqrt() as f32)
        .collect()
}

/// Tick values for the legend: `n + 1` evenly spaced values from 0 to `threshold`.
pub fn legend_ticks(threshold: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| threshold * i as f64 / n.max(1) as f64).collect()
}

/// Formats a distance compactly with 3 significant digits (`0.0182`, `1.82e-5`).
pub fn format_distance(d: f64) -> String {
    if d == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&d.abs()) {
        let digits = (2 - d.abs().log10().floor() as i32).max(0) as usize;
        format!("{d:.digits$}")
    } else {
        format!("{d:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
        (0..3).all(|c| (a[c] as i32 - b[c] as i32).abs() <= tol)
    }

    #[test]
    fn viridis_matches_reference_values() {
        // matplotlib's viridis at 0, 0.25, 0.5, 0.75, 1 (from its 256-entry table).
        let refs = [
            (0.0, [68, 1, 84]),
            (0.25, [59, 82, 139]),
            (0.5, [33, 145, 140]),
            (0.75, [94, 201, 98]),
            (1.0, [253, 231, 37]),
        ];
        for (t, want) in refs {
            let got = ColorMap::Viridis.sample(t);
            assert!(close(got, want, 6), "viridis({t}) = {got:?}, expected about {want:?}");
        }
    }

    #[test]
    fn turbo_runs_blue_cyan_green_yellow_red() {
        // Google's turbo at 0.5 and 1 (the polynomial fit is within a few percent there).
        for (t, want) in [(0.5, [164, 252, 60]), (1.0, [122, 4, 3])] {
            let got = ColorMap::Turbo.sample(t);
            assert!(close(got, want, 25), "turbo({t}) = {got:?}, expected about {want:?}");
        }
        let c = |t: f32| ColorMap::Turbo.sample(t).map(|x| x as i32);
        let [r, g, b] = c(0.1);
        assert!(b > r + 100 && b > g + 100, "0.1 is blue: {:?}", c(0.1));
        let [r, g, b] = c(0.3);
        assert!(g > r + 100 && b > r + 100, "0.3 is cyan: {:?}", c(0.3));
        let [r, g, b] = c(0.45);
        assert!(g > r && g > b + 100, "0.45 is green: {:?}", c(0.45));
        let [r, g, b] = c(0.7);
        assert!(r > g && g > b + 100, "0.7 is orange: {:?}", c(0.7));
        let [r, g, b] = c(0.9);
        assert!(r > g + 100 && r > b + 100, "0.9 is red: {:?}", c(0.9));
        // Both ends are dark.
        assert!(luminance(ColorMap::Turbo.sample(0.0)) < 0.03 && luminance(ColorMap::Turbo.sample(1.0)) < 0.08);
    }

    #[test]
    fn viridis_lightness_increases_monotonically() {
        let lut = ColorMap::Viridis.lut();
        for i in 1..LUT_SIZE {
            assert!(
                luminance(lut[i]) + 1e-3 >= luminance(lut[i - 1]),
                "luminance drops at entry {i}: {:?} -> {:?}",
                lut[i - 1],
                lut[i]
            );
        }
        assert!(luminance(lut[LUT_SIZE - 1]) > 10.0 * luminance(lut[0]));
    }

    #[test]
    fn sampling_clamps_and_interpolates() {
        for m in ColorMap::ALL {
            assert_eq!(m.sample(-3.0), m.sample(0.0));
            assert_eq!(m.sample(7.0), m.sample(1.0));
            assert_eq!(m.sample(f32::NAN), m.sample(0.0));
            assert_eq!(m.sample(0.0), m.lut()[0]);
            assert_eq!(m.sample(1.0), m.lut()[LUT_SIZE - 1]);
            // Halfway between two entries is their mean.
            let t = 10.5 / (LUT_SIZE - 1) as f32;
            let (a, b) = (m.lut()[10], m.lut()[11]);
            let mid = m.sample(t);
            for c in 0..3 {
                let want = (a[c] as f32 + b[c] as f32) / 2.0;
                assert!((mid[c] as f32 - want).abs() <= 1.0, "{m:?} channel {c}: {mid:?} between {a:?} and {b:?}");
            }
            // Neighbouring samples never jump.
            for i in 0..1000 {
                let (x, y) = (m.sample(i as f32 / 1000.0), m.sample((i + 1) as f32 / 1000.0));
                assert!(close(x, y, 8), "{m:?} jumps at {i}: {x:?} -> {y:?}");
            }
        }
    }

    #[test]
    fn heatmap_colours_follow_error_over_threshold() {
        let s = HeatmapStyle { map: ColorMap::Viridis, threshold: 0.02, highlight_above: None };
        let c0 = s.color(0.0);
        let c_half = s.color(0.01);
        let c_full = s.color(0.02);
        let rgb = |c: [u8; 4]| [c[0], c[1], c[2]];
        assert_eq!(rgb(c0), ColorMap::Viridis.sample(0.0));
        assert_eq!(rgb(c_half), ColorMap::Viridis.sample(0.5));
        assert_eq!(rgb(c_full), ColorMap::Viridis.sample(1.0));
        // Above T saturates at the top of the map.
        assert_eq!(s.color(0.05), c_full);
        assert!(luminance(rgb(c_full)) > luminance(rgb(c_half)) && luminance(rgb(c_half)) > luminance(rgb(c0)));
    }

    #[test]
    fn highlight_marks_exactly_the_vertices_above_the_fraction() {
        let s = HeatmapStyle { map: ColorMap::Turbo, threshold: 1.0, highlight_above: Some(0.5) };
        let errs = [0.1, 0.49, 0.5, 0.51, 0.9, 1.0];
        let cols = s.colors(&errs);
        let flagged: Vec<bool> = cols.iter().map(|c| [c[0], c[1], c[2]] == HIGHLIGHT).collect();
        assert_eq!(flagged, [false, false, false, true, true, true]);
        // The others are dimmed versions of the map.
        let plain = HeatmapStyle { highlight_above: None, ..s };
        let p = plain.color(0.1);
        assert!(cols[0][1] < p[1] || p[1] == 0);
        assert!(luminance([cols[0][0], cols[0][1], cols[0][2]]) < luminance([p[0], p[1], p[2]]));
    }

    #[test]
    fn vertex_errors_are_euclidean_distances() {
        let o = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
        let d = [[3.0, 4.0, 0.0], [1.0, 1.0, 1.0]];
        assert_eq!(vertex_errors(&o, &d), vec![5.0, 0.0]);
        // Agrees with the library's frame maximum.
        let (max, _) = hymesh::metrics::frame_errors(&o, &d);
        assert!((max - 5.0).abs() < 1e-9);
    }

    #[test]
    fn legend_ticks_and_formatting() {
        assert_eq!(legend_ticks(0.02, 4), vec![0.0, 0.005, 0.01, 0.015, 0.02]);
        assert_eq!(format_distance(0.0182237), "0.0182");
        assert_eq!(format_distance(1.5), "1.50");
        assert_eq!(format_distance(250.0), "250");
        assert_eq!(format_distance(0.0), "0");
        assert_eq!(format_distance(1.82e-5), "1.82e-5");
    }
}
