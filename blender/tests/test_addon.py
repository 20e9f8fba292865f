"""The add-on in Blender as a Python module (`bpy` from PyPI), headless: export an armature- and
shape-key-animated mesh and compare with Blender's own evaluation, import it back, and import a
stream made by the CLI from the shared data."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed in this Python")

import hymesh  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE.parent))
import hymesh_io  # noqa: E402

DATA = Path(os.environ.get("HYMESH_DATA", REPO.parent / "shared" / "data"))
CLI = Path(os.environ.get("HYMESH_CLI", REPO / "target" / "release" / "hymesh"))


@pytest.fixture(autouse=True)
def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    hymesh_io.register()
    yield
    hymesh_io.unregister()


def max_dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a.astype(np.float64) - b.astype(np.float64), axis=-1).max())


def mesh_positions(obj) -> np.ndarray:
    co = np.empty(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def evaluated(obj) -> np.ndarray:
    co, _ = hymesh_io.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get(), False)
    obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh_clear()
    return co


def make_rigged_tube(rings: int = 16, segments: int = 20, height: float = 4.0):
    """A tube skinned to a two-bone armature (weights blended by height), the upper bone bending
    over the clip, plus a keyed shape key that bulges it: armature, shape keys and a modifier."""
    verts, faces = [], []
    for r in range(rings):
        z = height * r / (rings - 1)
        for s in range(segments):
            a = 2 * math.pi * s / segments
            verts.append((0.5 * math.cos(a), 0.5 * math.sin(a), z))
    for r in range(rings - 1):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            faces.append((a, b, b + segments, a + segments))  # quads: the exporter triangulates
    mesh = bpy.data.meshes.new("tube")
    mesh.from_pydata(verts, [], faces)
    obj = bpy.data.objects.new("tube", mesh)
    scene = bpy.context.scene
    scene.collection.objects.link(obj)

    arm_data = bpy.data.armatures.new("rig")
    rig = bpy.data.objects.new("rig", arm_data)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    lower = arm_data.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, height / 2)
    upper = arm_data.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, height / 2), (0, 0, height)
    upper.parent = lower
    bpy.ops.object.mode_set(mode="OBJECT")

    g_lower, g_upper = obj.vertex_groups.new(name="lower"), obj.vertex_groups.new(name="upper")
    for i, (_, _, z) in enumerate(verts):
        w = min(max((z - height * 0.35) / (height * 0.3), 0.0), 1.0)
        g_lower.add([i], 1.0 - w, "REPLACE")
        g_upper.add([i], w, "REPLACE")
    mod = obj.modifiers.new("Armature", "ARMATURE")
    mod.object = rig

    obj.shape_key_add(name="Basis")
    bulge = obj.shape_key_add(name="bulge")
    for i, (x, y, z) in enumerate(verts):
        k = 1.0 + 0.3 * math.sin(math.pi * z / height)
        bulge.data[i].co = (x * k, y * k, z)

    scene.frame_start, scene.frame_end = 1, 24
    pb = rig.pose.bones["upper"]
    pb.rotation_mode = "XYZ"
    for f, angle, value in [(1, 0.0, 0.0), (12, 35.0, 1.0), (24, 70.0, 0.2)]:
        pb.rotation_euler = (math.radians(angle), 0, 0)
        pb.keyframe_insert("rotation_euler", frame=f)
        bulge.value = value
        bulge.keyframe_insert("value", frame=f)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def test_export_matches_blender_evaluation_and_imports_back(tmp_path: Path) -> None:
    obj = make_rigged_tube()
    scene = bpy.context.scene
    # Blender's evaluated positions, frame by frame (the reference).
    ref = []
    for f in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(f)
        ref.append(evaluated(obj))
    ref = np.stack(ref)
    rest = mesh_positions(obj)
    out = tmp_path / "tube.hym"
    assert bpy.ops.export_scene.hymesh(
        filepath=str(out), threshold="PERCENT", max_error_pct=0.2, keyframe_interval=8
    ) == {"FINISHED"}
    dec = hymesh.Decoder(out)
    assert (dec.frame_count, dec.vertex_count) == (24, len(rest))
    # Quads became two triangles each.
    assert dec.triangle_count == 2 * len(obj.data.polygons)
    back = dec.decode_all()
    assert max_dist(back, ref) <= dec.max_error
    # The animation is real: the armature and the shape key move vertices far beyond the bound.
    assert max_dist(ref[-1], ref[0]) > 50 * dec.max_error
    assert max_dist(ref[11], rest) > 50 * dec.max_error
    # Export restored the current frame and left the source unchanged.
    assert scene.frame_current == 24

    bpy.ops.object.select_all(action="DESELECT")
    assert bpy.ops.import_scene.hymesh(filepath=str(out), frame_start=1) == {"FINISHED"}
    imp = next(o for o in scene.objects if o.type == "MESH" and o.hymesh.filepath)
    assert imp.data.shape_keys is None  # streamed, not expanded into shape keys
    s = imp.hymesh
    assert (s.frame_count, s.vertex_count) == (24, len(rest))
    assert s.bound == pytest.approx(dec.max_error, rel=1e-6)
    assert s.ratio == pytest.approx(dec.ratio, rel=1e-6)
    for f in [1, 2, 3, 10, 24, 5, 17, 30, 0]:
        scene.frame_set(f)
        i = min(max(f - 1, 0), 23)
        np.testing.assert_array_equal(mesh_positions(imp), back[i])
        # The evaluated mesh (what renders) has the frame too, and is within the bound of Blender's.
        np.testing.assert_array_equal(evaluated(imp), back[i])
        assert max_dist(evaluated(imp), ref[i]) <= dec.max_error


def test_export_absolute_threshold_and_failure_leaves_no_file(tmp_path: Path) -> None:
    obj = make_rigged_tube(rings=6, segments=8)
    out = tmp_path / "abs.hym"
    assert bpy.ops.export_scene.hymesh(filepath=str(out), threshold="ABSOLUTE", max_error=0.004, mode="delta") == {
        "FINISHED"
    }
    assert hymesh.Decoder(out).max_error == pytest.approx(0.004)
    # A topology change mid-clip (a Decimate-like edit) is refused without leaving a partial file.
    bad = tmp_path / "bad.hym"
    weld = obj.modifiers.new("weld", "WELD")
    weld.merge_threshold = 0.0
    obj.keyframe_insert('modifiers["weld"].merge_threshold', frame=1)
    weld.merge_threshold = 10.0
    obj.keyframe_insert('modifiers["weld"].merge_threshold', frame=20)
    with pytest.raises(RuntimeError, match="vertices"):
        bpy.ops.export_scene.hymesh(filepath=str(bad), threshold="ABSOLUTE", max_error=0.004)
    assert not bad.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["abs.hym"]


def test_import_a_cli_stream_of_the_shared_data(tmp_path: Path) -> None:
    if not CLI.exists():
        pytest.fail(f"{CLI} is missing: run `cargo build --release` first (or set HYMESH_CLI)")
    src = DATA / "rigged-simple.pc2"
    out = tmp_path / "rigged-simple.hym"
    r = subprocess.run(
        [str(CLI), "encode", str(src), "-o", str(out), "--max-error-pct", "0.1", "--keyframe-interval", "40"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    orig = hymesh.read_animation(src)
    dec = hymesh.Decoder(out)
    assert bpy.ops.import_scene.hymesh(filepath=str(out), frame_start=1) == {"FINISHED"}
    obj = bpy.context.scene.objects["rigged-simple"]
    scene = bpy.context.scene
    assert (scene.frame_start, scene.frame_end) == (1, dec.frame_count)
    tris = np.array([p.vertices[:] for p in obj.data.polygons])
    np.testing.assert_array_equal(tris, dec.triangles)
    for f in list(range(1, dec.frame_count + 1, 7)) + [dec.frame_count, 2]:
        scene.frame_set(f)
        got = mesh_positions(obj)
        np.testing.assert_array_equal(got, dec.frame(f - 1))
        assert max_dist(got, orig.positions[f - 1]) <= dec.max_error
    assert obj.hymesh.bound == pytest.approx(dec.max_error, rel=1e-6)
