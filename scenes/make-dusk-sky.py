#!/usr/bin/env python3
"""Writes scenes/dusk-sky.exr, the sky of scenes/canyon-dusk.ini: an equirectangular
512 x 256 map of linear radiance in SPEC §12's orientation (u = 0.5 - atan2(z, x)/2pi,
v = 0.5 + asin(y)/pi, row 0 at the zenith), black below the horizon. The sun has just
set in the west-north-west (azimuth 290°, north -z, east +x): a warm band along the
horizon, brightest toward the sun and fading round to the east, under a deep blue
zenith; E on open flat ground about 0.24, 0.22, 0.40.
    python3 scenes/make-dusk-sky.py     (needs numpy and OpenEXR: python3-openexr)
"""
import math
import os

import Imath
import numpy as np
import OpenEXR

W, H = 512, 256
u = (np.arange(W) + 0.5) / W
v = 1.0 - (np.arange(H) + 0.5) / H
psi = (0.5 - u) * 2 * math.pi  # atan2(z, x)
lat = (v - 0.5) * math.pi
x = np.cos(lat)[:, None] * np.cos(psi)[None, :]
z = np.cos(lat)[:, None] * np.sin(psi)[None, :]
y = np.sin(lat)[:, None] * np.ones((1, W))
# Toward the set sun: azimuth 290° from north toward east, just below the horizon.
az = math.radians(290.0)
sun = np.array([math.sin(az), -0.05, -math.cos(az)])
sun /= np.linalg.norm(sun)
toward = (x * sun[0] + y * sun[1] + z * sun[2]).clip(-1, 1)
elev = np.arcsin(y.clip(0, 1))
band = np.exp(-elev / 0.45)  # the glow over the horizon
side = 0.25 + 0.75 * ((1 + toward) / 2) ** 3  # and faces the sun
glow = band * side
zenith = np.array([0.12, 0.18, 0.42])
warm = np.array([1.5, 0.9, 0.45])
rgb = zenith[None, None, :] * (1 - band[..., None]) + warm[None, None, :] * glow[..., None]
rgb[y < 0] = 0.0
rgb = rgb.astype(np.float32)
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "dusk-sky.exr")
header = OpenEXR.Header(W, H)
f = Imath.Channel(Imath.PixelType(Imath.PixelType.FLOAT))
header["channels"] = {"R": f, "G": f, "B": f}
header["compression"] = Imath.Compression(Imath.Compression.ZIP_COMPRESSION)
exr = OpenEXR.OutputFile(out, header)
exr.writePixels({c: rgb[..., k].tobytes() for k, c in enumerate("RGB")})
exr.close()
dw = (2 * math.pi / W) * (math.pi / H) * np.cos(lat) * np.sin(lat).clip(0, None) / math.pi
print(out, "E on flat ground", [round(float((rgb[..., k] * dw[:, None]).sum()), 4) for k in range(3)])
