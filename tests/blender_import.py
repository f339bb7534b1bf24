# Imports a GLB into Blender headless and checks that the baked performance arrives as actions.
# Run by CTest only where Blender is installed:  blender -b --factory-startup --python this -- file.glb
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer uses the alias NumPy 1.24 (Debian 12) removed

import bpy

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
actions = {a.name: (a.frame_range[1] - a.frame_range[0], len(a.fcurves)) for a in bpy.data.actions}
print("actions:", actions)
ok = any(length > 10 and curves > 10 for length, curves in actions.values()) and len(bpy.data.armatures) == 1
sys.exit(0 if ok else 1)
