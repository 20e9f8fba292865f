//! naga parses and validates every kernel, and the WGSL struct layouts match the Rust ones. Needs no GPU.
#![cfg(feature = "gpu")]

use hymesh::internals::kernels::CellGeom;
use hymesh::internals::{
    kernel_source, CheckParams, Chunk, DeltaParams, DELTA_CHECK_WGSL, FIT_ACCUMULATE_WGSL, OCTREE_CHECK_WGSL,
};

fn validate(name: &str, src: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let full = kernel_source(src);
    let module = naga::front::wgsl::parse_str(&full).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&full)));
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    assert!(
        module.entry_points.iter().any(|e| e.name == "main" && e.stage == naga::ShaderStage::Compute),
        "{name}: no compute entry point `main`"
    );
    (module, info)
}

/// Size and member offsets of WGSL struct `name`.
fn layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"))
        .1;
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => {
            (*span, members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect())
        }
        _ => panic!("{name} is not a struct"),
    }
}

#[test]
fn every_kernel_validates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name == "common.wgsl" || !name.ends_with(".wgsl") {
            continue;
        }
        // Each kernel has a CPU twin of the same name.
        let twin = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src/compute/kernels")
            .join(name.replace(".wgsl", ".rs"));
        assert!(twin.exists(), "{name} has no CPU twin {}", twin.display());
        validate(&name, &std::fs::read_to_string(&p).unwrap());
        seen += 1;
    }
    assert_eq!(seen, 3);
}

#[test]
fn struct_layouts_match_rust() {
    let (m, _) = validate("fit_accumulate", FIT_ACCUMULATE_WGSL);
    let (size, members) = layout(&m, "Cell");
    assert_eq!(size as usize, std::mem::size_of::<CellGeom>());
    let expect = [
        ("ox", std::mem::offset_of!(CellGeom, origin)),
        ("oy", std::mem::offset_of!(CellGeom, origin) + 4),
        ("oz", std::mem::offset_of!(CellGeom, origin) + 8),
        ("h", std::mem::offset_of!(CellGeom, h)),
        ("start", std::mem::offset_of!(CellGeom, start)),
        ("len", std::mem::offset_of!(CellGeom, len)),
    ];
    for (name, off) in expect {
        let got = members.iter().find(|(n, _)| n == name).unwrap().1;
        assert_eq!(got as usize, off, "Cell.{name}");
    }
    let (size, members) = layout(&m, "Chunk");
    assert_eq!(size as usize, std::mem::size_of::<Chunk>());
    assert_eq!(members[1], ("start".to_string(), std::mem::offset_of!(Chunk, start) as u32));
    assert_eq!(members[2], ("len".to_string(), std::mem::offset_of!(Chunk, len) as u32));

    let (m, _) = validate("octree_check", OCTREE_CHECK_WGSL);
    let (size, members) = layout(&m, "Params");
    assert_eq!(size as usize, std::mem::size_of::<CheckParams>());
    assert_eq!(members[0].1 as usize, std::mem::offset_of!(CheckParams, r2));
    assert_eq!(members[1].1 as usize, std::mem::offset_of!(CheckParams, slots));

    let (m, _) = validate("delta_check", DELTA_CHECK_WGSL);
    let (size, members) = layout(&m, "Params");
    assert_eq!(size as usize, std::mem::size_of::<DeltaParams>());
    for (name, off) in [
        ("min", std::mem::offset_of!(DeltaParams, min)),
        ("range", std::mem::offset_of!(DeltaParams, range)),
        ("r2", std::mem::offset_of!(DeltaParams, r2)),
        ("n", std::mem::offset_of!(DeltaParams, n)),
    ] {
        assert_eq!(members.iter().find(|(n, _)| n == name).unwrap().1 as usize, off, "Params.{name}");
    }
}
