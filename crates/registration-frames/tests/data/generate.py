#!/usr/bin/env python3
"""Reference test vectors for the `registration-frames` crate.

Pinned environment used to produce the committed CSV files:
    Python 3.11.7
    pip install pyproj==3.7.2 pymap3d==3.2.0 numpy==2.4.6
    (pyproj 3.7.2 bundles PROJ 9.5.1)
    python3 generate.py

Writes, next to this script:
    geodetic_ecef.csv  WGS-84 geodetic (lat, lon, ellipsoidal height) -> ECEF
    geodetic_enu.csv   WGS-84 geodetic target relative to a geodetic origin -> ENU

Reference values come from PROJ (through pyproj, EPSG:4979 -> EPSG:4978);
every row is cross-checked against pymap3d and the script aborts on any
disagreement above 1e-6 m. Floats are written with Python's repr(), the
shortest string that round-trips to the same IEEE-754 double.
"""

import math
import os
import sys

import numpy as np
import pymap3d
import pyproj
from pyproj import CRS, Geod, Transformer

SEED = 20240607
TOL_M = 1e-6  # cross-check tolerance between independent implementations

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563

HERE = os.path.dirname(os.path.abspath(__file__))

# --------------------------------------------------------------------------
# Sanity: the ellipsoid used by PROJ for EPSG:4979/4978 is WGS-84 as specified.
for code in ("EPSG:4979", "EPSG:4978"):
    ell = CRS.from_user_input(code).ellipsoid
    assert ell.semi_major_metre == WGS84_A, (code, ell.semi_major_metre)
    assert abs(ell.inverse_flattening - 298.257223563) < 1e-12, (code, ell.inverse_flattening)
PM_ELL = pymap3d.Ellipsoid.from_name("wgs84")
assert PM_ELL.semimajor_axis == WGS84_A
# pymap3d defines WGS-84 by a and a rounded b = 6356752.31424518 m, so its
# flattening differs from 1/298.257223563 by ~1e-16 (b differs by < 1 nm).
assert abs(PM_ELL.flattening - WGS84_F) < 1e-15

FWD = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
INV = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
GEOD = Geod(ellps="WGS84")

rng = np.random.default_rng(SEED)


def r(x):
    """repr of a value as a Python float (never numpy's 'np.float64(...)')."""
    v = float(x)
    if not math.isfinite(v):
        sys.exit(f"non-finite value {v!r}")
    return repr(v)


def norm_lon(lon):
    """Map a longitude to (-180, 180]."""
    lon = float(lon)
    while lon > 180.0:
        lon -= 360.0
    while lon <= -180.0:
        lon += 360.0
    return lon


def ecef_pyproj(lat, lon, h):
    x, y, z = FWD.transform(float(lon), float(lat), float(h))
    return float(x), float(y), float(z)


max_ecef_diff = 0.0
max_enu_diff = 0.0
max_inv = {"lat_deg": 0.0, "lon_deg": 0.0, "h_m": 0.0}


def checked_ecef(lat, lon, h):
    """ECEF from PROJ, aborting unless pymap3d agrees within TOL_M."""
    global max_ecef_diff
    p = ecef_pyproj(lat, lon, h)
    q = pymap3d.geodetic2ecef(float(lat), float(lon), float(h), deg=True)
    d = max(abs(a - float(b)) for a, b in zip(p, q))
    max_ecef_diff = max(max_ecef_diff, d)
    if not d <= TOL_M:
        sys.exit(f"ECEF disagreement {d} m at lat={lat!r} lon={lon!r} h={h!r}: {p} vs {q}")
    return p


# --------------------------------------------------------------------------
# geodetic_ecef.csv
ecef_rows = []


def add_ecef(lat, lon, h):
    lat, lon, h = float(lat), norm_lon(lon), float(h)
    assert -90.0 <= lat <= 90.0 and -180.0 < lon <= 180.0
    x, y, z = checked_ecef(lat, lon, h)
    # Information only: how well PROJ's own inverse recovers the inputs.
    lon_b, lat_b, h_b = INV.transform(x, y, z)
    max_inv["lat_deg"] = max(max_inv["lat_deg"], abs(lat_b - lat))
    max_inv["h_m"] = max(max_inv["h_m"], abs(h_b - h))
    if abs(lat) < 89.9:  # longitude is meaningless at/near the poles
        dl = abs(lon_b - lon)
        dl = min(dl, 360.0 - dl)
        max_inv["lon_deg"] = max(max_inv["lon_deg"], dl)
    ecef_rows.append((lat, lon, h, x, y, z))


# Hard cases: poles, near-poles, equator, antimeridian, prime meridian,
# sub-surface and extreme heights.
HARD_LATS = [90.0, -90.0, 89.9999999, -89.9999999, 0.0, 45.0, -45.0]
HARD_LONS = [0.0, 180.0, 179.9999999, -179.9999999, 90.0, -90.0, 45.0, -135.0]
HARD_HEIGHTS = [-11000.0, -5000.0, -1.0, 0.0, 1.0, 8848.86, 20000.0,
                1.0e6, 3.5786e7, 4.0e7]
for lat in HARD_LATS:
    for lon in HARD_LONS:
        for h in HARD_HEIGHTS:
            add_ecef(lat, lon, h)

# Random points, uniform over the sphere.
N_RANDOM = 1000
lats = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, N_RANDOM)))
lons = 180.0 - 360.0 * rng.uniform(0.0, 1.0, N_RANDOM)  # (-180, 180]
n_near = N_RANDOM // 2
h_near = rng.uniform(-11000.0, 20000.0, n_near)  # near surface
h_far = np.exp(rng.uniform(math.log(2.0e4), math.log(4.0e7), N_RANDOM - n_near))
heights = np.concatenate([h_near, h_far])
rng.shuffle(heights)
for lat, lon, h in zip(lats, lons, heights):
    add_ecef(lat, lon, h)

# --------------------------------------------------------------------------
# geodetic_enu.csv
enu_rows = []


def enu_numpy(lat0, lon0, h0, lat, lon, h):
    """Independent ENU: ECEF from PROJ, then R (origin) applied to the difference."""
    xo = ecef_pyproj(lat0, lon0, h0)
    xt = ecef_pyproj(lat, lon, h)
    d = [xt[i] - xo[i] for i in range(3)]
    phi, lam = math.radians(lat0), math.radians(lon0)
    sp, cp, sl, cl = math.sin(phi), math.cos(phi), math.sin(lam), math.cos(lam)
    R = np.array([[-sl, cl, 0.0],
                  [-sp * cl, -sp * sl, cp],
                  [cp * cl, cp * sl, sp]])
    # Exactly-rounded dot products (math.fsum) on the full-precision difference.
    return tuple(math.fsum(R[k, i] * d[i] for i in range(3)) for k in range(3))


def add_enu(lat0, lon0, h0, lat, lon, h):
    global max_enu_diff
    lat0, lon0, h0 = float(lat0), norm_lon(lon0), float(h0)
    lat, lon, h = float(lat), norm_lon(lon), float(h)
    assert -90.0 <= lat0 <= 90.0 and -180.0 < lon0 <= 180.0
    assert -90.0 <= lat <= 90.0 and -180.0 < lon <= 180.0
    checked_ecef(lat0, lon0, h0)
    checked_ecef(lat, lon, h)
    e, n, u = enu_numpy(lat0, lon0, h0, lat, lon, h)
    q = pymap3d.geodetic2enu(lat, lon, h, lat0, lon0, h0, deg=True)
    diff = max(abs(a - float(b)) for a, b in zip((e, n, u), q))
    max_enu_diff = max(max_enu_diff, diff)
    if not diff <= TOL_M:
        sys.exit(f"ENU disagreement {diff} m origin=({lat0!r},{lon0!r},{h0!r}) "
                 f"target=({lat!r},{lon!r},{h!r}): {(e, n, u)} vs {q}")
    enu_rows.append((lat0, lon0, h0, lat, lon, h, e, n, u))


def random_target(lat0, lon0, h0):
    """Target at a geodesic distance of 3 m .. 1000 km, -5 km .. +100 km vertically."""
    az = rng.uniform(-180.0, 180.0)
    dist = math.exp(rng.uniform(math.log(3.0), math.log(1.0e6)))
    if rng.uniform() < 0.3:
        dh = rng.uniform(-5.0, 5.0)  # small vertical offsets too
    else:
        dh = rng.uniform(-5000.0, 100000.0)
    lon, lat, _ = GEOD.fwd(lon0, lat0, az, dist)
    lat = max(-90.0, min(90.0, lat))
    return lat, lon, h0 + dh


origins = [
    (90.0, 0.0, 0.0),          # north pole
    (-90.0, 180.0, 2835.0),    # south pole (ice-sheet height)
    (0.0, 180.0, 0.0),         # antimeridian on the equator
    (52.0, 180.0, 150.0),      # antimeridian, mid latitude
    (-17.5, -179.9999999, -100.0),
    (89.9999999, 30.0, 10.0),
    (0.0, 0.0, 0.0),           # equator / prime meridian
    (46.5, 6.6, 10000.0),
]
N_RANDOM_ORIGINS = 52
o_lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, N_RANDOM_ORIGINS)))
o_lon = 180.0 - 360.0 * rng.uniform(0.0, 1.0, N_RANDOM_ORIGINS)
o_h = rng.uniform(-100.0, 10000.0, N_RANDOM_ORIGINS)
origins += list(zip(o_lat.tolist(), o_lon.tolist(), o_h.tolist()))

TARGETS_PER_ORIGIN = 5
for lat0, lon0, h0 in origins:
    for _ in range(TARGETS_PER_ORIGIN):
        add_enu(lat0, lon0, h0, *random_target(lat0, lon0, h0))
# Deterministic hard targets: across the antimeridian and over the poles.
add_enu(0.0, 180.0, 0.0, 0.0, -179.99, 0.0)
add_enu(0.0, 180.0, 0.0, 0.0, 179.99, 0.0)
add_enu(0.0, 179.9999999, 0.0, 0.0, -179.9999999, 0.0)
add_enu(90.0, 0.0, 0.0, 89.99, 180.0, 0.0)
add_enu(90.0, 0.0, 0.0, 89.99, 90.0, 100.0)
add_enu(-90.0, 180.0, 2835.0, -89.99, 0.0, 2835.0)
add_enu(89.9999999, 0.0, 0.0, 89.9999999, 180.0, 0.0)
add_enu(45.0, 10.0, 100.0, 45.0, 10.0, 100.0)     # identical points -> 0
add_enu(45.0, 10.0, 100.0, 45.0, 10.0, 100100.0)  # straight up

# --------------------------------------------------------------------------
def write_csv(name, header, rows):
    path = os.path.join(HERE, name)
    with open(path, "w", newline="\n") as f:
        f.write(header + "\n")
        for row in rows:
            f.write(",".join(r(v) for v in row) + "\n")
    return path


write_csv("geodetic_ecef.csv", "lat_deg,lon_deg,height_m,x_m,y_m,z_m", ecef_rows)
write_csv("geodetic_enu.csv",
          "origin_lat_deg,origin_lon_deg,origin_height_m,lat_deg,lon_deg,height_m,e_m,n_m,u_m",
          enu_rows)

print(f"pyproj {pyproj.__version__} (PROJ {pyproj.proj_version_str}), "
      f"pymap3d {pymap3d.__version__}, numpy {np.__version__}")
print(f"geodetic_ecef.csv: {len(ecef_rows)} rows; max |pyproj - pymap3d| ECEF = {max_ecef_diff:.3e} m")
print(f"geodetic_enu.csv:  {len(enu_rows)} rows; max |numpy - pymap3d| ENU = {max_enu_diff:.3e} m")
print("PROJ inverse round trip (information only): "
      f"lat {max_inv['lat_deg']:.3e} deg, lon {max_inv['lon_deg']:.3e} deg (|lat|<89.9), "
      f"h {max_inv['h_m']:.3e} m")
