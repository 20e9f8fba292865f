//! The Point Cache 2 reader on any bytes: `io::parse_pc2` returns frames or an error, never panics or
//! allocates beyond what the bytes hold; what it accepts re-serialises (`io::pc2_bytes`) to exactly
//! the bytes it read, and reads back the same.
#![no_main]

use std::path::Path;

use hymesh::io::{parse_pc2, pc2_bytes};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.pc2");
    let Ok(hymesh::io::Pc2 { frames, start_frame: start, sample_rate: rate }) = parse_pc2(data, path) else { return };
    assert!(!frames.is_empty());
    let points = frames[0].len();
    assert!(points > 0);
    assert!(frames.iter().all(|f| f.len() == points), "frames of unequal length");
    assert!(frames.iter().flatten().flatten().all(|c| c.is_finite()));
    // 32 header bytes and 12 a point: what it read is a prefix of the input (the rest is ignored).
    let used = 32 + frames.len() * points * 12;
    assert!(used <= data.len());
    let again = pc2_bytes(&frames, start, rate);
    assert!(again == data[..used], "re-serialised PC2 differs from the {used} bytes read");
    let hymesh::io::Pc2 { frames: f2, start_frame: s2, sample_rate: r2 } =
        parse_pc2(&again, path).expect("own PC2 reads back");
    assert!(f2 == frames && s2.to_bits() == start.to_bits() && r2.to_bits() == rate.to_bits());
});
