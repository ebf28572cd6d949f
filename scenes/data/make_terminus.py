#!/usr/bin/env python3
"""Writes a synthetic tidewater-glacier terminus as four small GeoTIFFs (python3-gdal):

  terminus_surface.tif  surface elevation (m above sea level), no data beyond the calving front (ocean)
  terminus_bed.tif      bed elevation (m), below sea level everywhere
  terminus_beta.tif     linear-sliding coefficient beta (Pa s/m): a stickier bed upstream and at the margins
  terminus_inflow.tif   along-flow ice speed (m/s) to hold the upstream end at: faster on the centre line

Grid: 50 m pixels, NSIDC polar stereographic north (EPSG:3413, metres); nodes (pixel centres) at
x = -182000 + 50 i (i = 0..42), y = -2272000 + 50 j (j = 0..30). In flow coordinates u = x + 182000 (along flow,
m) and v = y + 2272000 (across, m), over 2 km along flow and 1.5 km across:

  c(v)   = 1 - ((v - 750) / 750)^2            (1 on the centre line, 0 at the margins)
  bed    = -40 - 120 u/2000 - 120 c           (-40 .. -280 m)
  surface= 30 + 170 (1 - u/2000) + 20 c       (30 .. 220 m)
  front  : u_front(v) = 1850 + 150 c          (the centre reaches further out); no surface data beyond
  beta   = 1e5 (1 + 4 (1 - u/2000)) (2 - c)   (1e5 .. 1e6 Pa s/m: a "model" beta, see below)
  inflow = 5e-6 (0.3 + 0.7 c)                (1.5e-6 .. 5e-6 m/s, about 50 .. 160 m per year)

so the ice is about 190 m (front, margins) to 380 m (upstream, centre) thick. beta here is a model value, far
below real beds' 1e9-1e11 Pa s/m (the implicit sliding law is stable at those too: docs/models/basal-friction.md,
and `--set bed.friction.beta=1e10` runs the terminus so). The scenes scenes/glacier_flowline_2d.toml and scenes/glacier_terminus_3d.toml build from these files.

Usage: python3 scenes/data/make_terminus.py [output folder]   (default: this script's folder)
"""
import os
import sys

import numpy as np
from osgeo import gdal, osr

X0, Y0, STEP = -182000.0, -2272000.0, 50.0  # first node (pixel centre) and pixel size, m
NX, NY = 43, 31
NO_DATA = -9999.0


def fields():
    u = np.arange(NX) * STEP
    v = np.arange(NY) * STEP
    uu, vv = np.meshgrid(u, v)  # row j = v[j] (south to north)
    c = 1.0 - ((vv - 750.0) / 750.0) ** 2
    bed = -40.0 - 120.0 * uu / 2000.0 - 120.0 * c
    surface = 30.0 + 170.0 * (1.0 - uu / 2000.0) + 20.0 * c
    surface[uu > 1850.0 + 150.0 * c] = NO_DATA
    return surface, bed


def sliding_fields():
    u = np.arange(NX) * STEP
    v = np.arange(NY) * STEP
    uu, vv = np.meshgrid(u, v)
    c = 1.0 - ((vv - 750.0) / 750.0) ** 2
    beta = 1.0e5 * (1.0 + 4.0 * (1.0 - uu / 2000.0)) * (2.0 - c)
    inflow = 5.0e-6 * (0.3 + 0.7 * c)
    return beta, inflow


def write(path, values):
    driver = gdal.GetDriverByName("GTiff")
    ds = driver.Create(path, NX, NY, 1, gdal.GDT_Float32, ["COMPRESS=DEFLATE", "PREDICTOR=3"])
    # North-up: the first row is the northernmost; the geotransform names the top-left pixel corner.
    ds.SetGeoTransform([X0 - 0.5 * STEP, STEP, 0.0, Y0 + (NY - 0.5) * STEP, 0.0, -STEP])
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(3413)
    ds.SetProjection(srs.ExportToWkt())
    band = ds.GetRasterBand(1)
    band.SetNoDataValue(NO_DATA)
    band.WriteArray(values[::-1, :].astype(np.float32))
    ds.FlushCache()
    ds = None


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    surface, bed = fields()
    write(os.path.join(out, "terminus_surface.tif"), surface)
    write(os.path.join(out, "terminus_bed.tif"), bed)
    beta, inflow = sliding_fields()
    write(os.path.join(out, "terminus_beta.tif"), beta)
    write(os.path.join(out, "terminus_inflow.tif"), inflow)
    valid = surface != NO_DATA
    thickness = (surface - bed)[valid]
    print(f"wrote {out}/terminus_surface.tif and terminus_bed.tif: {NX} x {NY} nodes of {STEP:g} m; "
          f"ice {thickness.min():.0f} .. {thickness.max():.0f} m thick, bed {bed.min():.0f} .. {bed.max():.0f} m; "
          f"terminus_beta.tif, terminus_inflow.tif")


if __name__ == "__main__":
    main()
