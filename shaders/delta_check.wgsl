// Stage delta_check: the delta coder's per-vertex check of every candidate bit depth q in 0..32 at
// once; bit q of the result is set when some vertex misses the bound at depth q.
// CPU twin: src/kernels/delta_check.rs. One thread per vertex.

struct Params {
    min: vec4<i32>,
    range: vec4<u32>,
    r2: u32,
    n: u32,
    pad0: u32,
    pad1: u32,
}

@group(0) @binding(0) var<storage, read> prev: array<i32>;
@group(0) @binding(1) var<storage, read> orig: array<i32>;
@group(0) @binding(2) var<uniform> params: Params;
@group(0) @binding(3) var<storage, read_write> fail: atomic<u32>;

const WORKGROUP: u32 = 64u;

// `delta_step`: max(1, ceil(range / 2^q)), computed without 64-bit integers.
fn delta_step(range: u32, q: u32) -> u32 {
    if (q >= 32u) {
        return 1u;
    }
    let s = (range >> q) + select(0u, 1u, (range & ((1u << q) - 1u)) != 0u);
    return max(s, 1u);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = gid.x + gid.y * nwg.x * WORKGROUP;
    if (v >= params.n) {
        return;
    }
    let p = vec3<i32>(prev[v * 3u], prev[v * 3u + 1u], prev[v * 3u + 2u]);
    let o = vec3<i32>(orig[v * 3u], orig[v * 3u + 1u], orig[v * 3u + 2u]);
    var mask = 0u;
    for (var q = 0u; q < 32u; q++) {
        var rec = vec3<i32>(0);
        for (var a = 0u; a < 3u; a++) {
            let step = delta_step(params.range[a], q);
            let off = bitcast<u32>((o[a] - p[a]) - params.min[a]);
            let x = (off + step / 2u) / step;
            rec[a] = p[a] + params.min[a] + bitcast<i32>(x * step);
        }
        if (!within(rec, o, params.r2)) {
            mask |= 1u << q;
        }
    }
    if (mask != 0u) {
        atomicOr(&fail, mask);
    }
}
