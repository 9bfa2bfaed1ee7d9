#!/usr/bin/env python3
"""DEV-ONLY: convert the shipped ESRI ASCII map to the GeoTIFF that configs/paper_geotiff.toml reads, with GDAL.

Not part of the test suite: it needs `pip install rasterio` (rasterio's wheels bundle GDAL; checked with rasterio
1.4.4, GDAL 3.10.3). The planner's own GeoTIFF reader (crates/terrain/src/geotiff.rs, the `tiff` crate) is tested
on the file this writes, so the writer here is deliberately GDAL, an implementation independent of ours:

    python3 scripts/asc_to_geotiff.py configs/maps/jacksboro_fault_dem.asc configs/maps/jacksboro_fault_dem.tif

The output keeps the cells (16-bit integers: the .asc holds whole metres), the georeference (the .asc's corner
and cell size) and the no-data value (-9999), states the CRS as EPSG:4326 (WGS 84 longitude and latitude, the
coordinates the .asc's header is in), and is stored in 256 x 256 tiles with Deflate compression and the
horizontal predictor, so that the reader's tile and decompression paths are exercised too. With `--check` the
script reads a GeoTIFF back with GDAL and prints its size, transform, CRS and no-data value, and how it compares
with the .asc: the way the project checks that files it writes (policy.tif) are georeferenced as it says.
"""
import sys

import numpy as np
import rasterio


def convert(src, dst):
    with rasterio.open(src) as a:
        data = a.read(1)
        profile = dict(
            driver="GTiff", width=a.width, height=a.height, count=1, dtype="int16", crs="EPSG:4326",
            transform=a.transform, nodata=-9999, tiled=True, blockxsize=256, blockysize=256,
            compress="deflate", predictor=2,
        )
        if not np.array_equal(data, np.round(data)):
            sys.exit(f"{src}: not whole numbers; this converter writes 16-bit integers")
        with rasterio.open(dst, "w", **profile) as out:
            out.write(data.astype("int16"), 1)
    print(f"wrote {dst}: {a.width} x {a.height}, transform {tuple(a.transform)[:6]}")


def check(path, asc=None):
    with rasterio.open(path) as t:
        print(f"{path}: {t.width} x {t.height}, {t.count} band(s) {t.dtypes}, crs {t.crs}, nodata {t.nodata}")
        print(f"  transform {tuple(t.transform)[:6]}, bounds {tuple(t.bounds)}")
        print(f"  band descriptions {t.descriptions}")
        if asc:
            with rasterio.open(asc) as a:
                same = np.array_equal(a.read(1), t.read(1).astype(a.dtypes[0]))
                dt = max(abs(x - y) for x, y in zip(tuple(a.transform)[:6], tuple(t.transform)[:6]))
                print(f"  against {asc}: cells equal {same}, largest transform difference {dt:.3g}")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--check":
        check(sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else None)
    elif len(sys.argv) == 3:
        convert(sys.argv[1], sys.argv[2])
    else:
        sys.exit(__doc__)
