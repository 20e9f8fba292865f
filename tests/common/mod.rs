//! Generated animations for tests that must run anywhere.
#![allow(clippy::needless_range_loop)]
#![allow(dead_code)]

use hymesh::Animation;

/// A grid surface of `nx * ny` vertices, triangulated.
pub fn grid(nx: usize, ny: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (u, v) = (i as f32 / nx.max(2) as f32, j as f32 / ny.max(2) as f32);
            pos.push([u, v, 0.1 * (3.0 * u).sin() * (2.0 * v).cos()]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let a = (j * nx + i) as u32;
            let b = a + 1;
            let c = a + nx as u32;
            let d = c + 1;
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    (pos, tris)
}

#[derive(Clone, Copy, Debug)]
pub enum Motion {
    Static,
    Rigid,
    Twist,
    Bend,
    Noise,
    Jump,
}

/// Deterministic pseudo-random numbers in [-1, 1).
pub fn rnd(seed: &mut u64) -> f32 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

/// Animates `base` over `frames` frames, then scales by `scale` and shifts by `offset`.
pub fn animate(
    base: &[[f32; 3]],
    tris: &[[u32; 3]],
    frames: usize,
    motion: Motion,
    scale: f32,
    offset: f32,
    seed: u64,
) -> Animation {
    let mut s = seed | 1;
    let mut out = Vec::with_capacity(frames);
    for f in 0..frames {
        let t = f as f32 / frames.max(2) as f32;
        let fr: Vec<[f32; 3]> = base
            .iter()
            .map(|&[x, y, z]| {
                let p = match motion {
                    Motion::Static => [x, y, z],
                    Motion::Rigid => {
                        let a = 0.7 * t;
                        let (c, sn) = (a.cos(), a.sin());
                        [c * x - sn * y + 0.3 * t, sn * x + c * y, z - 0.2 * t]
                    }
                    Motion::Twist => {
                        let a = 2.0 * t * y;
                        let (c, sn) = (a.cos(), a.sin());
                        [c * x - sn * z, y, sn * x + c * z]
                    }
                    Motion::Bend => [x, y + 0.4 * t * x * x, z + 0.3 * (t * 6.0 + x * 4.0).sin() * t],
                    Motion::Noise => [x + 0.02 * rnd(&mut s), y + 0.02 * rnd(&mut s), z + 0.02 * rnd(&mut s)],
                    Motion::Jump => {
                        let k = if f % 3 == 1 { 5.0 } else { 0.0 };
                        [x + k, y - k, z + 0.5 * rnd(&mut s)]
                    }
                };
                p.map(|c| c * scale + offset)
            })
            .collect();
        out.push(fr);
    }
    Animation::new(tris.to_vec(), out).expect("generated animation is valid")
}

/// Largest Euclidean distance between two animations (f64 arithmetic on the f32 values).
pub fn max_error(a: &Animation, b: &[Vec<[f32; 3]>]) -> (f64, usize, usize) {
    let mut m = (0f64, 0, 0);
    for (f, (fa, fb)) in a.frames.iter().zip(b).enumerate() {
        for (v, (p, q)) in fa.iter().zip(fb).enumerate() {
            let d = (0..3).map(|k| (p[k] as f64 - q[k] as f64).powi(2)).sum::<f64>().sqrt();
            if d > m.0 {
                m = (d, f, v);
            }
        }
    }
    m
}

/// Writes `anim` as NAME.pc2 + NAME.obj into `dir`; returns the .pc2 path.
pub fn write_pc2(dir: &std::path::Path, name: &str, anim: &Animation) -> std::path::PathBuf {
    let p = dir.join(format!("{name}.pc2"));
    hymesh::io::write_pc2(&p, anim).unwrap();
    p
}

/// `../shared/data` beside the checkout, or `None` where it is missing; with
/// `HYMESH_REQUIRE_DATA=1` (set by `.ci/run`) a missing folder is a failure, not a skip.
pub fn shared_data() -> Option<std::path::PathBuf> {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if data.join("README.md").exists() {
        return Some(data);
    }
    assert!(
        std::env::var("HYMESH_REQUIRE_DATA").as_deref() != Ok("1"),
        "HYMESH_REQUIRE_DATA=1 but {} is missing",
        data.display()
    );
    eprintln!("skipping: {} not present", data.display());
    None
}
