//! glTF / GLB input: a small skinned, morphing, hierarchically animated file is built here, baked by
//! `hymesh::gltf`, and compared with an evaluation written out by hand from the known bones and
//! keys; then the seam merge, the error messages, the buffer sources and the command line.

#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

// ---------------------------------------------------------------------------------------------
// Building the file.

/// Binary buffer plus the buffer views and accessors that describe it.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn view(&mut self, data: &[u8], stride: Option<usize>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn f32s(&mut self, data: &[f32], ty: &str, minmax: bool) -> usize {
        let n = components(ty);
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let mut a = json!({"bufferView": view, "componentType": 5126, "count": data.len() / n, "type": ty});
        if minmax {
            let col = |c: usize| data.iter().skip(c).step_by(n).copied();
            a["min"] = json!((0..n).map(|c| col(c).fold(f32::INFINITY, f32::min)).collect::<Vec<_>>());
            a["max"] = json!((0..n).map(|c| col(c).fold(f32::NEG_INFINITY, f32::max)).collect::<Vec<_>>());
        }
        self.accessor(a)
    }

    fn u16s(&mut self, data: &[u16], ty: &str) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        self.accessor(
            json!({"bufferView": view, "componentType": 5123, "count": data.len() / components(ty), "type": ty}),
        )
    }

    fn u8s(&mut self, data: &[u8], ty: &str) -> usize {
        let view = self.view(data, None);
        self.accessor(
            json!({"bufferView": view, "componentType": 5121, "count": data.len() / components(ty), "type": ty}),
        )
    }
}

fn components(ty: &str) -> usize {
    match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => unreachable!(),
    }
}

/// `[x, y, z, w]` of a rotation by `deg` degrees about `axis`.
fn quat(axis: [f64; 3], deg: f64) -> [f32; 4] {
    let h = deg.to_radians() / 2.0;
    [(axis[0] * h.sin()) as f32, (axis[1] * h.sin()) as f32, (axis[2] * h.sin()) as f32, h.cos() as f32]
}

const Z: [f64; 3] = [0.0, 0.0, 1.0];
const X: [f64; 3] = [1.0, 0.0, 0.0];

/// The strip's rest positions: two columns (x = 0, 1), three rows (y = 0, 1, 2); vertex 6 repeats
/// vertex 2 with another UV and normal (a seam), vertex 7 sits on vertex 3 with other weights.
const STRIP: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 2.0, 0.0],
    [1.0, 2.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
];
/// Weight of joint 1 per strip vertex (joint 0 has the rest).
const W1: [f64; 8] = [0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 0.5, 0.75];
const STRIP_TRIS: [u16; 12] = [0, 1, 3, 0, 3, 2, 6, 7, 5, 6, 5, 4];
/// Morph target 0 moves the top row by +0.3 x; target 1 (sparse) the middle row by +0.4 z.
fn delta(target: usize, v: usize) -> [f64; 3] {
    match (target, v) {
        (0, 4 | 5) => [0.3, 0.0, 0.0],
        (1, 2 | 3 | 6 | 7) => [0.0, 0.0, 0.4],
        _ => [0.0; 3],
    }
}
const TRI: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

// Keys of the "Bend" animation.
const BEND_ROT_TIMES: [f32; 3] = [0.0, 1.0, 2.0];
const BEND_TR: [[f32; 3]; 6] = [
    [0.0, 0.0, 0.0], // in-tangent 0
    [0.0, 1.0, 0.0], // value 0
    [1.0, 0.0, 0.0], // out-tangent 0
    [0.5, 0.0, 0.0], // in-tangent 1
    [0.2, 1.5, 0.3], // value 1
    [0.0, 0.0, 0.0], // out-tangent 1
];
const BEND_SCALE_TIMES: [f32; 3] = [0.0, 0.5, 1.5];
const BEND_SCALES: [[f32; 3]; 3] = [[1.0, 1.0, 1.0], [1.5, 1.5, 1.5], [0.8, 1.2, 1.0]];
// Keys of the "Wave" animation.
const WAVE_ROT_TIMES: [f32; 3] = [0.5, 1.0, 1.5];
const WAVE_ROT_DEG: [f64; 3] = [10.0, 20.0, 30.0];
const WAVE_W: [[f32; 2]; 6] = [[0.0, 0.0], [0.2, 0.1], [1.0, 0.0], [0.0, -1.0], [0.6, 0.9], [0.0, 0.0]];

#[derive(Clone, Copy, PartialEq)]
enum Variant {
    Good,
    NoAnimations,
    Lines,
    NoPosition,
}

/// The document (buffer 0 without a source) and its binary buffer.
fn model(variant: Variant) -> (Value, Vec<u8>) {
    let mut b = Bin::default();
    // Mesh 0: the skinned strip.
    let pos: Vec<f32> = STRIP.iter().flatten().map(|&x| x as f32).collect();
    let p_acc = b.f32s(&pos, "VEC3", true);
    let normals: Vec<f32> = (0..8).flat_map(|v| if v == 6 { [1.0, 0.0, 0.0] } else { [0.0, 0.0, 1.0] }).collect();
    let n_acc = b.f32s(&normals, "VEC3", false);
    let uv: Vec<f32> = (0..8).flat_map(|v| [v as f32 * 0.1, if v >= 6 { 0.9 } else { 0.0 }]).collect();
    let uv_acc = b.f32s(&uv, "VEC2", false);
    let joints: Vec<u8> = (0..8).flat_map(|_| [0, 1, 0, 0]).collect();
    let j_acc = b.u8s(&joints, "VEC4");
    let weights: Vec<f32> = W1.iter().flat_map(|&w| [(1.0 - w) as f32, w as f32, 0.0, 0.0]).collect();
    let w_acc = b.f32s(&weights, "VEC4", false);
    let i_acc = b.u16s(&STRIP_TRIS, "SCALAR");
    let d0: Vec<f32> = (0..8).flat_map(|v| delta(0, v)).map(|x| x as f32).collect();
    let d0_acc = b.f32s(&d0, "VEC3", true);
    // Target 1 as a sparse accessor without a buffer view (zeros, four entries replaced).
    let sparse_idx: Vec<u8> = [2u16, 3, 6, 7].iter().flat_map(|x| x.to_le_bytes()).collect();
    let iv = b.view(&sparse_idx, None);
    let sparse_val: Vec<u8> =
        [2, 3, 6, 7].iter().flat_map(|&v| delta(1, v)).flat_map(|x| (x as f32).to_le_bytes()).collect();
    let vv = b.view(&sparse_val, None);
    let d1_acc = b.accessor(json!({
        "componentType": 5126, "count": 8, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0.4],
        "sparse": {"count": 4, "indices": {"bufferView": iv, "componentType": 5123}, "values": {"bufferView": vv}}
    }));
    // Mesh 1: one triangle, positions interleaved with normals (byte stride 24), no indices, no min/max.
    let inter: Vec<u8> =
        TRI.iter().flat_map(|p| [p[0], p[1], p[2], 0.0, 0.0, 1.0]).flat_map(|x| (x as f32).to_le_bytes()).collect();
    let tv = b.view(&inter, Some(24));
    let tp_acc = b.accessor(json!({"bufferView": tv, "componentType": 5126, "count": 3, "type": "VEC3"}));
    let tn_acc =
        b.accessor(json!({"bufferView": tv, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"}));
    // Skin: inverse bind matrices of the rest pose, T(-0.5, 0, 0) and T(-0.5, -1, 0), column major.
    let ibm: Vec<f32> = [[-0.5f32, 0.0, 0.0], [-0.5, -1.0, 0.0]]
        .iter()
        .flat_map(|t| [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, t[0], t[1], t[2], 1.0])
        .collect();
    let ibm_acc = b.f32s(&ibm, "MAT4", false);

    // Animation "Bend".
    let rot_t = b.f32s(&BEND_ROT_TIMES, "SCALAR", true);
    let q150 = quat(Z, 150.0);
    let rots: Vec<f32> = [quat(Z, 0.0), quat(Z, 60.0), q150.map(|c| -c)].concat();
    let rot_v = b.f32s(&rots, "VEC4", false);
    let tr_t = b.f32s(&[0.0, 2.0], "SCALAR", true);
    let tr_v = b.f32s(&BEND_TR.concat(), "VEC3", false);
    let sc_t = b.f32s(&BEND_SCALE_TIMES, "SCALAR", true);
    let sc_v = b.f32s(&BEND_SCALES.concat(), "VEC3", false);
    let mw_t = b.f32s(&[0.0, 2.0], "SCALAR", true);
    let mw_v = b.f32s(&[0.0, 0.0, 1.0, 0.5], "SCALAR", false);
    // Animation "Wave".
    let wr_t = b.f32s(&WAVE_ROT_TIMES, "SCALAR", true);
    let wr_v = b.f32s(&WAVE_ROT_DEG.map(|d| quat(Z, d)).concat(), "VEC4", false);
    let ww_t = b.f32s(&[0.5, 1.5], "SCALAR", true);
    let ww_v = b.f32s(&WAVE_W.concat(), "SCALAR", false);

    let mut tri_prim = json!({"attributes": {"POSITION": tp_acc, "NORMAL": tn_acc}});
    if variant == Variant::Lines {
        tri_prim["mode"] = json!(1);
    }
    if variant == Variant::NoPosition {
        tri_prim["attributes"] = json!({"NORMAL": tn_acc});
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "hymesh tests/gltf.rs"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "bone0", "translation": [0.5, 0.0, 0.0], "children": [1]},
            {"name": "bone1", "translation": [0.0, 1.0, 0.0], "children": [3]},
            {"name": "strip", "mesh": 0, "skin": 0, "translation": [5.0, 0.0, 0.0]},
            {"name": "rigid", "mesh": 1, "translation": [0.0, 0.5, 0.0], "rotation": quat(X, 90.0), "scale": [2.0, 2.0, 2.0]},
            {"name": "not in the scene", "mesh": 1}
        ],
        "meshes": [
            {"name": "strip", "weights": [0.0, 0.0], "primitives": [{
                "attributes": {"POSITION": p_acc, "NORMAL": n_acc, "TEXCOORD_0": uv_acc, "JOINTS_0": j_acc, "WEIGHTS_0": w_acc},
                "indices": i_acc,
                "targets": [{"POSITION": d0_acc}, {"POSITION": d1_acc}]
            }]},
            {"name": "tri", "primitives": [tri_prim]}
        ],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": ibm_acc}],
        "animations": [
            {"name": "Bend",
             "samplers": [
                {"input": rot_t, "output": rot_v, "interpolation": "LINEAR"},
                {"input": tr_t, "output": tr_v, "interpolation": "CUBICSPLINE"},
                {"input": sc_t, "output": sc_v, "interpolation": "STEP"},
                {"input": mw_t, "output": mw_v}
             ],
             "channels": [
                {"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                {"sampler": 1, "target": {"node": 1, "path": "translation"}},
                {"sampler": 2, "target": {"node": 1, "path": "scale"}},
                {"sampler": 3, "target": {"node": 2, "path": "weights"}}
             ]},
            {"name": "Wave",
             "samplers": [
                {"input": wr_t, "output": wr_v, "interpolation": "STEP"},
                {"input": ww_t, "output": ww_v, "interpolation": "CUBICSPLINE"}
             ],
             "channels": [
                {"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                {"sampler": 1, "target": {"node": 2, "path": "weights"}}
             ]}
        ],
        "bufferViews": b.views,
        "accessors": b.accessors,
        "buffers": [{"byteLength": b.bytes.len()}]
    });
    if variant == Variant::NoAnimations {
        doc.as_object_mut().unwrap().remove("animations");
    }
    (doc, b.bytes)
}

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// `.gltf` with the buffer embedded as a base64 data URI.
fn write_embedded(path: &Path, variant: Variant) {
    let (mut doc, bin) = model(variant);
    doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(&bin)));
    std::fs::write(path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
}

/// `.gltf` with the buffer in `bin_name` beside it.
fn write_external(path: &Path, bin_name: &str, uri: &str) {
    let (mut doc, bin) = model(Variant::Good);
    doc["buffers"][0]["uri"] = json!(uri);
    std::fs::write(path, serde_json::to_vec(&doc).unwrap()).unwrap();
    std::fs::write(path.with_file_name(bin_name), bin).unwrap();
}

/// Binary glTF: header, JSON chunk (space padded), BIN chunk (zero padded).
fn write_glb(path: &Path) {
    let (doc, mut bin) = model(Variant::Good);
    let mut js = serde_json::to_vec(&doc).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    std::fs::write(path, out).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The independent evaluation: affine maps p -> R p + t written out for the known bones.

#[derive(Clone, Copy)]
struct Affine {
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

impl Affine {
    fn translate(t: [f64; 3]) -> Self {
        Affine { r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], t }
    }
    fn scale(s: [f64; 3]) -> Self {
        Affine { r: [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]], t: [0.0; 3] }
    }
    fn rot_z(deg: f64) -> Self {
        let (s, c) = deg.to_radians().sin_cos();
        Affine { r: [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], t: [0.0; 3] }
    }
    fn rot_x(deg: f64) -> Self {
        let (s, c) = deg.to_radians().sin_cos();
        Affine { r: [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]], t: [0.0; 3] }
    }
    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let mut o = self.t;
        for i in 0..3 {
            for j in 0..3 {
                o[i] += self.r[i][j] * p[j];
            }
        }
        o
    }
    /// `self ∘ b`.
    fn then(&self, b: &Affine) -> Affine {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| self.r[i][k] * b.r[k][j]).sum();
            }
        }
        Affine { r, t: self.apply(b.t) }
    }
}

/// Cubic Hermite of the glTF spec between keys (v0, out0) and (in1, v1) at `s` in [0, 1], key
/// interval `td`.
fn hermite(v0: f64, out0: f64, in1: f64, v1: f64, s: f64, td: f64) -> f64 {
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * v0
        + td * (s3 - 2.0 * s2 + s) * out0
        + (-2.0 * s3 + 3.0 * s2) * v1
        + td * (s3 - s2) * in1
}

/// The pose at one moment: bone 0 rotation, bone 1 translation and scale, morph weights.
struct Pose {
    rot0: f64,
    tr1: [f64; 3],
    scale1: [f64; 3],
    w: [f64; 2],
}

fn bend_pose(t: f64) -> Pose {
    // LINEAR rotation about Z: 0 -> 60 degrees, then 60 -> 150 (the third key is -q(150), the
    // same rotation; the shorter arc is the 90 degree one).
    let rot0 = if t <= 1.0 { 60.0 * t } else { 60.0 + 90.0 * (t - 1.0) };
    let k = |i: usize, c: usize| BEND_TR[i][c] as f64;
    let tr1 = [0, 1, 2].map(|c| hermite(k(1, c), k(2, c), k(3, c), k(4, c), t / 2.0, 2.0));
    let si = if t < 0.5 {
        0
    } else if t < 1.5 {
        1
    } else {
        2
    };
    Pose { rot0, tr1, scale1: BEND_SCALES[si].map(f64::from), w: [t / 2.0, t / 4.0] }
}

fn wave_pose(t: f64) -> Pose {
    let ri = if t < 1.0 {
        0
    } else if t < 1.5 {
        1
    } else {
        2
    };
    let k = |i: usize, c: usize| WAVE_W[i][c] as f64;
    let w = [0, 1].map(|c| hermite(k(1, c), k(2, c), k(3, c), k(4, c), t - 0.5, 1.0));
    Pose { rot0: WAVE_ROT_DEG[ri], tr1: [0.0, 1.0, 0.0], scale1: [1.0; 3], w }
}

fn rest_pose() -> Pose {
    Pose { rot0: 0.0, tr1: [0.0, 1.0, 0.0], scale1: [1.0; 3], w: [0.0, 0.0] }
}

/// Expected world positions, in the reader's order: the strip's vertices without vertex 6 (merged
/// into 2), then the rigid triangle.
fn expected(p: &Pose) -> Vec<[f64; 3]> {
    let g0 = Affine::translate([0.5, 0.0, 0.0]).then(&Affine::rot_z(p.rot0));
    let g1 = g0.then(&Affine::translate(p.tr1)).then(&Affine::scale(p.scale1));
    let joint = [g0.then(&Affine::translate([-0.5, 0.0, 0.0])), g1.then(&Affine::translate([-0.5, -1.0, 0.0]))];
    let g3 = g1.then(&Affine::translate([0.0, 0.5, 0.0])).then(&Affine::rot_x(90.0)).then(&Affine::scale([2.0; 3]));
    let mut out = Vec::new();
    for v in (0..8).filter(|&v| v != 6) {
        let mut m = STRIP[v];
        for (k, w) in p.w.iter().enumerate() {
            let d = delta(k, v);
            for c in 0..3 {
                m[c] += w * d[c];
            }
        }
        let (a, b) = (joint[0].apply(m), joint[1].apply(m));
        out.push([0, 1, 2].map(|c| (1.0 - W1[v]) * a[c] + W1[v] * b[c]));
    }
    out.extend(TRI.iter().map(|&q| g3.apply(q)));
    out
}

fn assert_close(got: &[Vec<[f32; 3]>], want: impl Fn(usize) -> Vec<[f64; 3]>) {
    let mut worst = 0f64;
    for (f, frame) in got.iter().enumerate() {
        let w = want(f);
        assert_eq!(frame.len(), w.len(), "frame {f}: vertex count");
        for (v, (g, e)) in frame.iter().zip(&w).enumerate() {
            for c in 0..3 {
                let d = (g[c] as f64 - e[c]).abs();
                worst = worst.max(d);
                assert!(d <= 1e-5, "frame {f} vertex {v} axis {c}: got {} expected {}", g[c], e[c]);
            }
        }
    }
    eprintln!("worst deviation over {} frames: {worst:e}", got.len());
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn err_text(r: hymesh::Result<hymesh::Animation>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => {
            eprintln!("error: {e}");
            e.to_string()
        }
    }
}

// ---------------------------------------------------------------------------------------------

#[test]
fn bend_matches_the_independent_evaluation() {
    let dir = tmp();
    let path = dir.path().join("model.gltf");
    write_embedded(&path, Variant::Good);
    let a = hymesh::gltf::read_gltf(&path, Some("Bend"), 30.0).unwrap();
    assert_eq!(a.frame_count(), 61, "0..2 s at 30 fps, both ends");
    assert_eq!(a.frame_rate, Some(30.0));
    assert_eq!(a.start_frame, Some(0.0));
    assert_close(&a.frames, |f| expected(&bend_pose(f as f64 / 30.0)));
    // Animation 0 is the default, through the library's generic reader too.
    assert_eq!(hymesh::gltf::read_gltf(&path, None, 30.0).unwrap(), a);
    assert_eq!(hymesh::io::read_animation(&path, None).unwrap(), a);
}

#[test]
fn wave_by_index_at_another_rate() {
    let dir = tmp();
    let path = dir.path().join("model.gltf");
    write_embedded(&path, Variant::Good);
    let a = hymesh::gltf::read_gltf(&path, Some("1"), 24.0).unwrap();
    assert_eq!(a.frame_count(), 25, "0.5..1.5 s at 24 fps");
    assert_eq!(a.frame_rate, Some(24.0));
    assert_eq!(a.start_frame, Some(12.0));
    assert_close(&a.frames, |f| expected(&wave_pose(0.5 + f as f64 / 24.0)));
    assert_eq!(hymesh::gltf::read_gltf(&path, Some("Wave"), 24.0).unwrap(), a);
    let list = hymesh::gltf::list_animations(&path).unwrap();
    assert_eq!(list.len(), 2);
    assert_eq!((list[0].name.as_deref(), list[0].start, list[0].end, list[0].channels), (Some("Bend"), 0.0, 2.0, 4));
    assert_eq!((list[1].name.as_deref(), list[1].start, list[1].end, list[1].channels), (Some("Wave"), 0.5, 1.5, 2));
}

#[test]
fn no_animations_gives_the_rest_pose() {
    let dir = tmp();
    let path = dir.path().join("static.gltf");
    write_embedded(&path, Variant::NoAnimations);
    let a = hymesh::gltf::read_gltf(&path, None, 30.0).unwrap();
    assert_eq!(a.frame_count(), 1);
    assert_close(&a.frames, |_| expected(&rest_pose()));
    let e = err_text(hymesh::gltf::read_gltf(&path, Some("Bend"), 30.0));
    assert!(e.contains("static.gltf") && e.contains("no animations"), "{e}");
}

#[test]
fn seam_vertices_are_merged_and_triangles_remapped() {
    let dir = tmp();
    let path = dir.path().join("model.gltf");
    write_embedded(&path, Variant::Good);
    let a = hymesh::gltf::read_gltf(&path, None, 30.0).unwrap();
    // 8 strip vertices, one a pure seam duplicate (vertex 6 = vertex 2 but for UV and normal);
    // vertex 7 shares vertex 3's position but not its weights, so it stays. Then the 3 of the
    // triangle; the node outside the scene adds nothing.
    assert_eq!(a.vertex_count(), 7 + 3);
    assert_eq!(
        a.triangles,
        vec![[0, 1, 3], [0, 3, 2], [2, 6, 5], [2, 5, 4], [7, 8, 9]],
        "old 6 -> 2, old 7 -> 6, triangle after the strip"
    );
    // Merged vertices had the same position in every frame anyway: vertex 2 carries both.
    for f in &a.frames[1..] {
        assert_ne!(f[3], f[6], "different weights give different positions once bent");
    }
}

#[test]
fn glb_and_external_buffers_read_the_same() {
    let dir = tmp();
    let embedded = dir.path().join("model.gltf");
    write_embedded(&embedded, Variant::Good);
    let want = hymesh::gltf::read_gltf(&embedded, None, 30.0).unwrap();
    let glb = dir.path().join("model.glb");
    write_glb(&glb);
    assert_eq!(hymesh::gltf::read_gltf(&glb, None, 30.0).unwrap(), want);
    assert_eq!(hymesh::io::read_animation(&glb, None).unwrap(), want);
    let ext = dir.path().join("external.gltf");
    write_external(&ext, "model data.bin", "model%20data.bin");
    assert_eq!(hymesh::gltf::read_gltf(&ext, None, 30.0).unwrap(), want);
    std::fs::remove_file(dir.path().join("model data.bin")).unwrap();
    let e = err_text(hymesh::gltf::read_gltf(&ext, None, 30.0));
    assert!(e.contains("model data.bin"), "the missing buffer file is named: {e}");
}

#[test]
fn errors_say_what_is_wrong() {
    let dir = tmp();
    let path = dir.path().join("model.gltf");
    write_embedded(&path, Variant::Good);
    let e = err_text(hymesh::gltf::read_gltf(&path, Some("Run"), 30.0));
    assert!(e.contains("model.gltf") && e.contains("\"Run\""), "{e}");
    assert!(e.contains("0 \"Bend\"") && e.contains("1 \"Wave\""), "lists the animations: {e}");
    let e = err_text(hymesh::gltf::read_gltf(&path, Some("2"), 30.0));
    assert!(e.contains("0 \"Bend\""), "{e}");
    let e = err_text(hymesh::gltf::read_gltf(&path, None, 0.0));
    assert!(e.contains("frame rate"), "{e}");

    let lines = dir.path().join("lines.gltf");
    write_embedded(&lines, Variant::Lines);
    let e = err_text(hymesh::gltf::read_gltf(&lines, None, 30.0));
    assert!(e.contains("lines.gltf") && e.contains("mesh 1") && e.contains("LINES") && e.contains("triangle"), "{e}");

    let nopos = dir.path().join("nopos.gltf");
    write_embedded(&nopos, Variant::NoPosition);
    let e = err_text(hymesh::gltf::read_gltf(&nopos, None, 30.0));
    assert!(e.contains("nopos.gltf") && e.contains("mesh 1") && e.contains("POSITION"), "{e}");

    let garbage = dir.path().join("garbage.glb");
    std::fs::write(&garbage, b"this is not a glTF file").unwrap();
    let e = err_text(hymesh::io::read_animation(&garbage, None));
    assert!(e.contains("garbage.glb"), "{e}");
    // A GLB cut short, and JSON that is not glTF.
    let glb = dir.path().join("cut.glb");
    write_glb(&glb);
    let bytes = std::fs::read(&glb).unwrap();
    std::fs::write(&glb, &bytes[..bytes.len() / 2]).unwrap();
    let e = err_text(hymesh::gltf::read_gltf(&glb, None, 30.0));
    assert!(e.contains("cut.glb"), "{e}");
    let notgltf = dir.path().join("other.gltf");
    std::fs::write(&notgltf, br#"{"hello": "world"}"#).unwrap();
    let e = err_text(hymesh::gltf::read_gltf(&notgltf, None, 30.0));
    assert!(e.contains("other.gltf"), "{e}");
    // Every truncation of the GLB is an error, never a panic.
    for cut in (0..bytes.len()).step_by(7) {
        std::fs::write(&glb, &bytes[..cut]).unwrap();
        assert!(hymesh::gltf::read_gltf(&glb, None, 30.0).is_err(), "cut at {cut}");
    }
}

fn hymesh_cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hymesh"))
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{cmd:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn command_line_encode_and_verify() {
    let dir = tmp();
    let glb = dir.path().join("model.glb");
    write_glb(&glb);
    let hym: PathBuf = dir.path().join("model.hym");
    run_ok(hymesh_cli().arg("encode").arg(&glb).arg("-o").arg(&hym).args([
        "--max-error-pct",
        "0.5",
        "--device",
        "cpu",
    ]));
    let v: Value =
        serde_json::from_str(&run_ok(hymesh_cli().arg("verify").arg(&hym).arg("--original").arg(&glb).arg("--json")))
            .unwrap();
    assert_eq!(v["ok"], true, "{v}");
    let dec = hymesh::Decoder::open(&hym).unwrap();
    assert_eq!((dec.vertex_count(), dec.frame_count()), (10, 61));

    // Another animation at another rate: decoded within the bound of that bake.
    let wave = dir.path().join("wave.hym");
    run_ok(hymesh_cli().arg("encode").arg(&glb).arg("-o").arg(&wave).args([
        "--max-error",
        "0.001",
        "--animation",
        "Wave",
        "--fps",
        "24",
        "--device",
        "cpu",
    ]));
    let orig = hymesh::gltf::read_gltf(&glb, Some("Wave"), 24.0).unwrap();
    let mut dec = hymesh::Decoder::open(&wave).unwrap();
    let back = dec.decode_all().unwrap();
    assert_eq!(back.frame_count(), 25);
    assert_eq!(back.triangles, orig.triangles);
    let e = hymesh::metrics::compare(&orig, &back);
    assert!(e.max_error <= 0.001, "max error {}", e.max_error);

    // An unknown animation: exit code 2 and the list on stderr.
    let out = hymesh_cli()
        .arg("encode")
        .arg(&glb)
        .arg("-o")
        .arg(dir.path().join("x.hym"))
        .args(["--max-error", "0.001", "--animation", "Run", "--device", "cpu"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("\"Run\"") && err.contains("0 \"Bend\"") && err.contains("1 \"Wave\""), "{err}");
    assert!(!dir.path().join("x.hym").exists());
}

/// A named way of breaking a glTF document.
type Breakage = (&'static str, fn(&mut Value));

#[test]
fn malformed_documents_are_errors_not_panics() {
    let dir = tmp();
    let cases: Vec<Breakage> = vec![
        ("huge count", |d| d["accessors"][0]["count"] = json!(1_000_000_000u64)),
        ("offset past the view", |d| d["accessors"][0]["byteOffset"] = json!(1u64 << 40)),
        ("view past the buffer", |d| d["bufferViews"][0]["byteLength"] = json!(1u64 << 40)),
        ("stride below element", |d| d["bufferViews"][0]["byteStride"] = json!(4)),
        ("sparse past its views", |d| d["accessors"][7]["sparse"]["count"] = json!(40)),
        ("cycle", |d| d["nodes"][1]["children"] = json!([0])),
        ("two parents", |d| d["nodes"][2]["children"] = json!([1])),
        ("joint outside the skin", |d| d["skins"][0]["joints"] = json!([0])),
        ("mesh index out of range", |d| d["nodes"][2]["mesh"] = json!(9)),
        ("POSITION index out of range", |d| d["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = json!(99)),
        ("rotation keys short", |d| {
            let i = d["animations"][0]["samplers"][0]["output"].as_u64().unwrap() as usize;
            d["accessors"][i]["count"] = json!(2)
        }),
        ("weights width", |d| d["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 6}])),
        ("decreasing times", |d| {
            let w = d["animations"][1]["samplers"][1]["output"].clone();
            d["animations"][0]["samplers"][0]["input"] = w
        }),
        ("no meshes", |d| d["scenes"][0]["nodes"] = json!([])),
    ];
    for (name, mutate) in cases {
        let (mut doc, bin) = model(Variant::Good);
        doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(&bin)));
        mutate(&mut doc);
        let path = dir.path().join("bad.gltf");
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        let e = err_text(hymesh::gltf::read_gltf(&path, None, 30.0));
        assert!(e.contains("bad.gltf"), "{name}: {e}");
    }
}
