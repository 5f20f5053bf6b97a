# Imports a .glb with Blender's own glTF importer (blender -b --python this -- FILE) and
# prints, as one JSON line, the triangles and images Blender ended up with.
import json
import sys

import bpy
import numpy

# Debian 12 pairs Blender 3.4.1 with numpy 1.24, which dropped the `numpy.bool` alias
# that Blender 3.4's glTF importer still uses (fixed in later Blender releases).
if not hasattr(numpy, "bool"):
    numpy.bool = bool

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
triangles = 0
uv_layers = {}
for ob in bpy.context.scene.objects:
    if ob.type != "MESH":
        continue
    mesh = ob.data
    mesh.calc_loop_triangles()
    triangles += len(mesh.loop_triangles)
    uv_layers[ob.name] = [uv.name for uv in mesh.uv_layers]
images = [im.name for im in bpy.data.images if im.size[0] > 0]
print("LUMEL " + json.dumps({"triangles": triangles, "images": images, "uv_layers": uv_layers}))
