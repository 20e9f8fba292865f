//! Where the data-parallel stages run: the CPU (all cores, rayon) or the GPU (`gpu.rs`).
//!
//! Both produce exactly the same integers (the kernels are exact), so the choice of backend never
//! changes a byte of the output.

use rayon::prelude::*;

use crate::api::encoder::Device;
use crate::api::error::Result;

use crate::compute::kernels::delta_check::delta_check;
use crate::compute::kernels::fit_accumulate::{fit_accumulate, SUMS};
use crate::compute::kernels::octree_check::octree_check;
use crate::compute::kernels::CellGeom;

/// Time spent per stage, for benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Least-squares fits.
    pub fit: f64,
    /// Per-vertex error checks.
    pub check: f64,
    /// Transfers to and from the device.
    pub transfer: f64,
}

impl std::ops::AddAssign for StageTimes {
    fn add_assign(&mut self, t: StageTimes) {
        self.fit += t.fit;
        self.check += t.check;
        self.transfer += t.transfer;
    }
}

/// The data-parallel stages of the encoder.
pub trait Backend: Send {
    /// A short name for reports ("cpu", or the GPU adapter's name).
    fn name(&self) -> String;
    /// Whether the encoder may run several candidates' stages at once from different threads (the
    /// CPU's stages are pure functions; a GPU queue takes one frame's data at a time).
    fn concurrent_trials(&self) -> bool;
    /// Called once per frame before the stages below, with the frame's reconstructed previous
    /// positions and snapped originals (the GPU uploads them here). The stages below work on the
    /// frame given by the last call.
    fn begin_frame(&mut self, prev: &[[i32; 3]], orig: &[[i32; 3]]);
    /// Normal-equation sums of every cell of one octree level.
    fn fit_level(
        &mut self,
        cells: &[CellGeom],
        order: &[u32],
        prev: &[[i32; 3]],
        orig: &[[i32; 3]],
    ) -> Vec<[i64; SUMS]>;
    /// Per-cell pass flags of one level (the encoder recomputes the predictions it keeps while
    /// coding, so they are not handed back).
    #[allow(clippy::too_many_arguments)]
    fn check_level(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        prev: &[[i32; 3]],
        orig: &[[i32; 3]],
        r2: u32,
    ) -> Vec<bool>;
    /// Failure mask of the delta coder's candidate bit depths.
    fn delta_check(&mut self, prev: &[[i32; 3]], orig: &[[i32; 3]], min: [i32; 3], range: [u32; 3], r2: u32) -> u32;
    /// Accumulated stage times.
    fn times(&self) -> StageTimes;
    /// Adds stage times measured by helper backends (parallel trials) to this one's.
    fn add_times(&mut self, t: StageTimes);
}

/// The reference backend: the CPU twins, over all cores.
#[derive(Clone, Debug, Default)]
pub struct CpuBackend {
    times: StageTimes,
}

/// Cells with fewer vertices than this are grouped into one rayon task.
const PAR_GRAIN: usize = 4096;

impl Backend for CpuBackend {
    fn name(&self) -> String {
        "cpu".into()
    }

    fn concurrent_trials(&self) -> bool {
        true
    }

    fn begin_frame(&mut self, _prev: &[[i32; 3]], _orig: &[[i32; 3]]) {}

    fn fit_level(
        &mut self,
        cells: &[CellGeom],
        order: &[u32],
        prev: &[[i32; 3]],
        orig: &[[i32; 3]],
    ) -> Vec<[i64; SUMS]> {
        let t = std::time::Instant::now();
        let total: usize = cells.iter().map(|c| c.len as usize).sum();
        let out = if total < PAR_GRAIN {
            cells.iter().map(|c| fit_accumulate(c, order, prev, orig)).collect()
        } else {
            cells.par_iter().with_min_len(8).map(|c| fit_accumulate(c, order, prev, orig)).collect()
        };
        self.times.fit += t.elapsed().as_secs_f64();
        out
    }

    fn check_level(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        prev: &[[i32; 3]],
        orig: &[[i32; 3]],
        r2: u32,
    ) -> Vec<bool> {
        let t = std::time::Instant::now();
        // The twin writes every prediction; here they are scratch.
        let mut pred = vec![[0i32; 3]; order.len()];
        // Cells cover disjoint, increasing ranges of `order`: split `pred` along them.
        type Job<'a> = (&'a CellGeom, &'a [[i32; 3]; 8], &'a mut [[i32; 3]]);
        let mut slices: Vec<Job> = Vec::with_capacity(cells.len());
        let mut rest: &mut [[i32; 3]] = &mut pred;
        let mut at = 0usize;
        for (c, v) in cells.iter().zip(vectors) {
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(c.start as usize - at);
            let (mine, tail) = tail.split_at_mut(c.len as usize);
            at = (c.start + c.len) as usize;
            slices.push((c, v, mine));
            rest = tail;
        }
        let run = |(c, v, mine): &mut Job| {
            let local = CellGeom { start: 0, ..**c };
            let ord = &order[c.start as usize..(c.start + c.len) as usize];
            octree_check(&local, v, ord, prev, orig, r2, mine)
        };
        let ok: Vec<bool> = if order.len() < PAR_GRAIN {
            slices.iter_mut().map(run).collect()
        } else {
            slices.par_iter_mut().with_min_len(8).map(run).collect()
        };
        self.times.check += t.elapsed().as_secs_f64();
        ok
    }

    fn delta_check(&mut self, prev: &[[i32; 3]], orig: &[[i32; 3]], min: [i32; 3], range: [u32; 3], r2: u32) -> u32 {
        let t = std::time::Instant::now();
        let m = if prev.len() < PAR_GRAIN {
            delta_check(prev, orig, min, range, r2)
        } else {
            prev.par_chunks(PAR_GRAIN)
                .zip(orig.par_chunks(PAR_GRAIN))
                .map(|(p, o)| delta_check(p, o, min, range, r2))
                .reduce(|| 0, |a, b| a | b)
        };
        self.times.check += t.elapsed().as_secs_f64();
        m
    }

    fn times(&self) -> StageTimes {
        self.times
    }

    fn add_times(&mut self, t: StageTimes) {
        self.times += t;
    }
}

/// The backend for `device`, and a note for the user when the choice was not the one asked for.
/// `Auto` takes a hardware GPU when there is one and the CPU otherwise: a software adapter such as
/// lavapipe runs the kernels on the same cores, slower than the CPU path.
pub(crate) fn make_backend(device: Device) -> Result<(Box<dyn Backend>, Option<String>)> {
    match device {
        Device::Cpu => Ok((Box::new(CpuBackend::default()), None)),
        #[cfg(feature = "gpu")]
        Device::Gpu => Ok((Box::new(crate::compute::gpu::GpuBackend::new()?), None)),
        #[cfg(feature = "gpu")]
        Device::Auto => match crate::compute::gpu::GpuBackend::new() {
            Ok(g) if g.is_software() => {
                let note = format!(
                    "the only GPU adapter is a software one ({}); using the CPU path, which is faster (--device gpu forces it)",
                    g.name().trim_start_matches("gpu: ")
                );
                Ok((Box::new(CpuBackend::default()), Some(note)))
            }
            Ok(g) => {
                let note = format!("using the {}", g.name().replacen("gpu: ", "GPU ", 1));
                Ok((Box::new(g), Some(note)))
            }
            Err(e) => Ok((Box::new(CpuBackend::default()), Some(format!("no GPU adapter ({e}); using the CPU")))),
        },
        #[cfg(not(feature = "gpu"))]
        Device::Gpu => Err(crate::api::error::Error::Device("this build has no GPU support (feature `gpu`)".into())),
        #[cfg(not(feature = "gpu"))]
        Device::Auto => Ok((Box::new(CpuBackend::default()), None)),
    }
}
