//! glTF 2.0 input (`.gltf` with embedded or external buffers, `.glb`): one animation of the file,
//! evaluated at a fixed frame rate, as world-space vertex positions of every mesh in the scene.
//!
//! What is evaluated, per frame, at time `start + i / fps` over the animation's time range:
//!
//! - **Node transforms**: translation, rotation and scale channels with `LINEAR` (quaternion slerp
//!   along the shorter arc for rotations), `STEP` and `CUBICSPLINE` (Hermite, tangents scaled by the
//!   key interval; rotations renormalised) sampling, held at the first and last key outside them.
//!   Global transforms are parent × local down the node hierarchy.
//! - **Morph targets**: `POSITION` deltas weighted by the animated node weights (or the node's, or
//!   the mesh's default weights).
//! - **Skins**: joint matrix = global transform of the joint × its inverse bind matrix; every
//!   `JOINTS_n`/`WEIGHTS_n` set (4 influences each) of a primitive counts. As the specification
//!   says, the transform of the skinned mesh's own node is not applied.
//!
//! The meshes are the nodes with a mesh in the default scene (scene 0 when none is marked, every
//! root node when the file has no scenes), in node order, each primitive's vertices appended to one
//! vertex list and its triangles (`TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` modes) to one
//! triangle list. Vertices of one node that differ only in attributes that do not move them (UV,
//! normal, colour: texture and normal seams) are merged first: same node, and bitwise equal position,
//! joints, weights and morph-target deltas. The first occurrence is kept, in order, and the triangles
//! are remapped.
//!
//! Accessors are read here (every component type, normalised integers, byte strides, sparse
//! accessors) with bounds checks, so a malformed file gives an error, never a panic.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::animation::{Interpolation, Property};
use ::gltf::mesh::{Mode, Semantic};
use ::gltf::{Document, Gltf};
use glam::{DMat4, DQuat, DVec3};
use rayon::prelude::*;

mod uri;

use crate::api::animation::Animation;
use crate::api::error::{Error, Result};

/// The frame rate used when none is given.
pub const DEFAULT_FPS: f32 = 30.0;

/// One animation of a glTF file, as [`list_animations`] describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationInfo {
    /// Index in the file's `animations` array.
    pub index: usize,
    /// The animation's name, when it has one.
    pub name: Option<String>,
    /// The earliest key time of any channel, in seconds.
    pub start: f32,
    /// The latest key time of any channel, in seconds.
    pub end: f32,
    /// Number of channels.
    pub channels: usize,
}

impl AnimationInfo {
    /// `0 "Walk"` or `1 (unnamed)`.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("{} {n:?}", self.index),
            None => format!("{} (unnamed)", self.index),
        }
    }
}

/// Lists the animations of a `.gltf` / `.glb` file with their time ranges.
pub fn list_animations(path: &Path) -> Result<Vec<AnimationInfo>> {
    let file = GltfFile::open(path)?;
    (0..file.doc.animations().len()).map(|i| Ok(file.animation_channels(i)?.0)).collect()
}

/// Reads a `.gltf` / `.glb` file and bakes an animation into frames.
///
/// `animation` picks it by name or, when no animation has that name, by index; `None` takes
/// animation 0, or a single frame of the rest pose when the file has no animations. Frames are taken
/// at `fps` frames per second from the animation's first key time to its last (both included when
/// the range is a whole number of frames). The result has `frame_rate = Some(fps)` and
/// `start_frame = Some(start · fps)`.
pub fn read_gltf(path: &Path, animation: Option<&str>, fps: f32) -> Result<Animation> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::bad_input(path, format!("frame rate {fps} is not a positive number")));
    }
    let file = GltfFile::open(path)?;
    let scene = file.scene_meshes()?;
    let count = file.doc.animations().len();
    let chosen = match animation {
        None if count == 0 => None,
        None => Some(0),
        Some(sel) => Some(file.select_animation(sel)?),
    };
    let (info, channels) = match chosen {
        Some(i) => {
            let (info, ch) = file.animation_channels(i)?;
            (Some(info), ch)
        }
        None => (None, Vec::new()),
    };
    // Morph weights of a node whose mesh has no targets (or of a node without a mesh) move nothing.
    let mut channels = channels;
    channels.retain(|ch| ch.kind != ChannelKind::Weights || scene.node_target_count[ch.node] > 0);
    for ch in &channels {
        if let ChannelKind::Weights = ch.kind {
            let want = scene.node_target_count[ch.node];
            if ch.sampler.width != want {
                return Err(Error::bad_input(
                    path,
                    format!(
                        "animation channel on node {} animates {} morph weights, but its mesh has {want} morph targets",
                        ch.node, ch.sampler.width
                    ),
                ));
            }
        }
    }
    let (start, end) = info.as_ref().map_or((0.0, 0.0), |i| (i.start as f64, i.end as f64));
    let span = (end - start) * fps as f64;
    let frames = (span + 1e-4).floor() + 1.0;
    if !(frames <= crate::container::MAX_FRAMES as f64) {
        return Err(Error::bad_input(
            path,
            format!(
                "{} s at {fps} frames per second is {frames} frames, more than the limit of {}",
                end - start,
                crate::container::MAX_FRAMES
            ),
        ));
    }
    let times: Vec<f64> = (0..frames as usize).map(|i| (start + i as f64 / fps as f64).min(end)).collect();
    let positions: Vec<Vec<[f32; 3]>> = times.par_iter().map(|&t| scene.evaluate(&file.rest, &channels, t)).collect();
    let anim = Animation {
        triangles: scene.triangles,
        frames: positions,
        frame_rate: Some(fps),
        start_frame: Some((start * fps as f64) as f32),
    };
    anim.validate().map_err(|e| Error::bad_input(path, e.to_string()))?;
    Ok(anim)
}

/// A parsed file with its buffers loaded.
struct GltfFile {
    path: PathBuf,
    doc: Document,
    buffers: Vec<Vec<u8>>,
    /// Rest pose of every node.
    rest: Vec<Local>,
    /// Parent and children of every node.
    parent: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
    /// Nodes with parents before children.
    order: Vec<usize>,
}

/// A node's local transform: a fixed matrix, or translation / rotation / scale.
#[derive(Clone, Copy, Debug)]
enum Local {
    Matrix(DMat4),
    Trs(DVec3, DQuat, DVec3),
}

impl Local {
    fn matrix(&self) -> DMat4 {
        match *self {
            Local::Matrix(m) => m,
            Local::Trs(t, r, s) => DMat4::from_scale_rotation_translation(s, r, t),
        }
    }
    fn trs(&self) -> (DVec3, DQuat, DVec3) {
        match *self {
            Local::Trs(t, r, s) => (t, r, s),
            Local::Matrix(m) => {
                let (s, r, t) = m.to_scale_rotation_translation();
                (t, r, s)
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum ChannelKind {
    Translation,
    Rotation,
    Scale,
    Weights,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Interp {
    Step,
    Linear,
    Cubic,
}

/// Keys of one sampler: `times[k]`, and `width` values per key (three per key, in-tangent, value,
/// out-tangent, for cubic splines).
#[derive(Clone, Debug)]
struct Sampler {
    times: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    interp: Interp,
    rotation: bool,
}

#[derive(Clone, Debug)]
struct Channel {
    node: usize,
    kind: ChannelKind,
    sampler: Sampler,
}

impl Sampler {
    fn key(&self, k: usize, part: usize) -> &[f64] {
        let w = self.width;
        let i = if self.interp == Interp::Cubic { 3 * k + part } else { k };
        &self.values[i * w..(i + 1) * w]
    }

    /// The value at time `t`.
    fn sample(&self, t: f64, out: &mut Vec<f64>) {
        out.clear();
        let n = self.times.len();
        let last = n - 1;
        if n == 1 || t <= self.times[0] {
            out.extend_from_slice(self.key(0, 1));
            return;
        }
        if t >= self.times[last] {
            out.extend_from_slice(self.key(last, 1));
            return;
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let td = t1 - t0;
        let u = (t - t0) / td;
        match self.interp {
            Interp::Step => out.extend_from_slice(self.key(k, 1)),
            Interp::Linear if self.rotation => {
                let (a, b) = (self.key(k, 1), self.key(k + 1, 1));
                let q = slerp(DQuat::from_xyzw(a[0], a[1], a[2], a[3]), DQuat::from_xyzw(b[0], b[1], b[2], b[3]), u);
                out.extend_from_slice(&[q.x, q.y, q.z, q.w]);
            }
            Interp::Linear => {
                let (a, b) = (self.key(k, 1), self.key(k + 1, 1));
                out.extend(a.iter().zip(b).map(|(&a, &b)| a + (b - a) * u));
            }
            Interp::Cubic => {
                let (v0, b0) = (self.key(k, 1), self.key(k, 2));
                let (a1, v1) = (self.key(k + 1, 0), self.key(k + 1, 1));
                let (u2, u3) = (u * u, u * u * u);
                let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                let h10 = u3 - 2.0 * u2 + u;
                let h01 = -2.0 * u3 + 3.0 * u2;
                let h11 = u3 - u2;
                for c in 0..self.width {
                    out.push(h00 * v0[c] + h10 * td * b0[c] + h01 * v1[c] + h11 * td * a1[c]);
                }
                if self.rotation {
                    let len = out.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if len > 0.0 {
                        out.iter_mut().for_each(|x| *x /= len);
                    }
                }
            }
        }
    }
}

/// Spherical interpolation as the glTF specification gives it: along the shorter arc, linear (and
/// renormalised) where the quaternions are nearly equal.
fn slerp(a: DQuat, b: DQuat, u: f64) -> DQuat {
    let (a, b) = (a.normalize(), b.normalize());
    let d = a.dot(b);
    let (b, d) = if d < 0.0 { (-b, -d) } else { (b, d) };
    if d > 1.0 - 1e-9 {
        return (a * (1.0 - u) + b * u).normalize();
    }
    let angle = d.min(1.0).acos();
    let s = angle.sin();
    a * (((1.0 - u) * angle).sin() / s) + b * ((u * angle).sin() / s)
}

/// One unique vertex of a mesh instance.
#[derive(Clone, Debug)]
struct Vertex {
    position: DVec3,
    /// `(joint slot in the skin, weight)`, zero weights left out.
    influences: Vec<(u32, f64)>,
}

/// The meshes of the scene, ready to evaluate.
struct SceneMeshes {
    instances: Vec<Instance>,
    triangles: Vec<[u32; 3]>,
    /// Morph target count of each node's mesh (0 without one).
    node_target_count: Vec<usize>,
    parent: Vec<Option<usize>>,
    order: Vec<usize>,
}

/// One node with a mesh: its merged vertices and what moves them.
struct Instance {
    node: usize,
    /// Joint nodes and inverse bind matrices, for a skinned instance.
    skin: Option<(Vec<usize>, Vec<DMat4>)>,
    /// Default morph weights.
    weights: Vec<f64>,
    vertices: Vec<Vertex>,
    /// `deltas[v * targets + k]`: target `k`'s displacement of vertex `v`.
    deltas: Vec<DVec3>,
    targets: usize,
}

impl SceneMeshes {
    /// World-space positions of every vertex at time `t`.
    fn evaluate(&self, rest: &[Local], channels: &[Channel], t: f64) -> Vec<[f32; 3]> {
        let mut local = rest.to_vec();
        let mut weights: HashMap<usize, Vec<f64>> = HashMap::new();
        let mut val = Vec::new();
        for ch in channels {
            ch.sampler.sample(t, &mut val);
            let (mut tr, mut r, mut s) = local[ch.node].trs();
            match ch.kind {
                ChannelKind::Translation => tr = DVec3::new(val[0], val[1], val[2]),
                ChannelKind::Rotation => r = DQuat::from_xyzw(val[0], val[1], val[2], val[3]).normalize(),
                ChannelKind::Scale => s = DVec3::new(val[0], val[1], val[2]),
                ChannelKind::Weights => {
                    weights.insert(ch.node, val.clone());
                    continue;
                }
            }
            local[ch.node] = Local::Trs(tr, r, s);
        }
        let global = self.globals(&local);
        let total: usize = self.instances.iter().map(|i| i.vertices.len()).sum();
        let mut out = Vec::with_capacity(total);
        for inst in &self.instances {
            let w = weights.get(&inst.node).unwrap_or(&inst.weights);
            let joints: Option<Vec<DMat4>> =
                inst.skin.as_ref().map(|(nodes, ibm)| nodes.iter().zip(ibm).map(|(&j, m)| global[j] * *m).collect());
            let node_m = global[inst.node];
            for (v, vert) in inst.vertices.iter().enumerate() {
                let mut p = vert.position;
                for k in 0..inst.targets {
                    if w[k] != 0.0 {
                        p += inst.deltas[v * inst.targets + k] * w[k];
                    }
                }
                let q = match &joints {
                    Some(j) => vert
                        .influences
                        .iter()
                        .fold(DVec3::ZERO, |acc, &(ji, wt)| acc + j[ji as usize].transform_point3(p) * wt),
                    None => node_m.transform_point3(p),
                };
                out.push([q.x as f32, q.y as f32, q.z as f32]);
            }
        }
        out
    }

    /// Global transforms of every node, parents before children.
    fn globals(&self, local: &[Local]) -> Vec<DMat4> {
        let mut g = vec![DMat4::IDENTITY; local.len()];
        for &n in &self.order {
            let m = local[n].matrix();
            g[n] = match self.parent[n] {
                Some(p) => g[p] * m,
                None => m,
            };
        }
        g
    }
}

impl GltfFile {
    fn open(path: &Path) -> Result<Self> {
        let bytes = fs::read(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::bad_input(path, m);
        // The gltf crate subtracts the 12-byte GLB header from the stated length unchecked.
        if bytes.starts_with(b"glTF") {
            let stated = bytes.get(8..12).map(|b| u32::from_le_bytes(b.try_into().unwrap()));
            if stated.is_none_or(|n| n < 12 || n as usize > bytes.len()) {
                return Err(bad(format!("GLB header states {stated:?} bytes, the file has {}", bytes.len())));
            }
        }
        let gltf = Gltf::from_slice_without_validation(&bytes)
            .map_err(|e| bad(format!("not a valid glTF or GLB file: {e}")))?;
        check_document(&gltf.document).map_err(bad)?;
        let Gltf { document: doc, mut blob } = gltf;
        let base = path.parent().unwrap_or(Path::new(""));
        let mut buffers = Vec::with_capacity(doc.buffers().len());
        for b in doc.buffers() {
            let data = match b.source() {
                ::gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    bad(format!("buffer {} refers to the GLB binary chunk, which is missing", b.index()))
                })?,
                ::gltf::buffer::Source::Uri(u) => uri::load_uri(u, base).map_err(|e| match e {
                    uri::UriError::Io(p, e) => Error::io(p, e),
                    uri::UriError::Other(m) => bad(format!("buffer {}: {m}", b.index())),
                })?,
            };
            if data.len() < b.length() {
                return Err(bad(format!(
                    "buffer {} has {} bytes, its byteLength says {}",
                    b.index(),
                    data.len(),
                    b.length()
                )));
            }
            buffers.push(data);
        }
        let n = doc.nodes().len();
        let mut parent = vec![None; n];
        for node in doc.nodes() {
            for c in node.children() {
                if parent[c.index()].replace(node.index()).is_some() || c.index() == node.index() {
                    return Err(bad(format!("node {} has more than one parent", c.index())));
                }
            }
        }
        // Parents before children; a node never reached from a root is on a cycle.
        let children: Vec<Vec<usize>> = doc.nodes().map(|nd| nd.children().map(|c| c.index()).collect()).collect();
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = (0..n).rev().filter(|&i| parent[i].is_none()).collect();
        while let Some(i) = stack.pop() {
            order.push(i);
            stack.extend(&children[i]);
        }
        if order.len() != n {
            return Err(bad("the node hierarchy has a cycle".into()));
        }
        let rest = doc
            .nodes()
            .map(|nd| match nd.transform() {
                ::gltf::scene::Transform::Matrix { matrix } => {
                    Local::Matrix(DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from))))
                }
                ::gltf::scene::Transform::Decomposed { translation: t, rotation: r, scale: s } => Local::Trs(
                    DVec3::from_array(t.map(f64::from)),
                    DQuat::from_array(r.map(f64::from)).normalize(),
                    DVec3::from_array(s.map(f64::from)),
                ),
            })
            .collect();
        Ok(GltfFile { path: path.to_path_buf(), doc, buffers, rest, parent, children, order })
    }

    fn bad(&self, m: impl Into<String>) -> Error {
        Error::bad_input(&self.path, m)
    }

    /// Resolves `--animation NAME|INDEX`.
    fn select_animation(&self, sel: &str) -> Result<usize> {
        let anims: Vec<_> = self.doc.animations().collect();
        if let Some(a) = anims.iter().find(|a| a.name() == Some(sel)) {
            return Ok(a.index());
        }
        if let Ok(i) = sel.trim().parse::<usize>() {
            if i < anims.len() {
                return Ok(i);
            }
        }
        if anims.is_empty() {
            return Err(self.bad(format!("no animation {sel:?}: the file has no animations")));
        }
        let list: Vec<String> = (0..anims.len())
            .map(|i| match anims[i].name() {
                Some(n) => format!("{i} {n:?}"),
                None => format!("{i} (unnamed)"),
            })
            .collect();
        Err(self.bad(format!(
            "no animation {sel:?} (by name or index); the file has {}: {}",
            anims.len(),
            list.join(", ")
        )))
    }

    /// The channels of animation `i`, read and checked, with its description.
    fn animation_channels(&self, i: usize) -> Result<(AnimationInfo, Vec<Channel>)> {
        let a = self.doc.animations().nth(i).ok_or_else(|| self.bad(format!("no animation {i}")))?;
        let what = |c: usize| format!("animation {i}, channel {c}");
        let mut channels = Vec::new();
        let (mut start, mut end) = (f64::INFINITY, f64::NEG_INFINITY);
        for (c, ch) in a.channels().enumerate() {
            let s = ch.sampler();
            let (times, tw) = self.read_accessor(&s.input(), &format!("{} input", what(c)))?;
            if tw != 1 {
                return Err(self.bad(format!("{}: key times must be scalars", what(c))));
            }
            if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
                return Err(self.bad(format!("{}: key times must be finite and increasing", what(c))));
            }
            let (kind, rotation) = match ch.target().property() {
                Property::Translation => (ChannelKind::Translation, false),
                Property::Rotation => (ChannelKind::Rotation, true),
                Property::Scale => (ChannelKind::Scale, false),
                Property::MorphTargetWeights => (ChannelKind::Weights, false),
            };
            let interp = match s.interpolation() {
                Interpolation::Linear => Interp::Linear,
                Interpolation::Step => Interp::Step,
                Interpolation::CubicSpline => Interp::Cubic,
            };
            let (values, comps) = self.read_accessor(&s.output(), &format!("{} output", what(c)))?;
            let per_key = if interp == Interp::Cubic { 3 } else { 1 };
            let keys = times.len() * per_key;
            let width = match kind {
                ChannelKind::Translation | ChannelKind::Scale => 3,
                ChannelKind::Rotation => 4,
                ChannelKind::Weights => {
                    if comps != 1 || !values.len().is_multiple_of(keys) {
                        return Err(self.bad(format!(
                            "{}: {} weight values do not divide into {} keys",
                            what(c),
                            values.len(),
                            keys
                        )));
                    }
                    values.len() / keys
                }
            };
            if (kind != ChannelKind::Weights && comps != width) || values.len() != keys * width {
                return Err(self.bad(format!(
                    "{}: output has {} values of {comps} components, expected {keys} of {width}",
                    what(c),
                    values.len() / comps.max(1)
                )));
            }
            start = start.min(times[0]);
            end = end.max(times[times.len() - 1]);
            let sampler = Sampler { times, values, width, interp, rotation };
            channels.push(Channel { node: ch.target().node().index(), kind, sampler });
        }
        if channels.is_empty() {
            (start, end) = (0.0, 0.0);
        }
        let info = AnimationInfo {
            index: i,
            name: a.name().map(str::to_owned),
            start: start as f32,
            end: end as f32,
            channels: channels.len(),
        };
        Ok((info, channels))
    }

    /// The scene's mesh instances with merged vertices and one triangle list.
    fn scene_meshes(&self) -> Result<SceneMeshes> {
        let doc = &self.doc;
        let n = doc.nodes().len();
        let mut in_scene = vec![false; n];
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        let mut stack: Vec<usize> = match &scene {
            Some(s) => s.nodes().map(|nd| nd.index()).collect(),
            None => (0..n).filter(|&i| self.parent[i].is_none()).collect(),
        };
        while let Some(i) = stack.pop() {
            if !std::mem::replace(&mut in_scene[i], true) {
                stack.extend(&self.children[i]);
            }
        }
        let mut node_target_count = vec![0; n];
        let mut instances = Vec::new();
        let mut triangles = Vec::new();
        let mut base = 0usize;
        for node in doc.nodes() {
            let Some(mesh) = node.mesh() else { continue };
            let targets = mesh.primitives().next().map_or(0, |p| p.morph_targets().len());
            node_target_count[node.index()] = targets;
            if !in_scene[node.index()] {
                continue;
            }
            let inst = self.instance(&node, &mesh, targets, base, &mut triangles)?;
            base += inst.vertices.len();
            if base > crate::container::MAX_VERTICES as usize {
                return Err(
                    self.bad(format!("more than {} vertices in the scene's meshes", crate::container::MAX_VERTICES))
                );
            }
            instances.push(inst);
        }
        if instances.is_empty() {
            return Err(self.bad("the scene has no meshes"));
        }
        Ok(SceneMeshes {
            instances,
            triangles,
            node_target_count,
            parent: self.parent.clone(),
            order: self.order.clone(),
        })
    }

    /// Reads the primitives of `mesh` on `node`, merges their vertices and appends the triangles,
    /// numbered from `base`.
    fn instance(
        &self,
        node: &::gltf::Node,
        mesh: &::gltf::Mesh,
        targets: usize,
        base: usize,
        triangles: &mut Vec<[u32; 3]>,
    ) -> Result<Instance> {
        let skin = match node.skin() {
            Some(skin) => {
                let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
                let ibm = match skin.inverse_bind_matrices() {
                    Some(acc) => {
                        let (v, comps) =
                            self.read_accessor(&acc, &format!("skin {} inverse bind matrices", skin.index()))?;
                        if comps != 16 || v.len() < 16 * joints.len() {
                            return Err(self.bad(format!(
                                "skin {}: {} inverse bind matrices for {} joints",
                                skin.index(),
                                v.len() / comps.max(1),
                                joints.len()
                            )));
                        }
                        v.chunks_exact(16).take(joints.len()).map(DMat4::from_cols_slice).collect()
                    }
                    None => vec![DMat4::IDENTITY; joints.len()],
                };
                Some((joints, ibm))
            }
            None => None,
        };
        let weights: Vec<f64> = match node.weights().or(mesh.weights()) {
            Some(w) => (0..targets).map(|k| w.get(k).copied().unwrap_or(0.0) as f64).collect(),
            None => vec![0.0; targets],
        };
        let mut vertices = Vec::new();
        let mut deltas = Vec::new();
        let mut seen: HashMap<Vec<u64>, u32> = HashMap::new();
        for prim in mesh.primitives() {
            let what =
                format!("mesh {} ({}) primitive {}", mesh.index(), mesh.name().unwrap_or("unnamed"), prim.index());
            let pos_acc =
                prim.get(&Semantic::Positions).ok_or_else(|| self.bad(format!("{what} has no POSITION attribute")))?;
            let (pos, pc) = self.read_accessor(&pos_acc, &format!("{what} POSITION"))?;
            if pc != 3 {
                return Err(self.bad(format!("{what}: POSITION has {pc} components, expected 3")));
            }
            let nv = pos.len() / 3;
            if prim.morph_targets().len() != targets {
                return Err(self.bad(format!(
                    "{what} has {} morph targets, the mesh's first primitive {targets}",
                    prim.morph_targets().len()
                )));
            }
            let mut prim_deltas = Vec::with_capacity(targets);
            for (k, t) in prim.morph_targets().enumerate() {
                match t.positions() {
                    Some(acc) => {
                        let (d, dc) = self.read_accessor(&acc, &format!("{what} morph target {k} POSITION"))?;
                        if dc != 3 || d.len() != pos.len() {
                            return Err(self.bad(format!(
                                "{what}: morph target {k} has {} position deltas, the primitive {nv} vertices",
                                d.len() / dc.max(1)
                            )));
                        }
                        prim_deltas.push(d);
                    }
                    None => prim_deltas.push(vec![0.0; pos.len()]),
                }
            }
            // Every JOINTS_n / WEIGHTS_n pair, for a skinned node.
            let mut sets: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
            if let Some((joints, _)) = &skin {
                for set in 0.. {
                    let (Some(ja), Some(wa)) = (prim.get(&Semantic::Joints(set)), prim.get(&Semantic::Weights(set)))
                    else {
                        break;
                    };
                    let (j, jc) = self.read_accessor(&ja, &format!("{what} JOINTS_{set}"))?;
                    let (w, wc) = self.read_accessor(&wa, &format!("{what} WEIGHTS_{set}"))?;
                    if jc != 4 || wc != 4 || j.len() != 4 * nv || w.len() != 4 * nv {
                        return Err(self.bad(format!(
                            "{what}: JOINTS_{set} / WEIGHTS_{set} must be 4-component, one per vertex ({nv})"
                        )));
                    }
                    if let Some(&bad) = j.iter().find(|&&x| x < 0.0 || x as usize >= joints.len() || x.fract() != 0.0) {
                        return Err(self.bad(format!(
                            "{what}: JOINTS_{set} refers to joint {bad}, the skin has {}",
                            joints.len()
                        )));
                    }
                    sets.push((j, w));
                }
                if sets.is_empty() {
                    return Err(self.bad(format!("{what} is on a skinned node but has no JOINTS_0 / WEIGHTS_0")));
                }
            }
            // Merge vertices that evaluate identically: same position, skin influences and deltas.
            let mut remap = Vec::with_capacity(nv);
            for v in 0..nv {
                let mut key: Vec<u64> = Vec::with_capacity(3 + 8 * sets.len() + 3 * targets + 2);
                key.push(sets.len() as u64);
                key.push(targets as u64);
                key.extend(pos[3 * v..3 * v + 3].iter().map(|x| x.to_bits()));
                for (j, w) in &sets {
                    key.extend(j[4 * v..4 * v + 4].iter().map(|x| x.to_bits()));
                    key.extend(w[4 * v..4 * v + 4].iter().map(|x| x.to_bits()));
                }
                for d in &prim_deltas {
                    key.extend(d[3 * v..3 * v + 3].iter().map(|x| x.to_bits()));
                }
                let next = vertices.len() as u32;
                let id = *seen.entry(key).or_insert(next);
                if id == next {
                    let mut influences = Vec::new();
                    for (j, w) in &sets {
                        for c in 0..4 {
                            if w[4 * v + c] != 0.0 {
                                influences.push((j[4 * v + c] as u32, w[4 * v + c]));
                            }
                        }
                    }
                    vertices.push(Vertex { position: DVec3::from_slice(&pos[3 * v..3 * v + 3]), influences });
                    for d in &prim_deltas {
                        deltas.push(DVec3::from_slice(&d[3 * v..3 * v + 3]));
                    }
                }
                remap.push(id);
            }
            let indices: Vec<usize> = match prim.indices() {
                Some(acc) => {
                    let (ix, ic) = self.read_accessor(&acc, &format!("{what} indices"))?;
                    if ic != 1 {
                        return Err(self.bad(format!("{what}: indices must be scalars")));
                    }
                    if let Some(&bad) = ix.iter().find(|&&i| !(i >= 0.0 && (i as usize) < nv)) {
                        return Err(self.bad(format!("{what}: index {bad} outside its {nv} vertices")));
                    }
                    ix.iter().map(|&i| i as usize).collect()
                }
                None => (0..nv).collect(),
            };
            let tri = |a: usize, b: usize, c: usize| {
                [
                    (base + remap[a] as usize) as u32,
                    (base + remap[b] as usize) as u32,
                    (base + remap[c] as usize) as u32,
                ]
            };
            match prim.mode() {
                Mode::Triangles => {
                    if !indices.len().is_multiple_of(3) {
                        return Err(
                            self.bad(format!("{what}: {} indices is not a whole number of triangles", indices.len()))
                        );
                    }
                    triangles.extend(indices.chunks_exact(3).map(|t| tri(t[0], t[1], t[2])));
                }
                Mode::TriangleStrip => {
                    for i in 2..indices.len() {
                        let (a, b, c) = (indices[i - 2], indices[i - 1], indices[i]);
                        triangles.push(if i % 2 == 0 { tri(a, b, c) } else { tri(b, a, c) });
                    }
                }
                Mode::TriangleFan => {
                    for i in 2..indices.len() {
                        triangles.push(tri(indices[0], indices[i - 1], indices[i]));
                    }
                }
                m => {
                    let name = match m {
                        Mode::Points => "POINTS",
                        Mode::Lines => "LINES",
                        Mode::LineLoop => "LINE_LOOP",
                        _ => "LINE_STRIP",
                    };
                    return Err(self.bad(format!(
                        "{what} has mode {name}; only triangle primitives (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) are supported"
                    )));
                }
            }
        }
        Ok(Instance { node: node.index(), skin, weights, vertices, deltas, targets })
    }

    /// Reads an accessor as `f64`s (normalised integers mapped as the specification says), with its
    /// component count. Handles byte strides and sparse substitution; everything is bounds-checked.
    fn read_accessor(&self, acc: &::gltf::Accessor, what: &str) -> Result<(Vec<f64>, usize)> {
        let bad = |m: String| self.bad(format!("{what} (accessor {}): {m}", acc.index()));
        let comps = acc.dimensions().multiplicity();
        let ty = acc.data_type();
        let csize = ty.size();
        if matches!(acc.dimensions(), Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4) && csize < 4 {
            return Err(bad("matrices of 8- or 16-bit components are not supported".into()));
        }
        let elem = comps * csize;
        let count = acc.count();
        if count == 0 || count.saturating_mul(comps) > 1 << 28 {
            return Err(bad(format!("{count} elements of {comps} components: outside 1..=2^28 values")));
        }
        let view = match acc.view() {
            Some(view) => {
                let data = self.view_bytes(&view).map_err(bad)?;
                let stride = view.stride().unwrap_or(elem);
                if stride < elem {
                    return Err(bad(format!("byte stride {stride} below the element size {elem}")));
                }
                let need = acc.offset() as u128 + (count as u128 - 1) * stride as u128 + elem as u128;
                if need > data.len() as u128 {
                    return Err(bad(format!("needs {need} bytes, its buffer view has {}", data.len())));
                }
                Some((data, stride))
            }
            None => None,
        };
        let norm = acc.normalized();
        let read = |b: &[u8]| -> f64 {
            match ty {
                DataType::I8 => {
                    let v = b[0] as i8 as f64;
                    if norm {
                        (v / 127.0).max(-1.0)
                    } else {
                        v
                    }
                }
                DataType::U8 => {
                    let v = b[0] as f64;
                    if norm {
                        v / 255.0
                    } else {
                        v
                    }
                }
                DataType::I16 => {
                    let v = i16::from_le_bytes([b[0], b[1]]) as f64;
                    if norm {
                        (v / 32767.0).max(-1.0)
                    } else {
                        v
                    }
                }
                DataType::U16 => {
                    let v = u16::from_le_bytes([b[0], b[1]]) as f64;
                    if norm {
                        v / 65535.0
                    } else {
                        v
                    }
                }
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            }
        };
        let mut out = vec![0.0; count * comps];
        if let Some((data, stride)) = view {
            for i in 0..count {
                let o = acc.offset() + i * stride;
                for c in 0..comps {
                    out[i * comps + c] = read(&data[o + c * csize..]);
                }
            }
        }
        if let Some(sp) = acc.sparse() {
            let k = sp.count();
            let (iv, vv) = (sp.indices(), sp.values());
            let idata = self.view_bytes(&iv.view()).map_err(bad)?;
            let vdata = self.view_bytes(&vv.view()).map_err(bad)?;
            let isize = iv.index_type().size();
            let (ioff, voff) = (iv.offset(), vv.offset());
            if ioff as u128 + k as u128 * isize as u128 > idata.len() as u128
                || voff as u128 + k as u128 * elem as u128 > vdata.len() as u128
            {
                return Err(bad(format!("sparse part of {k} entries runs past its buffer views")));
            }
            for s in 0..k {
                let b = &idata[ioff + s * isize..];
                let idx = match isize {
                    1 => b[0] as usize,
                    2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                };
                if idx >= count {
                    return Err(bad(format!("sparse index {idx} outside its {count} elements")));
                }
                for c in 0..comps {
                    out[idx * comps + c] = read(&vdata[voff + s * elem + c * csize..]);
                }
            }
        }
        Ok((out, comps))
    }

    fn view_bytes(&self, view: &::gltf::buffer::View) -> std::result::Result<&[u8], String> {
        let buf = &self.buffers[view.buffer().index()];
        let (o, l) = (view.offset(), view.length());
        buf.get(o..o.saturating_add(l)).ok_or_else(|| {
            format!(
                "buffer view {} (bytes {o}..{}) runs past its buffer of {} bytes",
                view.index(),
                o.saturating_add(l),
                buf.len()
            )
        })
    }
}

/// Validates the document with the gltf crate, except for the POSITION `min`/`max` bounds (which
/// many exporters omit and nothing here needs) and a missing POSITION (reported per primitive later).
fn check_document(doc: &Document) -> std::result::Result<(), String> {
    use ::gltf::json::validation::{Checked, Validate};
    let root = doc.as_json();
    // The crate's validation indexes the POSITION accessor without a bounds check.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(i) = prim.attributes.get(&Checked::Valid(Semantic::Positions)) {
                if i.value() >= root.accessors.len() {
                    return Err(format!(
                        "mesh {m} primitive {p}: POSITION refers to accessor {}, the file has {}",
                        i.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    // Nor does it report a channel target path outside glTF's four, or a target node past the
    // nodes, which `property()` and `node()` unwrap.
    for (a, anim) in root.animations.iter().enumerate() {
        for (c, ch) in anim.channels.iter().enumerate() {
            if !matches!(ch.target.path, Checked::Valid(_)) {
                return Err(format!(
                    "animation {a} channel {c}: target path is none of translation, rotation, scale, weights"
                ));
            }
            if ch.target.node.value() >= root.nodes.len() {
                return Err(format!(
                    "animation {a} channel {c}: target node {} of {} nodes",
                    ch.target.node.value(),
                    root.nodes.len()
                ));
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, ::gltf::json::Path::new, &mut |path, e| {
        let p = path().to_string();
        let tolerated = p.ends_with("attributes[\"POSITION\"].min")
            || p.ends_with("attributes[\"POSITION\"].max")
            || (p.ends_with("attributes[\"POSITION\"]") && e == ::gltf::json::validation::Error::Missing);
        if !tolerated {
            errors.push(format!("{p}: {e}"));
        }
    });
    if errors.is_empty() {
        return Ok(());
    }
    let more = if errors.len() > 8 { format!("; and {} more", errors.len() - 8) } else { String::new() };
    errors.truncate(8);
    Err(format!("invalid glTF: {}{more}", errors.join("; ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slerp_is_the_shorter_arc() {
        let a = DQuat::from_rotation_z(0.0);
        let b = -DQuat::from_rotation_z(1.0);
        let q = slerp(a, b, 0.5);
        assert!((q.angle_between(DQuat::from_rotation_z(0.5))).abs() < 1e-12);
    }
}
