//! The container parser on any bytes: `Decoder::new` (strict) and `Decoder::new_tolerant` must
//! return a decoder or an error, never panic, and agree with each other on intact streams.
#![no_main]

use hymesh::Decoder;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let strict = Decoder::new(data.to_vec());
    let tolerant = Decoder::new_tolerant(data.to_vec());
    match (&strict, &tolerant) {
        (Ok(s), Ok(t)) => {
            // An intact stream: the tolerant parser finds the same frames and no damage.
            assert_eq!(s.frames(), t.frames());
            assert!(t.damage().is_empty(), "{:?}", t.damage());
            assert_eq!(s.triangles(), t.triangles());
        }
        (Ok(_), Err(e)) => panic!("strict parser accepts what the tolerant one refuses: {e}"),
        _ => {}
    }
    if let Ok(t) = &tolerant {
        assert_eq!(t.frames().len(), t.frame_count());
        for f in 0..t.frame_count() {
            // Never panics; an unlocated frame is an error.
            let r = t.check_frame(f);
            if !t.located(f) {
                assert!(r.is_err());
            }
            let _ = t.key_frame_before(f);
        }
    }
});
