# Imports baked GLBs into Blender headless (the glTF importer as an artist runs it) and checks each
# arrives whole: the import reports no error, the action spans the performance's frames, bones
# move, and where the file animates morph weights, shape keys vary. Exit 1 naming each failure.
#   blender -b --factory-startup --python this -- a.glb [b.glb ...]
import json
import struct
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer uses the alias NumPy 1.24 (Debian 12) removed

import bpy


def glb_json(path):
    with open(path, "rb") as f:
        header = f.read(20)
        length = struct.unpack_from("<I", header, 12)[0]
        return json.loads(f.read(length))


def check(path):
    doc = glb_json(path)
    anim = doc["animations"][0]
    seconds = max(doc["accessors"][s["input"]]["max"][0] for s in anim["samplers"])
    morphs = any(c["target"]["path"] == "weights" for c in anim["channels"])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    reports = []
    try:
        result = bpy.ops.import_scene.gltf(filepath=path)
    except Exception as e:  # the importer raises on what it refuses (an extension it lacks)
        return [f"import failed: {e}"]
    if result != {"FINISHED"}:
        return [f"import returned {result}"]
    scene = bpy.context.scene
    fps = scene.render.fps / scene.render.fps_base
    actions = [a for a in bpy.data.actions if a.fcurves]
    if not actions:
        return ["no action"]
    start = min(a.frame_range[0] for a in actions)
    end = max(a.frame_range[1] for a in actions)
    want = seconds * fps
    if abs((end - start) - want) > 1.01:
        reports.append(f"actions span {end - start:.1f} frames, the performance {want:.1f}")
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        reports.append(f"{len(armatures)} armatures, expected 1")
        return reports
    rig = armatures[0]
    frames = [int(start + (end - start) * k / 8) for k in range(9)]
    poses = []
    for f in frames:
        scene.frame_set(f)
        poses.append({b.name: b.matrix.copy() for b in rig.pose.bones})
    moving = [name for name in poses[0] if any(max(abs(x) for row in (p[name] - poses[0][name]) for x in row) > 1e-4 for p in poses[1:])]
    if not moving:
        reports.append("no bone moves")
    keys = 0
    if morphs:
        varying = set()
        meshes = [o for o in scene.objects if o.type == "MESH" and o.data.shape_keys]
        for f in frames:
            scene.frame_set(f)
            for o in meshes:
                for k in o.data.shape_keys.key_blocks[1:]:
                    varying.add((o.name, k.name, round(k.value, 4)))
        named = {}
        for mesh, key, value in varying:
            named.setdefault((mesh, key), set()).add(value)
        keys = sum(1 for values in named.values() if len(values) > 1)
        if keys == 0:
            reports.append("the file animates morph weights, but no shape key varies")
    print(f"{path}: {end - start:.0f} frames at {fps:g} fps, {len(moving)}/{len(poses[0])} bones move, {keys} shape keys vary")
    return reports


failures = 0
for path in sys.argv[sys.argv.index("--") + 1:]:
    for problem in check(path):
        print(f"{path}: {problem}", file=sys.stderr)
        failures += 1
sys.exit(1 if failures else 0)
