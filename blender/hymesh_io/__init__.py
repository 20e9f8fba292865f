"""hymesh for Blender: import and export ``.hym`` animated meshes.

*File > Import > hymesh (.hym)* creates the mesh and plays its animation by streaming frames from the
file during playback: a frame-change handler decodes the scene frame's positions and writes them
into the mesh, as the Mesh Sequence Cache modifier does for Alembic. Nothing is expanded into shape
keys, so a long clip costs the memory of one frame (and the decoder's file buffer).

*File > Export > hymesh (.hym)* evaluates the active object's deformed mesh (armature, shape keys,
modifiers) over the scene's frame range and encodes it frame by frame with the threshold chosen in
the dialog, with progress in the status bar.

The add-on needs the ``hymesh`` Python package in Blender's Python: the extension build bundles the
wheel (see docs/PYTHON.md, "Blender").
"""

from __future__ import annotations

bl_info = {
    "name": "hymesh (.hym) animated meshes",
    "author": "hymesh contributors",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "File > Import / Export > hymesh (.hym); Properties > Object > hymesh",
    "description": "Import (streamed playback) and export of hymesh animated mesh streams",
    "category": "Import-Export",
}

import os

import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

import hymesh

# Open decoders by absolute path: the file is read once, frames are decoded on demand (a frame
# after the previous one continues from it; a jump starts at the key frame before it).
_decoders: dict[str, hymesh.Decoder] = {}


def decoder_for(path: str) -> hymesh.Decoder:
    full = os.path.normpath(bpy.path.abspath(path))
    dec = _decoders.get(full)
    if dec is None:
        dec = hymesh.Decoder(full)
        _decoders[full] = dec
    return dec


class HymeshObjectSettings(bpy.types.PropertyGroup):
    filepath: StringProperty(name="File", subtype="FILE_PATH", description="The .hym stream this mesh plays")
    frame_start: IntProperty(name="Start Frame", default=1, description="Scene frame showing the stream's frame 0")
    # Shown in the panel; filled from the stream's header at import.
    frame_count: IntProperty(name="Frames")
    vertex_count: IntProperty(name="Vertices")
    bound: FloatProperty(name="Bound", precision=6, description="Guaranteed maximum error per vertex")
    ratio: FloatProperty(name="Ratio", precision=2, description="Compression ratio against float32 positions")
    # The stream frame the mesh holds now (-1: none yet), so that a redraw decodes nothing.
    loaded_frame: IntProperty(default=-1, options={"HIDDEN", "SKIP_SAVE"})


def stream_frame(settings: HymeshObjectSettings, scene_frame: int) -> int:
    """The stream frame shown at `scene_frame`: held at the first and last outside the clip."""
    return min(max(scene_frame - settings.frame_start, 0), max(settings.frame_count - 1, 0))


def apply_frame(obj: bpy.types.Object, scene_frame: int) -> bool:
    """Writes the stream frame for `scene_frame` into `obj`'s mesh; False when it cannot."""
    s = obj.hymesh
    mesh = obj.data
    try:
        dec = decoder_for(s.filepath)
    except hymesh.HymeshError as e:
        print(f"hymesh: {obj.name}: {e}")
        return False
    if len(mesh.vertices) != dec.vertex_count:
        print(f"hymesh: {obj.name}: the mesh has {len(mesh.vertices)} vertices, the stream {dec.vertex_count}")
        return False
    i = stream_frame(s, scene_frame)
    if s.loaded_frame == i:
        return True
    try:
        co = dec.frame(i)
    except hymesh.HymeshError as e:
        print(f"hymesh: {obj.name}: frame {i}: {e}")
        return False
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.update()
    s.loaded_frame = i
    return True


@persistent
def _on_frame_change(scene: bpy.types.Scene, _depsgraph=None) -> None:
    # Before the depsgraph evaluates the frame, so modifiers on top and renders see the new positions.
    for obj in scene.objects:
        if obj.type == "MESH" and obj.hymesh.filepath:
            apply_frame(obj, scene.frame_current)


@persistent
def _on_load(_scene=None, _depsgraph=None) -> None:
    _decoders.clear()
    for obj in bpy.data.objects:
        if obj.type == "MESH" and obj.hymesh.filepath:
            obj.hymesh.loaded_frame = -1


def import_hym(context: bpy.types.Context, filepath: str, frame_start: int, set_frame_range: bool) -> bpy.types.Object:
    dec = decoder_for(filepath)
    name = os.path.splitext(os.path.basename(filepath))[0]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(dec.frame(0).tolist(), [], dec.triangles.tolist())
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    context.collection.objects.link(obj)
    s = obj.hymesh
    s.filepath = filepath
    s.frame_start = frame_start
    s.frame_count = dec.frame_count
    s.vertex_count = dec.vertex_count
    s.bound = dec.max_error
    s.ratio = dec.ratio
    s.loaded_frame = 0
    scene = context.scene
    if set_frame_range:
        scene.frame_start = frame_start
        scene.frame_end = frame_start + dec.frame_count - 1
        if dec.frame_rate:
            scene.render.fps = max(1, round(dec.frame_rate))
            scene.render.fps_base = scene.render.fps / dec.frame_rate
    apply_frame(obj, scene.frame_current)
    return obj


class IMPORT_SCENE_OT_hymesh(bpy.types.Operator, ImportHelper):
    """Import a hymesh .hym animated mesh (frames stream from the file during playback)"""

    bl_idname = "import_scene.hymesh"
    bl_label = "Import hymesh"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".hym"
    filter_glob: StringProperty(default="*.hym", options={"HIDDEN"})
    frame_start: IntProperty(name="Start Frame", default=1, description="Scene frame showing the stream's frame 0")
    set_frame_range: BoolProperty(name="Set Frame Range", default=True, description="Fit the scene's range and rate")

    def execute(self, context):
        try:
            obj = import_hym(context, self.filepath, self.frame_start, self.set_frame_range)
        except hymesh.HymeshError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        s = obj.hymesh
        self.report({"INFO"}, f"{obj.name}: {s.vertex_count} vertices x {s.frame_count} frames, bound {s.bound:.4g}")
        return {"FINISHED"}


def evaluated_positions(obj: bpy.types.Object, depsgraph, world_space: bool) -> tuple[np.ndarray, bpy.types.Mesh]:
    """The evaluated (deformed) mesh's vertex positions, float32 (vertices, 3); the caller clears
    the temporary mesh with ``to_mesh_clear``."""
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    if world_space:
        m = np.array(ev.matrix_world, dtype=np.float64)
        co = (co @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
    return co, me


def export_hym(
    context: bpy.types.Context,
    obj: bpy.types.Object,
    filepath: str,
    *,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 30,
    mode: str = "best",
    world_space: bool = False,
    progress=None,
) -> int:
    """Encodes `obj`'s evaluated mesh over the scene's frame range into `filepath`; returns the
    frame count. The stream encoder takes one frame at a time, so memory does not grow with length."""
    scene = context.scene
    frames = range(scene.frame_start, scene.frame_end + 1)
    if not frames:
        raise hymesh.HymeshValueError("the scene's frame range is empty")
    keep = scene.frame_current
    depsgraph = context.evaluated_depsgraph_get()
    try:
        scene.frame_set(frames[0])
        co, me = evaluated_positions(obj, depsgraph, world_space)
        me.calc_loop_triangles()
        tris = np.empty(len(me.loop_triangles) * 3, dtype=np.int64)
        me.loop_triangles.foreach_get("vertices", tris)
        obj.evaluated_get(depsgraph).to_mesh_clear()
        # An exception in the block (a frame with another vertex count, a cancelled export)
        # abandons the stream: the file is written whole or not at all.
        with hymesh.StreamEncoder(
            filepath,
            tris.reshape(-1, 3),
            max_error=max_error,
            max_error_pct=max_error_pct,
            keyframe_interval=keyframe_interval,
            mode=mode,
        ) as enc:
            for k, f in enumerate(frames):
                if k:
                    scene.frame_set(f)
                    co, _ = evaluated_positions(obj, depsgraph, world_space)
                    obj.evaluated_get(depsgraph).to_mesh_clear()
                enc.write(co)
                if progress:
                    progress(k + 1, len(frames))
    finally:
        scene.frame_set(keep)
    return len(frames)


class EXPORT_SCENE_OT_hymesh(bpy.types.Operator, ExportHelper):
    """Export the active object's deformed mesh over the scene's frame range as a hymesh .hym stream"""

    bl_idname = "export_scene.hymesh"
    bl_label = "Export hymesh"
    filename_ext = ".hym"
    filter_glob: StringProperty(default="*.hym", options={"HIDDEN"})
    threshold: EnumProperty(
        name="Threshold",
        items=[
            ("PERCENT", "Percent of Size", "A percentage of the largest extent of the first frame's bounding box"),
            ("ABSOLUTE", "Distance", "A distance in scene units"),
        ],
        default="PERCENT",
    )
    max_error_pct: FloatProperty(name="Max Error %", default=0.1, min=1e-6, max=100.0, precision=4)
    max_error: FloatProperty(name="Max Error", default=0.001, min=1e-9, precision=6, subtype="DISTANCE")
    keyframe_interval: IntProperty(
        name="Key Frame Interval", default=30, min=0, description="A seek point every N frames (0: frame 0 only)"
    )
    mode: EnumProperty(
        name="Coders",
        items=[
            ("best", "Best", "Every coder per frame, the smallest kept"),
            ("hybrid", "Hybrid", "Octree or delta per frame (the paper's hybrid)"),
            ("octree", "Octree", "The octree motion coder only"),
            ("delta", "Delta", "The delta coder only"),
        ],
        default="best",
    )
    world_space: BoolProperty(name="World Space", default=False, description="Apply the object's transform")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type in {"MESH", "CURVE", "SURFACE", "META", "FONT"}

    def execute(self, context):
        obj = context.active_object
        wm = context.window_manager
        n = context.scene.frame_end - context.scene.frame_start + 1
        wm.progress_begin(0, max(n, 1))
        workspace = context.workspace

        def progress(done: int, total: int) -> None:
            wm.progress_update(done)
            if workspace is not None:
                workspace.status_text_set(f"hymesh: encoding frame {done} of {total}")

        kw = {"max_error_pct": self.max_error_pct} if self.threshold == "PERCENT" else {"max_error": self.max_error}
        try:
            frames = export_hym(
                context,
                obj,
                self.filepath,
                keyframe_interval=self.keyframe_interval,
                mode=self.mode,
                world_space=self.world_space,
                progress=progress,
                **kw,
            )
        except hymesh.HymeshError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
            if workspace is not None:
                workspace.status_text_set(None)
        dec = hymesh.Decoder(self.filepath)
        self.report(
            {"INFO"}, f"{obj.name}: {frames} frames, bound {dec.max_error:.4g}, ratio {dec.ratio:.1f}:1 -> {self.filepath}"
        )
        return {"FINISHED"}


class OBJECT_PT_hymesh(bpy.types.Panel):
    bl_label = "hymesh"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type == "MESH" and obj.hymesh.filepath

    def draw(self, context):
        s = context.object.hymesh
        col = self.layout.column()
        col.prop(s, "filepath")
        col.prop(s, "frame_start")
        info = col.column()
        info.enabled = False
        info.prop(s, "frame_count")
        info.prop(s, "vertex_count")
        info.prop(s, "bound")
        info.prop(s, "ratio")


def _menu_import(self, _context):
    self.layout.operator(IMPORT_SCENE_OT_hymesh.bl_idname, text="hymesh (.hym)")


def _menu_export(self, _context):
    self.layout.operator(EXPORT_SCENE_OT_hymesh.bl_idname, text="hymesh (.hym)")


_classes = (HymeshObjectSettings, IMPORT_SCENE_OT_hymesh, EXPORT_SCENE_OT_hymesh, OBJECT_PT_hymesh)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Object.hymesh = PointerProperty(type=HymeshObjectSettings)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)
    if _on_frame_change not in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.append(_on_frame_change)
    if _on_load not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(_on_load)


def unregister() -> None:
    for lst, fn in ((bpy.app.handlers.frame_change_pre, _on_frame_change), (bpy.app.handlers.load_post, _on_load)):
        if fn in lst:
            lst.remove(fn)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    del bpy.types.Object.hymesh
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
    _decoders.clear()
