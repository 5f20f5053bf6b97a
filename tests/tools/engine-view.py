# What an engine shows against a path-traced truth (tests/exposed.rs, issue 43):
#   blender -b --python engine-view.py -- SCENE.glb OUT W H SAMPLES PITCH YAW \
#       SUN_R SUN_G SUN_B SKY_R SKY_G SKY_B TERRAIN_ALBEDO MESH_ALBEDO \
#       EYE_X EYE_Y EYE_Z AT_X AT_Y AT_Z
# SCENE.glb is `lumel export` of a baked scene (points in lumel's frame below; after
# Blender's import lumel's (x, y, z) is Blender's (x, z, y)). Renders it twice with
# Cycles from a camera at EYE looking at AT (lumel's frame), W x H pixels:
#  - the engine view: the export's own unlit materials (albedo x lightmap, its
#    textures filtered bilinearly), SAMPLES samples a pixel (the same pixel samples as
#    the truth, so that edges are antialiased alike);
#  - the truth: every surface a Diffuse BSDF of its albedo (the terrain's, the
#    meshes'), a Sun lamp of strength pi and colour c (lumel's sun, SPEC §3), the world
#    the sky's colour, a black plane under the terrain, direct light only (lumel bakes
#    no bounce here), SAMPLES samples, no denoising, no adaptive sampling.
# Writes OUT.json: per pixel region, the mean of each render and the mean |engine −
# truth| (all channels): "all" (every pixel on the geometry), "crease" (mesh pixels
# within 2 px of one whose face normal differs by more than 30°), "interior" (mesh
# pixels farther than 2 px from such a pixel and from the mesh's outline), "rim"
# (terrain pixels within 0.25 units of a mesh), "foot" (mesh pixels at most 0.25 above
# the terrain). Also OUT-engine.f32 and OUT-truth.f32 (H*W*3 little-endian floats, rows
# from the top).
import json
import math
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool
from mathutils import Vector

a = sys.argv[sys.argv.index("--") + 1 :]
glb, out = a[0], a[1]
w, h, samples = int(a[2]), int(a[3]), int(a[4])
pitch, yaw = math.radians(float(a[5])), math.radians(float(a[6]))
sun_c = [float(x) / 255 for x in a[7:10]]
sky_c = [float(x) / 255 for x in a[10:13]]
terrain_albedo, mesh_albedo = float(a[13]), float(a[14])
eye = [float(x) for x in a[15:18]]
at = [float(x) for x in a[18:21]]


def blender(p):
    return Vector((p[0], p[2], p[1]))


bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
sc = bpy.context.scene
meshes = [o for o in sc.objects if o.type == "MESH"]
terrain = max(meshes, key=lambda o: len(o.data.vertices))
others = [o for o in meshes if o is not terrain]
sc.render.engine = "CYCLES"
sc.render.resolution_x, sc.render.resolution_y = w, h
sc.render.resolution_percentage = 100
sc.render.image_settings.file_format = "OPEN_EXR"
sc.render.image_settings.color_depth = "32"
sc.view_settings.view_transform = "Standard"
sc.render.film_transparent = True
cy = sc.cycles
cy.device = "CPU"
cy.use_denoising = False
cy.use_adaptive_sampling = False
cy.max_bounces = 0
cy.diffuse_bounces = 0
cy.glossy_bounces = 0
cy.transmission_bounces = 0
cy.transparent_max_bounces = 0
cy.volume_bounces = 0
cy.sample_clamp_direct = 0
cy.sample_clamp_indirect = 0
cy.seed = 1

cam_data = bpy.data.cameras.new("cam")
cam_data.lens = 35
cam = bpy.data.objects.new("cam", cam_data)
sc.collection.objects.link(cam)
cam.location = blender(eye)
cam.rotation_mode = "QUATERNION"
cam.rotation_quaternion = (blender(at) - blender(eye)).to_track_quat("-Z", "Y")
sc.camera = cam

world = bpy.data.worlds.new("sky")
world.use_nodes = True
sc.world = world
bg = world.node_tree.nodes["Background"]


def render(tag):
    path = f"{out}-{tag}.exr"
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = numpy.array(img.pixels[:], dtype=numpy.float32).reshape(h, w, 4)[::-1, :, :3]
    return numpy.ascontiguousarray(px)


# The engine view: the unlit materials as imported, no lights, a black world.
bg.inputs["Color"].default_value = (0, 0, 0, 1)
cy.samples = samples
engine = render("engine")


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


for o, albedo in [(terrain, terrain_albedo)] + [(o, mesh_albedo) for o in others]:
    mat = diffuse(o.name, albedo)
    o.data.materials.clear()
    o.data.materials.append(mat)
    for poly in o.data.polygons:
        poly.use_smooth = False
zmin = min((terrain.matrix_world @ v.co).z for v in terrain.data.vertices)
bpy.ops.mesh.primitive_plane_add(size=1e5, location=(0, 0, zmin - 1e-3))
plane = bpy.context.active_object
plane.data.materials.append(diffuse("black", 0.0))
bg.inputs["Color"].default_value = (*sky_c, 1)
bg.inputs["Strength"].default_value = 1.0
d = Vector((-math.sin(yaw) * math.cos(pitch), -math.sin(pitch), math.cos(yaw) * math.cos(pitch)))
light = bpy.data.lights.new("sun", "SUN")
light.energy = math.pi
light.color = sun_c
light.angle = 0.0
sun = bpy.data.objects.new("sun", light)
sc.collection.objects.link(sun)
sun.rotation_mode = "QUATERNION"
sun.rotation_quaternion = Vector((0, 0, -1)).rotation_difference(Vector((d.x, d.z, d.y)))
cy.samples = samples
truth = render("truth")

# What each pixel's centre sees: the object, its face normal, its point.
dg = bpy.context.evaluated_depsgraph_get()
frame = [cam.matrix_world @ v for v in cam.data.view_frame(scene=sc)]
tr, br, bl, tl = frame
origin = cam.matrix_world.translation
kind = numpy.zeros((h, w), numpy.int8)  # 0 nothing or the plane, 1 terrain, 2 mesh
normal = numpy.zeros((h, w, 3), numpy.float32)
point = numpy.zeros((h, w, 3), numpy.float32)
for y in range(h):
    fy = (y + 0.5) / h
    left, right = tl.lerp(bl, fy), tr.lerp(br, fy)
    for x in range(w):
        p = left.lerp(right, (x + 0.5) / w)
        hit, loc, nrm, _, ob, _ = sc.ray_cast(dg, origin, (p - origin).normalized())
        if not hit or ob is plane:
            continue
        kind[y, x] = 1 if ob.name == terrain.name else 2
        normal[y, x] = nrm
        point[y, x] = loc

mesh_px = kind == 2
crease = numpy.zeros((h, w), bool)
outline = numpy.zeros((h, w), bool)
cos30 = math.cos(math.radians(30))
for dy in range(-2, 3):
    for dx in range(-2, 3):
        if dx == 0 and dy == 0:
            continue
        sh_kind = numpy.roll(numpy.roll(kind, dy, 0), dx, 1)
        sh_n = numpy.roll(numpy.roll(normal, dy, 0), dx, 1)
        both = mesh_px & (sh_kind == 2)
        crease |= both & ((normal * sh_n).sum(-1) < cos30)
        outline |= mesh_px & (sh_kind != 2)
interior = mesh_px & ~crease & ~outline
crease &= ~outline


def near_mesh(q):
    best = 1e9
    for o in others:
        inv = o.matrix_world.inverted()
        ok, c, _, _ = o.closest_point_on_mesh(inv @ Vector(q))
        if ok:
            best = min(best, ((o.matrix_world @ c) - Vector(q)).length)
    return best


rim = numpy.zeros((h, w), bool)
foot = numpy.zeros((h, w), bool)
for y, x in zip(*numpy.nonzero(kind > 0)):
    q = point[y, x]
    if kind[y, x] == 1:
        rim[y, x] = near_mesh(q) <= 0.25
    else:
        # The terrain's height under a mesh point: a ray down from high above it.
        top = Vector((q[0], q[1], 1e4))
        hit, loc, _, _, ob, _ = sc.ray_cast(dg, top, Vector((0, 0, -1)))
        ground = zmin
        while hit and ob.name != terrain.name:
            hit, loc, _, _, ob, _ = sc.ray_cast(dg, loc + Vector((0, 0, -1e-4)), Vector((0, 0, -1)))
        if hit:
            ground = loc.z
        foot[y, x] = q[2] - ground <= 0.25


def stats(m):
    n = int(m.sum())
    if n == 0:
        return {"pixels": 0}
    e, t = engine[m], truth[m]
    return {
        "pixels": n,
        "engine": float(e.mean()),
        "truth": float(t.mean()),
        "abs": float(numpy.abs(e - t).mean()),
    }


report = {
    name: stats(m)
    for name, m in [
        ("all", kind > 0),
        ("crease", crease),
        ("interior", interior),
        ("rim", rim),
        ("foot", foot),
    ]
}
json.dump(report, open(f"{out}.json", "w"))
engine.astype("<f4").tofile(f"{out}-engine.f32")
truth.astype("<f4").tofile(f"{out}-truth.f32")
print("LUMEL " + json.dumps(report))
