//! The guarantee, as property tests: every vertex of every decoded frame lies within T of the
//! original, and the encoder's reconstruction is the decoder's output bit for bit.

mod common;

use common::{animate, grid, max_error, Motion};
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Error, Mode, Threshold};
use proptest::prelude::*;

/// Encodes, decodes, and checks the bound and the bit-exact reconstruction. Returns the stream size,
/// or None when the encoder refused a threshold finer than float32 resolves (checked to be genuine).
fn check(anim: &Animation, t: Threshold, mode: Mode, keyframe_interval: u32) -> Option<usize> {
    let mut opts = EncodeOptions::new(t);
    opts.mode = mode;
    opts.keyframe_interval = keyframe_interval;
    opts.device = Device::Cpu;
    opts.keep_reconstruction = true;
    let tabs = t.resolve(anim).unwrap();
    let enc = match Encoder::new(opts).encode(anim) {
        Ok(e) => e,
        Err(Error::ThresholdTooFine { max_error, magnitude, min_max_error }) => {
            // Genuine only if T is within a small factor of float32's resolution at this magnitude.
            let ulp = (magnitude + max_error) * f64::EPSILON * (1u64 << 29) as f64; // 2^-23 relative
            assert!(max_error < min_max_error, "refused {max_error} although min is {min_max_error}");
            assert!(
                min_max_error <= 16.0 * ulp,
                "refused {max_error} at magnitude {magnitude}: min {min_max_error} is not near float32 resolution"
            );
            return None;
        }
        Err(e) => panic!("encode failed: {e}"),
    };
    let mut dec = Decoder::new(enc.bytes.clone()).expect("stream parses");
    let out = dec.decode_all().expect("stream decodes");
    let recon = enc.reconstruction.as_ref().unwrap();
    for (f, (a, b)) in recon.iter().zip(&out.frames).enumerate() {
        for (v, (p, q)) in a.iter().zip(b).enumerate() {
            assert!(
                p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits()),
                "encoder reconstruction differs from decoder output at frame {f} vertex {v}: {p:?} vs {q:?}"
            );
        }
    }
    let (e, f, v) = max_error(anim, &out.frames);
    assert!(e <= tabs, "max error {e} > T = {tabs} at frame {f} vertex {v} ({mode:?})");
    assert_eq!(out.triangles, anim.triangles);
    Some(enc.bytes.len())
}

fn motion() -> impl Strategy<Value = Motion> {
    prop_oneof![
        Just(Motion::Static),
        Just(Motion::Rigid),
        Just(Motion::Twist),
        Just(Motion::Bend),
        Just(Motion::Noise),
        Just(Motion::Jump),
    ]
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![Just(Mode::Best), Just(Mode::Hybrid), Just(Mode::Octree), Just(Mode::Delta)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn bound_holds_on_generated_animations(
        nx in 1usize..14, ny in 1usize..14, frames in 1usize..7,
        m in motion(), md in mode(),
        scale_exp in prop_oneof![Just(-6i32), Just(0), Just(6), -3i32..4],
        offset_sel in 0usize..3,
        pct_exp in -6.0f64..1.7,
        kfi in 0u32..4, seed in any::<u64>(),
    ) {
        let (base, tris) = grid(nx, ny);
        let scale = 10f32.powi(scale_exp);
        let offset = [0.0, scale * 3.0, 1e6][offset_sel];
        let anim = animate(&base, &tris, frames, m, scale, offset, seed);
        let pct = 10f64.powf(pct_exp).min(50.0);
        let t = if anim.largest_extent() > 0.0 {
            Threshold::Percent(pct)
        } else {
            Threshold::Absolute(pct / 100.0 * scale as f64)
        };
        check(&anim, t, md, kfi);
    }

    /// Meshes large enough that predictive frames reach three lanes (`LANES_MIN` bytes and more).
    #[test]
    fn bound_holds_on_large_frames(
        nx in 30usize..48, ny in 30usize..48, frames in 2usize..5,
        m in prop_oneof![Just(Motion::Noise), Just(Motion::Jump), Just(Motion::Twist)],
        pct_exp in -3.0f64..-1.0, kfi in 0u32..3, seed in any::<u64>(),
    ) {
        let (base, tris) = grid(nx, ny);
        let anim = animate(&base, &tris, frames, m, 1.0, 0.0, seed);
        check(&anim, Threshold::Percent(10f64.powf(pct_exp)), Mode::Best, kfi);
    }
}

#[test]
fn single_vertex_all_equal_and_coplanar() {
    // One vertex.
    let one = Animation::new(vec![], (0..5).map(|f| vec![[f as f32 * 0.3, 1.0, -2.0]]).collect()).unwrap();
    for md in [Mode::Best, Mode::Hybrid, Mode::Octree, Mode::Delta] {
        check(&one, Threshold::Absolute(1e-3), md, 0).unwrap();
    }
    // All vertices at one point, moving together.
    let same = Animation::new(vec![[0, 1, 2]], (0..5).map(|f| vec![[f as f32, 2.0, 3.0]; 3]).collect()).unwrap();
    check(&same, Threshold::Absolute(0.01), Mode::Hybrid, 0).unwrap();
    // Coplanar grid deforming in its plane.
    let (base, tris) = grid(9, 9);
    let flat: Vec<[f32; 3]> = base.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let anim = animate(&flat, &tris, 6, Motion::Twist, 1.0, 0.0, 7);
    let anim = Animation::new(
        anim.triangles.clone(),
        anim.frames.iter().map(|f| f.iter().map(|p| [p[0], p[1] + 0.1 * p[0], 0.0]).collect()).collect(),
    )
    .unwrap();
    for pct in [0.01, 0.5, 5.0, 50.0] {
        check(&anim, Threshold::Percent(pct), Mode::Hybrid, 0).unwrap();
    }
}

#[test]
fn crowded_vertices_and_edges() {
    // Meshes no modeller makes but a file may hold: many triangles on one edge, at one vertex (in
    // order and shuffled) and repeated. Their open-edge lists, rows and parallelograms are long;
    // each once cost quadratic time. They must still round-trip within the bound.
    for (_, tris, v) in hymesh::synthetic::crowded_triangles(3000) {
        let frames: Vec<Vec<[f32; 3]>> = (0..4)
            .map(|f| {
                (0..v)
                    .map(|i| {
                        let a = i as f32 * 0.002 + f as f32 * 0.05;
                        [a.cos(), a.sin(), (i % 5) as f32 * 0.1 + f as f32 * 0.01]
                    })
                    .collect()
            })
            .collect();
        let anim = Animation::new(tris, frames).unwrap();
        check(&anim, Threshold::Percent(0.1), Mode::Best, 0).unwrap();
    }
}

#[test]
fn huge_and_tiny_coordinates() {
    let (base, tris) = grid(8, 6);
    for (scale, offset) in [(1e6f32, 0.0f32), (1e6, 3e6), (1e-6, 0.0), (1e-6, 2e-6)] {
        let anim = animate(&base, &tris, 5, Motion::Bend, scale, offset, 3);
        for pct in [0.001, 0.1, 2.0, 50.0] {
            check(&anim, Threshold::Percent(pct), Mode::Hybrid, 2);
        }
    }
}

#[test]
fn refuses_thresholds_float32_cannot_honour() {
    let (base, tris) = grid(4, 4);
    let anim = animate(&base, &tris, 3, Motion::Rigid, 1.0, 1e6, 1);
    let mut opts = EncodeOptions::new(Threshold::Absolute(1e-4));
    opts.device = Device::Cpu;
    match Encoder::new(opts).encode(&anim) {
        Err(Error::ThresholdTooFine { .. }) => {}
        other => panic!("expected ThresholdTooFine, got {:?}", other.map(|e| e.bytes.len())),
    }
}

#[test]
fn hybrid_is_no_larger_than_either_coder_alone() {
    let (base, tris) = grid(20, 20);
    for m in [Motion::Bend, Motion::Noise, Motion::Twist] {
        let anim = animate(&base, &tris, 12, m, 1.0, 0.0, 11);
        for pct in [0.1, 1.0, 5.0] {
            let t = Threshold::Percent(pct);
            let h = check(&anim, t, Mode::Hybrid, 0).unwrap();
            let o = check(&anim, t, Mode::Octree, 0).unwrap();
            let d = check(&anim, t, Mode::Delta, 0).unwrap();
            assert!(h <= o.min(d), "{m:?} {pct}%: hybrid {h} > min(octree {o}, delta {d})");
            let b = check(&anim, t, Mode::Best, 0).unwrap();
            assert!(b <= o, "{m:?} {pct}%: best {b} > octree {o}");
        }
    }
}

#[test]
fn bad_animations_are_rejected_with_clear_errors() {
    let nan =
        Animation { triangles: vec![], frames: vec![vec![[0.0, f32::NAN, 0.0]]], frame_rate: None, start_frame: None };
    let e = Encoder::new(EncodeOptions::new(Threshold::Absolute(0.1))).encode(&nan).unwrap_err().to_string();
    assert!(e.contains("frame 0, vertex 0") && e.contains("NaN"), "{e}");
    let bad_tri =
        Animation { triangles: vec![[0, 1, 5]], frames: vec![vec![[0.0; 3]; 3]], frame_rate: None, start_frame: None };
    let e = Encoder::new(EncodeOptions::new(Threshold::Absolute(0.1))).encode(&bad_tri).unwrap_err().to_string();
    assert!(e.contains("triangle 0 refers to vertex 5"), "{e}");
    let ragged = Animation {
        triangles: vec![],
        frames: vec![vec![[0.0; 3]; 3], vec![[0.0; 3]; 2]],
        frame_rate: None,
        start_frame: None,
    };
    let e = Encoder::new(EncodeOptions::new(Threshold::Absolute(0.1))).encode(&ragged).unwrap_err().to_string();
    assert!(e.contains("frame 1 has 2 vertices"), "{e}");
    let ok = Animation::new(vec![], vec![vec![[0.0; 3]; 3]]).unwrap();
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Encoder::new(EncodeOptions::new(Threshold::Absolute(t))).encode(&ok),
            Err(Error::InvalidThreshold(_))
        ));
    }
    let empty = Animation::default();
    assert!(Encoder::new(EncodeOptions::new(Threshold::Absolute(0.1))).encode(&empty).is_err());
}
