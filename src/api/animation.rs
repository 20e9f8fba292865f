//! The animated mesh: one triangle list and, for every frame, a position for every vertex.

use crate::api::error::{Error, Result};

/// An animated triangle mesh with fixed connectivity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Animation {
    /// Triangles as 0-based vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// `frames[f][v]` is the position of vertex `v` in frame `f`.
    pub frames: Vec<Vec<[f32; 3]>>,
    /// Frames per second, when the source says (PC2's sample rate is its inverse).
    pub frame_rate: Option<f32>,
    /// Time of the first frame in frames, when the source says (PC2's start frame).
    pub start_frame: Option<f32>,
}

impl Animation {
    /// Builds an animation from its parts, checking it (see [`Animation::validate`]).
    pub fn new(triangles: Vec<[u32; 3]>, frames: Vec<Vec<[f32; 3]>>) -> Result<Self> {
        let a = Animation { triangles, frames, frame_rate: None, start_frame: None };
        a.validate()?;
        Ok(a)
    }

    /// Vertices per frame (those of frame 0).
    pub fn vertex_count(&self) -> usize {
        self.frames.first().map_or(0, Vec::len)
    }

    /// Frames.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Checks what the encoder relies on: at least one frame and one vertex, the same vertex count in
    /// every frame, finite coordinates, triangle indices inside the vertex list.
    pub fn validate(&self) -> Result<()> {
        let v = self.vertex_count();
        if self.frames.is_empty() {
            return Err(Error::InvalidAnimation("no frames".into()));
        }
        if v == 0 {
            return Err(Error::InvalidAnimation("frame 0 has no vertices".into()));
        }
        if v > crate::container::MAX_VERTICES as usize {
            return Err(Error::InvalidAnimation(format!(
                "{v} vertices exceed the limit of {}",
                crate::container::MAX_VERTICES
            )));
        }
        if self.frames.len() > crate::container::MAX_FRAMES as usize {
            return Err(Error::InvalidAnimation(format!(
                "{} frames exceed the limit of {}",
                self.frames.len(),
                crate::container::MAX_FRAMES
            )));
        }
        for (f, frame) in self.frames.iter().enumerate() {
            if frame.len() != v {
                return Err(Error::InvalidAnimation(format!(
                    "frame {f} has {} vertices, frame 0 has {v}",
                    frame.len()
                )));
            }
            for (i, p) in frame.iter().enumerate() {
                if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
                    return Err(Error::InvalidAnimation(format!(
                        "frame {f}, vertex {i}: non-finite coordinate ({}, {}, {})",
                        p[0], p[1], p[2]
                    )));
                }
            }
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= v) {
                return Err(Error::InvalidAnimation(format!(
                    "triangle {t} refers to vertex {bad}, but there are only {v} vertices"
                )));
            }
        }
        Ok(())
    }

    /// Axis-aligned bounds `(min, max)` of frame `f`.
    pub fn bounds(&self, f: usize) -> ([f32; 3], [f32; 3]) {
        frame_bounds(&self.frames[f])
    }

    /// The largest extent of frame 0's bounding box: the paper's object size, to which
    /// percentage thresholds refer.
    pub fn largest_extent(&self) -> f64 {
        largest_extent(&self.frames[0])
    }
}

/// Axis-aligned bounds `(min, max)` of one frame.
pub fn frame_bounds(frame: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in frame {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// The largest extent of one frame's bounding box.
pub fn largest_extent(frame: &[[f32; 3]]) -> f64 {
    let (lo, hi) = frame_bounds(frame);
    (0..3).map(|a| hi[a] as f64 - lo[a] as f64).fold(0.0, f64::max)
}
