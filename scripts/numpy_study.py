#!/usr/bin/env python3
"""The paper's Monte Carlo study (Wang et al. 2013, section 3) in numpy, vectorised over runs.

The same work as `registration-sim`'s study on scenarios/paper-2013.toml: per scan and run, both
ships and the target move (constant velocity, white acceleration noise), the ships' ENU positions
go to ECEF and geodetic (Bowring's iteration), the radars (biased, levelled at the ship) measure the
target, the epoch is linearised at the measurements (the paper's Z, H, R, eqs 14-19), the AAM (14
states) and OBEM (8) Kalman filters are updated (expanded Joseph form, checked positive definite by
a Cholesky factorisation), and every metric of the Rust study is formed: each component's error, Δθ−Δφ
of AAM, the gross range errors, the plots rectified with each estimate (and with AAM's without pitch
and roll), the raw plots, NEES. Every array has the runs as its first axis; the loop is over scans.

The random numbers are numpy's (PCG64 seeded with the scenario seed), not the Rust engine's, so
the RMSE curves agree statistically, not digit for digit (scripts/compare_speed.sh checks that).

Needs numpy (`pip install numpy`, or `apt-get install python3-numpy`) and Python >= 3.11 (tomllib).

Usage: python3 scripts/numpy_study.py [SCENARIO.toml] [--runs N] [--se FILE]
Prints "study: X ms" on stderr and, per metric, its RMSE (mean for NEES) at the last scan and at
scan 50, in the format of `cargo run --release -p registration-sim --example paper`. With --se, also
writes per metric and for those two scans the mean over runs of the squared error (the value
itself for NEES; internal units: m, rad) and its standard error, as JSON.
"""

import sys
import time
import tomllib

try:
    import numpy as np
except ImportError:  # pragma: no cover
    sys.exit("numpy is missing: pip install numpy (or apt-get install python3-numpy)")

A = 6378137.0
F = 1.0 / 298.257223563
B = A * (1.0 - F)
E2 = F * (2.0 - F)
EP2 = E2 / (1.0 - E2)


def geodetic_to_ecef(lat, lon, h):
    sl, cl, sr, cr = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    n = A / np.sqrt(1.0 - E2 * sl * sl)
    return np.stack([(n + h) * cl * cr, (n + h) * cl * sr, (n * (1.0 - E2) + h) * sl], -1)


def enu_to_ecef(lat, lon):
    """T (…, 3, 3) of paper eq 19."""
    a, b, c, d = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    z = np.zeros_like(a)
    return np.stack(
        [np.stack([-c, -a * d, b * d], -1), np.stack([d, -a * c, b * c], -1), np.stack([z, b, a], -1)],
        -2,
    )


def ecef_to_geodetic(p):
    """Bowring's iteration to convergence, vectorised (every point iterated until all converge)."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    rho = np.hypot(x, y)
    lon = np.arctan2(y, x)
    n = np.hypot(z, (1.0 - F) * rho)
    sb, cb = z / n, (1.0 - F) * rho / n
    lat = np.full_like(z, np.nan)
    for _ in range(12):
        nxt = np.arctan2(z + EP2 * B * sb**3, rho - E2 * A * cb**3)
        step = np.abs(nxt - lat)
        lat = nxt
        sl, cl = np.sin(lat), np.cos(lat)
        if np.all(step <= 1e-14):
            break
        n = np.hypot(cl, (1.0 - F) * sl)
        sb, cb = (1.0 - F) * sl / n, cl / n
    h = rho * cl + z * sl - A * np.sqrt(1.0 - E2 * sl * sl)
    return lat, lon, h


def platform_to_enu(yaw, pitch, roll):
    """T_p2ENU = T_yaw T_pitch T_roll (eq 5), broadcasting over leading axes."""
    sf, cf, se, ce, ss, cs = np.sin(yaw), np.cos(yaw), np.sin(pitch), np.cos(pitch), np.sin(roll), np.cos(roll)
    o, z = np.ones_like(sf), np.zeros_like(sf)
    ty = np.stack([np.stack([cf, sf, z], -1), np.stack([-sf, cf, z], -1), np.stack([z, z, o], -1)], -2)
    tp = np.stack([np.stack([o, z, z], -1), np.stack([z, ce, -se], -1), np.stack([z, se, ce], -1)], -2)
    tr = np.stack([np.stack([cs, z, -ss], -1), np.stack([z, o, z], -1), np.stack([ss, z, cs], -1)], -2)
    return ty @ tp @ tr


def polar_to_cartesian(r, th, el):
    return np.stack([r * np.sin(th) * np.cos(el), r * np.cos(th) * np.cos(el), r * np.sin(el)], -1)


class Filter:
    """Kalman filters of one model, one per run: x (R, N), P (R, N, N)."""

    def __init__(self, name, runs, prior_var, columns, truth):
        self.name, self.columns, self.truth = name, columns, np.asarray(truth)
        n = len(prior_var)
        self.x = np.zeros((runs, n))
        self.p = np.broadcast_to(np.diag(prior_var), (runs, n, n)).copy()

    def update(self, z, g0, g1, r, ok):
        """z (R,3), g0/g1 (R,3,7) the radars' G blocks, r (R,3,3); updates the runs of `ok`."""
        h = np.zeros(z.shape + (self.x.shape[1],))
        for i, (radar, col, sign) in enumerate(self.columns):
            h[:, :, i] = sign * (g0 if radar == 0 else -g1)[:, :, col]
        hp = h @ self.p
        s = hp @ np.swapaxes(h, 1, 2) + r
        s_inv = np.linalg.inv(s)
        k = np.swapaxes(hp, 1, 2) @ s_inv
        nu = z - np.einsum("rck,rk->rc", h, self.x)
        x = self.x + np.einsum("rkc,rc->rk", k, nu)
        e = 0.5 * s @ np.swapaxes(k, 1, 2) - hp
        ke = k @ e
        p = self.p + ke + np.swapaxes(ke, 1, 2)
        # The positive-definiteness check (and the factor NEES uses).
        chol = np.linalg.cholesky(p)
        self.x = np.where(ok[:, None], x, self.x)
        self.p = np.where(ok[:, None, None], p, self.p)
        self.chol = chol

    def nees(self):
        e = self.x - self.truth
        return np.einsum("ri,ri->r", e, np.linalg.solve(self.p, e[..., None])[..., 0])


def main():
    args = sys.argv[1:]
    runs, se_path = None, None
    if "--se" in args:
        i = args.index("--se")
        se_path = args[i + 1]
        del args[i : i + 2]
    if "--runs" in args:
        i = args.index("--runs")
        runs = int(args[i + 1])
        del args[i : i + 2]
    path = args[0] if args else "scenarios/paper-2013.toml"
    with open(path, "rb") as f:
        sc = tomllib.load(f)
    runs = runs or sc["runs"]
    scans, period = sc["scans"], sc["period_s"]
    ships = sc["ships"]
    rng = np.random.default_rng(sc["seed"])
    t0 = time.perf_counter()

    d2r = np.pi / 180.0
    fc = sc.get("fusion_centre", ships[0]["start"])
    c_lat, c_lon, c_h = fc["lat_deg"] * d2r, fc["lon_deg"] * d2r, fc["height_m"]
    c_org, c_t = geodetic_to_ecef(c_lat, c_lon, c_h), enu_to_ecef(c_lat, c_lon)
    s_org = np.stack([geodetic_to_ecef(s["start"]["lat_deg"] * d2r, s["start"]["lon_deg"] * d2r, s["start"]["height_m"]) for s in ships])
    s_t = np.stack([enu_to_ecef(s["start"]["lat_deg"] * d2r, s["start"]["lon_deg"] * d2r) for s in ships])
    rad = [s["radar"] for s in ships]
    unit = [d2r if r.get("angle_noise_unit", "deg") == "deg" else d2r / 60 for r in rad]
    off = np.array([[r["range_offset_m"], r["range_gain"], r["azimuth_offset_deg"] * d2r, r["elevation_offset_deg"] * d2r] for r in rad])
    att = np.array([[r["yaw_deg"] * d2r, r["pitch_deg"] * d2r, r["roll_deg"] * d2r] for r in rad])
    sig = np.array([[r["sigma_range_m"], r["sigma_azimuth"] * u, r["sigma_elevation"] * u] for r, u in zip(rad, unit)])
    t_p = platform_to_enu(att[:, 0], att[:, 1], att[:, 2])  # (2,3,3)

    est = sc["estimator"]
    pr, pk, pa = est["prior_range_m"], est["prior_range_gain"], est["prior_angle_deg"] * d2r
    # State columns: (radar, column of G = [Δr, k, Δθ, Δε, Δφ, Δη, Δψ], sign); truth.
    aam_cols = [(r, c, 1) for r in range(2) for c in range(4)] + [(r, c, 1) for r in range(2) for c in (4, 5, 6)]
    aam_truth = [off[r, c] for r in range(2) for c in range(4)] + [att[r, c] for r in range(2) for c in range(3)]
    aam_var = [v**2 for r in range(2) for v in (pr, pk, pa, pa)] + [pa**2] * 6
    obem_cols = [(r, c, 1) for r in range(2) for c in range(4)]
    obem_truth = [[off[r, 0], off[r, 1], off[r, 2] - att[r, 0], off[r, 3]][c] for r in range(2) for c in range(4)]
    obem_var = [v**2 for r in range(2) for v in (pr, pk, pa, pa)]
    filters = [Filter("aam", runs, aam_var, aam_cols, aam_truth), Filter("obem", runs, obem_var, obem_cols, obem_truth)]

    sp = np.tile(np.array([s["position_m"] for s in ships], float), (runs, 1, 1))
    sv = np.tile(np.array([s["velocity_mps"] for s in ships], float), (runs, 1, 1))
    s_sig = np.array([s["process_noise_mps2"] for s in ships], float)
    tg = sc["target"]
    tp = np.tile(np.array(tg["position_m"], float), (runs, 1))
    tv = np.tile(np.array(tg["velocity_mps"], float), (runs, 1))
    t_sig = np.array(tg["process_noise_mps2"], float)

    names = metric_names()
    sums = np.zeros((scans, len(names)))
    squares = np.zeros((scans, len(names)))
    counts = np.zeros(scans, int)
    for scan in range(scans):
        if scan > 0:
            a = rng.standard_normal((runs, 2, 3)) * s_sig
            sp += sv * period + a * (0.5 * period**2)
            sv += a * period
            a = rng.standard_normal((runs, 3)) * t_sig
            tp += tv * period + a * (0.5 * period**2)
            tv += a * period
        ship_ecef = s_org + np.einsum("sij,rsj->rsi", s_t, sp)
        lat, lon, h = ecef_to_geodetic(ship_ecef)
        site = geodetic_to_ecef(lat, lon, h)  # (R,2,3)
        t_site = enu_to_ecef(lat, lon)  # (R,2,3,3)
        target = c_org + tp @ c_t.T
        enu = np.einsum("rsji,rsj->rsi", t_site, target[:, None, :] - site)  # (R,2,3) true ENU
        # Measurements.
        xp = np.einsum("sji,rsj->rsi", t_p, enu)
        rt = np.linalg.norm(xp, axis=-1)
        th_t = np.arctan2(xp[..., 0], xp[..., 1])
        el_t = np.arctan2(xp[..., 2], np.hypot(xp[..., 0], xp[..., 1]))
        noise = rng.standard_normal((runs, 2, 3)) * sig
        el = el_t + off[:, 3] + noise[..., 2]
        ok = np.all(np.abs(el) <= np.pi / 2, axis=1)
        rm = (1.0 + off[:, 1]) * rt + off[:, 0] + noise[..., 0]
        th = np.mod(th_t + off[:, 2] + noise[..., 1], 2 * np.pi)
        # First-order blocks at the measurements (eqs 15-19).
        st, ct, se, ce = np.sin(th), np.cos(th), np.sin(el), np.cos(el)
        j0 = np.stack([st * ce, ct * ce, se], -1)
        x_m = j0 * rm[..., None]
        j1 = np.stack([x_m[..., 1], -x_m[..., 0], np.zeros_like(st)], -1)
        j2 = np.stack([-rm * st * se, -rm * ct * se, rm * ce], -1)
        jac = np.stack([j0, j1, j2], -1)  # (R,2,3,3) columns ∂r, ∂θ, ∂ε
        a_m = -np.stack([j0, x_m, j1, j2], -1)  # (R,2,3,4)
        zero = np.zeros_like(st)
        m_m = np.stack(
            [np.stack([x_m[..., 1], zero, -x_m[..., 2]], -1), np.stack([-x_m[..., 0], -x_m[..., 2], zero], -1), np.stack([zero, x_m[..., 1], x_m[..., 0]], -1)],
            -2,
        )
        g = np.concatenate([t_site @ a_m, t_site @ m_m], -1)  # (R,2,3,7)
        tc = (t_site @ jac) * sig[:, None, :]
        sigma = tc @ np.swapaxes(tc, -1, -2)
        z = (site[:, 1] - site[:, 0]) + np.einsum("rij,rj->ri", t_site[:, 1], x_m[:, 1]) - np.einsum("rij,rj->ri", t_site[:, 0], x_m[:, 0])
        r = sigma[:, 0] + sigma[:, 1]
        for f in filters:
            f.update(z, g[:, 0], g[:, 1], r, ok)
        # Metrics of the complete runs.
        raw = x_m - enu
        rows = []
        for f in filters:
            x = f.x
            err = x - f.truth
            rows += [err**2]
            if f.name == "aam":
                rows += [((x[:, [2, 6]] - x[:, [8, 11]]) - (off[:, 2] - att[:, 0])) ** 2]
            rows += [((x[:, [0, 4]] + x[:, [1, 5]] * rm) - (off[:, 0] + off[:, 1] * rt_true(enu))) ** 2]
            # Corrections: AAM folds yaw into the azimuth; OBEM's azimuth is Δθ−Δφ.
            dr, kr, de = x[:, [0, 4]], x[:, [1, 5]], x[:, [3, 7]]
            daz = x[:, [2, 6]] - x[:, [8, 11]] if f.name == "aam" else x[:, [2, 6]]
            xp_fix = polar_to_cartesian((rm - dr) / (1.0 + kr), th - daz, el - de)
            if f.name == "aam":
                zero = np.zeros_like(dr)
                rot = platform_to_enu(zero, x[:, [9, 12]], x[:, [10, 13]])
                with_pr = np.einsum("rsij,rsj->rsi", rot, xp_fix)
                rows += [((with_pr - enu) ** 2).reshape(runs, 6), ((xp_fix - enu) ** 2).reshape(runs, 6)]
            else:
                rows += [((xp_fix - enu) ** 2).reshape(runs, 6)]
            rows += [f.nees()[:, None]]
        rows += [(raw**2).reshape(runs, 6)]
        values = np.concatenate(rows, 1)
        sums[scan] = values[ok].sum(0)
        squares[scan] = (values[ok] ** 2).sum(0)
        counts[scan] = ok.sum()
    elapsed = time.perf_counter() - t0
    print(f"study: {elapsed * 1e3:.1f} ms", file=sys.stderr)
    report(names, sums, counts)
    if se_path:
        import json

        out = {}
        for k in (min(50, scans - 1), scans - 1):
            mean = sums[k] / counts[k]
            se = np.sqrt(np.maximum(squares[k] / counts[k] - mean**2, 0.0) / counts[k])
            for i, name in enumerate(names):
                out.setdefault(name, {})[str(k)] = [mean[i], se[i]]
        with open(se_path, "w") as f:
            json.dump(out, f)


def rt_true(enu):
    return np.linalg.norm(enu, axis=-1)


def metric_names():
    comp = ["range_offset_{}_m", "range_gain_{}", "azimuth_{}_deg", "elevation_{}_deg"]
    aam = [c.format(r) for r in (1, 2) for c in comp] + [f"{k}_{r}_deg" for r in (1, 2) for k in ("yaw", "pitch", "roll")]
    aam += ["azimuth_minus_yaw_1_deg", "azimuth_minus_yaw_2_deg", "gross_range_1_m", "gross_range_2_m"]
    axes = ("east", "north", "up")
    rect = [f"rectified_{r}_{a}_m" for r in (1, 2) for a in axes]
    aam += rect + [f"without_pitch_roll_{q}" for q in rect] + ["nees"]
    obem_comp = ["range_offset_{}_m", "range_gain_{}", "azimuth_minus_yaw_{}_deg", "elevation_{}_deg"]
    obem = [c.format(r) for r in (1, 2) for c in obem_comp] + ["gross_range_1_m", "gross_range_2_m"] + rect + ["nees"]
    raw = [f"raw_{r}_{a}_m" for r in (1, 2) for a in axes]
    return [f"aam_{n}" for n in aam] + [f"obem_{n}" for n in obem] + raw


def report(names, sums, counts):
    last = len(counts) - 1
    mid = min(50, last)
    for i, name in enumerate(names):
        def value(k):
            m = sums[k, i] / counts[k]
            v = m if name.endswith("_nees") else np.sqrt(m)
            return np.degrees(v) if name.endswith("_deg") else v

        print(f"{name:48} {value(last):>12.5f} (scan {mid}: {value(mid):.5f})")


if __name__ == "__main__":
    main()
