//! The OBJ reader on any bytes (read as `io::read_obj` reads a file: UTF-8, invalid sequences
//! replaced): `io::parse_obj` returns a mesh or an error, never panics; every face index it returns
//! is a vertex it read, every coordinate is finite, and what it accepts re-serialises
//! (`io::obj_text`) to text that reads back bit-identically, and serialises again to the same text.
#![no_main]

use std::path::Path;

use hymesh::io::{obj_text, parse_obj};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.obj");
    let text = String::from_utf8_lossy(data);
    let Ok(m) = parse_obj(&text, path) else { return };
    assert!(!m.positions.is_empty());
    assert!(m.positions.iter().flatten().all(|c| c.is_finite()));
    let n = m.positions.len() as u32;
    assert!(m.triangles.iter().flatten().all(|&i| i < n), "face index outside the vertices");
    let out = obj_text(&m.positions, &m.triangles);
    let back = parse_obj(&out, path).expect("own OBJ reads back");
    // Bit-identical, -0.0 included (== would let 0.0 stand for -0.0).
    let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    assert!(bits(&back.positions) == bits(&m.positions), "positions change through obj_text");
    assert!(back.triangles == m.triangles, "triangles change through obj_text");
    assert!(obj_text(&back.positions, &back.triangles) == out);
});
