# Blender Cycles as the oracle of bounced light on a terrain (tests/bounces.rs):
#   blender -b --python cycles-bounce.py -- SCENE.glb OUT RES SAMPLES BOUNCES SEED \
#       PITCH YAW SUN_R SUN_G SUN_B SKY_R SKY_G SKY_B ALBEDO
# SCENE.glb is `lumel export` of the scene (the terrain, its lightmap UVs as the last UV
# set). The terrain gets a Diffuse BSDF of ALBEDO (roughness 0), the world the sky's
# colour, a Sun lamp lumel's sun (strength pi, colour c: Cycles' diffuse light pass,
# without the colour, is then lumel's E), a black plane closes the lower hemisphere
# under the terrain. Bakes the DIFFUSE pass over the lightmap UVs at RES x RES texels,
# direct + indirect and direct alone, with BOUNCES diffuse bounces, no denoising, no
# adaptive sampling, and writes OUT-both.f32 and OUT-direct.f32: RES*RES*3 little-endian
# floats, row-major, rows from z = 0 (the lightmap's orientation).
import math
import sys

import bpy
import numpy

# Debian 12 pairs Blender 3.4.1 with numpy 1.24, which dropped the `numpy.bool` alias
# that Blender 3.4's glTF importer still uses.
if not hasattr(numpy, "bool"):
    numpy.bool = bool
from mathutils import Vector

a = sys.argv[sys.argv.index("--") + 1 :]
glb, out, res, samples, bounces, seed = a[0], a[1], int(a[2]), int(a[3]), int(a[4]), int(a[5])
pitch, yaw = math.radians(float(a[6])), math.radians(float(a[7]))
sun_c = [float(x) / 255 for x in a[8:11]]
sky_c = [float(x) / 255 for x in a[11:14]]
albedo = float(a[14])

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
cy.max_bounces = bounces
cy.diffuse_bounces = bounces
cy.glossy_bounces = 0
cy.transmission_bounces = 0
cy.transparent_max_bounces = 0
cy.volume_bounces = 0
cy.sample_clamp_direct = 0
cy.sample_clamp_indirect = 0
cy.caustics_reflective = False
cy.caustics_refractive = False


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


mat = diffuse("terrain", albedo)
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
bg = world.node_tree.nodes["Background"]
bg.inputs["Color"].default_value = (*sky_c, 1)
bg.inputs["Strength"].default_value = 1.0
sc.world = world

# lumel's travel direction d (SPEC §3), in Blender's frame after the import: (x, z, y).
d = Vector((-math.sin(yaw) * math.cos(pitch), -math.sin(pitch), math.cos(yaw) * math.cos(pitch)))
light = bpy.data.lights.new("sun", "SUN")
light.energy = math.pi
light.color = sun_c
light.angle = 0.0
sun = bpy.data.objects.new("sun", light)
sc.collection.objects.link(sun)
sun.rotation_mode = "QUATERNION"
sun.rotation_quaternion = Vector((0, 0, -1)).rotation_difference(Vector((d.x, d.z, d.y)))

for o in sc.objects:
    o.select_set(False)
terrain.select_set(True)
bpy.context.view_layer.objects.active = terrain
for tag, passes in (("both", {"DIRECT", "INDIRECT"}), ("direct", {"DIRECT"})):
    bpy.ops.object.bake(type="DIFFUSE", pass_filter=passes, margin=0, use_clear=True)
    px = numpy.array(img.pixels[:], dtype=numpy.float32).reshape(res, res, 4)
    # Blender's rows run from v = 0 (z = SZ after the import's flip): reversed, from z = 0.
    numpy.ascontiguousarray(px[::-1, :, :3]).astype("<f4").tofile(f"{out}-{tag}.f32")
    print("LUMEL baked", tag, float(px[..., :3].mean()))
