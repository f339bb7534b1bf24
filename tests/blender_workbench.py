# The peer baseline of issue 14: the same baked performance rendered by Blender's cheapest engine
# (Workbench) at 1280x720, timed per frame. A benchmark, not a test (renderer/README.md, "Speed"):
#   prosody render --audio LINE --out line.glb
#   xvfb-run -a blender -b --factory-startup --python tests/blender_workbench.py -- line.glb OUT_DIR FRAMES
# Workbench draws with OpenGL, which xvfb-run gives it through Mesa's llvmpipe on the same CPUs.
import math
import sys
import time

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer uses the alias NumPy 1.24 (Debian 12) removed

import bpy

glb, out_dir, frames = sys.argv[sys.argv.index("--") + 1:][:3]
frames = int(frames)
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = 30  # the importer turns glTF seconds into frames at the scene's rate
start = time.perf_counter()
bpy.ops.import_scene.gltf(filepath=glb)
imported = time.perf_counter() - start

scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1280, 720, 100
scene.display.render_aa = "8"  # Workbench's default for final renders
scene.display.shading.light = "STUDIO"
scene.display.shading.color_type = "MATERIAL"
# A medium shot of the 1.76 m mannequin, as `prosody render` frames it: waist up, from the front
# (glTF's +Z front is Blender's -Y).
camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
camera.data.sensor_fit = "VERTICAL"
camera.data.angle_y = math.radians(27.0)
camera.location = (0.0, -2.0, 1.35)
camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)
scene.collection.objects.link(camera)
scene.camera = camera
scene.frame_start, scene.frame_end = 1, frames
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = out_dir + "/frame_"

start = time.perf_counter()
bpy.ops.render.render(animation=True)
seconds = time.perf_counter() - start


def triangle_count(mesh):
    mesh.calc_loop_triangles()
    return len(mesh.loop_triangles)


triangles = sum(triangle_count(o.data) for o in scene.objects if o.type == "MESH")
print(f"workbench: {frames} frames at 1280x720, AA {scene.display.render_aa}, {triangles} triangles: "
      f"{seconds:.2f} s, {1000.0 * seconds / frames:.0f} ms a frame (import {imported:.2f} s)")
