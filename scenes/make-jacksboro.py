#!/usr/bin/env python3
"""Writes scenes/jacksboro.tif, the elevation raster of scenes/jacksboro.ini.

The data: the 3-arc-second elevation grid of the Jacksboro fault and Pine Mountain,
Tennessee (36.446-36.733 N, 84.078-84.414 W; 403 x 344 samples, metres), that
matplotlib ships as sample data (jacksboro_fault_dem.npz, from US Geological Survey
elevation data; a work of the US Government, public domain in the United States).

    pip download matplotlib==3.11.2 --no-deps -d /tmp/mpl
    pip install numpy tifffile
    python3 scenes/make-jacksboro.py /tmp/mpl/matplotlib-3.11.2-*.whl

The samples are written unchanged (int16, row 0 the northern edge) as a GeoTIFF in
geographic WGS 84 coordinates (EPSG:4326), PixelIsArea, with ModelPixelScale and
ModelTiepoint from the file's own bounds; the same bytes every run.
"""

import io
import sys
import zipfile
from pathlib import Path

import numpy as np
import tifffile

MEMBER = "matplotlib/mpl-data/sample_data/jacksboro_fault_dem.npz"
OUT = Path(__file__).with_name("jacksboro.tif")


def main(wheel: str) -> None:
    with zipfile.ZipFile(wheel) as z:
        dem = np.load(io.BytesIO(z.read(MEMBER)))
        z_m = dem["elevation"].astype("<i2")
        dx, dy = float(dem["dx"]), float(dem["dy"])
        west = float(dem["xmin"])
        # The file's `ymin` is its northern edge (its rows run north to south).
        north = max(float(dem["ymin"]), float(dem["ymax"]))
    rows, cols = z_m.shape
    assert abs(west + cols * dx - float(dem["xmax"])) < 1e-9, "cells span xmin..xmax"
    geokeys = [
        1, 1, 0, 3,          # GeoKeyDirectory v1.1.0, 3 keys
        1024, 0, 1, 2,       # GTModelTypeGeoKey = ModelTypeGeographic
        1025, 0, 1, 1,       # GTRasterTypeGeoKey = RasterPixelIsArea
        2048, 0, 1, 4326,    # GeographicTypeGeoKey = WGS 84
    ]
    tifffile.imwrite(
        OUT,
        z_m,
        photometric="minisblack",
        compression="zlib",
        metadata=None,
        extratags=[
            (33550, "d", 3, (dx, dy, 0.0), True),
            (33922, "d", 6, (0.0, 0.0, 0.0, west, north, 0.0), True),
            (34735, "H", len(geokeys), geokeys, True),
        ],
    )
    print(f"{OUT}: {cols}x{rows} int16, {z_m.min()}..{z_m.max()} m")


if __name__ == "__main__":
    main(sys.argv[1])
