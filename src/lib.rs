//! # hymesh
//!
//! A codec for animated triangle meshes (fixed connectivity, new vertex positions every frame) with a
//! **guaranteed maximum error**: every vertex of every decoded frame, as the float32 the decoder
//! writes, lies within a distance `T` of the original.
//!
//! It implements the hybrid method of Zhang, Owen and Xu ("Hybrid Coding for Animated Polygonal
//! Meshes"): every inter frame is coded by an octree motion coder and by a delta coder, and the
//! smaller is kept. docs/ARCHITECTURE.md maps the code, docs/FORMAT.md is the bitstream.
//!
//! ```
//! use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
//! let frames = (0..4).map(|f| vec![[f as f32, 0.0, 0.0], [f as f32, 1.0, 0.0], [0.0, 0.0, 1.0]]).collect();
//! let anim = Animation::new(vec![[0, 1, 2]], frames)?;
//! let mut opts = EncodeOptions::new(Threshold::Percent(1.0));
//! opts.device = Device::Cpu;
//! let enc = Encoder::new(opts).encode(&anim)?;
//! let back = Decoder::new(enc.bytes)?.decode_all()?;
//! assert_eq!(back.frames.len(), 4);
//! # Ok::<(), hymesh::Error>(())
//! ```

// Numeric kernels index several arrays in lockstep, as their WGSL twins do; `!(x >= y)` is how
// NaN-rejecting checks are written here.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod api;
mod coders;
mod compute;
mod container;
mod entropy;
pub mod io;
mod mesh;

pub use api::metrics;
pub use compute::synthetic;
pub use io::gltf;

/// Helpers shared by the unit tests.
#[cfg(test)]
pub(crate) mod test_rng {
    /// A seeded 64-bit linear congruential generator (Knuth's MMIX constants): each call of the
    /// returned closure with `m > 0` gives the next number in `0..m`.
    pub fn lcg(seed: u64) -> impl FnMut(u64) -> u64 {
        let mut s = seed;
        move |m| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) % m
        }
    }
}

pub use api::animation::Animation;
pub use api::decoder::{DecodeOptions, Decoder, DEFAULT_MAX_MEMORY};
pub use api::encoder::{
    Device, EncodeOptions, EncodeStats, Encoded, Encoder, FrameStats, Mode, StreamEncoder, Threshold,
};
pub use api::error::{Error, Result};
pub use api::verify::{verify, DamageReport, ErrorReport, LostFrames, Sizes, VerifyReport};
pub use compute::backend::StageTimes;
pub use container::{Damage, FrameEntry, FrameKind, Header, LostRange};

/// Internal pieces exposed for tests and fuzzing; not a stable API.
#[doc(hidden)]
pub mod internals {
    pub use crate::coders::octree::quantize_vectors;
    pub use crate::coders::predict::{lanes_min, LANES_MIN, LANES_MIN_FLOOR};
    pub use crate::compute::backend::{Backend, CpuBackend};
    #[cfg(feature = "gpu")]
    pub use crate::compute::gpu::{
        kernel_source, CheckParams, Chunk, DeltaParams, GpuBackend, GpuKernels, DELTA_CHECK_WGSL, FIT_ACCUMULATE_WGSL,
        OCTREE_CHECK_WGSL,
    };
    pub use crate::compute::kernels;
    pub use crate::container::{
        bound_frame_crc, crc, parse, parse_tolerant, stream_tag, Writer, KEY_PREFIX_LEN, MAX_FRAMES, MAX_VERTICES,
    };
    pub use crate::entropy::intcoder::{IntModel, SmallTree};
    pub use crate::entropy::rangecoder::{BitIo, Prob, RangeDecoder, RangeEncoder};
    pub use crate::mesh::lattice::{within, Lattice};
}
