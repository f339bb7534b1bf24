# Puts a render's MOV and an EXR sequence with its sidecar WAV into Blender's Video Sequencer and
# checks what an editor would: the frame count, the rate and the sound's length agree.
# Run by CTest only where Blender is installed:
#   blender -b --factory-startup --python this -- line.mov seq_dir/line.00000.exr seq_dir/line.wav
import os
import sys

import bpy

mov, first_exr, wav = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
seq = scene.sequence_editor_create()
movie = seq.sequences.new_movie("mov", mov, channel=1, frame_start=1)
folder = os.path.dirname(first_exr)
names = sorted(f for f in os.listdir(folder) if f.endswith(".exr"))
frames = len(names)  # both renders are of the same line at the same rate
images = seq.sequences.new_image("exr", os.path.join(folder, names[0]), channel=2, frame_start=1)
for name in names[1:]:
    images.elements.append(name)
sound = seq.sequences.new_sound("wav", wav, channel=3, frame_start=1)
fps = movie.fps
print("movie:", movie.frame_final_duration, "frames at", fps, "fps; exr:", images.frame_final_duration,
      "frames; sound:", sound.sound.frame_duration if hasattr(sound.sound, "frame_duration") else sound.frame_final_duration)
scene.render.fps, scene.render.fps_base = 30000, 1001
ok = (movie.frame_final_duration == frames and images.frame_final_duration == frames
      and abs(fps - 30000 / 1001) < 1e-3 and abs(sound.frame_final_duration - frames) <= 1)
sys.exit(0 if ok else 1)
