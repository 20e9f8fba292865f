//! # hymesh
//!
//! A codec for animated triangle meshes (fixed connectivity, new vertex positions every frame) with a
//! **guaranteed maximum error**: every vertex of every decoded frame, as the float32 the decoder
//! writes, lies within a distance `T` of the original.
//!
//! It implements the hybrid method of Zhang, Owen and Xu ("Hybrid Coding for Animated Polygonal
//! Meshes"): every inter frame is coded by an octree motion coder and by a delta coder, and the
//! smaller is kept. See the README for the file-by-file map and docs/FORMAT.md for the bitstream.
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

mod animation;
mod backend;
mod connectivity;
mod container;
mod decoder;
mod delta;
mod encoder;
mod error;
mod field;
pub mod gltf;
#[cfg(feature = "gpu")]
mod gpu;
mod intcoder;
mod intra;
pub mod io;
pub mod kernels;
mod lattice;
pub mod metrics;
mod octree;
mod predict;
mod rangecoder;
pub mod synthetic;
mod verify;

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

pub use animation::Animation;
pub use backend::{Backend, CpuBackend, StageTimes};
pub use container::{Damage, FrameEntry, FrameKind, Header, LostRange};
pub use decoder::{DecodeOptions, Decoder, DEFAULT_MAX_MEMORY};
pub use encoder::{Device, EncodeOptions, EncodeStats, Encoded, Encoder, FrameStats, Mode, StreamEncoder, Threshold};
pub use error::{Error, Result};
pub use lattice::{within, Lattice};
pub use verify::{verify, DamageReport, ErrorReport, LostFrames, Sizes, VerifyReport};

/// Picks the backend for `device`. `Auto` takes a hardware GPU when there is one and the CPU
/// otherwise (a software adapter such as lavapipe is slower than the CPU path); it says which on stderr.
pub fn make_backend(device: Device) -> Result<Box<dyn Backend>> {
    match device {
        Device::Cpu => Ok(Box::new(CpuBackend::default())),
        #[cfg(feature = "gpu")]
        Device::Gpu => Ok(Box::new(gpu::GpuBackend::new()?)),
        #[cfg(feature = "gpu")]
        Device::Auto => match gpu::GpuBackend::new() {
            Ok(g) if g.is_software() => {
                eprintln!(
                    "hymesh: the only GPU adapter is a software one ({}); using the CPU path, which is faster (--device gpu forces it)",
                    g.name().trim_start_matches("gpu: ")
                );
                Ok(Box::new(CpuBackend::default()))
            }
            Ok(g) => {
                eprintln!("hymesh: using the {}", g.name().replacen("gpu: ", "GPU ", 1));
                Ok(Box::new(g))
            }
            Err(e) => {
                eprintln!("hymesh: no GPU adapter ({e}); using the CPU");
                Ok(Box::new(CpuBackend::default()))
            }
        },
        #[cfg(not(feature = "gpu"))]
        Device::Gpu => Err(Error::Device("this build has no GPU support (feature `gpu`)".into())),
        #[cfg(not(feature = "gpu"))]
        Device::Auto => Ok(Box::new(CpuBackend::default())),
    }
}

/// Internal pieces exposed for tests and fuzzing; not a stable API.
#[doc(hidden)]
pub mod internals {
    pub use crate::container::{crc, parse, parse_tolerant, MAX_FRAMES, MAX_VERTICES};
    #[cfg(feature = "gpu")]
    pub use crate::gpu::{
        kernel_source, CheckParams, Chunk, DeltaParams, GpuBackend, GpuKernels, DELTA_CHECK_WGSL, FIT_ACCUMULATE_WGSL,
        OCTREE_CHECK_WGSL,
    };
    pub use crate::intcoder::{IntModel, SmallTree};
    pub use crate::octree::quantize_vectors;
    pub use crate::predict::{lanes_min, LANES_MIN, LANES_MIN_FLOOR};
    pub use crate::rangecoder::{BitIo, Prob, RangeDecoder, RangeEncoder};
}
