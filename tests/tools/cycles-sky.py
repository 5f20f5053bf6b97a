# Blender Cycles as the oracle of a terrain under an image sky (tests/image_sky.rs):
#   blender -b --python cycles-sky.py -- SCENE.glb SKY.exr OUT RES SAMPLES SEED
# SCENE.glb is `lumel export` of the scene (the terrain, its lightmap UVs as the last UV
# set). The world is an Environment Texture of SKY.exr (vector left at its default,
# linear interpolation, strength 1: SPEC §12 states lumel's orientation as Blender's), the
# terrain a Diffuse BSDF (colour 0.5, roughness 0), a black plane closes the lower
# hemisphere under it. Bakes the DIFFUSE pass's direct light without its colour over the
# lightmap UVs at RES x RES texels (Cycles' diffuse light pass is then lumel's E, as
# tests/tools/cycles-bounce.py finds for a uniform world), no bounces, no denoising, no
# adaptive sampling, and writes OUT.f32: RES*RES*3 little-endian floats, row-major, rows
# from z = 0 (the lightmap's orientation).
import sys

import bpy
import numpy

# Debian 12 pairs Blender 3.4.1 with numpy 1.24, which dropped the `numpy.bool` alias
# that Blender 3.4's glTF importer still uses.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

a = sys.argv[sys.argv.index("--") + 1 :]
glb, sky, out, res, samples, seed = a[0], a[1], a[2], int(a[3]), int(a[4]), int(a[5])

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
terrain = [o for o in bpy.context.scene.objects if o.type == "MESH"][0]
sc = bpy.context.scene
sc.render.engine = "CYCLES"
cy = sc.cycles
cy.device = "CPU"
cy.samples = samples
cy.seed = seed
cy.use_denoising = False
cy.use_adaptive_sampling = False
cy.max_bounces = 0
cy.diffuse_bounces = 0
cy.sample_clamp_direct = 0
cy.sample_clamp_indirect = 0


def diffuse(name, colour):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (colour, colour, colour, 1)
    d.inputs["Roughness"].default_value = 0.0
    o = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(d.outputs["BSDF"], o.inputs["Surface"])
    return m


mat = diffuse("terrain", 0.5)
img = bpy.data.images.new("bake", res, res, float_buffer=True)
node = mat.node_tree.nodes.new("ShaderNodeTexImage")
node.image = img
mat.node_tree.nodes.active = node
for poly in terrain.data.polygons:
    poly.use_smooth = False
terrain.data.materials.clear()
terrain.data.materials.append(mat)
uvs = terrain.data.uv_layers
uvs.active = uvs[len(uvs) - 1]

zmin = min((terrain.matrix_world @ v.co).z for v in terrain.data.vertices)
bpy.ops.mesh.primitive_plane_add(size=1e5, location=(0, 0, zmin - 1e-3))
bpy.context.active_object.data.materials.append(diffuse("black", 0.0))

world = bpy.data.worlds.new("sky")
world.use_nodes = True
nt = world.node_tree
env = nt.nodes.new("ShaderNodeTexEnvironment")
env.image = bpy.data.images.load(sky)
env.image.colorspace_settings.name = "Linear"
env.interpolation = "Linear"
env.projection = "EQUIRECTANGULAR"
bg = nt.nodes["Background"]
bg.inputs["Strength"].default_value = 1.0
nt.links.new(env.outputs["Color"], bg.inputs["Color"])
sc.world = world

for o in sc.objects:
    o.select_set(False)
terrain.select_set(True)
bpy.context.view_layer.objects.active = terrain
bpy.ops.object.bake(type="DIFFUSE", pass_filter={"DIRECT"}, margin=0, use_clear=True)
px = numpy.array(img.pixels[:], dtype=numpy.float32).reshape(res, res, 4)
# Blender's rows run from v = 0 (z = SZ after the import's flip): reversed, from z = 0.
numpy.ascontiguousarray(px[::-1, :, :3]).astype("<f4").tofile(f"{out}.f32")
print("LUMEL baked", float(px[..., :3].mean()))
