"""Estimate the biases of two ship-borne radars from arrays, in a notebook or a script.

    pip install ./crates/registration-py        # once, from the repository's root
    python examples/python_estimate.py [scenario.toml]

Simulates one run of the paper's scenario, estimates the merged model's biases with MAP, checks
them against the truth and the Cramér-Rao bound, and plots the rectified tracks if matplotlib is
installed (rectified.png next to this script's working directory).
"""

import pathlib
import sys

import numpy as np

import radar_registration as rr

root = pathlib.Path(__file__).resolve().parents[1]
scenario = sys.argv[1] if len(sys.argv) > 1 else root / "scenarios" / "paper-2013.toml"

# One run as arrays: plots (time_s, range_m, azimuth_deg, elevation_deg) and navigation
# (time_s, lat_deg, lon_deg, height_m) per radar. Your own data go in the same shapes.
sim = rr.simulate(scenario, seed=1)
result = rr.estimate_arrays(model="merged", estimator="map", **sim.arrays())
bound = rr.crlb(model="merged", at={k: result.value(k) for k in result.order}, **sim.arrays())

truth = sim.true_values["merged"]
crlb = bound.sigma()
print(f"{result.pairs_used} pairs, mean NIS {result.mean_nis:.2f} (about 3 when the model fits)")
print(f"{'component':<26}{'estimate':>12}{'1σ':>10}{'√CRLB':>10}{'truth':>10}{'z':>7}")
for k in result.order:
    v, s = result.estimates[k]
    print(f"{k:<26}{v:>12.4f}{s:>10.4f}{crlb[k]:>10.4f}{truth[k]:>10.4f}{(v - truth[k]) / s:>7.2f}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no figure")
    sys.exit(0)

fig, ax = plt.subplots(figsize=(7, 6))
for i, r in enumerate(result.rectified):
    ax.plot(r["centre_east_m"] / 1e3, r["centre_north_m"] / 1e3, ".", ms=2,
            label=f"radar {i + 1}, rectified")
ax.set_xlabel("east of the fusion centre (km)")
ax.set_ylabel("north of the fusion centre (km)")
ax.set_title(f"{sim.scenario}: plots rectified with the {result.model} estimate")
ax.legend()
ax.set_aspect("equal")
fig.savefig("rectified.png", dpi=120, bbox_inches="tight")
print("wrote rectified.png")
