// Stage octree_check: predict every vertex of a level from its cell's quantized corner vectors
// (exact integer trilinear interpolation) and test the guarantee's predicate; a cell with any failing
// vertex is marked to split. CPU twin: src/kernels/octree_check.rs. One thread per vertex slot.

struct Params {
    r2: u32,
    slots: u32,
    pad0: u32,
    pad1: u32,
}

@group(0) @binding(0) var<storage, read> prev: array<i32>;
@group(0) @binding(1) var<storage, read> orig: array<i32>;
@group(0) @binding(2) var<storage, read> order: array<u32>;
@group(0) @binding(3) var<storage, read> cells: array<Cell>;
@group(0) @binding(4) var<storage, read> slot_cell: array<u32>;
// 8 corners x 3 axes per cell, lattice units, corner k = x | y<<1 | z<<2.
@group(0) @binding(5) var<storage, read> vectors: array<i32>;
@group(0) @binding(6) var<uniform> params: Params;
@group(0) @binding(7) var<storage, read_write> pred: array<i32>;
@group(0) @binding(8) var<storage, read_write> cell_fail: array<atomic<u32>>;

const WORKGROUP: u32 = 64u;

fn corner(c: u32, k: u32, a: u32) -> i32 {
    return vectors[c * 24u + k * 3u + a];
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let s = gid.x + gid.y * nwg.x * WORKGROUP;
    if (s >= params.slots) {
        return;
    }
    let c = slot_cell[s];
    let cell = cells[c];
    let vi = order[s];
    let p = vec3<i32>(prev[vi * 3u], prev[vi * 3u + 1u], prev[vi * 3u + 2u]);
    let o = vec3<i32>(orig[vi * 3u], orig[vi * 3u + 1u], orig[vi * 3u + 2u]);
    let u = local_coords(p, cell);
    var m = vec3<i32>(0);
    for (var a = 0u; a < 3u; a++) {
        let e00 = lerp_i(corner(c, 0u, a), corner(c, 1u, a), u.x);
        let e10 = lerp_i(corner(c, 2u, a), corner(c, 3u, a), u.x);
        let e01 = lerp_i(corner(c, 4u, a), corner(c, 5u, a), u.x);
        let e11 = lerp_i(corner(c, 6u, a), corner(c, 7u, a), u.x);
        let f0 = lerp_i(e00, e10, u.y);
        let f1 = lerp_i(e01, e11, u.y);
        m[a] = lerp_i(f0, f1, u.z);
    }
    let q = p + m;
    pred[s * 3u] = q.x;
    pred[s * 3u + 1u] = q.y;
    pred[s * 3u + 2u] = q.z;
    if (!within(q, o, params.r2)) {
        atomicOr(&cell_fail[c], 1u);
    }
}
