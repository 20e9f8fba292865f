//! Every WGSL kernel against its CPU twin on the same inputs, and whole files encoded on the GPU
//! against the CPU path. Runs on any adapter wgpu finds (lavapipe in CI); without one it skips with
//! the reason, unless HYMESH_REQUIRE_GPU=1 (CI), where a missing adapter fails.
#![cfg(feature = "gpu")]

mod common;

use common::{animate, grid, rnd, Motion};
use hymesh::internals::kernels::{
    delta_check::delta_check,
    fit_accumulate::{fit_accumulate, solve},
    octree_check::octree_check,
    CellGeom,
};
use hymesh::internals::{quantize_vectors, GpuKernels};
use hymesh::{Device, EncodeOptions, Encoder, Mode, Threshold};

fn kernels() -> Option<GpuKernels> {
    match GpuKernels::new() {
        Ok(k) => Some(k),
        Err(e) => {
            if std::env::var("HYMESH_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("HYMESH_REQUIRE_GPU=1 but no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// Previous positions, originals, vertex order and cells of one octree level.
type Level = (Vec<[i32; 3]>, Vec<[i32; 3]>, Vec<u32>, Vec<CellGeom>);

/// A level of random cells over random vertices.
fn level(seed: u64, n: usize, ncells: usize) -> Level {
    let mut s = seed;
    let mut prev = Vec::new();
    let mut orig = Vec::new();
    let mut order = Vec::new();
    let mut cells = Vec::new();
    let per = n / ncells;
    for c in 0..ncells {
        let h = (c % 14) as u32 + 1;
        let size = 1i32 << h;
        let origin = [(rnd(&mut s) * 1e6) as i32, (rnd(&mut s) * 1e6) as i32, (rnd(&mut s) * 1e6) as i32];
        let start = order.len() as u32;
        let len = if c == ncells - 1 { n - per * (ncells - 1) } else { per };
        for _ in 0..len {
            let p: [i32; 3] =
                std::array::from_fn(|a| origin[a] + ((rnd(&mut s) * 0.5 + 0.5) * (size - 1) as f32) as i32);
            let big = if rnd(&mut s) > 0.97 { 100000.0 } else { 10.0 };
            let o: [i32; 3] = std::array::from_fn(|a| p[a] + (rnd(&mut s) * big) as i32);
            order.push(prev.len() as u32);
            prev.push(p);
            orig.push(o);
        }
        cells.push(CellGeom { origin, h, start, len: len as u32, _pad: [0; 2] });
    }
    // Shuffle vertex ids so `order` is a real indirection.
    let perm: Vec<usize> = {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = ((rnd(&mut s) * 0.5 + 0.5) * i as f32) as usize % (i + 1);
            p.swap(i, j);
        }
        p
    };
    let mut prev2 = vec![[0; 3]; n];
    let mut orig2 = vec![[0; 3]; n];
    for (i, &pi) in perm.iter().enumerate() {
        prev2[pi] = prev[i];
        orig2[pi] = orig[i];
    }
    let order = order.iter().map(|&o| perm[o as usize] as u32).collect();
    (prev2, orig2, order, cells)
}

#[test]
fn fit_accumulate_matches_cpu() {
    let Some(mut k) = kernels() else { return };
    for (seed, n, nc) in [(1u64, 50usize, 3usize), (2, 5000, 40), (3, 3000, 1)] {
        let (prev, orig, order, cells) = level(seed, n, nc);
        k.upload_frame(&prev, &orig);
        let gpu = k.fit_accumulate(&cells, &order);
        for (c, g) in cells.iter().zip(&gpu) {
            assert_eq!(*g, fit_accumulate(c, &order, &prev, &orig), "cell {c:?}");
        }
    }
}

#[test]
fn octree_check_matches_cpu() {
    let Some(mut k) = kernels() else { return };
    for (seed, n, nc) in [(4u64, 64usize, 4usize), (5, 7000, 70)] {
        let (prev, orig, order, cells) = level(seed, n, nc);
        let mut s = seed;
        // Even cells: their real least-squares fit (mostly passing); odd cells: random vectors.
        let vectors: Vec<[[i32; 3]; 8]> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if i % 2 == 0 {
                    quantize_vectors(&solve(&fit_accumulate(c, &order, &prev, &orig)), 1)
                } else {
                    std::array::from_fn(|_| std::array::from_fn(|_| (rnd(&mut s) * 60.0) as i32))
                }
            })
            .collect();
        k.upload_frame(&prev, &orig);
        let (gp, gok) = k.octree_check(&cells, &vectors, &order, 961);
        let mut cp = vec![[0; 3]; order.len()];
        for (i, (c, v)) in cells.iter().zip(&vectors).enumerate() {
            let ok = octree_check(c, v, &order, &prev, &orig, 961, &mut cp);
            assert_eq!(ok, gok[i], "cell {i}");
        }
        assert_eq!(gp, cp);
        assert!(gok.iter().any(|&x| x) || n < 100, "test should include passing cells");
        assert!(gok.iter().any(|&x| !x), "test should include failing cells");
    }
}

#[test]
fn delta_check_matches_cpu() {
    let Some(mut k) = kernels() else { return };
    for seed in 0..6u64 {
        let (prev, orig, _, _) = level(seed + 10, 3000, 5);
        let (min, range) = {
            let mut lo = [i32::MAX; 3];
            let mut hi = [i32::MIN; 3];
            for (p, o) in prev.iter().zip(&orig) {
                for a in 0..3 {
                    lo[a] = lo[a].min(o[a] - p[a]);
                    hi[a] = hi[a].max(o[a] - p[a]);
                }
            }
            (lo, [0, 1, 2].map(|a| (hi[a] - lo[a]) as u32))
        };
        k.upload_frame(&prev, &orig);
        for r2 in [0u32, 3, 300, 961, 100000] {
            assert_eq!(k.delta_check(min, range, r2), delta_check(&prev, &orig, min, range, r2), "seed {seed} r2 {r2}");
        }
    }
}

#[test]
fn gpu_and_cpu_encode_identical_files() {
    if kernels().is_none() {
        return;
    }
    let (base, tris) = grid(30, 25);
    for (m, pct, mode, kfi) in [
        (Motion::Bend, 0.1, Mode::Hybrid, 0),
        (Motion::Twist, 1.0, Mode::Octree, 4),
        (Motion::Noise, 0.5, Mode::Delta, 0),
        (Motion::Jump, 2.0, Mode::Hybrid, 3),
    ] {
        let anim = animate(&base, &tris, 8, m, 1.0, 0.0, 21);
        let enc = |device| {
            let mut o = EncodeOptions::new(Threshold::Percent(pct));
            o.mode = mode;
            o.keyframe_interval = kfi;
            o.device = device;
            Encoder::new(o).encode(&anim).unwrap()
        };
        let g = enc(Device::Gpu);
        let c = enc(Device::Cpu);
        assert!(g.stats.device.starts_with("gpu"), "{}", g.stats.device);
        assert!(g.bytes == c.bytes, "{m:?} {pct}% {mode:?}: GPU file differs from CPU file");
        let out = hymesh::Decoder::new(g.bytes).unwrap().decode_all().unwrap();
        let (e, _, _) = common::max_error(&anim, &out.frames);
        assert!(e <= g.stats.max_error);
    }
}
