//! Generated animations for benchmarks and tests: a finely subdivided surface under a smooth
//! deformation, of any size; and crowded triangle lists that stress the connectivity coder.

use crate::api::animation::Animation;

/// A closed, finely subdivided tube (a cylinder of `rings x segments` vertices, about
/// `vertices` in all) that bends, twists and carries a travelling wave over `frames` frames.
pub fn deforming_tube(vertices: usize, frames: usize) -> Animation {
    let (rings, segments) = tube_shape(vertices);
    let frames_v = (0..frames.max(1)).map(|f| tube_frame(rings, segments, f as f32 / frames.max(2) as f32)).collect();
    Animation {
        triangles: tube_triangles(rings, segments),
        frames: frames_v,
        frame_rate: Some(30.0),
        start_frame: None,
    }
}

/// Rings and segments of a tube of about `vertices` vertices.
pub fn tube_shape(vertices: usize) -> (usize, usize) {
    let rings = ((vertices as f64 / 2.0).sqrt().round() as usize).max(2);
    (rings, (vertices / rings).max(3))
}

/// The triangles of a tube of `rings x segments` vertices.
pub fn tube_triangles(rings: usize, segments: usize) -> Vec<[u32; 3]> {
    let mut tris = Vec::with_capacity(rings * segments * 2);
    for r in 0..rings - 1 {
        for s in 0..segments {
            let a = (r * segments + s) as u32;
            let b = (r * segments + (s + 1) % segments) as u32;
            let c = a + segments as u32;
            let d = b + segments as u32;
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    tris
}

/// One frame of the tube at time `t` (0 to 1 over the animation; any value works).
pub fn tube_frame(rings: usize, segments: usize, t: f32) -> Vec<[f32; 3]> {
    let mut fr = Vec::with_capacity(rings * segments);
    for r in 0..rings {
        let y = r as f32 / (rings - 1) as f32 * 4.0 - 2.0;
        let bend = 0.6 * (std::f32::consts::PI * t).sin();
        let twist = 1.5 * t * y;
        let wave = 0.08 * (6.0 * y - 9.0 * t).sin();
        for s in 0..segments {
            let th = s as f32 / segments as f32 * std::f32::consts::TAU + twist;
            let rad = 0.5 + wave + 0.03 * (5.0 * th).cos();
            let (x, z) = (rad * th.cos(), rad * th.sin());
            // Bend the tube's axis into an arc.
            let (sb, cb) = (bend * y / 2.0).sin_cos();
            fr.push([x * cb + y * sb * 0.5 + 0.2 * t, -x * sb + y * cb, z]);
        }
    }
    fr
}

/// Triangle lists no modeller makes but a file may hold, with a vertex or an edge that many
/// triangles share (a careless connectivity coder or adjacency handles them in quadratic time),
/// each named, with its vertex count: `n` triangles on one edge (a book), at one vertex and
/// nothing else (a star), a closed fan in a shuffled order (the same on every call), and two
/// triangles repeated `n / 2` times each.
pub fn crowded_triangles(n: u32) -> Vec<(&'static str, Vec<[u32; 3]>, usize)> {
    let mut s = 1u64;
    let mut fan: Vec<[u32; 3]> = (0..n).map(|i| [0, i + 1, (i + 1) % n + 1]).collect();
    for i in (1..fan.len()).rev() {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        fan.swap(i, ((s >> 33) % (i as u64 + 1)) as usize);
    }
    vec![
        ("book (one edge)", (0..n).map(|i| [0, 1, i + 2]).collect(), n as usize + 2),
        ("star (one vertex)", (0..n).map(|i| [0, 2 * i + 1, 2 * i + 2]).collect(), 2 * n as usize + 1),
        ("fan in random order", fan, n as usize + 1),
        ("repeated triangles", (0..n).map(|i| if i < n / 2 { [0, 1, 2] } else { [0, 2, 3] }).collect(), 4),
    ]
}
