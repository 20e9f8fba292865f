//! The triangle list, stored once per file, coded losslessly in its original order.
//!
//! The coder keeps the **open edges**: every directed edge of a decoded triangle whose twin (the same
//! edge traversed the other way, by the neighbour across it) has not appeared yet, in the order they
//! were opened. A triangle that has one of them reversed (a neighbour of an earlier triangle, however
//! far back) is coded as that edge, the rotation of the triangle that puts it first, and the third
//! vertex; any other as three vertices. The edge is named by how many open edges are newer than it
//! (a neighbour of a recent triangle: small), or by its distance from a cursor that sits just past
//! the last edge named from far away (a strip or ring that runs along an older one: also small).
//!
//! A vertex is coded as "one above the largest index used so far", or (for the third vertex of a
//! triangle coded by an edge) one of the vertices joined to the edge's ends by open edges, or one of
//! the 32 most recently used vertices, or a signed difference from a reference vertex. All choices are
//! adaptive bits, bit trees and integers (contexts in `Models`).

use std::collections::HashMap;

use crate::entropy::intcoder::{IntModel, SmallTree};
use crate::entropy::rangecoder::{BitIo, Prob};

/// Entries of the recently-used vertex list. Part of the format.
const VERTS: usize = 32;
/// Candidates for a third vertex from the open edges at its edge's ends. Part of the format.
const NEAR: usize = 8;
/// Edges named with at least this many newer open edges (or from the cursor) move the cursor.
/// Part of the format.
const FAR: u32 = 32;
/// Open edges (at either end, together) the third-vertex candidates are looked for among. Part of
/// the format from version 5; see [`NearWalk`].
const NEAR_WALK: u32 = 64;
/// Open edges a triangle block of version 3 or 4 may walk for its candidates, per triangle, plus
/// `LEGACY_SLACK` in all: far more than any real mesh needs (at most 11 in the test data).
const LEGACY_WALK: u64 = 64;
const LEGACY_SLACK: u64 = 1 << 20;

/// How far the third-vertex candidates are looked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NearWalk {
    /// Among the newest [`NEAR_WALK`] open edges at the two ends (version 5 on).
    Capped,
    /// Among all of them (versions 3 and 4). A vertex with many open edges that give no new
    /// candidate (repeated triangles) made this quadratic, so such a block is read only while it
    /// walks at most `LEGACY_WALK` edges per triangle (plus `LEGACY_SLACK`), and refused beyond.
    Uncapped,
}

/// The three kinds of coded vertex, each with its own contexts.
const FIRST: usize = 0;
const THIRD: usize = 1;
const LATER: usize = 2;

#[derive(Clone, Debug, Default)]
struct Models {
    edge_hit: [Prob; 2],
    from_cursor: [Prob; 2],
    newer: IntModel,
    offset: IntModel,
    rotation: [Prob; 2],
    fresh: [Prob; 3],
    near: Prob,
    near_index: SmallTree<3>,
    cached: [Prob; 3],
    cache_index: SmallTree<5>,
    /// Explicit first vertices: the difference from the previous one.
    diff: IntModel,
    /// Explicit third and later vertices: the difference from their reference.
    rel: [IntModel; 2],
}

/// A Fenwick tree of counts that grows at the end.
#[derive(Default)]
struct Fenwick {
    tree: Vec<u32>,
}

impl Fenwick {
    /// Appends an entry of count `value`.
    fn push(&mut self, value: u32) {
        // 1-based index i; the new node covers (i - lowbit(i), i]: the entry itself plus the nodes it spans.
        let i = self.tree.len() + 1;
        let low = i & i.wrapping_neg();
        let mut sum = value;
        let mut j = i - 1;
        while j > i - low {
            sum += self.tree[j - 1];
            j -= j & j.wrapping_neg();
        }
        self.tree.push(sum);
    }

    fn add(&mut self, entry: usize, delta: i32) {
        let mut i = entry + 1;
        while i <= self.tree.len() {
            self.tree[i - 1] = self.tree[i - 1].wrapping_add(delta as u32);
            i += i & i.wrapping_neg();
        }
    }

    /// The sum of the entries below `entry`.
    fn prefix(&self, entry: usize) -> u32 {
        let mut i = entry.min(self.tree.len());
        let mut s = 0;
        while i > 0 {
            s += self.tree[i - 1];
            i -= i & i.wrapping_neg();
        }
        s
    }

    /// The entry where the running sum passes `rank` (`rank` below the total), and the sum of the
    /// entries below it.
    fn select(&self, rank: u32) -> (usize, u32) {
        let n = self.tree.len();
        let (mut pos, mut left) = (0usize, rank);
        let mut step = if n == 0 { 0 } else { 1usize << (usize::BITS - 1 - n.leading_zeros()) };
        while step > 0 {
            let next = pos + step;
            if next <= n && self.tree[next - 1] <= left {
                pos = next;
                left -= self.tree[next - 1];
            }
            step >>= 1;
        }
        (pos, rank - left)
    }
}

/// Words of live bits per block of [`Ranks`].
const BLOCK_WORDS: usize = 16;

/// Ranks among the live open edges: one bit per slot, and a Fenwick tree of the live counts of
/// blocks of `64 * BLOCK_WORDS` slots. Opening and closing a slot cost a bit and a walk up a tree
/// that many times smaller than one over the slots; ranks near the newest slot are a few popcounts.
#[derive(Default)]
struct Ranks {
    words: Vec<u64>,
    len: usize,
    blocks: Fenwick,
}

/// The position of the `r`-th set bit of `w` (from the lowest; `r` below its popcount).
#[inline]
fn select_bit(mut w: u64, r: u32) -> usize {
    for _ in 0..r {
        w &= w - 1;
    }
    w.trailing_zeros() as usize
}

/// The position of the `r`-th set bit of `w` from the highest (`r` below its popcount): what
/// [`Ranks::newest`] asks for, where `r` is small and the set bits below it many.
#[inline]
fn select_bit_from_top(mut w: u64, r: u32) -> usize {
    for _ in 0..r {
        w &= !(1u64 << (63 - w.leading_zeros()));
    }
    63 - w.leading_zeros() as usize
}

impl Ranks {
    /// Appends a live slot (its index is the old length).
    fn push(&mut self) {
        let (w, b) = (self.len / 64, self.len % 64);
        if b == 0 {
            self.words.push(0);
            if w % BLOCK_WORDS == 0 {
                self.blocks.push(0);
            }
        }
        self.words[w] |= 1 << b;
        self.blocks.add(w / BLOCK_WORDS, 1);
        self.len += 1;
    }

    fn is_live(&self, slot: usize) -> bool {
        (self.words[slot / 64] >> (slot % 64)) & 1 == 1
    }

    fn remove(&mut self, slot: usize) {
        self.words[slot / 64] &= !(1 << (slot % 64));
        self.blocks.add(slot / 64 / BLOCK_WORDS, -1);
    }

    /// Live slots below `slot`.
    fn rank(&self, slot: usize) -> u32 {
        let slot = slot.min(self.len);
        let w = slot / 64;
        let first = w - w % BLOCK_WORDS;
        let mut s = self.blocks.prefix(w / BLOCK_WORDS);
        for &x in &self.words[first..w] {
            s += x.count_ones();
        }
        if !slot.is_multiple_of(64) {
            s += (self.words[w] & ((1u64 << (slot % 64)) - 1)).count_ones();
        }
        s
    }

    /// The live slot with `rank` live slots below it (`rank` below the live count).
    fn select(&self, rank: u32) -> usize {
        let (block, below) = self.blocks.select(rank);
        let mut left = rank - below;
        let first = block * BLOCK_WORDS;
        for (i, &x) in self.words[first..].iter().enumerate() {
            let c = x.count_ones();
            if left < c {
                return (first + i) * 64 + select_bit(x, left);
            }
            left -= c;
        }
        unreachable!("rank {rank} beyond the live slots")
    }

    /// The live slot with `k` live slots after it (`k` below the live count): the words walked
    /// back from the newest when it is near the end, as it usually is, else [`Ranks::select`].
    fn newest(&self, k: u32, count: u32) -> usize {
        let mut left = k;
        for (i, &x) in self.words.iter().enumerate().rev().take(WALK_BACK_WORDS) {
            let c = x.count_ones();
            if left < c {
                return i * 64 + select_bit_from_top(x, left);
            }
            left -= c;
        }
        self.select(count - 1 - k)
    }
}

/// Words of live bits [`Ranks::newest`] walks back over before it asks the blocks.
const WALK_BACK_WORDS: usize = 8;

/// No slot.
const NONE: u32 = u32::MAX;

/// Open edges [`Open::find`] walks past at one vertex before it keeps that vertex's edges in
/// [`Open::by_edge`] instead (a vertex with many open edges at once: a fan in random order, many
/// triangles on one edge or at one vertex). Not part of the format: both ways find the same slot.
const HEAVY: u32 = 32;

/// The open edges, by slot (the order they were opened).
#[derive(Default)]
struct Open {
    edge: Vec<[u32; 2]>,
    ranks: Ranks,
    count: u32,
    /// Per vertex, the newest node of its list of open edges; node `2 * slot + end` is slot's
    /// membership in the list of its end `edge[slot][end]`, newest first (dead ones unlinked when met).
    head: Vec<u32>,
    /// Per node, the next (older) node of the same vertex.
    link: Vec<u32>,
    /// Per vertex: whether the open edges that start at it are also kept in `by_edge`.
    heavy: Vec<bool>,
    /// The heavy vertices' open edges: each directed edge's slots, oldest first (closed ones are
    /// popped from the end when met).
    by_edge: HashMap<[u32; 2], Vec<u32>>,
}

impl Open {
    /// Open edges for `vertex_count` vertices, with room for `edges` of them (a hint: they grow
    /// beyond it).
    fn new(vertex_count: usize, edges: usize) -> Open {
        let mut ranks = Ranks::default();
        ranks.words.reserve(edges.div_ceil(64));
        Open {
            edge: Vec::with_capacity(edges),
            ranks,
            head: vec![NONE; vertex_count],
            link: Vec::with_capacity(2 * edges),
            heavy: vec![false; vertex_count],
            ..Default::default()
        }
    }

    fn open(&mut self, e: [u32; 2]) {
        let slot = self.edge.len() as u32;
        self.edge.push(e);
        self.ranks.push();
        self.count += 1;
        for end in 0..2 {
            let v = e[end] as usize;
            if end == 1 && e[1] == e[0] {
                self.link.push(NONE);
                continue;
            }
            self.link.push(self.head[v]);
            self.head[v] = 2 * slot + end as u32;
        }
        if self.heavy[e[0] as usize] {
            self.keep(e, slot);
        }
    }

    /// Keeps `slot` of edge `e` (at a heavy vertex) in `by_edge`.
    #[cold]
    #[inline(never)]
    fn keep(&mut self, e: [u32; 2], slot: u32) {
        self.by_edge.entry(e).or_default().push(slot);
    }

    /// The live slot with `k` live slots after it (`k` below the live count).
    fn newest(&self, k: u32) -> usize {
        self.ranks.newest(k, self.count)
    }

    fn close(&mut self, slot: usize) {
        debug_assert!(self.ranks.is_live(slot));
        self.ranks.remove(slot);
        self.count -= 1;
    }

    /// The newest live slot of edge `e`: from the open edges at its first end (usually a few), or,
    /// once that vertex has had more than [`HEAVY`] at once, from `by_edge`.
    fn find(&mut self, e: [u32; 2]) -> Option<usize> {
        // The newest `HEAVY` are walked even at a heavy vertex: the usual case needs no lookup.
        let mut walk = Walk::new(self, e[0]);
        let mut passed = 0;
        while let Some(s) = walk.next(self) {
            if self.edge[s as usize] == e {
                return Some(s as usize);
            }
            passed += 1;
            if passed == HEAVY {
                if !self.heavy[e[0] as usize] {
                    self.make_heavy(e[0]);
                }
                return self.find_heavy(e);
            }
        }
        None
    }

    /// `find` at a heavy vertex.
    #[cold]
    #[inline(never)]
    fn find_heavy(&mut self, e: [u32; 2]) -> Option<usize> {
        let slots = self.by_edge.get_mut(&e)?;
        while let Some(&s) = slots.last() {
            if self.ranks.is_live(s as usize) {
                return Some(s as usize);
            }
            slots.pop();
        }
        self.by_edge.remove(&e);
        None
    }

    /// Puts the open edges that start at `v` into `by_edge`, and every later one as it opens.
    #[cold]
    #[inline(never)]
    fn make_heavy(&mut self, v: u32) {
        let mut slots = vec![];
        let mut walk = Walk::new(self, v);
        while let Some(s) = walk.next(self) {
            if self.edge[s as usize][0] == v {
                slots.push(s);
            }
        }
        // The walk is newest first.
        for &s in slots.iter().rev() {
            self.keep(self.edge[s as usize], s);
        }
        self.heavy[v as usize] = true;
    }

    /// Third-vertex candidates for edge `(a, b)`: among the newest `limit` open edges at `a` or
    /// `b`, the other ends of those with exactly one end in `{a, b}`, newest edge first, each vertex
    /// once, `next` left out, at most `NEAR`. (The two vertices' lists, both newest first, are
    /// merged as they are walked.) Also returns the number of open edges looked at.
    fn near(&mut self, a: u32, b: u32, next: u64, limit: u32, out: &mut Near) -> u32 {
        // The count in a register, the candidates padded with `NONE` (no vertex: the duplicate
        // check compares all `NEAR` at once).
        let mut len = 0;
        let mut cand = [NONE; NEAR];
        let mut wa = Walk::new(self, a);
        let mut wb = Walk::new(self, b);
        let mut sa = wa.next(self);
        let mut sb = if b != a { wb.next(self) } else { None };
        let mut looked = 0;
        while len < NEAR && looked < limit {
            looked += 1;
            // The newer of the two heads (an edge at both ends appears in both lists: once).
            let s = match (sa, sb) {
                (None, None) => break,
                (Some(x), Some(y)) if x < y => {
                    sb = wb.next(self);
                    y
                }
                (None, Some(y)) => {
                    sb = wb.next(self);
                    y
                }
                (Some(x), _) => {
                    if sb == Some(x) {
                        sb = wb.next(self);
                    }
                    sa = wa.next(self);
                    x
                }
            };
            let [u, v] = self.edge[s as usize];
            let (ua, va) = (u == a || u == b, v == a || v == b);
            let other = match (ua, va) {
                (true, false) => v,
                (false, true) => u,
                _ => continue,
            };
            if other as u64 != next && !cand.contains(&other) {
                cand[len] = other;
                len += 1;
            }
        }
        *out = Near { v: cand, len };
        looked
    }
}

/// Up to `NEAR` third-vertex candidates.
struct Near {
    v: [u32; NEAR],
    len: usize,
}

/// Where a coded vertex's candidates come from: none (a vertex of a triangle coded as three), the
/// open edges at an edge's ends (looked at only if the vertex is not fresh), or a list found already.
enum Cands {
    None,
    Edge { a: u32, b: u32, limit: u32 },
    Found(Near),
}

impl Near {
    const EMPTY: Near = Near { v: [NONE; NEAR], len: 0 };

    fn as_slice(&self) -> &[u32] {
        &self.v[..self.len]
    }
}

/// A walk along a vertex's list of open edges, newest first, that unlinks the dead nodes it meets.
struct Walk {
    v: u32,
    prev: u32,
    node: u32,
}

impl Walk {
    fn new(open: &Open, v: u32) -> Walk {
        Walk { v, prev: NONE, node: open.head[v as usize] }
    }

    #[inline(always)]
    fn next(&mut self, open: &mut Open) -> Option<u32> {
        while self.node != NONE {
            #[cfg(test)]
            tests::STEPS.with(|c| c.set(c.get() + 1));
            let next = open.link[self.node as usize];
            let slot = self.node / 2;
            if open.ranks.is_live(slot as usize) {
                self.prev = self.node;
                self.node = next;
                return Some(slot);
            }
            if self.prev == NONE {
                open.head[self.v as usize] = next;
            } else {
                open.link[self.prev as usize] = next;
            }
            self.node = next;
        }
        None
    }
}

/// The [`VERTS`] most recently used vertices, newest first, kept as a log of uses: using a vertex
/// appends it to the log and stamps it with its place there, so an entry is live when it is its
/// vertex's latest use, and the list is the live entries from the newest back. A use costs a store
/// and a push, where moving the list to the front cost eight vector compares and eight masked
/// shifts, three times a triangle; reading entry `i`, only for the vertices coded as recently used,
/// walks back over the log, which is compacted to its newest live entries whenever it reaches
/// [`Recent::CAP`].
struct Recent {
    log: Vec<u32>,
    /// Per vertex: one more than the place of its latest use in `log` (0: never used). A vertex
    /// whose entry a compaction dropped keeps its stamp, which then names an entry of another
    /// vertex or none: valid only where that entry is the vertex's.
    stamp: Vec<u32>,
    /// Vertices used so far, counted until a compaction drops one (from then on the list is full,
    /// and its length is [`VERTS`] however it counts).
    distinct: usize,
}

impl Recent {
    /// Log entries at which the log is compacted: bounds the walk of [`Recent::get`].
    const CAP: usize = 256;

    fn new(vertex_count: usize) -> Recent {
        Recent { log: Vec::with_capacity(Self::CAP), stamp: vec![0; vertex_count], distinct: 0 }
    }

    fn len(&self) -> usize {
        self.distinct.min(VERTS)
    }

    /// Marks `v` (below the vertex count) used: it becomes entry 0.
    #[inline(always)]
    fn touch(&mut self, v: u32) {
        if self.log.len() == Self::CAP {
            self.compact();
        }
        let s = &mut self.stamp[v as usize];
        self.distinct += (*s == 0) as usize;
        self.log.push(v);
        *s = self.log.len() as u32;
    }

    /// Whether log entry `j` is its vertex's latest use.
    #[inline(always)]
    fn live(&self, j: usize) -> bool {
        self.stamp[self.log[j] as usize] as usize == j + 1
    }

    /// Entry `i` (below [`Recent::len`]).
    fn get(&self, i: usize) -> u32 {
        let mut left = i;
        for j in (0..self.log.len()).rev() {
            if self.live(j) {
                if left == 0 {
                    return self.log[j];
                }
                left -= 1;
            }
        }
        unreachable!("entry {i} beyond the {} recently used vertices", self.len())
    }

    /// Encoder: the entry holding `v`, if any.
    fn position(&self, v: u32) -> Option<usize> {
        let s = self.stamp[v as usize] as usize;
        if s == 0 || self.log.get(s - 1) != Some(&v) {
            return None;
        }
        let newer = (s..self.log.len()).filter(|&j| self.live(j)).count();
        (newer < VERTS).then_some(newer)
    }

    /// Keeps the newest [`VERTS`] live entries, in order (the older ones leave the list).
    #[cold]
    #[inline(never)]
    fn compact(&mut self) {
        let mut keep = [0u32; VERTS];
        let mut k = VERTS;
        for j in (0..self.log.len()).rev() {
            if self.live(j) {
                k -= 1;
                keep[k] = self.log[j];
                if k == 0 {
                    break;
                }
            }
        }
        self.log.clear();
        for &v in &keep[k..] {
            self.log.push(v);
            self.stamp[v as usize] = self.log.len() as u32;
        }
    }
}

/// Coding state shared by encoder and decoder.
struct State {
    m: Models,
    open: Open,
    /// The slot just past which the cursor sits (the last edge named from far away).
    cursor: Option<usize>,
    /// Most recently used first.
    recent: Recent,
    next: u64,
    last: i64,
    last_hit: bool,
    last_from_cursor: bool,
    vertex_count: usize,
}

impl State {
    /// Marks `v` used: it becomes the most recent entry of the vertex list.
    fn touch(&mut self, v: u32) {
        self.next = self.next.max(v as u64 + 1);
        self.recent.touch(v);
    }

    /// Codes one vertex of kind `kind` (`want` for the encoder): fresh, one of `near`, recently
    /// used, or explicit (from the previous explicit first vertex, or from `reference`).
    fn vertex<B: BitIo>(
        &mut self,
        io: &mut B,
        want: Option<u32>,
        kind: usize,
        cands: Cands,
        reference: Option<u32>,
    ) -> Result<u32, String> {
        let fresh = io.bit(&mut self.m.fresh[kind], want.is_some_and(|w| w as u64 == self.next));
        let mut near = Near::EMPTY;
        match cands {
            Cands::None => {}
            // Only now that the vertex is known not to be fresh (about half the third vertices are).
            Cands::Edge { a, b, limit } if !fresh => {
                self.open.near(a, b, self.next, limit, &mut near);
            }
            Cands::Edge { .. } => {}
            Cands::Found(found) => near = found,
        }
        let near = near.as_slice();
        let v = if fresh {
            self.next as i64
        } else if let Some(i) = self.near_vertex(io, want, near)? {
            near[i] as i64
        } else {
            let pos = want.and_then(|w| self.recent.position(w));
            let cached = io.bit(&mut self.m.cached[kind], pos.is_some());
            if cached {
                let i = self.m.cache_index.code(io, pos.unwrap_or(0) as u32) as usize;
                if i >= self.recent.len() {
                    return Err(format!("vertex list index {i} beyond its {} entries", self.recent.len()));
                }
                self.recent.get(i) as i64
            } else if let Some(r) = reference {
                let model = &mut self.m.rel[kind - 1];
                r as i64 - model.code(io, want.map_or(0, |w| (r as i64 - w as i64) as i32)) as i64
            } else {
                let d = self.m.diff.code(io, want.map_or(0, |w| (self.last - w as i64) as i32)) as i64;
                self.last -= d;
                self.last
            }
        };
        if v < 0 || v >= self.vertex_count as i64 {
            return Err(format!("vertex {v} of {}", self.vertex_count));
        }
        Ok(v as u32)
    }

    /// The "one of the candidates" choice, when there are candidates.
    fn near_vertex<B: BitIo>(&mut self, io: &mut B, want: Option<u32>, near: &[u32]) -> Result<Option<usize>, String> {
        if near.is_empty() {
            return Ok(None);
        }
        let pos = want.and_then(|w| near.iter().position(|&x| x == w));
        if !io.bit(&mut self.m.near, pos.is_some()) {
            return Ok(None);
        }
        let i = self.m.near_index.code(io, pos.unwrap_or(0) as u32) as usize;
        if i >= near.len() {
            return Err(format!("near-vertex index {i} beyond its {} candidates", near.len()));
        }
        Ok(Some(i))
    }

    /// Encoder: the cheapest way to name one of `w`'s edges that closes an open edge, given the
    /// cursor's rank.
    fn choose_edge(&mut self, w: [u32; 3], cursor_rank: Option<i64>) -> Option<EdgeChoice> {
        let mut best: Option<EdgeChoice> = None;
        let mut best_key = (u32::MAX, true, usize::MAX);
        for rotation in 0..3 {
            let Some(slot) = self.open.find([w[rotation], w[(rotation + 1) % 3]]) else { continue };
            let rank = self.open.ranks.rank(slot) as i64;
            let newer = self.open.count as i64 - 1 - rank;
            let from_cursor = cursor_rank.map(|c| rank - c);
            for (fc, value) in [(false, Some(newer)), (true, from_cursor)] {
                let Some(value) = value else { continue };
                let key = ((64 - value.unsigned_abs().leading_zeros()) + fc as u32, fc, rotation);
                if key < best_key {
                    best_key = key;
                    best = Some(EdgeChoice { rotation, from_cursor: fc, value });
                }
            }
        }
        best
    }
}

/// Encoder: how a triangle names the open edge it closes.
#[derive(Clone, Copy, Debug, Default)]
struct EdgeChoice {
    rotation: usize,
    from_cursor: bool,
    /// `d` from the cursor, or `k`, the number of newer open edges.
    value: i64,
}

/// Codes `count` triangles over `vertex_count` vertices. Encoder: pass the triangles (and
/// [`NearWalk::Capped`], what this build writes).
pub fn code_triangles<B: BitIo>(
    io: &mut B,
    count: usize,
    vertex_count: usize,
    tris: Option<&[[u32; 3]]>,
    walk: NearWalk,
) -> Result<Vec<[u32; 3]>, String> {
    let (limit, budget) = match walk {
        NearWalk::Capped => (NEAR_WALK, u64::MAX),
        NearWalk::Uncapped => (u32::MAX, LEGACY_WALK * count as u64 + LEGACY_SLACK),
    };
    let mut looked_in_all = 0u64;
    let mut st = State {
        m: Models::default(),
        // A closed mesh opens 3/2 edges a triangle, an open one up to 3 (room for the first: the
        // vectors double past it). Capped, like the triangles' room below, against a header's
        // absurd count.
        open: Open::new(vertex_count, (count + count / 2 + 16).min(1 << 20)),
        cursor: None,
        recent: Recent::new(vertex_count),
        next: 0,
        last: 0,
        last_hit: false,
        last_from_cursor: false,
        vertex_count,
    };
    let mut out = Vec::with_capacity(count.min(1 << 20));
    for t in 0..count {
        let want = tris.map(|ts| ts[t]);
        // Every vertex used so far is below it.
        let unused = st.next;
        // The cursor's rank: the encoder needs it to choose, the decoder only when an edge is named
        // from the cursor (a Fenwick query saved on every other triangle).
        let rank_of = |st: &State, c: usize| st.open.ranks.rank(c) as i64;
        let cursor_rank = if want.is_some() { st.cursor.map(|c| rank_of(&st, c)) } else { None };
        let choice = want.and_then(|w| st.choose_edge(w, cursor_rank));
        let hctx = st.last_hit as usize;
        let is_hit = io.bit(&mut st.m.edge_hit[hctx], choice.is_some());
        let mut hit_slot = None;
        let tri = if is_hit {
            let EdgeChoice { rotation: wr, from_cursor: wfc, value: wval } = choice.unwrap_or_default();
            let from_cursor = match st.cursor {
                Some(c) if io.bit(&mut st.m.from_cursor[st.last_from_cursor as usize], wfc) => {
                    Some(cursor_rank.unwrap_or_else(|| rank_of(&st, c)))
                }
                _ => None,
            };
            let fc = from_cursor.is_some();
            // The edge's rank among the open edges, and (named from the newest) how many are newer.
            let (rank, newer) = if let Some(c) = from_cursor {
                let d = st.m.offset.code(io, wval as i32) as i64;
                (c + d, None)
            } else {
                let k = st.m.newer.code_unsigned(io, wval as u32) as i64;
                (st.open.count as i64 - 1 - k, Some(k as u32))
            };
            if rank < 0 || rank >= st.open.count as i64 {
                return Err(format!("triangle {t}: open edge {rank} of {}", st.open.count));
            }
            let far = newer.is_none_or(|k| k >= FAR);
            let slot = match newer {
                Some(k) => st.open.newest(k),
                None => st.open.ranks.select(rank as u32),
            };
            st.last_from_cursor = fc;
            if far {
                st.cursor = Some(slot);
            }
            hit_slot = Some(slot);
            // Rotation 0, 1 or 2 as two bits: "is 0", then "is 1".
            let r0 = io.bit(&mut st.m.rotation[0], wr == 0);
            let r = if r0 {
                0
            } else if io.bit(&mut st.m.rotation[1], wr == 1) {
                1
            } else {
                2
            };
            let [a, b] = st.open.edge[slot];
            let cands = match walk {
                NearWalk::Capped => Cands::Edge { a, b, limit },
                // The legacy budget counts every triangle's walk, so it is walked whether needed or not.
                NearWalk::Uncapped => {
                    let mut near = Near::EMPTY;
                    let looked = st.open.near(a, b, st.next, limit, &mut near);
                    looked_in_all += looked as u64;
                    if looked_in_all > budget {
                        return Err(format!(
                            "triangle {t}: this version-3/4 triangle block walks more than {LEGACY_WALK} open edges \
                             a triangle for its candidates (quadratic work); it is not read (re-encode from the \
                             source)"
                        ));
                    }
                    Cands::Found(near)
                }
            };
            let third = st
                .vertex(io, want.map(|w| w[(r + 2) % 3]), THIRD, cands, Some(a.max(b)))
                .map_err(|m| format!("triangle {t}: {m}"))?;
            let mut tri = [0u32; 3];
            tri[r] = a;
            tri[(r + 1) % 3] = b;
            tri[(r + 2) % 3] = third;
            for &v in &tri {
                st.touch(v);
            }
            tri
        } else {
            let mut tri = [0u32; 3];
            for j in 0..3 {
                let (kind, reference) = if j == 0 { (FIRST, None) } else { (LATER, Some(tri[j - 1])) };
                tri[j] = st
                    .vertex(io, want.map(|w| w[j]), kind, Cands::None, reference)
                    .map_err(|m| format!("triangle {t}: {m}"))?;
                st.touch(tri[j]);
            }
            tri
        };
        st.last_hit = is_hit;
        // Each edge closes the open edge it matches (the named one first), or opens its twin. An
        // edge at a vertex not used before this triangle (`unused` on) matches none.
        let mut closed = [false; 3];
        for (r, c) in closed.iter_mut().enumerate() {
            let e = [tri[r], tri[(r + 1) % 3]];
            let slot = match hit_slot {
                Some(s) if st.open.edge[s] == e && st.open.ranks.is_live(s) => Some(s),
                _ if e[0].max(e[1]) as u64 >= unused => None,
                _ => st.open.find(e),
            };
            if let Some(s) = slot {
                st.open.close(s);
                *c = true;
            }
        }
        for r in 0..3 {
            if !closed[r] {
                st.open.open([tri[(r + 1) % 3], tri[r]]);
            }
        }
        out.push(tri);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::entropy::rangecoder::{RangeDecoder, RangeEncoder};

    thread_local! {
        /// Nodes walked over the open edges' lists (this thread).
        pub(super) static STEPS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    }

    fn round_trip(tris: &[[u32; 3]], v: usize) -> usize {
        let mut enc = RangeEncoder::new();
        code_triangles(&mut enc, tris.len(), v, Some(tris), NearWalk::Capped).unwrap();
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        assert_eq!(code_triangles(&mut dec, tris.len(), v, None, NearWalk::Capped).unwrap(), tris);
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
        assert!(bytes * 8 < tris.len() * 3, "{} bits per triangle", bytes as f64 * 8.0 / tris.len() as f64);
    }

    #[test]
    fn rings_along_older_rings_are_cheap() {
        // A tube coded ring by ring: each ring's first triangles meet the previous ring's edges,
        // opened a whole ring earlier (far beyond any recent-edge window); the cursor follows them.
        // The vertices of a ring are numbered in a stride that makes no index the "next" one.
        let (around, rings) = (48u32, 20u32);
        let id = |ring: u32, k: u32| ring * around + (k * 7) % around;
        let mut tris = vec![];
        for j in 0..rings - 1 {
            for k in 0..around {
                let (a, b) = (id(j, k), id(j, (k + 1) % around));
                let (c, d) = (id(j + 1, (k + 1) % around), id(j + 1, k));
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            }
        }
        let bytes = round_trip(&tris, (around * rings) as usize);
        assert!(bytes * 8 < tris.len() * 5, "{} bits per triangle", bytes as f64 * 8.0 / tris.len() as f64);
    }

    #[test]
    fn recent_vertices_match_a_plain_list() {
        // The log against a `Vec` kept by definition (moved to the front at each use), on small and
        // large vertex ranges (mostly hits, mostly misses), across many compactions.
        for range in [3u64, 20, 33, 40, 1000] {
            let mut rnd = crate::test_rng::lcg(range);
            let mut recent = Recent::new(range as usize);
            let mut plain: Vec<u32> = Vec::new();
            for _ in 0..5000 {
                let v = rnd(range) as u32;
                recent.touch(v);
                if let Some(i) = plain.iter().position(|&x| x == v) {
                    plain.remove(i);
                }
                plain.insert(0, v);
                plain.truncate(VERTS);
                assert_eq!(recent.len(), plain.len());
                assert_eq!((0..recent.len()).map(|i| recent.get(i)).collect::<Vec<_>>(), plain);
                for w in 0..range.min(64) as u32 {
                    assert_eq!(recent.position(w), plain.iter().position(|&x| x == w), "vertex {w}");
                }
            }
        }
    }

    #[test]
    fn ranks_match_a_plain_list() {
        let mut rnd = crate::test_rng::lcg(99);
        let mut r = Ranks::default();
        let mut live: Vec<bool> = Vec::new();
        for _ in 0..6000 {
            if live.is_empty() || rnd(3) > 0 {
                r.push();
                live.push(true);
            } else {
                let slot = rnd(live.len() as u64) as usize;
                if live[slot] {
                    r.remove(slot);
                    live[slot] = false;
                }
            }
            let slot = rnd(live.len() as u64 + 1) as usize;
            assert_eq!(r.rank(slot) as usize, live[..slot].iter().filter(|&&x| x).count());
            let alive: Vec<usize> = (0..live.len()).filter(|&i| live[i]).collect();
            if !alive.is_empty() {
                let k = rnd(alive.len() as u64) as usize;
                assert_eq!(r.select(k as u32), alive[k]);
            }
        }
    }

    #[test]
    fn newest_matches_the_ranks() {
        let mut rnd = crate::test_rng::lcg(3);
        let mut open = Open::new(4, 0);
        for step in 0..2000 {
            // Mostly recent edges closed, sometimes old ones: both ends of the walk back are met.
            let len = open.edge.len();
            if len > 0 && rnd(2) == 0 {
                let back = if rnd(10) == 0 { rnd(len as u64) } else { rnd(8.min(len as u64)) } as usize;
                let slot = len - 1 - back;
                if open.ranks.is_live(slot) {
                    open.close(slot);
                }
            } else {
                open.open([rnd(4) as u32, rnd(4) as u32]);
            }
            for k in 0..open.count {
                assert_eq!(open.newest(k), open.ranks.select(open.count - 1 - k), "step {step}, k {k}");
            }
        }
    }

    #[test]
    fn crowded_vertices_cost_linear_work() {
        // Walking a crowded vertex's whole list on every triangle is quadratic: twice the
        // triangles, four times the steps. Linear work doubles, at a few hundred steps a triangle.
        let steps = |n| -> Vec<(&str, u64)> {
            crate::compute::synthetic::crowded_triangles(n)
                .into_iter()
                .map(|(name, tris, v)| {
                    let before = STEPS.with(|c| c.get());
                    round_trip(&tris, v);
                    (name, STEPS.with(|c| c.get()) - before)
                })
                .collect()
        };
        let n = 3000;
        for ((name, a), (_, b)) in steps(n).into_iter().zip(steps(2 * n)) {
            assert!(b < 5 * a / 2 && b < 400 * 2 * n as u64, "{name}: {a} steps for {n} triangles, {b} for {}", 2 * n);
        }
    }

    #[test]
    fn uncapped_walk_reads_old_blocks_and_refuses_quadratic_ones() {
        // On a mesh whose candidates lie among the newest edges, both walks are the same code.
        let (nx, ny) = (20u32, 20u32);
        let tris: Vec<[u32; 3]> = (0..ny - 1)
            .flat_map(|j| (0..nx - 1).flat_map(move |i| [[j * nx + i, j * nx + i + 1, (j + 1) * nx + i]]))
            .collect();
        let v = (nx * ny) as usize;
        let code = |walk| {
            let mut enc = RangeEncoder::new();
            code_triangles(&mut enc, tris.len(), v, Some(&tris), walk).unwrap();
            enc.finish()
        };
        let old = code(NearWalk::Uncapped);
        assert_eq!(old, code(NearWalk::Capped));
        assert_eq!(
            code_triangles(&mut RangeDecoder::new(&old), tris.len(), v, None, NearWalk::Uncapped).unwrap(),
            tris
        );
        // Repeated triangles walk every open edge at their ends: refused past the budget.
        let (_, rep, _) = crate::compute::synthetic::crowded_triangles(6000).pop().unwrap();
        let e = code_triangles(&mut RangeEncoder::new(), rep.len(), 4, Some(&rep), NearWalk::Uncapped).unwrap_err();
        assert!(e.contains("quadratic work"), "{e}");
    }

    #[test]
    fn find_matches_the_definition_at_heavy_vertices() {
        // Few vertices and many edges at once: every vertex passes `HEAVY` and is looked up in
        // the map; `find` must still give the newest live slot of the edge.
        let mut rnd = crate::test_rng::lcg(11);
        let mut open = Open::new(6, 0);
        for step in 0..4000 {
            let e = [rnd(6) as u32, rnd(6) as u32];
            let want = (0..open.edge.len()).rev().find(|&s| open.ranks.is_live(s) && open.edge[s] == e);
            assert_eq!(open.find(e), want, "step {step}, edge {e:?}");
            match want {
                Some(s) if rnd(4) == 0 => open.close(s),
                _ => open.open(e),
            }
        }
        assert!(open.heavy.iter().all(|&h| h), "every vertex went heavy: {:?}", open.heavy);
    }

    #[test]
    fn garbage_decodes_to_an_error_or_valid_indices() {
        let mut rnd = crate::test_rng::lcg(5);
        for len in 0..200usize {
            let data: Vec<u8> = (0..len).map(|_| rnd(256) as u8).collect();
            let v = 1 + len % 17;
            if let Ok(tris) = code_triangles(&mut RangeDecoder::new(&data), 300, v, None, NearWalk::Capped) {
                assert!(tris.iter().flatten().all(|&i| (i as usize) < v));
            }
        }
    }

    #[test]
    fn arbitrary_orders_and_degenerate_triangles() {
        let mut rnd = crate::test_rng::lcg(7);
        let tris: Vec<[u32; 3]> = (0..500).map(|_| std::array::from_fn(|_| rnd(97) as u32)).collect();
        round_trip(&tris, 97);
        round_trip(&[[0, 0, 0], [1, 1, 0], [0, 1, 1]], 2);
        round_trip(&[], 5);
    }

    #[test]
    fn bad_indices_are_errors() {
        let mut enc = RangeEncoder::new();
        code_triangles(&mut enc, 1, 10, Some(&[[0, 5, 9]]), NearWalk::Capped).unwrap();
        let bytes = enc.finish();
        assert!(code_triangles(&mut RangeDecoder::new(&bytes), 1, 5, None, NearWalk::Capped).is_err());
    }
}
