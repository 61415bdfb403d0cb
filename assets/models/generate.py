#!/usr/bin/env python3
"""Writes the glTF models in this folder. Run from anywhere: python3 assets/models/generate.py

Every model is built from scratch here (no third-party data), so they are ours to license
(see assets/LICENSES.md). The cube and plane use exactly the vertex order of the engine's
Mesh::cube and Mesh::plane, so a model and a hand-written scene file can be compared pixel
for pixel.

- textured_box.gltf (+ .bin + checker.png): a cube with a baseColor texture; external buffer
  and image files.
- hierarchy.glb: three cubes in a parent → child → grandchild hierarchy (TRS and a matrix
  node); binary container; 16-bit indices; the grandchild's mesh has no normals (the importer
  generates them).
- lights_camera.gltf: a floor and a cube under KHR_lights_punctual point, spot and
  directional lights, seen by a perspective camera; one base64-embedded buffer; 32-bit indices.
- animated_arm.gltf: what moves. A column skinned to a chain of three joints (base → mid →
  tip) with eight influences per vertex (JOINTS_0 as unsigned bytes with float weights,
  JOINTS_1 as unsigned shorts with normalised unsigned-byte weights), a bumped flag with one
  morph target (position and normal deltas; mesh weights 0, node weights 0.25), and two
  clips that between them use every channel path and every interpolation: "Bend" (LINEAR
  rotation, CUBICSPLINE rotation, STEP translation, LINEAR weights) and "Wave" (STEP
  rotation, CUBICSPLINE weights, LINEAR scale). One base64-embedded buffer.
"""
import base64
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def cube(size=1.0):
    h = 0.5 * size
    positions, normals, uvs, indices = [], [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = sign
            t1 = [1.0 if i == (axis + 1) % 3 else 0.0 for i in range(3)]
            t2 = [n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]]
            base = len(positions)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append([(n[i] + t1[i] * a + t2[i] * b) * h for i in range(3)])
                normals.append(list(n))
                uvs.append([(a + 1) * 0.5, (b + 1) * 0.5])
            indices += [base, base + 1, base + 2, base, base + 2, base + 3]
    return positions, normals, uvs, indices


def plane(size):
    positions, uvs = [], []
    for iz in range(2):
        for ix in range(2):
            u, v = float(ix), float(iz)
            positions.append([(u - 0.5) * size, 0.0, (v - 0.5) * size])
            uvs.append([u, v])
    return positions, [[0.0, 1.0, 0.0]] * 4, uvs, [0, 2, 1, 1, 2, 3]


class Builder:
    """Accumulates one buffer, its views and accessors."""

    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def _view(self, payload, target):
        while len(self.data) % 4:
            self.data.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.data), "byteLength": len(payload), "target": target})
        self.data += payload
        return len(self.views) - 1

    def floats(self, rows, kind):
        flat = [x for row in rows for x in row]
        view = self._view(struct.pack("<%df" % len(flat), *flat), 34962)
        acc = {"bufferView": view, "componentType": 5126, "count": len(rows), "type": kind}
        if kind == "VEC3":
            acc["min"] = [min(r[i] for r in rows) for i in range(3)]
            acc["max"] = [max(r[i] for r in rows) for i in range(3)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def indices(self, values, wide):
        fmt, ctype = ("<%dI", 5125) if wide else ("<%dH", 5123)
        view = self._view(struct.pack(fmt % len(values), *values), 34963)
        self.accessors.append({"bufferView": view, "componentType": ctype, "count": len(values), "type": "SCALAR"})
        return len(self.accessors) - 1

    def primitive(self, geometry, material, wide=False, with_normals=True):
        positions, normals, uvs, indices = geometry
        attributes = {"POSITION": self.floats(positions, "VEC3"), "TEXCOORD_0": self.floats(uvs, "VEC2")}
        if with_normals:
            attributes["NORMAL"] = self.floats(normals, "VEC3")
        return {"attributes": attributes, "indices": self.indices(indices, wide), "material": material}


def material(name, colour, metallic=0.0, roughness=0.5, texture=None):
    pbr = {"baseColorFactor": colour + [1.0], "metallicFactor": metallic, "roughnessFactor": roughness}
    if texture is not None:
        pbr["baseColorTexture"] = {"index": texture}
    return {"name": name, "pbrMetallicRoughness": pbr}


def png(width, height, pixels):
    raw = b"".join(b"\x00" + bytes(pixels[y * width * 4:(y + 1) * width * 4]) for y in range(height))
    chunk = lambda tag, body: struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)
    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


def document(builder, **parts):
    doc = {"asset": {"version": "2.0", "generator": "assets/models/generate.py"}, "scene": 0}
    doc.update(parts)
    doc["bufferViews"], doc["accessors"] = builder.views, builder.accessors
    return doc


def textured_box():
    b = Builder()
    prim = b.primitive(cube(1.0), 0)
    doc = document(
        b,
        scenes=[{"nodes": [0]}],
        nodes=[{"name": "box", "mesh": 0}],
        meshes=[{"name": "box", "primitives": [prim]}],
        materials=[material("checkered", [1.0, 1.0, 1.0], texture=0)],
        textures=[{"source": 0, "sampler": 0}],
        samplers=[{"wrapS": 10497, "wrapT": 10497}],
        images=[{"uri": "checker.png"}],
        buffers=[{"uri": "textured_box.bin", "byteLength": len(b.data)}],
    )
    pixels = []
    for y in range(8):
        for x in range(8):
            pixels += [230, 200, 60, 255] if (x // 2 + y // 2) % 2 == 0 else [40, 70, 160, 255]
    with open(os.path.join(HERE, "checker.png"), "wb") as f:
        f.write(png(8, 8, pixels))
    with open(os.path.join(HERE, "textured_box.bin"), "wb") as f:
        f.write(b.data)
    with open(os.path.join(HERE, "textured_box.gltf"), "w") as f:
        json.dump(doc, f, indent=1)


def hierarchy():
    b = Builder()
    meshes = [
        {"name": "big", "primitives": [b.primitive(cube(1.0), 0)]},
        {"name": "middle", "primitives": [b.primitive(cube(1.0), 1)]},
        {"name": "small", "primitives": [b.primitive(cube(1.0), 2, with_normals=False)]},
    ]
    nodes = [
        {"name": "root", "mesh": 0, "translation": [0.0, 0.5, 0.0], "children": [1]},
        # A half turn about Y: an exact quaternion.
        {"name": "child", "mesh": 1, "translation": [1.5, 0.0, 0.0], "rotation": [0.0, 1.0, 0.0, 0.0], "scale": [0.5, 0.5, 0.5], "children": [2]},
        # The same as translation (0, 1.25, 0), scale 0.5, written as a matrix (column-major).
        {"name": "grandchild", "mesh": 2, "matrix": [0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 1.25, 0, 1]},
    ]
    doc = document(
        b,
        scenes=[{"nodes": [0]}],
        nodes=nodes,
        meshes=meshes,
        materials=[material("violet", [0.5, 0.25, 0.75]), material("teal", [0.25, 0.5, 0.5]), material("sand", [0.75, 0.5, 0.25])],
        buffers=[{"byteLength": len(b.data)}],
    )
    body = json.dumps(doc, separators=(",", ":")).encode()
    body += b" " * (-len(body) % 4)
    blob = bytes(b.data) + b"\x00" * (-len(b.data) % 4)
    glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(body) + 8 + len(blob))
    glb += struct.pack("<II", len(body), 0x4E4F534A) + body + struct.pack("<II", len(blob), 0x004E4942) + blob
    with open(os.path.join(HERE, "hierarchy.glb"), "wb") as f:
        f.write(glb)


def column(width, height, rings):
    """A square column along +Y from 0 to `height`, its four sides cut into `rings` bands
    (flat normals per side), with caps."""
    h = 0.5 * width
    positions, normals, uvs, indices = [], [], [], []
    sides = [((1, 0, 0), (0, 0, -1)), ((-1, 0, 0), (0, 0, 1)), ((0, 0, 1), (1, 0, 0)), ((0, 0, -1), (-1, 0, 0))]
    for n, t in sides:
        base = len(positions)
        for r in range(rings + 1):
            y = height * r / rings
            for a in (-1, 1):
                positions.append([n[0] * h + t[0] * a * h, y, n[2] * h + t[2] * a * h])
                normals.append(list(n))
                uvs.append([(a + 1) * 0.5, r / rings])
        for r in range(rings):
            i = base + 2 * r
            # Counter-clockwise seen from outside: t × up = n.
            indices += [i, i + 1, i + 3, i, i + 3, i + 2]
    for y, ny in ((0.0, -1.0), (height, 1.0)):
        base = len(positions)
        for x, z in ((-h, -h), (h, -h), (h, h), (-h, h)):
            positions.append([x, y, z])
            normals.append([0.0, ny, 0.0])
            uvs.append([0.5 + x, 0.5 + z])
        quad = [base, base + 2, base + 1, base, base + 3, base + 2] if ny > 0 else [base, base + 1, base + 2, base, base + 2, base + 3]
        indices += quad
    return positions, normals, uvs, indices


def smooth(edge0, edge1, x):
    t = min(max((x - edge0) / (edge1 - edge0), 0.0), 1.0)
    return t * t * (3 - 2 * t)


def quaternion_z(degrees):
    half = math.radians(degrees) / 2
    return [0.0, 0.0, math.sin(half), math.cos(half)]


def animated_arm():
    b = Builder()
    height = 3.0
    arm = column(0.4, height, 12)
    positions = arm[0]
    prim = b.primitive(arm, 0)
    # Influences: base → mid over y in [0.75, 2.25] (set 0), mid → tip over [1.5, 3] with the
    # tip's share in set 1, so both sets matter.
    joints0, weights0, joints1, weights1 = [], [], [], []
    for p in positions:
        y = p[1]
        to_mid = smooth(0.75, 2.25, y)
        to_tip = smooth(1.5, 3.0, y) * 0.5
        w = [1.0 - to_mid, to_mid * (1.0 - to_tip), 0.0, 0.0]
        joints0.append([0, 1, 0, 0])
        tip = to_mid * to_tip
        weights1.append([round(tip * 255), 0, 0, 0])
        # The float set takes the rest, so that the sum is 1 up to the byte's rounding.
        rest = 1.0 - weights1[-1][0] / 255.0
        total = w[0] + w[1]
        weights0.append([w[0] / total * rest, w[1] / total * rest, 0.0, 0.0])
        joints1.append([2, 0, 0, 0])
    prim["attributes"]["WEIGHTS_0"] = b.floats(weights0, "VEC4")
    view = b._view(struct.pack("<%dB" % (4 * len(joints0)), *[j for row in joints0 for j in row]), 34962)
    b.accessors.append({"bufferView": view, "componentType": 5121, "count": len(joints0), "type": "VEC4"})
    prim["attributes"]["JOINTS_0"] = len(b.accessors) - 1
    view = b._view(struct.pack("<%dH" % (4 * len(joints1)), *[j for row in joints1 for j in row]), 34962)
    b.accessors.append({"bufferView": view, "componentType": 5123, "count": len(joints1), "type": "VEC4"})
    prim["attributes"]["JOINTS_1"] = len(b.accessors) - 1
    view = b._view(struct.pack("<%dB" % (4 * len(weights1)), *[w for row in weights1 for w in row]), 34962)
    b.accessors.append({"bufferView": view, "componentType": 5121, "normalized": True, "count": len(weights1), "type": "VEC4"})
    prim["attributes"]["WEIGHTS_1"] = len(b.accessors) - 1
    # Inverse bind matrices: the joints stand at y = 0, 1.5 and 3 (column-major).
    ibm = []
    for y in (0.0, 1.5, 3.0):
        ibm.append([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -y, 0, 1])
    ibm_accessor = b.floats(ibm, "MAT4")

    # The flag: a 1.6 × 1.6 plane of 6 × 6 quads, a bump in its middle as the morph target.
    s = 6
    fp, fn, fu, fi = [], [], [], []
    for iz in range(s + 1):
        for ix in range(s + 1):
            u, v = ix / s, iz / s
            fp.append([(u - 0.5) * 1.6, 0.0, (v - 0.5) * 1.6])
            fn.append([0.0, 1.0, 0.0])
            fu.append([u, v])
    for iz in range(s):
        for ix in range(s):
            i = iz * (s + 1) + ix
            fi += [i, i + s + 1, i + 1, i + 1, i + s + 1, i + s + 2]
    flag = b.primitive((fp, fn, fu, fi), 1)
    bump, bump_normals = [], []
    for p in fp:
        r2 = (p[0] ** 2 + p[2] ** 2) / 0.36
        height_here = 0.6 * math.exp(-r2)
        bump.append([0.0, height_here, 0.0])
        # The bump's normal minus the flat one: (−∂h/∂x, 1, −∂h/∂z) normalised, less (0, 1, 0).
        gx = -2 * p[0] / 0.36 * height_here
        gz = -2 * p[2] / 0.36 * height_here
        length = math.sqrt(gx * gx + 1 + gz * gz)
        bump_normals.append([-gx / length, 1 / length - 1.0, -gz / length])
    flag["targets"] = [{"POSITION": b.floats(bump, "VEC3"), "NORMAL": b.floats(bump_normals, "VEC3")}]

    def times(values):
        view = b._view(struct.pack("<%df" % len(values), *values), None)
        b.views[view].pop("target")
        b.accessors.append({"bufferView": view, "componentType": 5126, "count": len(values), "type": "SCALAR", "min": [min(values)], "max": [max(values)]})
        return len(b.accessors) - 1

    def outputs(rows, kind):
        view = b._view(struct.pack("<%df" % sum(len(r) for r in rows), *[x for r in rows for x in r]), None)
        b.views[view].pop("target")
        b.accessors.append({"bufferView": view, "componentType": 5126, "count": len(rows), "type": kind})
        return len(b.accessors) - 1

    zero4 = [0.0, 0.0, 0.0, 0.0]
    bend = {
        "name": "Bend",
        "samplers": [
            {"input": times([0.0, 1.0, 2.0]), "output": outputs([quaternion_z(0), quaternion_z(50), quaternion_z(0)], "VEC4"), "interpolation": "LINEAR"},
            {"input": times([0.0, 2.0]), "output": outputs([zero4, quaternion_z(0), zero4, zero4, quaternion_z(-70), zero4], "VEC4"), "interpolation": "CUBICSPLINE"},
            {"input": times([0.0, 1.0]), "output": outputs([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]], "VEC3"), "interpolation": "STEP"},
            {"input": times([0.0, 1.0, 2.0]), "output": outputs([[0.0], [1.0], [0.0]], "SCALAR"), "interpolation": "LINEAR"},
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
            {"sampler": 1, "target": {"node": 3, "path": "rotation"}},
            {"sampler": 2, "target": {"node": 1, "path": "translation"}},
            {"sampler": 3, "target": {"node": 4, "path": "weights"}},
        ],
    }
    wave = {
        "name": "Wave",
        "samplers": [
            {"input": times([0.0, 0.5, 1.0]), "output": outputs([quaternion_z(-30), quaternion_z(30), quaternion_z(-30)], "VEC4"), "interpolation": "STEP"},
            {"input": times([0.0, 1.5]), "output": outputs([[0.0], [0.0], [2.0], [0.0], [1.0], [0.0]], "SCALAR"), "interpolation": "CUBICSPLINE"},
            {"input": times([0.0, 1.5]), "output": outputs([[1.0, 1.0, 1.0], [1.2, 0.8, 1.2]], "VEC3"), "interpolation": "LINEAR"},
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
            {"sampler": 1, "target": {"node": 4, "path": "weights"}},
            {"sampler": 2, "target": {"node": 1, "path": "scale"}},
        ],
    }
    nodes = [
        {"name": "arm", "mesh": 0, "skin": 0},
        {"name": "base", "children": [2]},
        {"name": "mid", "translation": [0.0, 1.5, 0.0], "children": [3]},
        {"name": "tip", "translation": [0.0, 1.5, 0.0]},
        {"name": "flag", "mesh": 1, "translation": [1.6, 0.0, 0.0], "weights": [0.25]},
    ]
    data = bytes(b.data)
    doc = document(
        b,
        scenes=[{"nodes": [0, 1, 4]}],
        nodes=nodes,
        meshes=[{"name": "arm", "primitives": [prim]}, {"name": "flag", "primitives": [flag], "weights": [0.0]}],
        skins=[{"name": "chain", "joints": [1, 2, 3], "inverseBindMatrices": ibm_accessor, "skeleton": 1}],
        animations=[bend, wave],
        materials=[material("clay", [0.8, 0.45, 0.3]), material("cloth", [0.3, 0.55, 0.8], roughness=0.7)],
        buffers=[{"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
    )
    with open(os.path.join(HERE, "animated_arm.gltf"), "w") as f:
        json.dump(doc, f, indent=1)


def quaternion_x(degrees):
    half = math.radians(degrees) / 2
    return [math.sin(half), 0.0, 0.0, math.cos(half)]


def lights_camera():
    b = Builder()
    meshes = [
        {"name": "floor", "primitives": [b.primitive(plane(10.0), 0, wide=True)]},
        {"name": "box", "primitives": [b.primitive(cube(1.0), 1, wide=True)]},
    ]
    nodes = [
        {"name": "floor", "mesh": 0},
        {"name": "box", "mesh": 1, "translation": [0.0, 0.5, 0.0]},
        {"name": "lamp", "translation": [1.5, 2.5, 2.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "spot", "translation": [-1.5, 3.0, 0.0], "rotation": quaternion_x(-90), "extensions": {"KHR_lights_punctual": {"light": 1}}},
        {"name": "sun", "rotation": quaternion_x(-60), "extensions": {"KHR_lights_punctual": {"light": 2}}},
        {"name": "camera", "translation": [0.0, 2.0, 6.0], "rotation": quaternion_x(-15), "camera": 0},
    ]
    lights = [
        {"type": "point", "color": [1.0, 0.9, 0.8], "intensity": 6.0},
        {"type": "spot", "color": [0.6, 0.8, 1.0], "intensity": 8.0, "range": 20.0, "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.5}},
        {"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 0.3},
    ]
    doc = document(
        b,
        extensionsUsed=["KHR_lights_punctual"],
        extensions={"KHR_lights_punctual": {"lights": lights}},
        scenes=[{"nodes": list(range(len(nodes)))}],
        nodes=nodes,
        meshes=meshes,
        cameras=[{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
        materials=[material("floor", [0.6, 0.6, 0.6], roughness=0.9), material("copper", [0.95, 0.64, 0.54], metallic=1.0, roughness=0.3)],
        buffers=[{"uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(b.data)).decode(), "byteLength": len(b.data)}],
    )
    with open(os.path.join(HERE, "lights_camera.gltf"), "w") as f:
        json.dump(doc, f, indent=1)


if __name__ == "__main__":
    animated_arm()
    textured_box()
    hierarchy()
    lights_camera()
    print("wrote", ", ".join(sorted(n for n in os.listdir(HERE) if not n.endswith(".py"))))
