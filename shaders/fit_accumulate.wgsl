// Stage fit_accumulate: the normal equations of every cell's least-squares corner-vector fit.
// CPU twin: src/kernels/fit_accumulate.rs. One workgroup per chunk (a run of at most CHUNK vertices
// of one cell); thread t accumulates sum t of 64 exactly, as a 64-bit integer in two u32 words:
// t < 36: A[j][k] = sum w_j w_k (upper triangle, row-major); t < 60: b[k][a] = sum w_k d_a;
// t < 63: sum d_a; t = 63: the count.

struct Chunk {
    cell: u32,
    start: u32,
    len: u32,
    pad: u32,
}

@group(0) @binding(0) var<storage, read> prev: array<i32>;
@group(0) @binding(1) var<storage, read> orig: array<i32>;
@group(0) @binding(2) var<storage, read> order: array<u32>;
@group(0) @binding(3) var<storage, read> cells: array<Cell>;
@group(0) @binding(4) var<storage, read> chunks: array<Chunk>;
@group(0) @binding(5) var<storage, read_write> sums: array<vec2<u32>>;

const WORKGROUP: u32 = 64u;
const D_CLAMP: i32 = 32767;

fn weight16(k: u32, u: vec3<i32>) -> u32 {
    var p = 1u;
    for (var a = 0u; a < 3u; a++) {
        var f = FRAC_ONE - u[a];
        if (((k >> a) & 1u) == 1u) {
            f = u[a];
        }
        p = p * u32(f);
    }
    return min(p >> 8u, 65535u);
}

fn add64(acc: vec2<u32>, lo: u32, hi: u32) -> vec2<u32> {
    let l = acc.x + lo;
    let carry = select(0u, 1u, l < acc.x);
    return vec2<u32>(l, acc.y + hi + carry);
}

fn add_signed(acc: vec2<u32>, x: i32) -> vec2<u32> {
    return add64(acc, bitcast<u32>(x), select(0u, 0xffffffffu, x < 0));
}

@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) t: u32,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let chunk_index = wg.x + wg.y * nwg.x;
    if (chunk_index >= arrayLength(&chunks)) {
        return;
    }
    let ch = chunks[chunk_index];
    let cell = cells[ch.cell];
    // Which sum this thread owns.
    var j = 0u;
    var k = 0u;
    if (t < 36u) {
        var idx = t;
        while (idx >= 8u - j) {
            idx -= 8u - j;
            j += 1u;
        }
        k = j + idx;
    }
    var acc = vec2<u32>(0u, 0u);
    for (var i = 0u; i < ch.len; i++) {
        let vi = order[ch.start + i];
        let p = vec3<i32>(prev[vi * 3u], prev[vi * 3u + 1u], prev[vi * 3u + 2u]);
        let o = vec3<i32>(orig[vi * 3u], orig[vi * 3u + 1u], orig[vi * 3u + 2u]);
        let u = local_coords(p, cell);
        let d = clamp(o - p, vec3<i32>(-D_CLAMP), vec3<i32>(D_CLAMP));
        if (t < 36u) {
            acc = add64(acc, weight16(j, u) * weight16(k, u), 0u);
        } else if (t < 60u) {
            let kk = (t - 36u) / 3u;
            let a = (t - 36u) % 3u;
            acc = add_signed(acc, i32(weight16(kk, u)) * d[a]);
        } else if (t < 63u) {
            acc = add_signed(acc, d[t - 60u]);
        } else {
            acc = add64(acc, 1u, 0u);
        }
    }
    sums[chunk_index * WORKGROUP + t] = acc;
}
