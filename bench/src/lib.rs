//! The peers hymesh is measured against, and the pieces of the benchmark that are worth testing.
//!
//! Every peer is driven to the same guaranteed maximum Euclidean error `T` as hymesh by one global
//! quantization grid ([`Grid`]): the per-axis step is `2T/sqrt(3)` (less a float32 rounding margin, see
//! [`Grid::for_bound`]), so rounding to the nearest grid point is off by at most half a step per axis,
//! `T` in Euclidean distance. On that grid:
//!
//! - [`GridCodec::Zstd`]: integer temporal deltas (frame `f` minus frame `f-1`, frame 0 raw), zigzag
//!   LEB128 varints, one zstd stream at [`ZSTD_LEVEL`];
//! - [`GridCodec::Meshopt`]: the same deltas, each frame as a buffer of 12-byte `[i32; 3]` vertices
//!   through meshoptimizer's vertex codec (level 3), the frames' blobs through zstd at [`ZSTD_LEVEL`].
//!
//! Both count the triangle list, coded with meshoptimizer's index codec and then zstd, and a small
//! header (counts, grid origin and step). Google Draco is driven from `bench/draco_peer.py` on the same
//! grid; [`match_decoded`] puts its reordered output back into the original vertex order.

use std::collections::HashMap;

/// zstd level of the grid peers (19: the highest non-"ultra" level).
pub const ZSTD_LEVEL: i32 = 19;
/// meshoptimizer vertex codec compression level (0-3; 3 is its strongest).
pub const MESHOPT_LEVEL: i32 = 3;

/// One global quantization grid: `x = origin + q * step` per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub origin: [f64; 3],
    pub step: f64,
    /// Number of steps the grid must span on the widest axis of all frames.
    pub span_steps: u64,
}

impl Grid {
    /// The grid that meets max error `t` on `frames`: origin at the minimum corner of all frames,
    /// per-axis step `2 (t/sqrt(3) - m)`, where `m = 4 * M * 2^-23` (M the largest coordinate magnitude or
    /// axis range) covers the float32 rounding of a decoder that writes float32 positions (Draco does its
    /// dequantization arithmetic in float32, a few roundings). Returns `None` when `t` is too small for
    /// float32 data of this magnitude.
    pub fn for_bound(frames: &[Vec<[f32; 3]>], t: f64) -> Option<Grid> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut max_abs = 0f64;
        for f in frames {
            for p in f {
                for a in 0..3 {
                    let x = p[a] as f64;
                    lo[a] = lo[a].min(x);
                    hi[a] = hi[a].max(x);
                    max_abs = max_abs.max(x.abs());
                }
            }
        }
        if !lo[0].is_finite() {
            return None;
        }
        let range = (0..3).map(|a| hi[a] - lo[a]).fold(0f64, f64::max);
        let m = 4.0 * max_abs.max(range) * f64::from(f32::EPSILON);
        let step = 2.0 * (t / 3f64.sqrt() - m);
        if !(step > 0.0 && step.is_finite()) {
            return None;
        }
        let span_steps = (range / step).ceil() as u64 + 1;
        if span_steps > (1 << 30) {
            return None;
        }
        Some(Grid { origin: lo, step, span_steps })
    }

    /// The grid cell of `p` (nearest grid point).
    pub fn key(&self, p: [f32; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| ((p[a] as f64 - self.origin[a]) / self.step).round() as i64)
    }

    /// The integer grid coordinates of `p`.
    pub fn quantize(&self, p: [f32; 3]) -> [i32; 3] {
        self.key(p).map(|k| k as i32)
    }

    /// The float32 position of grid point `q`.
    pub fn dequantize(&self, q: [i32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|a| (self.origin[a] + q[a] as f64 * self.step) as f32)
    }
}

/// The two grid peers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridCodec {
    /// Integer deltas as zigzag varints, then zstd.
    Zstd,
    /// Integer deltas through meshoptimizer's vertex codec, then zstd.
    Meshopt,
}

impl GridCodec {
    pub fn name(self) -> &'static str {
        match self {
            GridCodec::Zstd => "grid+delta+zstd",
            GridCodec::Meshopt => "grid+delta+meshopt+zstd",
        }
    }
}

fn zigzag(v: i32) -> u32 {
    ((v << 1) ^ (v >> 31)) as u32
}

fn unzigzag(u: u32) -> i32 {
    ((u >> 1) as i32) ^ -((u & 1) as i32)
}

fn put_varint(out: &mut Vec<u8>, mut v: u32) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn get_varint(b: &[u8], pos: &mut usize) -> Result<u32, String> {
    let mut v = 0u32;
    for shift in (0..35).step_by(7) {
        let byte = *b.get(*pos).ok_or("varint past the end")?;
        *pos += 1;
        v |= ((byte & 0x7f) as u32) << shift;
        if byte < 0x80 {
            return Ok(v);
        }
    }
    Err("varint too long".into())
}

fn take<'a>(b: &'a [u8], pos: &mut usize, n: usize) -> Result<&'a [u8], String> {
    let s = b.get(*pos..*pos + n).ok_or("stream truncated")?;
    *pos += n;
    Ok(s)
}

fn u32_at(b: &[u8], pos: &mut usize) -> Result<u32, String> {
    Ok(u32::from_le_bytes(take(b, pos, 4)?.try_into().unwrap()))
}

fn f64_at(b: &[u8], pos: &mut usize) -> Result<f64, String> {
    Ok(f64::from_le_bytes(take(b, pos, 8)?.try_into().unwrap()))
}

/// Codes a triangle list: meshoptimizer's index codec, then zstd.
pub fn encode_triangles(triangles: &[[u32; 3]], vertex_count: usize) -> Vec<u8> {
    let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
    let idx = meshopt::encode_index_buffer(&flat, vertex_count).expect("meshopt index encode");
    zstd::bulk::compress(&idx, ZSTD_LEVEL).expect("zstd")
}

/// Decodes [`encode_triangles`].
pub fn decode_triangles(bytes: &[u8], triangle_count: usize) -> Result<Vec<[u32; 3]>, String> {
    let idx = zstd::stream::decode_all(bytes).map_err(|e| e.to_string())?;
    let flat: Vec<u32> = meshopt::decode_index_buffer(&idx, triangle_count * 3).map_err(|e| e.to_string())?;
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// True when two triangle lists are the same triangles in the same order, each up to a rotation of
/// its corners (meshoptimizer's index codec may rotate a triangle; winding is kept).
pub fn same_triangles(a: &[[u32; 3]], b: &[[u32; 3]]) -> bool {
    let norm = |t: [u32; 3]| {
        let r = (0..3).min_by_key(|&i| t[i]).unwrap();
        [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
    };
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| norm(*x) == norm(*y))
}

/// Encodes `frames` on `grid` with `codec`, triangle list and header included.
pub fn grid_encode(codec: GridCodec, grid: &Grid, triangles: &[[u32; 3]], frames: &[Vec<[f32; 3]>]) -> Vec<u8> {
    let v = frames.first().map_or(0, Vec::len);
    let tri = encode_triangles(triangles, v);
    let mut prev = vec![[0i32; 3]; v];
    let mut payload = Vec::new();
    let mut cur = vec![[0i32; 3]; v];
    let mut delta = vec![[0i32; 3]; v];
    for f in frames {
        for (i, p) in f.iter().enumerate() {
            cur[i] = grid.quantize(*p);
            delta[i] = [0, 1, 2].map(|a| cur[i][a].wrapping_sub(prev[i][a]));
        }
        match codec {
            GridCodec::Zstd => {
                for a in 0..3 {
                    for d in &delta {
                        put_varint(&mut payload, zigzag(d[a]));
                    }
                }
            }
            GridCodec::Meshopt => {
                let blob =
                    meshopt::encode_vertex_buffer_level(&delta, MESHOPT_LEVEL, Some(1)).expect("meshopt vertex encode");
                put_varint(&mut payload, blob.len() as u32);
                payload.extend_from_slice(&blob);
            }
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    let z = zstd::bulk::compress(&payload, ZSTD_LEVEL).expect("zstd");
    let mut out = Vec::with_capacity(48 + tri.len() + z.len());
    for n in [v as u32, frames.len() as u32, triangles.len() as u32, tri.len() as u32] {
        out.extend_from_slice(&n.to_le_bytes());
    }
    for x in grid.origin.iter().chain([&grid.step]) {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out.extend_from_slice(&tri);
    out.extend_from_slice(&z);
    out
}

/// A decoded grid stream.
#[derive(Clone, Debug, PartialEq)]
pub struct GridDecoded {
    pub triangles: Vec<[u32; 3]>,
    pub frames: Vec<Vec<[f32; 3]>>,
}

/// Decodes [`grid_encode`].
pub fn grid_decode(codec: GridCodec, bytes: &[u8]) -> Result<GridDecoded, String> {
    let mut pos = 0;
    let v = u32_at(bytes, &mut pos)? as usize;
    let fc = u32_at(bytes, &mut pos)? as usize;
    let tc = u32_at(bytes, &mut pos)? as usize;
    let tl = u32_at(bytes, &mut pos)? as usize;
    let origin = [f64_at(bytes, &mut pos)?, f64_at(bytes, &mut pos)?, f64_at(bytes, &mut pos)?];
    let step = f64_at(bytes, &mut pos)?;
    let grid = Grid { origin, step, span_steps: 0 };
    let triangles = decode_triangles(take(bytes, &mut pos, tl)?, tc)?;
    let payload = zstd::stream::decode_all(&bytes[pos..]).map_err(|e| e.to_string())?;
    let mut p = 0;
    let mut q = vec![[0i32; 3]; v];
    let mut frames = Vec::with_capacity(fc);
    for _ in 0..fc {
        match codec {
            GridCodec::Zstd => {
                for a in 0..3 {
                    for qi in q.iter_mut() {
                        qi[a] = qi[a].wrapping_add(unzigzag(get_varint(&payload, &mut p)?));
                    }
                }
            }
            GridCodec::Meshopt => {
                let n = get_varint(&payload, &mut p)? as usize;
                let blob = take(&payload, &mut p, n)?;
                let d: Vec<[i32; 3]> = meshopt::decode_vertex_buffer(blob, v).map_err(|e| e.to_string())?;
                for (qi, di) in q.iter_mut().zip(&d) {
                    *qi = [0, 1, 2].map(|a| qi[a].wrapping_add(di[a]));
                }
            }
        }
        frames.push(q.iter().map(|&x| grid.dequantize(x)).collect());
    }
    Ok(GridDecoded { triangles, frames })
}

/// How a matcher finds grid cells: of original positions (as the encoder rounds them) and of decoded
/// points (which lie on grid points).
pub trait Cells {
    fn orig_key(&self, p: [f32; 3]) -> [i64; 3];
    fn dec_key(&self, p: [f32; 3]) -> [i64; 3];
}

impl Cells for Grid {
    fn orig_key(&self, p: [f32; 3]) -> [i64; 3] {
        self.key(p)
    }
    fn dec_key(&self, p: [f32; 3]) -> [i64; 3] {
        self.key(p)
    }
}

/// Draco's quantizer on a grid, replicated in its float32 arithmetic
/// (`AttributeQuantizationTransform`: `q = floor((x - min) * (max_q / range) + 0.5)`), so that original
/// positions fall in the very cell Draco put them in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DracoGrid {
    pub origin: [f32; 3],
    pub inv_delta: f32,
    pub delta: f32,
}

impl DracoGrid {
    pub fn new(origin: [f64; 3], range: f64, bits: u32) -> DracoGrid {
        let max_q = ((1u64 << bits) - 1) as f32;
        let range = range as f32;
        DracoGrid { origin: origin.map(|o| o as f32), inv_delta: max_q / range, delta: range / max_q }
    }
}

impl Cells for DracoGrid {
    fn orig_key(&self, p: [f32; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| ((p[a] - self.origin[a]) * self.inv_delta + 0.5).floor() as i64)
    }
    fn dec_key(&self, p: [f32; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| ((p[a] as f64 - self.origin[a] as f64) / self.delta as f64).round() as i64)
    }
}

/// Puts a decoder's output for one frame that reorders and merges vertices (Draco: Edgebreaker order,
/// vertices with identical positions merged) back into the original vertex order.
///
/// Every distinct original position gets its own decoded point (a perfect matching, found with augmenting paths)
/// among those in its grid cell and the 26 around it (a float32 rounding at a cell boundary may put a
/// point in the next cell). Candidates are first limited to `limit` (the bound): if a matching exists
/// where every position is within it, that one is used; otherwise any matching over the 27 cells, whose
/// error the caller then measures and flags. Decoded points left over (Draco splits non-manifold
/// vertices into copies) must each lie near an original position.
pub fn match_decoded(
    grid: &impl Cells,
    orig: &[[f32; 3]],
    dec: &[[f32; 3]],
    limit: f64,
) -> Result<Vec<[f32; 3]>, String> {
    let mut uniq: HashMap<[u32; 3], usize> = HashMap::with_capacity(orig.len());
    let mut uniq_pos: Vec<[f32; 3]> = Vec::new();
    let vert_uniq: Vec<usize> = orig
        .iter()
        .map(|p| {
            *uniq.entry(p.map(f32::to_bits)).or_insert_with(|| {
                uniq_pos.push(*p);
                uniq_pos.len() - 1
            })
        })
        .collect();
    if dec.len() < uniq_pos.len() {
        return Err(format!("decoder returned {} points for {} distinct positions", dec.len(), uniq_pos.len()));
    }
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::with_capacity(dec.len());
    for (i, d) in dec.iter().enumerate() {
        cells.entry(grid.dec_key(*d)).or_default().push(i);
    }
    let dist2 = |a: [f32; 3], b: [f32; 3]| (0..3).map(|k| (a[k] as f64 - b[k] as f64).powi(2)).sum::<f64>();
    // Candidates of every position, nearest first.
    let all: Vec<Vec<(f64, usize)>> = uniq_pos
        .iter()
        .map(|p| {
            let k = grid.orig_key(*p);
            let mut c = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            c.extend(list.iter().map(|&i| (dist2(*p, dec[i]), i)));
                        }
                    }
                }
            }
            c.sort_by(|a, b| a.0.total_cmp(&b.0));
            c
        })
        .collect();
    for lim in [limit * limit, f64::INFINITY] {
        let cand: Vec<Vec<usize>> =
            all.iter().map(|c| c.iter().filter(|x| x.0 <= lim).map(|x| x.1).collect()).collect();
        if let Some(assign) = perfect_matching(&cand, dec.len()) {
            // Points left over (Draco splits non-manifold vertices into copies) must be copies: each
            // near some original position.
            let mut near = vec![false; dec.len()];
            cand.iter().flatten().for_each(|&i| near[i] = true);
            if let Some(i) = near.iter().position(|&n| !n) {
                return Err(format!("decoded point {:?} is near no original position", dec[i]));
            }
            return Ok(vert_uniq.iter().map(|&u| dec[assign[u]]).collect());
        }
    }
    Err("no one-to-one matching of decoded points to original positions within neighbouring grid cells".into())
}

/// A perfect matching of left nodes to right nodes over `cand` (Kuhn's augmenting paths after a greedy
/// start), or `None`.
fn perfect_matching(cand: &[Vec<usize>], right: usize) -> Option<Vec<usize>> {
    const NONE: usize = usize::MAX;
    let mut owner = vec![NONE; right];
    let mut assign = vec![NONE; cand.len()];
    for (u, c) in cand.iter().enumerate() {
        if let Some(&i) = c.iter().find(|&&i| owner[i] == NONE) {
            owner[i] = u;
            assign[u] = i;
        }
    }
    let mut seen = vec![usize::MAX; right];
    for root in 0..cand.len() {
        if assign[root] != NONE {
            continue;
        }
        // Iterative DFS for an augmenting path from `root`.
        let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
        let mut via: Vec<usize> = Vec::new(); // right node taken at each stack level
        let mut found = false;
        while let Some(&mut (u, ref mut next)) = stack.last_mut() {
            if *next >= cand[u].len() {
                stack.pop();
                via.pop();
                continue;
            }
            let i = cand[u][*next];
            *next += 1;
            if seen[i] == root {
                continue;
            }
            seen[i] = root;
            via.push(i);
            if owner[i] == NONE {
                found = true;
                break;
            }
            stack.push((owner[i], 0));
        }
        if !found {
            return None;
        }
        // Flip the path: stack[k].0 takes via[k].
        for (k, &(u, _)) in stack.iter().enumerate() {
            let i = via[k];
            owner[i] = u;
            assign[u] = i;
        }
    }
    Some(assign)
}

/// Best memcpy bandwidth of this machine, bytes copied per second, over `reps` copies of `mib` MiB.
pub fn memcpy_bandwidth(mib: usize, reps: usize) -> f64 {
    let n = mib << 20;
    let src = vec![1u8; n];
    let mut dst = vec![0u8; n];
    dst.copy_from_slice(&src); // fault the pages in
    let mut best = f64::INFINITY;
    for r in 0..reps {
        let mut s = src.clone();
        s[r % n] = r as u8;
        let t = std::time::Instant::now();
        dst.copy_from_slice(&s);
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&dst);
    }
    n as f64 / best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A generated animation: a wavy sheet moving and deforming, with coordinates far from the origin
    /// so float32 rounding matters.
    fn sheet(n: usize, frames: usize) -> (Vec<[u32; 3]>, Vec<Vec<[f32; 3]>>) {
        let mut tris = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let i = (y * n + x) as u32;
                let n = n as u32;
                tris.push([i, i + 1, i + n]);
                tris.push([i + 1, i + n + 1, i + n]);
            }
        }
        let fr = (0..frames)
            .map(|f| {
                let t = f as f32 * 0.07;
                (0..n * n)
                    .map(|i| {
                        let (x, y) = ((i % n) as f32 / n as f32, (i / n) as f32 / n as f32);
                        [100.0 + x + 0.3 * t, -50.0 + y, 7.0 + 0.2 * (6.0 * x + t).sin() * (4.0 * y - t).cos()]
                    })
                    .collect()
            })
            .collect();
        (tris, fr)
    }

    #[test]
    fn grid_codecs_round_trip_within_bound() {
        let (tris, frames) = sheet(24, 12);
        for t in [1e-2, 1e-3, 1e-4] {
            let grid = Grid::for_bound(&frames, t).unwrap();
            assert!(grid.step < 2.0 * t / 3f64.sqrt());
            for codec in [GridCodec::Zstd, GridCodec::Meshopt] {
                let bytes = grid_encode(codec, &grid, &tris, &frames);
                let dec = grid_decode(codec, &bytes).unwrap();
                assert!(same_triangles(&tris, &dec.triangles), "{codec:?}: triangles differ");
                assert_eq!(dec.frames.len(), frames.len());
                let mut max = 0f64;
                for (fo, fd) in frames.iter().zip(&dec.frames) {
                    for (o, d) in fo.iter().zip(fd) {
                        let e = (0..3).map(|a| (o[a] as f64 - d[a] as f64).powi(2)).sum::<f64>().sqrt();
                        max = max.max(e);
                    }
                }
                assert!(max <= t, "{codec:?} at T={t}: max error {max}");
                assert!(max > 0.25 * grid.step, "{codec:?} at T={t}: suspiciously exact ({max})");
                assert!(bytes.len() < frames.len() * frames[0].len() * 12, "{codec:?} did not compress");
            }
            // Draco-style output (reordered, duplicates merged) goes back into the original order.
            let q: Vec<[f32; 3]> = frames[3].iter().map(|&p| grid.dequantize(grid.quantize(p))).collect();
            let mut dec = q.clone();
            dec.reverse();
            let back = match_decoded(&grid, &frames[3], &dec, t).unwrap();
            assert_eq!(back, q);
            assert!(match_decoded(&grid, &frames[3], &dec[1..], t).is_err());
        }
    }
}
