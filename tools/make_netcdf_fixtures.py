#!/usr/bin/env python3
"""Writes the NetCDF fixtures of world/tests/fixtures/netcdf/ with an
independent writer: Python's netCDF4 (Unidata's netCDF-C library underneath).

    pip install netCDF4            # 1.7.6 was used; numpy comes with it
    python3 tools/make_netcdf_fixtures.py

Every file is small (a few kB) and deterministic. The tests read them with
the fleet's own reader and compare with the values computed here; the
formulas are repeated in the tests (world/tests/files/netcdf_files.rs).

Layouts:
- classic_geo.nc        NetCDF-3 classic, lat/lon ascending, float64 `elevation`
- offset64_desc.nc      NetCDF-3 64-bit offset, latitude descending, float32
                        `z` with _FillValue
- nc4_packed.nc         NetCDF-4, deflate + shuffle, int16 `elevation` packed
                        with scale_factor/add_offset, _FillValue and missing_value
- nc4_projected.nc      NetCDF-4 classic model, x/y in metres, float64 `height`
                        and a `crs` grid-mapping variable
- two_vars.nc           NetCDF-4, `elevation` and `tid` on the same grid
- series.nc             NetCDF-4, `temp(time, depth, lat, lon)` and currents
                        `u`, `v` on the same axes, 3 times, 2 depth levels
- hills_degrees.nc      NetCDF-4, the paper's `hills` field laid out in
                        degrees at 45 N, 10 E (0.0014 x 0.001 degree, about
                        110 m), packed int16, CF geographic coordinates
- strait_of_georgia_nc4.nc  the shipped terrain/strait_of_georgia.asc as
                        NetCDF-4 (float64, deflate + shuffle), x/y in metres
Not a fixture: `--drifting OUT.nc` writes the example of docs/ocean.md
"Model output" (`hills` drifting east at 40 units/s, 13 steps 5 s apart,
100 m cells, NetCDF-4, 81 kB) and nothing else.

Bad files, each refused with one line:
- bad_not_netcdf.nc     text
- bad_no_coord.nc       `elevation(lat, lon)` without a `lat` variable
- bad_lon_lat.nc        `elevation(lon, lat)`: x before y
- bad_uneven.nc         latitudes not equally spaced
"""

import os

import numpy as np
from netCDF4 import Dataset

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "world", "tests", "fixtures", "netcdf")
ASC = os.path.join(HERE, "..", "terrain", "strait_of_georgia.asc")

# The small geographic grid: 8 columns x 6 rows of 0.01 degree at 49 N.
NLON, NLAT = 8, 6
LON0, LAT0, STEP = -123.5, 49.0, 0.01


def field(lat, lon):
    """The value every small fixture holds at a node (repeated in the tests)."""
    return -100.0 - 2000.0 * (lat - 49.0) + 1500.0 * (lon + 123.5)


def axes():
    lat = np.array([LAT0 + j * STEP for j in range(NLAT)])
    lon = np.array([LON0 + i * STEP for i in range(NLON)])
    return lat, lon


def geo_axes(ds, lat, lon, lat_name="lat", lon_name="lon"):
    ds.createDimension(lat_name, len(lat))
    ds.createDimension(lon_name, len(lon))
    la = ds.createVariable(lat_name, "f8", (lat_name,))
    la.units = "degrees_north"
    la.standard_name = "latitude"
    la[:] = lat
    lo = ds.createVariable(lon_name, "f8", (lon_name,))
    lo.units = "degrees_east"
    lo.standard_name = "longitude"
    lo[:] = lon


def grid_values(lat, lon):
    return np.array([[field(a, o) for o in lon] for a in lat])


def classic_geo():
    lat, lon = axes()
    with Dataset(os.path.join(OUT, "classic_geo.nc"), "w", format="NETCDF3_CLASSIC") as ds:
        ds.Conventions = "CF-1.8"
        geo_axes(ds, lat, lon)
        v = ds.createVariable("elevation", "f8", ("lat", "lon"))
        v.units = "m"
        v[:] = grid_values(lat, lon)


def offset64_desc():
    lat, lon = axes()
    lat = lat[::-1]
    with Dataset(os.path.join(OUT, "offset64_desc.nc"), "w", format="NETCDF3_64BIT_OFFSET") as ds:
        ds.Conventions = "CF-1.8"
        geo_axes(ds, lat, lon)
        v = ds.createVariable("z", "f4", ("lat", "lon"), fill_value=np.float32(-32767.0))
        vals = grid_values(lat, lon).astype(np.float32)
        # Land: the northernmost row's first two nodes (row 0 here, north first).
        vals[0, 0] = -32767.0
        vals[0, 1] = -32767.0
        v.set_auto_maskandscale(False)
        v[:] = vals


def nc4_packed():
    lat, lon = axes()
    with Dataset(os.path.join(OUT, "nc4_packed.nc"), "w", format="NETCDF4") as ds:
        ds.Conventions = "CF-1.8"
        geo_axes(ds, lat, lon)
        v = ds.createVariable(
            "elevation", "i2", ("lat", "lon"), zlib=True, shuffle=True, complevel=6,
            fill_value=np.int16(-32767),
        )
        v.scale_factor = 0.5
        v.add_offset = -1000.0
        v.missing_value = np.int16(-32768)
        v.set_auto_maskandscale(False)
        packed = np.round((grid_values(lat, lon) - (-1000.0)) / 0.5).astype(np.int16)
        packed[0, 7] = -32767  # south-east node: _FillValue
        packed[5, 0] = -32768  # north-west node: missing_value
        v[:] = packed


def nc4_projected():
    with Dataset(os.path.join(OUT, "nc4_projected.nc"), "w", format="NETCDF4_CLASSIC") as ds:
        ds.Conventions = "CF-1.8"
        nx, ny, cs = 7, 5, 50.0
        ds.createDimension("y", ny)
        ds.createDimension("x", nx)
        y = ds.createVariable("y", "f8", ("y",))
        y.units = "m"
        y.standard_name = "projection_y_coordinate"
        y[:] = [1000.0 + j * cs for j in range(ny)]
        x = ds.createVariable("x", "f8", ("x",))
        x.units = "m"
        x.standard_name = "projection_x_coordinate"
        x[:] = [500.0 + i * cs for i in range(nx)]
        crs = ds.createVariable("crs", "i4", ())
        crs.grid_mapping_name = "transverse_mercator"
        h = ds.createVariable("height", "f8", ("y", "x"), zlib=True)
        h.grid_mapping = "crs"
        h[:] = [[3.0 * i - 7.0 * j for i in range(nx)] for j in range(ny)]


def two_vars():
    lat, lon = axes()
    with Dataset(os.path.join(OUT, "two_vars.nc"), "w", format="NETCDF4") as ds:
        geo_axes(ds, lat, lon)
        e = ds.createVariable("elevation", "f4", ("lat", "lon"))
        e[:] = grid_values(lat, lon)
        t = ds.createVariable("tid", "i1", ("lat", "lon"))
        t[:] = np.ones((NLAT, NLON), dtype=np.int8)


def series_value(k, d, lat, lon):
    """temp at time index k, depth index d (repeated in the tests)."""
    return 12.0 + 0.5 * k - 0.02 * d * 50.0 + 100.0 * (lat - 49.0) - 30.0 * (lon + 123.5)


def series():
    lat, lon = axes()
    with Dataset(os.path.join(OUT, "series.nc"), "w", format="NETCDF4") as ds:
        ds.Conventions = "CF-1.8"
        ds.createDimension("time", None)
        ds.createDimension("depth", 2)
        geo_axes(ds, lat, lon)
        t = ds.createVariable("time", "f8", ("time",))
        t.units = "hours since 2026-01-01 00:00:00"
        t.standard_name = "time"
        t[:] = [0.0, 1.0, 2.0]
        d = ds.createVariable("depth", "f8", ("depth",))
        d.units = "m"
        d.positive = "down"
        d[:] = [0.0, 50.0]
        dims = ("time", "depth", "lat", "lon")
        temp = ds.createVariable("temp", "f4", dims, zlib=True, shuffle=True)
        temp.units = "degC"
        u = ds.createVariable("u", "f4", dims, zlib=True)
        u.standard_name = "eastward_sea_water_velocity"
        u.units = "m s-1"
        v = ds.createVariable("v", "f4", dims, zlib=True)
        v.standard_name = "northward_sea_water_velocity"
        v.units = "m s-1"
        for k in range(3):
            for di in range(2):
                temp[k, di] = [[series_value(k, di, a, o) for o in lon] for a in lat]
                u[k, di] = np.full((NLAT, NLON), 0.1 * (k + 1))
                v[k, di] = np.full((NLAT, NLON), -0.05 * k + 0.01 * di)


R = 6_371_000.0  # the sphere the hills field is laid out on (as tests/tests/geographic.rs)
HLAT0, HLON0 = 45.0, 10.0


def hills(x, y):
    """docs/method.md section 9, exactly."""
    a = 5750.0 * np.exp(-(x * x + y * y) / (2.0 * 1650.0**2))
    b = 1800.0 * np.exp(-((x - 2550.0) ** 2 + y * y) / (2.0 * 1270.0**2))
    return a + b


def hills_field(lat, lon):
    """`hills` centred on (HLAT0, HLON0), its x offset by its domain's centre (1000, 0)."""
    x = R * np.cos(np.radians(HLAT0)) * np.radians(lon - HLON0)
    y = R * np.radians(lat - HLAT0)
    return hills(x + 1000.0, y)


def hills_degrees():
    dlon, dlat = 0.0014, 0.001
    span_lon = np.degrees(14_000.0 / (R * np.cos(np.radians(HLAT0))))
    span_lat = np.degrees(12_000.0 / R)
    w = int(np.floor(span_lon / dlon)) + 1
    h = int(np.floor(span_lat / dlat)) + 1
    lon = np.array([HLON0 + (i - 0.5 * (w - 1)) * dlon for i in range(w)])
    lat = np.array([HLAT0 + (j - 0.5 * (h - 1)) * dlat for j in range(h)])
    with Dataset(os.path.join(OUT, "hills_degrees.nc"), "w", format="NETCDF4") as ds:
        ds.Conventions = "CF-1.8"
        ds.title = "the paper's hills field in degrees at 45 N, 10 E"
        geo_axes(ds, lat, lon)
        e = ds.createVariable(
            "elevation", "i2", ("lat", "lon"), zlib=True, shuffle=True, complevel=9,
            fill_value=np.int16(-32767),
        )
        e.units = "m"
        e.scale_factor = 0.25
        e.add_offset = 0.0
        e.set_auto_maskandscale(False)
        vals = hills_field(lat[:, None], lon[None, :])
        e[:] = np.round(vals / 0.25).astype(np.int16)


def read_asc(path):
    with open(path) as f:
        head = {}
        for _ in range(6):
            key, val = f.readline().split()
            head[key.lower()] = val
        rows = [[float(t) for t in line.split()] for line in f if line.strip()]
    return head, np.array(rows)


def strait_nc4():
    head, rows = read_asc(ASC)
    ncols, nrows = int(head["ncols"]), int(head["nrows"])
    cs = float(head["cellsize"])
    # The same arithmetic as the .asc reader: the first centre is the corner
    # plus half a cell, the others first centre + i * cell.
    x0 = float(head["xllcorner"]) + 0.5 * cs
    y0 = float(head["yllcorner"]) + 0.5 * cs
    nodata = float(head["nodata_value"])
    with Dataset(os.path.join(OUT, "strait_of_georgia_nc4.nc"), "w", format="NETCDF4") as ds:
        ds.Conventions = "CF-1.8"
        ds.source = "terrain/strait_of_georgia.asc"
        ds.createDimension("y", nrows)
        ds.createDimension("x", ncols)
        y = ds.createVariable("y", "f8", ("y",))
        y.units = "m"
        y[:] = [y0 + j * cs for j in range(nrows)]
        x = ds.createVariable("x", "f8", ("x",))
        x.units = "m"
        x[:] = [x0 + i * cs for i in range(ncols)]
        h = ds.createVariable(
            "height", "f8", ("y", "x"), zlib=True, shuffle=True, complevel=9,
            fill_value=nodata,
        )
        h.units = "m"
        h.set_auto_maskandscale(False)
        h[:] = rows[::-1]  # the .asc runs north first; y ascends


def bad_files():
    with open(os.path.join(OUT, "bad_not_netcdf.nc"), "w") as f:
        f.write("this is not a NetCDF file\n")
    lat, lon = axes()
    with Dataset(os.path.join(OUT, "bad_no_coord.nc"), "w", format="NETCDF3_CLASSIC") as ds:
        ds.createDimension("lat", NLAT)
        ds.createDimension("lon", NLON)
        lo = ds.createVariable("lon", "f8", ("lon",))
        lo.units = "degrees_east"
        lo[:] = lon
        ds.createVariable("elevation", "f8", ("lat", "lon"))[:] = grid_values(lat, lon)
    with Dataset(os.path.join(OUT, "bad_lon_lat.nc"), "w", format="NETCDF3_CLASSIC") as ds:
        geo_axes(ds, lat, lon)
        ds.createVariable("elevation", "f8", ("lon", "lat"))[:] = grid_values(lat, lon).T
    with Dataset(os.path.join(OUT, "bad_uneven.nc"), "w", format="NETCDF3_CLASSIC") as ds:
        uneven = np.array([49.0, 49.01, 49.02, 49.035, 49.04, 49.05])
        geo_axes(ds, uneven, lon)
        ds.createVariable("elevation", "f8", ("lat", "lon"))[:] = grid_values(uneven, lon)


def drifting(path):
    cs, speed = 100.0, 40.0
    t = np.arange(13) * 5.0
    x = -6000.0 + np.arange(int(16_400 / cs) + 1) * cs
    y = -6000.0 + np.arange(int(12_000 / cs) + 1) * cs
    with Dataset(path, "w", format="NETCDF4") as ds:
        ds.Conventions = "CF-1.8"
        ds.createDimension("time", len(t))
        ds.createDimension("y", len(y))
        ds.createDimension("x", len(x))
        v = ds.createVariable("time", "f8", ("time",))
        v.units = "seconds since 2026-01-01"
        v[:] = t
        for name, vals in (("y", y), ("x", x)):
            v = ds.createVariable(name, "f8", (name,))
            v.units = "m"
            v[:] = vals
        h = ds.createVariable("height", "f4", ("time", "y", "x"), zlib=True, shuffle=True)
        for k, tk in enumerate(t):
            h[k] = hills(x[None, :] - speed * tk, y[:, None])


def main():
    import sys

    if len(sys.argv) == 3 and sys.argv[1] == "--drifting":
        drifting(sys.argv[2])
        return
    os.makedirs(OUT, exist_ok=True)
    classic_geo()
    offset64_desc()
    nc4_packed()
    nc4_projected()
    two_vars()
    series()
    hills_degrees()
    strait_nc4()
    bad_files()
    for name in sorted(os.listdir(OUT)):
        print(f"{name}: {os.path.getsize(os.path.join(OUT, name))} bytes")


if __name__ == "__main__":
    main()
