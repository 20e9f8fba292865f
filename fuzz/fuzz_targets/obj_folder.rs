//! The OBJ-folder reader: the input is up to 8 OBJ files separated by NUL bytes, written into a
//! per-process folder under /dev/shm (or the temp dir) with frame numbers whose text order is not
//! their natural order (`frame_9.obj` before `frame_10.obj`), some with an upper-case `.OBJ`, beside
//! a file that is not OBJ. `io::read_obj_folder` must never panic; it succeeds exactly when every
//! file parses (`io::parse_obj`) with frame 0's vertex count and triangle list, and then its frames
//! are those files' positions in natural order; `io::read_animation` on the folder agrees.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use hymesh::io::{parse_obj, read_animation, read_obj_folder};
use libfuzzer_sys::fuzz_target;

/// Frame numbers in natural order; a file takes them in the order the first byte says.
const NUMBERS: [u32; 8] = [0, 1, 2, 9, 10, 11, 100, 1000];

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let root =
            if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let d = root.join(format!("hymesh-fuzz-obj-folder-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create the fuzz folder");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&order, rest)) = data.split_first() else { return };
    let files: Vec<&[u8]> = rest.split(|&b| b == 0).take(NUMBERS.len()).collect();
    let d = dir();
    for e in std::fs::read_dir(d).expect("read the fuzz folder").flatten() {
        std::fs::remove_file(e.path()).expect("clear the fuzz folder");
    }
    // File i gets number NUMBERS[(i + order) % 8] (distinct), reversed when bit 3 of `order` is set.
    let mut numbered: Vec<(u32, &[u8])> = files
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let k = (i + order as usize) % NUMBERS.len();
            (NUMBERS[if order & 8 != 0 { NUMBERS.len() - 1 - k } else { k }], *f)
        })
        .collect();
    for (i, (num, body)) in numbered.iter().enumerate() {
        let ext = if (order >> 4) as usize & (1 << (i % 4)) != 0 { "OBJ" } else { "obj" };
        std::fs::write(d.join(format!("frame_{num}.{ext}")), body).expect("write a frame");
    }
    std::fs::write(d.join("notes.txt"), b"not an OBJ file\n").expect("write the other file");

    let got = read_obj_folder(d);
    numbered.sort_by_key(|&(n, _)| n);
    let parsed: Vec<_> = numbered.iter().map(|(_, b)| parse_obj(&String::from_utf8_lossy(b), d)).collect();
    let consistent = parsed.iter().all(|p| {
        p.as_ref().is_ok_and(|m| {
            let first = parsed[0].as_ref().unwrap();
            m.positions.len() == first.positions.len() && m.triangles == first.triangles
        })
    });
    match &got {
        Ok(anim) => {
            assert!(consistent, "read_obj_folder accepts a folder with a bad or differing frame");
            assert_eq!(anim.frames.len(), numbered.len());
            let first = parsed[0].as_ref().unwrap();
            assert!(anim.triangles == first.triangles);
            for (i, p) in parsed.iter().enumerate() {
                let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
                assert!(
                    bits(&anim.frames[i]) == bits(&p.as_ref().unwrap().positions),
                    "frame {i} is not frame_{}.obj (natural order)",
                    numbered[i].0
                );
            }
        }
        Err(e) => assert!(!consistent, "read_obj_folder refuses a consistent folder: {e}"),
    }
    let via = read_animation(d, None);
    assert_eq!(via.is_ok(), got.is_ok());
    if let (Ok(a), Ok(b)) = (&via, &got) {
        assert!(a.frames == b.frames && a.triangles == b.triangles);
    }
});
