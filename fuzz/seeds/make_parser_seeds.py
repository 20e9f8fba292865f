#!/usr/bin/env python3
"""Seed inputs for the parser fuzz targets (pc2, obj, obj_folder, gltf), written to OUT/<target>/.

PC2 and OBJ seeds are cut from the real data (../shared/data, samples/fox-walk): the first points
and frames, so that they stay small. glTF seeds are generated: a small skinned, morphing,
hierarchically animated mesh as .gltf with a data: URI, as .gltf with an external buffer.bin (the
obj_folder/gltf harness convention: JSON, NUL, buffer bytes), and as GLB, plus one without
animations. Usage: make_parser_seeds.py REPO_ROOT OUT
"""
import base64, json, os, struct, sys

root, out = sys.argv[1], sys.argv[2]
shared = os.path.join(root, "..", "shared", "data")
fox = os.path.join(root, "samples", "fox-walk")


def put(target, name, data):
    d = os.path.join(out, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


# --- PC2: the first P points of the first S samples of each real cache.
# Only the CC-BY caches: the Chicken and Dance licences do not allow redistributing their data.
for name in ["cesium-man", "rigged-simple"]:
    p = os.path.join(shared, name + ".pc2")
    if not os.path.exists(p):
        continue
    b = open(p, "rb").read()
    _, ver, pts, start, rate, samples = struct.unpack("<12siiffi", b[:32])
    for P, S in [(1, 1), (16, 3), (64, 2)]:
        body = b"".join(b[32 + (s * pts) * 12: 32 + (s * pts + P) * 12] for s in range(S))
        put("pc2", f"{name}-{P}x{S}.pc2", struct.pack("<12siiffi", b"POINTCACHE2\0", 1, P, start, rate, S) + body)

# --- OBJ: the first lines of fox-walk frames (v lines then the faces that only use them), and forms
# of face indices (v/vt, v//vn, v/vt/vn, negative), polygons, comments.
def obj_prefix(path, nv):
    lines = open(path).read().splitlines()
    vs = [l for l in lines if l.startswith("v ")][:nv]
    fs = []
    for l in lines:
        if l.startswith("f "):
            idx = [int(t.split("/")[0]) for t in l.split()[1:]]
            if max(idx) <= nv:
                fs.append(l)
    return ("\n".join(vs + fs) + "\n").encode()

frames = sorted(os.listdir(fox))
for nv in [3, 40]:
    put("obj", f"fox-{nv}.obj", obj_prefix(os.path.join(fox, frames[0]), nv))
put("obj", "forms.obj", b"# comment\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 -0.0\nvt 0 0\nvn 0 0 1\n"
    b"f 1/1 2/1 3/1\nf 1//1 3//1 4//1\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -4 -3 -2\ng x\no y\ns off\n")
put("obj", "crlf-exp.obj", b"v 1e-3 -2.5E+2 3\r\nv 0x1 inf 0\r\nv 1 2 3\r\nv 4 5 6\r\nf 1 2 3\r\n")

# --- OBJ folders: 2 or 3 frames, NUL between files.
for nv, n in [(3, 3), (40, 2)]:
    put("obj_folder", f"fox-{nv}x{n}", b"\x05" + b"\0".join(obj_prefix(os.path.join(fox, frames[i]), nv) for i in range(n)))
put("obj_folder", "differ", b"\x00" + b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\0v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 3 2\n")

# --- glTF.
def f32(xs): return struct.pack(f"<{len(xs)}f", *xs)

bin_ = bytearray(); views = []; accs = []
def view(data, target=None):
    while len(bin_) % 4: bin_.append(0)
    v = {"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data)}
    if target: v["target"] = target
    bin_.extend(data); views.append(v); return len(views) - 1
def acc(data, ctype, count, ty, **kw):
    a = {"bufferView": view(data), "componentType": ctype, "count": count, "type": ty}; a.update(kw)
    accs.append(a); return len(accs) - 1

pos = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 2, 0, 1, 2, 0]
p_acc = acc(f32(pos), 5126, 6, "VEC3", min=[0, 0, 0], max=[1, 2, 0])
idx = acc(struct.pack("<12H", 0, 1, 2, 0, 2, 3, 3, 2, 5, 3, 5, 4), 5123, 12, "SCALAR")
morph = acc(f32([0, 0, 0.5] * 6), 5126, 6, "VEC3", min=[0, 0, 0.5], max=[0, 0, 0.5])
joints = acc(bytes([0, 1, 0, 0] * 6), 5121, 6, "VEC4")
weights = acc(f32([1, 0, 0, 0] * 2 + [0.5, 0.5, 0, 0] * 2 + [0, 1, 0, 0] * 2), 5126, 6, "VEC4")
ibm = acc(f32([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] + [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1]), 5126, 2, "MAT4")
t_in = acc(f32([0, 0.5, 1]), 5126, 3, "SCALAR", min=[0], max=[1])
t_out = acc(f32([0, 0, 0, 0.2, 0, 0, 0, 0.1, 0]), 5126, 3, "VEC3")
r_out = acc(f32([0] * 4 + [0, 0, 0, 1] + [0] * 4 + [0] * 4 + [0, 0, 0.38268, 0.92388] + [0, 0, 0.1, 0] + [0] * 4 + [0, 0, 0.7071, 0.7071] + [0] * 4), 5126, 9, "VEC4")
w_out = acc(f32([0, 1, 0.5]), 5126, 3, "SCALAR")
anim_doc = {
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0, 3]}],
    "nodes": [
        {"children": [1], "translation": [0, 0, 0]},
        {"children": [2], "rotation": [0, 0, 0, 1]},
        {"translation": [0, 1, 0]},
        {"mesh": 0, "skin": 0},
        {"mesh": 1, "scale": [2, 2, 2]},
    ],
    "skins": [{"joints": [1, 2], "inverseBindMatrices": ibm, "skeleton": 0}],
    "meshes": [
        {"primitives": [{"attributes": {"POSITION": p_acc, "JOINTS_0": joints, "WEIGHTS_0": weights},
                          "indices": idx, "targets": [{"POSITION": morph}]}], "weights": [0]},
        {"primitives": [{"attributes": {"POSITION": p_acc}, "mode": 5}]},
    ],
    "animations": [{"name": "bend", "channels": [
        {"sampler": 0, "target": {"node": 0, "path": "translation"}},
        {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
        {"sampler": 2, "target": {"node": 3, "path": "weights"}}],
        "samplers": [{"input": t_in, "output": t_out, "interpolation": "LINEAR"},
                     {"input": t_in, "output": r_out, "interpolation": "CUBICSPLINE"},
                     {"input": t_in, "output": w_out, "interpolation": "STEP"}]}],
    "accessors": accs,
    "bufferViews": views,
}
anim_doc["nodes"].append({"mesh": 1})
anim_doc["scenes"][0]["nodes"].append(5)
data = bytes(bin_)

def with_buffer(doc, buf):
    d = json.loads(json.dumps(doc)); d["buffers"] = [buf]; return json.dumps(d, separators=(",", ":")).encode()

put("gltf", "embedded.gltf", with_buffer(anim_doc, {"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}))
put("gltf", "external.gltf", with_buffer(anim_doc, {"byteLength": len(data), "uri": "buffer.bin"}) + b"\0" + data)
js = with_buffer(anim_doc, {"byteLength": len(data)})
js += b" " * (-len(js) % 4); bn = data + b"\0" * (-len(data) % 4)
glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(js) + 8 + len(bn)) + struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(bn), b"BIN\0") + bn
put("gltf", "model.glb", glb)
rest = json.loads(json.dumps(anim_doc)); del rest["animations"]
put("gltf", "rest.gltf", with_buffer(rest, {"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}))
sparse = json.loads(json.dumps(rest))
sparse["accessors"].append({"componentType": 5126, "count": 6, "type": "VEC3", "bufferView": 0,
    "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 2}}})
sparse["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = len(sparse["accessors"]) - 1
put("gltf", "sparse.gltf", with_buffer(sparse, {"byteLength": len(data), "uri": "buffer.bin"}) + b"\0" + data)
