//! The mesh's vertex adjacency (compressed sparse rows), its welded form for seam copies, and the
//! parallelograms the key-frame predictors read: all derived from the triangle list alone.

/// Vertex adjacency from the triangle list (compressed sparse rows), used by spatial predictors.
#[derive(Clone, Debug, Default)]
pub struct Adjacency {
    start: Vec<u32>,
    /// Per vertex, the end of its neighbours below it (rows are sorted, so they come first).
    below: Vec<u32>,
    list: Vec<u32>,
    /// Per vertex, the same row in fixed-size slots (see [`Slots`]).
    slots: Vec<Slots>,
    /// Per vertex `v`, its parallelograms (`par_start[v]..par_start[v + 1]` in `par`; empty in a
    /// welded adjacency): see [`Adjacency::parallelograms`].
    par_start: Vec<u32>,
    par: Vec<[u32; 3]>,
}

/// `(row, item)` pairs that can be visited more than once: [`csr`] counts, then fills.
trait Pairs<T> {
    fn each(&self, f: impl FnMut(usize, T));
}

/// Compressed rows of `n` rows from `(row, item)` pairs by a counting sort: `(start, items)` with
/// row `r` at `items[start[r]..start[r + 1]]`, in the order the pairs come.
fn csr<T: Copy + Default>(n: usize, pairs: &impl Pairs<T>) -> (Vec<u32>, Vec<T>) {
    let mut start = vec![0u32; n + 1];
    pairs.each(|r, _| start[r + 1] += 1);
    for r in 0..n {
        start[r + 1] += start[r];
    }
    let mut fill = start.clone();
    let mut items = vec![T::default(); start[n] as usize];
    pairs.each(|r, x| {
        items[fill[r] as usize] = x;
        fill[r] += 1;
    });
    (start, items)
}

/// Both directions of every edge of every triangle, except loops and out-of-range indices.
struct TrianglePairs<'a> {
    n: usize,
    triangles: &'a [[u32; 3]],
}

impl Pairs<u32> for TrianglePairs<'_> {
    fn each(&self, mut f: impl FnMut(usize, u32)) {
        for t in self.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                if a != b && (a as usize) < self.n && (b as usize) < self.n {
                    f(a as usize, b);
                    f(b as usize, a);
                }
            }
        }
    }
}

/// Every edge `{p, q}`, `p < q`, of every proper triangle (three distinct corners, all in range),
/// with the triangle's third corner: `[q, third]` in row `p`.
struct EdgePairs<'a> {
    n: usize,
    triangles: &'a [[u32; 3]],
}

impl Pairs<[u32; 2]> for EdgePairs<'_> {
    fn each(&self, mut f: impl FnMut(usize, [u32; 2])) {
        for t in self.triangles {
            if proper(t, self.n) {
                for e in 0..3 {
                    let (x, y, z) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                    f(x.min(y) as usize, [x.max(y), z]);
                }
            }
        }
    }
}

/// Whether `t` has three distinct corners, all below `n`.
fn proper(t: &[u32; 3], n: usize) -> bool {
    t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && t.iter().all(|&x| (x as usize) < n)
}

/// The pairs of a clonable iterator.
struct IterPairs<I>(I);

impl<T, I: Iterator<Item = (usize, T)> + Clone> Pairs<T> for IterPairs<I> {
    fn each(&self, mut f: impl FnMut(usize, T)) {
        for (v, nb) in self.0.clone() {
            f(v, nb);
        }
    }
}

/// Most parallelograms kept per vertex (the first in sorted order). Part of the format.
pub const MAX_PARALLELOGRAMS: usize = 8;

/// Rows of edges up to this long are searched whole when finding parallelograms.
const SHORT_ROW: usize = 16;

/// The parallelograms across the edge `{p, q}`, `p < q`: `thirds` are the third corners of its
/// triangles, ascending, each once. Each `v > q` among them gets `[p, q, c]` for the `c < v` (a
/// prefix), at most the first `MAX_PARALLELOGRAMS` (no later one could be kept).
fn edge_parallelograms(found: &mut Vec<(u32, [u32; 3])>, p: u32, q: u32, thirds: &[u32]) {
    for (i, &v) in thirds.iter().enumerate().filter(|&(_, &v)| v > q) {
        for &c in &thirds[..i.min(MAX_PARALLELOGRAMS)] {
            found.push((v, [p, q, c]));
        }
    }
}

/// Per vertex, its parallelograms (see [`Adjacency::parallelograms`]) in compressed rows, found
/// through the triangles' edges grouped by their lower end (counting sorts, [`csr`], no hashing):
/// the result depends only on the triangle list.
fn parallelograms(n: usize, triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<[u32; 3]>) {
    let (es, mut el) = csr(n, &EdgePairs { n, triangles });
    // A triangle whose third corner `v` is its largest is `(v, p, q)` seen from its edge `{p, q}`;
    // the other triangles on that edge, `(p, q, c)` with `c < v`, are in the same row. A short row
    // is searched whole for them. A long one (a fan's centre, an edge shared by many triangles) is
    // sorted first, so that each edge's triangles are side by side with their third corners
    // ascending: the `c < v` are a prefix of them, and only its first `MAX_PARALLELOGRAMS` distinct
    // ones can be kept (any later one sorts after them), so the work stays near-linear in the row.
    let mut found: Vec<(u32, [u32; 3])> = Vec::new();
    let mut thirds: Vec<u32> = Vec::new();
    for p in 0..n {
        let row = &mut el[es[p] as usize..es[p + 1] as usize];
        if row.len() <= SHORT_ROW {
            for &[q, v] in &*row {
                if v > q {
                    for &[q2, c] in &*row {
                        if q2 == q && c < v {
                            found.push((v, [p as u32, q, c]));
                        }
                    }
                }
            }
            continue;
        }
        row.sort_unstable();
        for run in row.chunk_by(|x, y| x[0] == y[0]) {
            // Each third corner once (repeated triangles repeat them, and the same `v` finds the
            // same parallelograms).
            thirds.clear();
            thirds.extend(run.iter().map(|&[_, c]| c));
            thirds.dedup();
            edge_parallelograms(&mut found, p as u32, run[0][0], &thirds);
        }
    }
    let (fs, mut fl) = csr(n, &IterPairs(found.iter().map(|&(v, abc)| (v as usize, abc))));
    let mut out_start = vec![0u32; n + 1];
    let mut w = 0usize;
    for v in 0..n {
        let (a, b) = (fs[v] as usize, fs[v + 1] as usize);
        let row = &mut fl[a..b];
        row.sort_unstable();
        let start = w;
        for i in a..b {
            if (i == a || fl[i] != fl[i - 1]) && w - start < MAX_PARALLELOGRAMS {
                fl[w] = fl[i];
                w += 1;
            }
        }
        out_start[v + 1] = w as u32;
    }
    fl.truncate(w);
    (out_start, fl)
}

/// A vertex's neighbours in fixed-size slots, for loops whose trip count does not depend on the
/// vertex (a varying count costs a mispredicted loop exit per vertex): `earlier` holds its
/// neighbours below it, `all` all of them, ascending, each padded with the vertex count `n` (an
/// index a caller keeps as a zero entry). Rows longer than the slots are marked by `fits == false`
/// and must be read with [`Adjacency::row`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Slots {
    pub earlier: [u32; Slots::EARLIER],
    pub all: [u32; Slots::ALL],
    pub fits: bool,
    /// When it fits: how many neighbours are below the vertex, and how many there are.
    pub below: u8,
    pub len: u8,
}

impl Slots {
    pub const EARLIER: usize = 4;
    pub const ALL: usize = 8;

    /// The slots of `row` (ascending; its first `below` entries are below its vertex), padded with
    /// `pad`; all padding, and `fits == false`, where it is too long.
    fn of(row: &[u32], below: usize, pad: u32) -> Slots {
        let fits = below <= Self::EARLIER && row.len() <= Self::ALL;
        let (e, l) = if fits { (below, row.len()) } else { (0, 0) };
        Slots {
            earlier: std::array::from_fn(|i| if i < e { row[i] } else { pad }),
            all: std::array::from_fn(|i| if i < l { row[i] } else { pad }),
            fits,
            below: e as u8,
            len: l as u8,
        }
    }
}

impl Adjacency {
    pub fn new(vertex_count: usize, triangles: &[[u32; 3]]) -> Self {
        let n = vertex_count;
        if triangles.iter().all(|t| proper(t, n)) {
            return Adjacency::from_proper(n, triangles);
        }
        let mut adj = Adjacency::from_pairs(n, TrianglePairs { n, triangles });
        (adj.par_start, adj.par) = parallelograms(n, triangles);
        adj
    }

    /// [`Adjacency::new`] of a triangle list whose triangles are all proper (three distinct corners,
    /// all below `n`: every mesh a decoder reads, in practice), in one pass over the triangles'
    /// edges grouped by their lower end, with no comparison sort. Row `p`'s edges `[q, third]` come
    /// in ascending `q`, in runs of one `q` each: the distinct `q`s are `p`'s neighbours above it,
    /// in order, and `p` is a neighbour below each `q` (the rows are visited in ascending order, so
    /// these arrive sorted too, and all of row `p`'s are there when it is visited). A run's third
    /// corners are its edge's triangles: each `v > q` among them has the parallelograms `[p, q, c]`
    /// of the `c < v`. For each `v` they are found in ascending `[p, q, c]` order, each once, so
    /// they need no sort either. Same result as the general path (tested).
    fn from_proper(n: usize, triangles: &[[u32; 3]]) -> Adjacency {
        // Each edge `{p, q}`, `p < q`, of each triangle with its third corner: grouped by `q`
        // (counting sort), then dealt out to rows by `p` in ascending `q`, so each row is sorted by
        // `q`. Both counts: `lo` by lower end, `hi` by upper end (also the room for the neighbours
        // below each vertex, duplicates included).
        let mut lo = vec![0u32; n + 1];
        let mut hi = vec![0u32; n + 1];
        for t in triangles {
            for e in 0..3 {
                let (x, y) = (t[e], t[(e + 1) % 3]);
                lo[x.min(y) as usize + 1] += 1;
                hi[x.max(y) as usize + 1] += 1;
            }
        }
        for r in 0..n {
            lo[r + 1] += lo[r];
            hi[r + 1] += hi[r];
        }
        let total = lo[n] as usize;
        let mut fill = hi.clone();
        let mut by_hi = vec![[0u32; 2]; total];
        for t in triangles {
            for e in 0..3 {
                let (x, y, z) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                let f = &mut fill[x.max(y) as usize];
                by_hi[*f as usize] = [x.min(y), z];
                *f += 1;
            }
        }
        fill.copy_from_slice(&lo);
        let mut by_lo = vec![[0u32; 2]; total];
        for q in 0..n {
            for &[p, z] in &by_hi[hi[q] as usize..hi[q + 1] as usize] {
                let f = &mut fill[p as usize];
                by_lo[*f as usize] = [q as u32, z];
                *f += 1;
            }
        }
        drop(fill);
        drop(by_hi);
        let mut lower = vec![0u32; total];
        let mut lower_len = vec![0u32; n];
        let pad = n as u32;
        let mut start = vec![0u32; n + 1];
        let mut below = vec![0u32; n];
        // Room for a closed mesh's rows (each edge twice, and on two triangles); an open one grows it.
        let mut list = Vec::with_capacity(total);
        let mut slots = Vec::with_capacity(n);
        // About one per triangle in a closed mesh.
        let mut found: Vec<(u32, [u32; 3])> = Vec::with_capacity(triangles.len());
        let mut thirds: Vec<u32> = Vec::new();
        for p in 0..n {
            // Row `p`: its neighbours below it (complete: they come from the rows before it), then
            // those above it, from its own edges.
            let e = lower_len[p] as usize;
            let row_start = list.len();
            list.extend_from_slice(&lower[hi[p] as usize..][..e]);
            for run in by_lo[lo[p] as usize..lo[p + 1] as usize].chunk_by(|x, y| x[0] == y[0]) {
                let q = run[0][0];
                list.push(q);
                let qi = q as usize;
                lower[hi[qi] as usize + lower_len[qi] as usize] = p as u32;
                lower_len[qi] += 1;
                // The edge's triangles' third corners, each once (repeated triangles repeat them):
                // see `edge_parallelograms`, spelled out for the usual two.
                match *run {
                    [_] => {}
                    [[_, x], [_, y]] => {
                        let (c, v) = (x.min(y), x.max(y));
                        if v > q && c != v {
                            found.push((v, [p as u32, q, c]));
                        }
                    }
                    _ => {
                        thirds.clear();
                        thirds.extend(run.iter().map(|&[_, z]| z));
                        thirds.sort_unstable();
                        thirds.dedup();
                        edge_parallelograms(&mut found, p as u32, q, &thirds);
                    }
                }
            }
            slots.push(Slots::of(&list[row_start..], e, pad));
            below[p] = (row_start + e) as u32;
            start[p + 1] = list.len() as u32;
        }
        list.shrink_to_fit();
        drop((by_lo, lower, lower_len));
        let (fs, mut fl) = csr(n, &IterPairs(found.iter().map(|&(v, abc)| (v as usize, abc))));
        let mut par_start = vec![0u32; n + 1];
        let mut w = 0usize;
        for v in 0..n {
            let (a, b) = (fs[v] as usize, fs[v + 1] as usize);
            for i in a..b.min(a + MAX_PARALLELOGRAMS) {
                fl[w] = fl[i];
                w += 1;
            }
            par_start[v + 1] = w as u32;
        }
        fl.truncate(w);
        Adjacency { start, below, list, slots, par_start, par: fl }
    }

    /// The parallelograms that predict `v` from vertices before it: each `[a, b, c]` has
    /// `a, b, c < v`, `(v, a, b)` a triangle and `(a, b, c)` a triangle across the edge `ab`
    /// (so `a + b - c` continues the surface to `v`); sorted, at most [`MAX_PARALLELOGRAMS`].
    pub fn parallelograms(&self, v: usize) -> &[[u32; 3]] {
        match (self.par_start.get(v), self.par_start.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.par[a as usize..b as usize],
            _ => &[],
        }
    }

    /// The adjacency of the mesh with the copies of each vertex welded: `rep[v]` is the first copy of
    /// `v` (`u32::MAX` or `v` itself: none). The row of a first copy holds the first copies of the
    /// neighbours of all its copies; the rows of the other copies are empty.
    pub fn welded(&self, rep: &[u32]) -> Adjacency {
        let n = self.start.len() - 1;
        let first = move |x: usize| match rep.get(x) {
            Some(&r) if (r as usize) < x => r as usize,
            _ => x,
        };
        let pairs = (0..n)
            .flat_map(move |c| self.neighbours(c).iter().map(move |&nb| (first(c), first(nb as usize) as u32)))
            .filter(|&(r, f)| f as usize != r);
        Adjacency::from_pairs(n, IterPairs(pairs))
    }

    /// The rows of `n` vertices from `(vertex, neighbour)` pairs (iterated twice, every index below
    /// `n`), each sorted and deduplicated, so that the result is independent of the pairs' order.
    /// No comparison sort: the pairs are grouped by neighbour (a counting sort), then dealt out to
    /// their vertices' rows in neighbour order, so each row fills in ascending order and its
    /// duplicates arrive side by side.
    fn from_pairs(n: usize, pairs: impl Pairs<u32>) -> Adjacency {
        // Counts by vertex (each row's room, duplicates included) and by neighbour.
        let mut room = vec![0u32; n + 1];
        let mut by_nb = vec![0u32; n + 1];
        pairs.each(|v, nb| {
            room[v + 1] += 1;
            by_nb[nb as usize + 1] += 1;
        });
        for r in 0..n {
            room[r + 1] += room[r];
            by_nb[r + 1] += by_nb[r];
        }
        let total = room[n] as usize;
        // The vertices of each neighbour.
        let mut fill = by_nb.clone();
        let mut of_nb = vec![0u32; total];
        pairs.each(|v, nb| {
            let f = &mut fill[nb as usize];
            of_nb[*f as usize] = v as u32;
            *f += 1;
        });
        drop(fill);
        // Dealt out in neighbour order. A duplicate is written over by the next entry (branch-free:
        // half the entries of a closed mesh are duplicates, in no predictable pattern).
        let mut list = vec![0u32; total];
        let mut len = vec![0u32; n];
        let mut below = vec![0u32; n];
        for nb in 0..n {
            for &v in &of_nb[by_nb[nb] as usize..by_nb[nb + 1] as usize] {
                let v = v as usize;
                let (base, l) = (room[v] as usize, len[v] as usize);
                let fresh = l == 0 || list[base + l - 1] != nb as u32;
                list[base + l] = nb as u32;
                len[v] += fresh as u32;
                below[v] += (fresh && nb < v) as u32;
            }
        }
        drop(of_nb);
        // Packed, and copied into the slots.
        let pad = n as u32;
        let mut start = vec![0u32; n + 1];
        let mut slots = Vec::with_capacity(n);
        let mut w = 0usize;
        for v in 0..n {
            let (a, l, e) = (room[v] as usize, len[v] as usize, below[v] as usize);
            list.copy_within(a..a + l, w);
            slots.push(Slots::of(&list[w..w + l], e, pad));
            below[v] = (w + e) as u32;
            w += l;
            start[v + 1] = w as u32;
        }
        list.truncate(w);
        list.shrink_to_fit();
        Adjacency { start, below, list, slots, par_start: Vec::new(), par: Vec::new() }
    }

    /// The row of `v` in fixed-size slots.
    #[inline]
    pub fn slots(&self, v: usize) -> &Slots {
        &self.slots[v]
    }

    /// Neighbours of `v` with a smaller index (those a decoder going in index order already has),
    /// ascending.
    #[inline]
    #[cfg(test)]
    pub fn earlier(&self, v: usize) -> &[u32] {
        &self.list[self.start[v] as usize..self.below[v] as usize]
    }

    /// Neighbours of `v`, ascending, and how many of them come before `v` (`earlier(v)` is that
    /// prefix).
    #[inline]
    pub fn row(&self, v: usize) -> (&[u32], usize) {
        let (s, b) = (self.start[v] as usize, self.below[v] as usize);
        (&self.list[s..self.start[v + 1] as usize], b - s)
    }

    /// Neighbours of `v`, ascending.
    pub fn neighbours(&self, v: usize) -> &[u32] {
        &self.list[self.start[v] as usize..self.start[v + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random triangle lists over `n` vertices, with repeated, degenerate and out-of-range corners.
    fn random_triangles(seed: u64, n: u32, count: usize) -> Vec<[u32; 3]> {
        let mut lcg = crate::test_rng::lcg(seed);
        let mut rnd = move |m: u32| lcg(m as u64) as u32;
        (0..count)
            .map(|_| {
                let a = rnd(n);
                // Mostly near each other, so that edges are shared (and sometimes by 3+ triangles).
                let mut near = || if rnd(50) == 0 { rnd(n + 2) } else { (a + rnd(5)) % n };
                [a, near(), near()]
            })
            .collect()
    }

    #[test]
    fn rows_and_parallelograms_match_their_definitions() {
        use std::collections::BTreeSet;
        let mut found = 0;
        // A double-sided fan around vertex 0, so that its rows are long; and 40 triangles on the
        // edge {0, 1} (with repeats), so that one edge has more parallelograms than are kept.
        let fan: Vec<[u32; 3]> = (1..60).map(|i| [0, i, i + 1]).chain((1..60).map(|i| [0, i + 1, i])).collect();
        let book: Vec<[u32; 3]> = (0..40).map(|i| [0, 1, 2 + (i * 7) % 23]).collect();
        // Each random mesh twice: as drawn, and with only its proper triangles (three distinct
        // corners in range), which `Adjacency::new` builds another way.
        let cases =
            [(1, 12, 40), (2, 50, 300), (3, 200, 900), (4, 7, 200), (5, 1, 3), (6, 30, 0), (0, 61, 0), (0, 25, 1)];
        let mut paths = [0; 2];
        for (seed, n, count, only_proper) in cases.into_iter().flat_map(|(s, n, c)| [(s, n, c, false), (s, n, c, true)])
        {
            let mut tris = match (seed, count) {
                (0, 0) => fan.clone(),
                (0, _) => book.clone(),
                _ => random_triangles(seed, n, count),
            };
            if only_proper {
                tris.retain(|t| proper(t, n as usize));
            }
            paths[tris.iter().all(|t| proper(t, n as usize)) as usize] += 1;
            let n = n as usize;
            let adj = Adjacency::new(n, &tris);
            let ok = |x: u32| (x as usize) < n;
            let mut rows = vec![BTreeSet::new(); n];
            for t in &tris {
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    if a != b && ok(a) && ok(b) {
                        rows[a as usize].insert(b);
                        rows[b as usize].insert(a);
                    }
                }
            }
            let proper: Vec<[u32; 3]> = tris
                .iter()
                .copied()
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && t.iter().all(|&x| ok(x)))
                .collect();
            for v in 0..n {
                let want: Vec<u32> = rows[v].iter().copied().collect();
                let (row, below) = adj.row(v);
                assert_eq!(row, &want[..], "seed {seed} vertex {v}");
                assert_eq!(below, want.iter().filter(|&&x| (x as usize) < v).count());
                // Parallelograms: triangles (v, a, b) with v largest, and (a, b, c) across ab, c < v.
                let mut par = BTreeSet::new();
                for t in proper.iter().filter(|t| t.iter().all(|&x| x as usize <= v) && t.contains(&(v as u32))) {
                    let (a, b) = {
                        let o: Vec<u32> = t.iter().copied().filter(|&x| x as usize != v).collect();
                        (o[0].min(o[1]), o[0].max(o[1]))
                    };
                    for u in &proper {
                        let c = u[0] ^ u[1] ^ u[2] ^ a ^ b;
                        if u.contains(&a) && u.contains(&b) && (c as usize) < v {
                            par.insert([a, b, c]);
                        }
                    }
                }
                found += par.len();
                let want: Vec<[u32; 3]> = par.into_iter().take(MAX_PARALLELOGRAMS).collect();
                assert_eq!(adj.parallelograms(v), &want[..], "seed {seed} vertex {v}");
            }
        }
        assert!(found > 1000, "{found} parallelograms: the meshes share too few edges to test");
        assert!(paths[0] >= 4 && paths[1] >= 8, "meshes by path (general, proper): {paths:?}");
    }

    #[test]
    fn welding_joins_the_neighbourhoods_of_copies() {
        // Two triangles that share the edge 1-2 in space, but the second uses copies 3 (of 1) and
        // 4 (of 2): a seam.
        let adj = Adjacency::new(6, &[[0, 1, 2], [3, 5, 4]]);
        assert_eq!(adj.neighbours(1), &[0, 2]);
        assert_eq!(adj.earlier(5), &[3, 4]);
        let rep = [u32::MAX, u32::MAX, u32::MAX, 1, 2, u32::MAX];
        let w = adj.welded(&rep);
        assert_eq!(w.neighbours(0), &[1, 2]);
        assert_eq!(w.neighbours(1), &[0, 2, 5]);
        assert_eq!(w.neighbours(2), &[0, 1, 5]);
        assert!(w.neighbours(3).is_empty() && w.neighbours(4).is_empty());
        assert_eq!(w.neighbours(5), &[1, 2]);
        assert_eq!(w.earlier(5), &[1, 2]);
        assert_eq!(w.earlier(2), &[0, 1]);
        // No copies: the same rows.
        let same = adj.welded(&[u32::MAX; 6]);
        for v in 0..6 {
            assert_eq!(same.neighbours(v), adj.neighbours(v));
            assert_eq!(same.earlier(v), adj.earlier(v));
        }
    }

    #[test]
    fn slots_hold_the_rows_padded_with_n() {
        // A fan: vertex 0 has 10 neighbours (too many for the slots), the others 2 or 3.
        let n = 11;
        let tris: Vec<[u32; 3]> = (1..n as u32 - 1).map(|i| [0, i, i + 1]).collect();
        let adj = Adjacency::new(n, &tris);
        let pad = n as u32;
        for v in 0..n {
            let (row, below) = adj.row(v);
            let s = adj.slots(v);
            assert_eq!(s.fits, below <= Slots::EARLIER && row.len() <= Slots::ALL, "vertex {v}");
            if s.fits {
                assert_eq!((s.below as usize, s.len as usize), (below, row.len()));
                assert_eq!(&s.earlier[..below], &row[..below]);
                assert!(s.earlier[below..].iter().all(|&x| x == pad));
                assert_eq!(&s.all[..row.len()], row);
                assert!(s.all[row.len()..].iter().all(|&x| x == pad));
            }
        }
        assert!(!adj.slots(0).fits);
        assert_eq!(adj.slots(5).earlier, [0, 4, pad, pad]);
    }

    #[test]
    fn parallelograms_continue_across_edges() {
        // Two quads in a strip, (0 1 2 3) and (2 3 4 5), plus a degenerate triangle.
        let tris = [[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5], [5, 5, 1]];
        let adj = Adjacency::new(6, &tris);
        assert!(adj.parallelograms(0).is_empty() && adj.parallelograms(2).is_empty());
        // 3 closes (2, 1, 3) across {1, 2} from (0, 1, 2).
        assert_eq!(adj.parallelograms(3), &[[1, 2, 0]]);
        // 4 closes (2, 3, 4) across {2, 3} from (2, 1, 3); 5 closes (4, 3, 5) across {3, 4}.
        assert_eq!(adj.parallelograms(4), &[[2, 3, 1]]);
        assert_eq!(adj.parallelograms(5), &[[3, 4, 2]]);
        // A welded adjacency has none.
        assert!(adj.welded(&[u32::MAX; 6]).parallelograms(5).is_empty());
    }
}
