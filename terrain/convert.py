#!/usr/bin/env python3
"""Builds terrain/strait_of_georgia.asc from matplotlib's sample grid
`topobathy.npz` (see terrain/README.md for the source, licence and why).

    pip install matplotlib        # 3.11.2 was used; numpy comes with it
    python3 terrain/convert.py    # writes terrain/strait_of_georgia.asc

Steps (all deterministic, no randomness, no network):
1. Load `topo` (heights in metres, negative below sea level), `longitude`
   (degrees east, 0..360) and `latitude` (degrees north) from
   matplotlib/mpl-data/sample_data/topobathy.npz.
2. Check that the grid is a 2-arc-minute Mercator lattice: columns 2' apart
   in longitude, rows equally spaced in Mercator ordinate
   psi = ln tan(pi/4 + lat/2) by the same 2' (in radians). Each node is then
   placed on that ideal lattice (the stored float32 coordinates differ from it
   by < 1e-4 degree, i.e. float32 rounding; the script asserts it).
3. Crop to the central Strait of Georgia (COLS x ROWS of the source grid).
4. Project to a local metric frame: spherical Mercator scaled to true scale
   at the crop's centre latitude lat0,
       x = R cos(lat0) (lon - lon0),   y = R cos(lat0) (psi(lat) - psi(lat0)),
   R = 6 371 008.8 m (mean Earth radius), origin (0, 0) at the crop's centre
   (lon0, lat0). The Mercator lattice maps onto a square grid of cell
   R cos(lat0) * 2' exactly; the projection is conformal, with a scale error
   under 0.5 % over the crop (printed).
5. Land (height >= 0 m) becomes NODATA (-9999): the world treats NODATA cells
   as land.
6. Refine by an integer FACTOR with bilinear interpolation between the
   source nodes, every source node kept as a node. The simulator samples an
   .asc grid bilinearly between cell centres, and a bilinear patch is
   bilinear on every sub-rectangle, so the refined grid describes exactly the
   same surface as the source grid (no new detail is invented); what changes
   is the cell size at which the true isobath is extracted for the metrics
   (marching squares at one cell), which at the source's ~2.4 km would put
   the reference line on chords of the bilinear contour, hundreds of metres
   off it. A fine node that falls in a source cell with a land corner that
   carries weight is NODATA, as the simulator would sample it.
7. Write ESRI ASCII, rows north to south, heights rounded to DECIMALS.
"""

import argparse
import math
import os
import sys

import numpy as np
from matplotlib import cbook

R_EARTH = 6_371_008.8  # m, mean Earth radius (IUGG)
STEP_DEG = 2.0 / 60.0  # 2 arc-minutes
NODATA = -9999.0

# Source-grid index ranges (inclusive start, exclusive end), row 0 = south.
COLS = (50, 77)
ROWS = (48, 69)
FACTOR = 12
DECIMALS = 2


def psi(lat_deg):
    """Mercator ordinate (radians of longitude) of a latitude in degrees."""
    return np.log(np.tan(np.pi / 4 + np.radians(lat_deg) / 2))


def inv_psi(p):
    return np.degrees(2 * np.arctan(np.exp(p)) - np.pi / 2)


def refine(z, land, k):
    """Bilinear refinement by integer factor k keeping every source node.

    Returns (values, nodata_mask) of shape ((ny-1)k+1, (nx-1)k+1)."""
    ny, nx = z.shape
    u = np.arange((nx - 1) * k + 1) / k
    v = np.arange((ny - 1) * k + 1) / k
    i0 = np.minimum(np.floor(u).astype(int), nx - 2)
    j0 = np.minimum(np.floor(v).astype(int), ny - 2)
    tx = (u - i0)[None, :]
    ty = (v - j0)[:, None]
    I = i0[None, :]
    J = j0[:, None]
    corners = [
        (J, I, (1 - tx) * (1 - ty)),
        (J, I + 1, tx * (1 - ty)),
        (J + 1, I, (1 - tx) * ty),
        (J + 1, I + 1, tx * ty),
    ]
    zz = np.where(land, 0.0, z)
    val = np.zeros((len(v), len(u)))
    bad = np.zeros((len(v), len(u)), dtype=bool)
    for jj, ii, w in corners:
        w = np.broadcast_to(w, val.shape)
        val += w * zz[jj, ii]
        bad |= (w > 0) & land[jj, ii]
    return val, bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out", default=os.path.join(here, "strait_of_georgia.asc"))
    ap.add_argument("--factor", type=int, default=FACTOR)
    ap.add_argument("--decimals", type=int, default=DECIMALS)
    args = ap.parse_args()

    path = cbook.get_sample_data("topobathy.npz", asfileobj=False)
    with np.load(path) as d:
        topo = d["topo"].astype(np.float64)
        lon = d["longitude"].astype(np.float64)
        lat = d["latitude"].astype(np.float64)
    ny, nx = topo.shape
    assert (len(lat), len(lon)) == (ny, nx)

    # Step 2: the ideal 2' Mercator lattice.
    step = math.radians(STEP_DEG)
    lon_ideal0 = round(lon[0] * 60) / 60  # nodes sit on odd arc-minutes
    lon_ideal = lon_ideal0 + STEP_DEG * np.arange(nx)
    p = psi(lat)
    # Fit the row offset (least squares with the slope fixed at `step`).
    p0 = np.mean(p - step * np.arange(ny))
    lat_ideal = inv_psi(p0 + step * np.arange(ny))
    dlon = np.abs(lon - lon_ideal).max()
    dlat = np.abs(lat - lat_ideal).max()
    assert dlon < 1e-4 and dlat < 1e-4, (dlon, dlat)

    # Step 3: crop.
    c0, c1 = COLS
    r0, r1 = ROWS
    z = topo[r0:r1, c0:c1]
    lons = lon_ideal[c0:c1]
    pss = p0 + step * np.arange(r0, r1)
    # Step 4: local frame about the crop centre.
    lon0 = 0.5 * (lons[0] + lons[-1])
    psi0 = 0.5 * (pss[0] + pss[-1])
    lat0 = float(inv_psi(psi0))
    scale = R_EARTH * math.cos(math.radians(lat0))
    cell = scale * step
    x_first = scale * math.radians(lons[0] - lon0)
    y_first = scale * (pss[0] - psi0)
    lat_s, lat_n = float(inv_psi(pss[0])), float(inv_psi(pss[-1]))
    scale_err = max(
        abs(math.cos(math.radians(lat0)) / math.cos(math.radians(a)) - 1)
        for a in (lat_s, lat_n)
    )
    # Step 5: land.
    land = z >= 0.0
    # Step 6: refine.
    k = args.factor
    val, bad = refine(z, land, k)
    fine = cell / k
    nrows, ncols = val.shape
    fmt = "%." + str(args.decimals) + "f"
    rows_txt = []
    for j in range(nrows - 1, -1, -1):  # north to south
        row = np.where(bad[j], NODATA, np.round(val[j], args.decimals))
        rows_txt.append(
            " ".join("-9999" if b else (fmt % x) for x, b in zip(row, bad[j]))
        )
    header = [
        f"ncols {ncols}",
        f"nrows {nrows}",
        f"xllcorner {x_first - fine / 2:.6f}",
        f"yllcorner {y_first - fine / 2:.6f}",
        f"cellsize {fine:.9f}",
        f"NODATA_value {NODATA:.0f}",
    ]
    text = "\n".join(header + rows_txt) + "\n"
    with open(args.out, "w") as f:
        f.write(text)

    wet = ~bad
    print(f"source           {path}")
    print(f"source grid      {nx} x {ny} nodes, 2' Mercator, "
          f"lon {lon_ideal[0] - 360:.4f}..{lon_ideal[-1] - 360:.4f}, "
          f"lat {lat_ideal[0]:.4f}..{lat_ideal[-1]:.4f}; "
          f"stored vs ideal lattice: {dlon:.1e} deg lon, {dlat:.1e} deg lat")
    print(f"crop             cols {c0}..{c1 - 1}, rows {r0}..{r1 - 1} "
          f"({c1 - c0} x {r1 - r0} nodes), lon {lons[0] - 360:.4f}..{lons[-1] - 360:.4f}, "
          f"lat {lat_s:.4f}..{lat_n:.4f}")
    print(f"frame origin     lon0 {lon0 - 360:.5f}, lat0 {lat0:.5f} "
          f"(true scale there, max scale error {100 * scale_err:.2f} %)")
    print(f"source cell      {cell:.2f} m; refined x{k}: {fine:.4f} m")
    print(f"output           {args.out}: {ncols} x {nrows} cells, "
          f"{len(text.encode())} bytes, {int(bad.sum())} NODATA (land)")
    print(f"heights          {val[wet].min():.1f} .. {val[wet].max():.1f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
