//! The triangle list, stored once per file, coded losslessly in its original order.
//!
//! Neighbouring triangles in a mesh's order usually share an edge, and a new vertex is usually the
//! next one not used yet. Each triangle `(a, b, c)` is coded as either
//! - an edge of a recent triangle (a FIFO of the last 32 edges, each stored reversed, as
//!   the neighbour across it traverses it) at one of the three rotations of the triangle, plus its
//!   third vertex; or
//! - three vertices.
//!
//! A vertex is coded as "one above the largest index used so far", or one of the 32 most recently used
//! vertices, or a
//! signed difference from the previous explicitly coded vertex. All choices are adaptive bits and bit
//! trees (contexts in `Models`).

use crate::intcoder::{BitTree, IntModel};
use crate::rangecoder::{BitIo, Prob};

const EDGES: usize = 32;
const VERTS: usize = 32;

#[derive(Clone, Debug)]
struct Models {
    edge_hit: [Prob; 2],
    edge_index: BitTree,
    rotation: [Prob; 2],
    fresh: [Prob; 2],
    cached: [Prob; 2],
    cache_index: BitTree,
    diff: IntModel,
}

impl Default for Models {
    fn default() -> Self {
        Models {
            edge_hit: [Prob::default(); 2],
            edge_index: BitTree::new(5),
            rotation: [Prob::default(); 2],
            fresh: [Prob::default(); 2],
            cached: [Prob::default(); 2],
            cache_index: BitTree::new(5),
            diff: IntModel::default(),
        }
    }
}

/// Coding state shared by encoder and decoder.
struct State {
    m: Models,
    edges: [[u32; 2]; EDGES],
    edge_len: usize,
    edge_head: usize,
    /// Most recently used first.
    verts: [u32; VERTS],
    vert_len: usize,
    next: u64,
    last: i64,
    last_hit: bool,
    vertex_count: usize,
}

impl State {
    fn edge_at(&self, i: usize) -> [u32; 2] {
        self.edges[(self.edge_head + EDGES - 1 - i) % EDGES]
    }

    fn push_edge(&mut self, e: [u32; 2]) {
        self.edges[self.edge_head] = e;
        self.edge_head = (self.edge_head + 1) % EDGES;
        self.edge_len = (self.edge_len + 1).min(EDGES);
    }

    fn vert_at(&self, i: usize) -> u32 {
        self.verts[i]
    }

    /// Marks `v` used: it becomes the most recent entry of the vertex cache.
    fn touch(&mut self, v: u32) {
        self.next = self.next.max(v as u64 + 1);
        let pos = (0..self.vert_len).find(|&i| self.verts[i] == v).unwrap_or_else(|| {
            self.vert_len = (self.vert_len + 1).min(VERTS);
            self.vert_len - 1
        });
        self.verts.copy_within(0..pos, 1);
        self.verts[0] = v;
    }

    /// Codes one vertex (`want` for the encoder).
    fn vertex<B: BitIo>(&mut self, io: &mut B, want: Option<u32>, ctx: usize) -> Result<u32, String> {
        let fresh = io.bit(&mut self.m.fresh[ctx], want.is_some_and(|w| w as u64 == self.next));
        let v = if fresh {
            self.next as i64
        } else {
            let pos = want.and_then(|w| (0..self.vert_len).find(|&i| self.vert_at(i) == w));
            let cached = io.bit(&mut self.m.cached[ctx], pos.is_some());
            if cached {
                let i = self.m.cache_index.code(io, pos.unwrap_or(0) as u32) as usize;
                if i >= self.vert_len {
                    return Err(format!("vertex cache index {i} beyond its {} entries", self.vert_len));
                }
                self.vert_at(i) as i64
            } else {
                let d = self.m.diff.code(io, want.map_or(0, |w| (self.last - w as i64) as i32)) as i64;
                let v = self.last - d;
                self.last = v;
                v
            }
        };
        if v < 0 || v >= self.vertex_count as i64 {
            return Err(format!("vertex {v} of {}", self.vertex_count));
        }
        Ok(v as u32)
    }
}

/// Codes `count` triangles over `vertex_count` vertices. Encoder: pass the triangles.
pub fn code_triangles<B: BitIo>(
    io: &mut B,
    count: usize,
    vertex_count: usize,
    tris: Option<&[[u32; 3]]>,
) -> Result<Vec<[u32; 3]>, String> {
    let mut st = State {
        m: Models::default(),
        edges: [[0; 2]; EDGES],
        edge_len: 0,
        edge_head: 0,
        verts: [0; VERTS],
        vert_len: 0,
        next: 0,
        last: 0,
        last_hit: false,
        vertex_count,
    };
    let mut out = Vec::with_capacity(count.min(1 << 20));
    for t in 0..count {
        let want = tris.map(|ts| ts[t]);
        // Encoder: the most recent cached edge that is an edge of this triangle, and its rotation.
        let hit = want.and_then(|w| {
            (0..st.edge_len).find_map(|i| {
                let e = st.edge_at(i);
                (0..3).find(|&r| [w[r], w[(r + 1) % 3]] == e).map(|r| (i, r))
            })
        });
        let hctx = st.last_hit as usize;
        let is_hit = io.bit(&mut st.m.edge_hit[hctx], hit.is_some());
        let tri = if is_hit {
            let (wi, wr) = hit.unwrap_or((0, 0));
            let i = st.m.edge_index.code(io, wi as u32) as usize;
            if i >= st.edge_len {
                return Err(format!("triangle {t}: edge cache index {i} beyond its {} entries", st.edge_len));
            }
            // Rotation 0, 1 or 2 as two bits: "is 0", then "is 1".
            let r0 = io.bit(&mut st.m.rotation[0], wr == 0);
            let r = if r0 {
                0
            } else if io.bit(&mut st.m.rotation[1], wr == 1) {
                1
            } else {
                2
            };
            let e = st.edge_at(i);
            let third = st.vertex(io, want.map(|w| w[(r + 2) % 3]), 1).map_err(|m| format!("triangle {t}: {m}"))?;
            let mut tri = [0u32; 3];
            tri[r] = e[0];
            tri[(r + 1) % 3] = e[1];
            tri[(r + 2) % 3] = third;
            tri
        } else {
            let mut tri = [0u32; 3];
            for j in 0..3 {
                tri[j] = st.vertex(io, want.map(|w| w[j]), 0).map_err(|m| format!("triangle {t}: {m}"))?;
                st.touch(tri[j]);
            }
            tri
        };
        if is_hit {
            for &v in &tri {
                st.touch(v);
            }
        }
        st.last_hit = is_hit;
        for j in 0..3 {
            st.push_edge([tri[(j + 1) % 3], tri[j]]);
        }
        out.push(tri);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rangecoder::{RangeDecoder, RangeEncoder};

    fn round_trip(tris: &[[u32; 3]], v: usize) -> usize {
        let mut enc = RangeEncoder::new();
        code_triangles(&mut enc, tris.len(), v, Some(tris)).unwrap();
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        assert_eq!(code_triangles(&mut dec, tris.len(), v, None).unwrap(), tris);
        bytes.len()
    }

    #[test]
    fn grid_strip_is_cheap_and_exact() {
        let (nx, ny) = (40u32, 30u32);
        let mut tris = vec![];
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let a = j * nx + i;
                tris.push([a, a + 1, a + nx + 1]);
                tris.push([a, a + nx + 1, a + nx]);
            }
        }
        let bytes = round_trip(&tris, (nx * ny) as usize);
        assert!(bytes * 8 < tris.len() * 6, "{} bits per triangle", bytes as f64 * 8.0 / tris.len() as f64);
    }

    #[test]
    fn arbitrary_orders_and_degenerate_triangles() {
        let mut s = 7u64;
        let tris: Vec<[u32; 3]> = (0..500)
            .map(|_| {
                std::array::from_fn(|_| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
                    ((s >> 33) % 97) as u32
                })
            })
            .collect();
        round_trip(&tris, 97);
        round_trip(&[[0, 0, 0], [1, 1, 0], [0, 1, 1]], 2);
        round_trip(&[], 5);
    }

    #[test]
    fn bad_indices_are_errors() {
        let mut enc = RangeEncoder::new();
        code_triangles(&mut enc, 1, 10, Some(&[[0, 5, 9]])).unwrap();
        let bytes = enc.finish();
        assert!(code_triangles(&mut RangeDecoder::new(&bytes), 1, 5, None).is_err());
    }
}
