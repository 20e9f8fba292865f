//! What the UI knows about an open stream, copied out of a [`hymesh::Decoder`] before the decoder
//! moves to the decoding thread: header, frame table, triangles, sizes, and the figures derived
//! from them for the stats panel.

use std::path::PathBuf;
use std::sync::Arc;

use hymesh::{Decoder, FrameEntry, FrameKind, Header};

use crate::mesh::unique_edges;

/// Playback rate of streams that carry none.
pub const DEFAULT_FPS: f64 = 30.0;
/// Stream rates below this are taken as not meant for playback.
pub const MIN_PLAYBACK_FPS: f64 = 2.0;

#[derive(Clone, Debug)]
pub struct StreamInfo {
    pub path: Option<PathBuf>,
    pub header: Header,
    pub frames: Vec<FrameEntry>,
    pub triangles: Arc<Vec<[u32; 3]>>,
    pub edges: Arc<Vec<[u32; 2]>>,
    /// Key frames, ascending (frame 0 always among them).
    pub keys: Vec<usize>,
    /// Size of the whole stream in bytes.
    pub stream_len: usize,
    pub triangle_bytes: usize,
}

impl StreamInfo {
    pub fn from_decoder(dec: &Decoder, path: Option<PathBuf>) -> StreamInfo {
        let frames = dec.frames().to_vec();
        let keys = frames.iter().enumerate().filter(|(_, e)| e.kind == FrameKind::Key).map(|(i, _)| i).collect();
        let triangles = dec.triangles().to_vec();
        let edges = unique_edges(&triangles);
        StreamInfo {
            path,
            header: dec.header().clone(),
            frames,
            triangles: Arc::new(triangles),
            edges: Arc::new(edges),
            keys,
            stream_len: dec.stream_len(),
            triangle_bytes: dec.triangle_bytes(),
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.header.vertex_count as usize
    }

    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// The guaranteed maximum error T, in the data's units.
    pub fn threshold(&self) -> f64 {
        self.header.max_error
    }

    /// T as a percentage of frame 0's largest extent.
    pub fn threshold_percent(&self) -> f64 {
        if self.header.extent > 0.0 {
            100.0 * self.header.max_error / self.header.extent
        } else {
            f64::NAN
        }
    }

    /// Frames per second for playback: the stream's own rate, or [`DEFAULT_FPS`] when it has none
    /// or one below [`MIN_PLAYBACK_FPS`]. (A PC2 cache stores its sample interval in frames, which
    /// arrives here as a "rate" of 1 for every-frame caches: not a playback rate.)
    pub fn frame_rate(&self) -> f64 {
        match self.header.frame_rate {
            Some(r) if r.is_finite() && r as f64 >= MIN_PLAYBACK_FPS => r as f64,
            _ => DEFAULT_FPS,
        }
    }

    /// Bytes of the raw float32 positions (12 bytes per vertex per frame).
    pub fn raw_bytes(&self) -> f64 {
        12.0 * self.vertex_count() as f64 * self.frame_count() as f64
    }

    /// Compression ratio against raw float32 positions: 12·V·F / stream bytes.
    pub fn ratio(&self) -> f64 {
        self.raw_bytes() / self.stream_len.max(1) as f64
    }

    /// Bits per vertex per frame of the whole stream.
    pub fn bits_per_vertex_frame(&self) -> f64 {
        8.0 * self.stream_len as f64 / (self.vertex_count() as f64 * self.frame_count() as f64).max(1.0)
    }

    /// Frames of each kind: (key, octree, delta, predict).
    pub fn kind_counts(&self) -> (usize, usize, usize, usize) {
        self.frames.iter().fold((0, 0, 0, 0), |(k, o, d, p), e| match e.kind {
            FrameKind::Key => (k + 1, o, d, p),
            FrameKind::Octree => (k, o + 1, d, p),
            FrameKind::Delta => (k, o, d + 1, p),
            FrameKind::Predict => (k, o, d, p + 1),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hymesh::{Animation, Device, EncodeOptions, Encoder, Threshold};

    #[test]
    fn figures_come_from_the_stream() {
        let frames: Vec<Vec<[f32; 3]>> = (0..12)
            .map(|f| {
                let x = f as f32 * 0.05;
                vec![[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x + 1.0, 1.0, 0.0], [x, 1.0, 0.3]]
            })
            .collect();
        let anim = Animation::new(vec![[0, 1, 2], [0, 2, 3]], frames).unwrap();
        let mut opts = EncodeOptions::new(Threshold::Absolute(0.01));
        opts.device = Device::Cpu;
        opts.keyframe_interval = 5;
        let enc = Encoder::new(opts).encode(&anim).unwrap();
        let n = enc.bytes.len();
        let dec = Decoder::new(enc.bytes).unwrap();
        let info = StreamInfo::from_decoder(&dec, None);
        assert_eq!(info.vertex_count(), 4);
        assert_eq!(info.frame_count(), 12);
        assert_eq!(info.keys, vec![0, 5, 10]);
        assert_eq!(info.stream_len, n);
        assert_eq!(info.threshold(), 0.01);
        assert!((info.ratio() - 12.0 * 4.0 * 12.0 / n as f64).abs() < 1e-9);
        assert!((info.bits_per_vertex_frame() - 8.0 * n as f64 / 48.0).abs() < 1e-9);
        let (k, o, d, p) = info.kind_counts();
        assert_eq!((k, k + o + d + p), (3, 12));
        assert_eq!(info.edges.len(), 5);
        assert_eq!(info.frame_rate(), DEFAULT_FPS);
        let mut i2 = info.clone();
        i2.header.frame_rate = Some(24.0);
        assert_eq!(i2.frame_rate(), 24.0);
        i2.header.frame_rate = Some(1.0);
        assert_eq!(i2.frame_rate(), DEFAULT_FPS);
    }
}
