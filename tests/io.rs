//! hymesh's OBJ reader against an independent one (tobj): same positions, same triangles, once
//! tobj's renumbering (vertices in order of first use by a face) is undone.

mod common;

use std::path::Path;

fn cross_check(text: &str) {
    let ours = hymesh::io::parse_obj(text, Path::new("test.obj")).unwrap();
    let opts = tobj::LoadOptions { triangulate: true, ..Default::default() };
    let (models, _) =
        tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| Err(tobj::LoadError::OpenFileFailed)).unwrap();
    let mut tobj_tris: Vec<[[u32; 3]; 3]> = Vec::new();
    for m in &models {
        let pos = &m.mesh.positions;
        let at = |i: u32| -> [u32; 3] {
            let i = i as usize * 3;
            [pos[i].to_bits(), pos[i + 1].to_bits(), pos[i + 2].to_bits()]
        };
        for t in m.mesh.indices.chunks_exact(3) {
            tobj_tris.push([at(t[0]), at(t[1]), at(t[2])]);
        }
    }
    let at = |i: u32| -> [u32; 3] { ours.positions[i as usize].map(f32::to_bits) };
    let ours_tris: Vec<[[u32; 3]; 3]> = ours.triangles.iter().map(|t| [at(t[0]), at(t[1]), at(t[2])]).collect();
    // Both fan-triangulate in face order: the triangles, as position triples, agree one for one.
    assert_eq!(ours_tris, tobj_tris);
    // Positions keep the file's `v` order (what a PC2 cache relies on).
    let v_lines: Vec<[f32; 3]> = text
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let c: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect();
    assert_eq!(ours.positions, v_lines);
}

#[test]
fn matches_tobj_on_generated_meshes() {
    // Quads and a pentagon, slashes, negative indices, an unused vertex and out-of-order first use.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 9 9 9\nv 3 0.5 0\n\
                f 3/1 4/2 1/3 2/4\nf 2//1 5//1 6//1 3//1\nf -3 -4 6\nf 5 8 6 3 2\n";
    cross_check(text);
}

#[test]
fn matches_tobj_on_the_shared_meshes() {
    let Some(data) = common::shared_data() else { return };
    for name in ["chicken.obj", "cesium-man.obj", "rigged-simple.obj"] {
        cross_check(&std::fs::read_to_string(data.join(name)).unwrap());
    }
    cross_check(
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/fox-walk/frame_0000.obj"))
            .unwrap(),
    );
}
