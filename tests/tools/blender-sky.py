# Blender Cycles as the oracle of `lumel sky` (tests/sky_maps.rs):
#   blender -b --python blender-sky.py -- MAP.exr OUT TURBIDITY SUN_X SUN_Y SUN_Z W
# Renders, through one equirectangular panoramic camera of W x W/2 pixels at the origin,
# three worlds: Blender's Sky Texture in Preetham mode for TURBIDITY and the sun toward
# (SUN_X, SUN_Y, SUN_Z) in Blender's frame ("sky"); an Environment Texture of MAP.exr
# (linear, bilinear, the default vector: "map"); and an Environment Texture of a map that
# is 1 above the horizon and 0 below ("mask"). Both skies are seen by the same pixels, so
# the camera's orientation cancels. Writes OUT-sky.f32, OUT-map.f32, OUT-mask.f32:
# W*(W/2)*3 little-endian floats (RGB), rows as Blender stores them (bottom first).
# No denoising, no adaptive sampling, 16 samples a pixel, exposure 0, view Standard.
import math
import sys

import bpy
import numpy

a = sys.argv[sys.argv.index("--") + 1 :]
map_path, out, turbidity = a[0], a[1], float(a[2])
sun = [float(x) for x in a[3:6]]
w = int(a[6])
h = w // 2

bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.engine = "CYCLES"
cy = sc.cycles
cy.device = "CPU"
cy.samples = 16
cy.use_denoising = False
cy.use_adaptive_sampling = False
sc.render.resolution_x = w
sc.render.resolution_y = h
sc.render.resolution_percentage = 100
sc.view_settings.view_transform = "Standard"
sc.view_settings.exposure = 0.0
sc.view_settings.gamma = 1.0
sc.render.image_settings.file_format = "OPEN_EXR"
sc.render.image_settings.color_depth = "32"

cam_data = bpy.data.cameras.new("pano")
cam_data.type = "PANO"
cam_data.cycles.panorama_type = "EQUIRECTANGULAR"
cam = bpy.data.objects.new("pano", cam_data)
sc.collection.objects.link(cam)
cam.location = (0.0, 0.0, 0.0)
cam.rotation_euler = (math.pi / 2, 0.0, 0.0)
sc.camera = cam

world = bpy.data.worlds.new("sky")
world.use_nodes = True
sc.world = world
nodes = world.node_tree.nodes
links = world.node_tree.links
background = nodes["Background"]
background.inputs["Strength"].default_value = 1.0


def use(node):
    for link in list(background.inputs["Color"].links):
        links.remove(link)
    links.new(node.outputs["Color"], background.inputs["Color"])


def render(tag):
    path = f"{out}-{tag}.exr"
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = numpy.array(img.pixels[:], dtype=numpy.float32).reshape(img.size[1], img.size[0], 4)
    px[:, :, :3].astype("<f4").tofile(f"{out}-{tag}.f32")
    print(f"LUMEL rendered {tag}: {img.size[0]}x{img.size[1]}")


sky = nodes.new("ShaderNodeTexSky")
sky.sky_type = "PREETHAM"
sky.turbidity = turbidity
sky.sun_direction = sun
use(sky)
render("sky")

env = nodes.new("ShaderNodeTexEnvironment")
env.interpolation = "Linear"
env.image = bpy.data.images.load(map_path)
env.image.colorspace_settings.name = "Linear"
use(env)
render("map")

mh, mw = 64, 128
mask = bpy.data.images.new("mask", mw, mh, float_buffer=True)
m = numpy.zeros((mh, mw, 4), dtype=numpy.float32)
m[mh // 2 :, :, :] = 1.0  # Blender's rows run bottom first: the top half is the sky
mask.pixels[:] = m.ravel()
mask.filepath_raw = f"{out}-mask-map.exr"
mask.file_format = "OPEN_EXR"
mask.save()
env.image = bpy.data.images.load(f"{out}-mask-map.exr")
env.image.colorspace_settings.name = "Linear"
render("mask")
