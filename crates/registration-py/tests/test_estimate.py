"""estimate(config) and estimate_arrays(...) against the command line's biases.toml."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import radar_registration as rr
from conftest import SCENARIOS, load_csv, load_toml

REL = 1e-9


def arrays_of(rec, n):
    plots = [load_csv(rec / f"radar{i}_plots.csv") for i in range(1, n + 1)]
    nav = [load_csv(rec / f"ship{i}_nav.csv") for i in range(1, n + 1)]
    return plots, nav


def options_of(cfg):
    keys = ["pairing_tolerance_s", "prior_range_m", "prior_range_gain", "prior_angle_deg"]
    return {k: cfg[k] for k in keys if k in cfg}


def sigmas_of(cfg):
    radars = cfg.get("radars") or [cfg["radar1"], cfg["radar2"]]
    return [(r["sigma_range_m"], r["sigma_azimuth_deg"], r["sigma_elevation_deg"]) for r in radars]


def close(a, b):
    return abs(a - b) <= REL * max(abs(a), abs(b), 1e-300)


def assert_same(result, toml_estimates):
    assert set(result.estimates) == set(toml_estimates)
    for k, e in toml_estimates.items():
        v, s = result.estimates[k]
        assert close(v, e["value"]) and close(s, e["sigma"]), (k, v, e["value"], s, e["sigma"])


def write_config(rec, text_changes):
    """The simulator's estimate.toml with `key = value` lines replaced or added."""
    text = (rec / "estimate.toml").read_text()
    lines = text.splitlines()
    for key, value in text_changes.items():
        new = f"{key} = {value}"
        for i, line in enumerate(lines):
            if line.startswith(f"{key} ="):
                lines[i] = new
                break
        else:
            first_table = next(i for i, l in enumerate(lines) if l.startswith("["))
            lines.insert(first_table, new)
    path = rec / f"estimate-{abs(hash(tuple(text_changes.items())))}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


CASES = [
    ("obem", "map", None),
    ("merged", "map", None),
    ("aam", "kalman", "iterated"),
    ("merged", "ukf", None),
    ("obem", "ml", None),
]


@pytest.mark.parametrize("model,estimator,linearisation", CASES)
def test_config_and_arrays_give_the_written_biases(recording, tmp_path, model, estimator,
                                                   linearisation):
    rec, _ = recording
    changes = {"model": f'"{model}"', "estimator": f'"{estimator}"'}
    if linearisation:
        changes["linearisation"] = f'"{linearisation}"'
    config = write_config(rec, changes)
    out = tmp_path / "out"
    by_config = rr.estimate(config, out=out)
    written = load_toml(out / "biases.toml")
    assert_same(by_config, written["estimates"])
    assert by_config.pairs_used == written["pairs_used"]
    assert close(by_config.mean_nis, written["mean_nis"])
    # The same recording as arrays read back from its CSV files.
    cfg = load_toml(config)
    plots, nav = arrays_of(rec, 2)
    by_arrays = rr.estimate_arrays(plots, nav, sigmas_of(cfg), model=model, estimator=estimator,
                                   linearisation=linearisation, **options_of(cfg))
    assert_same(by_arrays, written["estimates"])
    assert by_arrays.estimator == written["estimator"]
    np.testing.assert_allclose(by_arrays.covariance_internal,
                               np.array(written["covariance"]["matrix"]), rtol=REL, atol=0)
    # The rectified plots: the same numbers as the files (written with fixed decimals).
    for i in range(2):
        f = np.loadtxt(out / f"rectified_radar{i + 1}.csv", delimiter=",", skiprows=1)
        r = by_arrays.rectified[i]
        assert len(r["time_s"]) == f.shape[0]
        np.testing.assert_allclose(r["east_m"], f[:, 5], atol=6e-4, rtol=0)
        np.testing.assert_allclose(r["lat_deg"], f[:, 14], atol=6e-10, rtol=0)
        np.testing.assert_array_equal(r["line"], np.arange(f.shape[0]))


def test_the_command_line_writes_the_same_biases(recording, tmp_path):
    """With RADAR_REGISTRATION_CLI set (as .ci/run does), the binary itself is compared."""
    cli = os.environ.get("RADAR_REGISTRATION_CLI")
    if not cli:
        pytest.skip("RADAR_REGISTRATION_CLI is not set")
    rec, _ = recording
    out = tmp_path / "cli"
    subprocess.run([cli, "estimate", "--config", str(rec / "estimate.toml"), "--out", str(out)],
                   check=True, capture_output=True)
    written = load_toml(out / "biases.toml")
    cfg = load_toml(rec / "estimate.toml")
    plots, nav = arrays_of(rec, 2)
    r = rr.estimate_arrays(plots, nav, sigmas_of(cfg), model=cfg["model"], **options_of(cfg))
    assert_same(r, written["estimates"])


def test_three_radars_and_fixed_sites(tmp_path):
    sim = rr.simulate(SCENARIOS / "three-ships.toml", seed=2, out=tmp_path / "rec")
    assert len(sim.plots) == 3
    by_config = rr.estimate(tmp_path / "rec" / "estimate.toml")
    cfg = load_toml(tmp_path / "rec" / "estimate.toml")
    r = rr.estimate_arrays(sim.plots, sim.navigation, sim.sigmas, model=cfg["model"],
                           **options_of(cfg))
    assert r.estimates == by_config.estimates


def test_fixed_sites_equal_a_ship_that_does_not_move(recording):
    """`sites=` and a navigation array that stays at the site give the same estimate."""
    _, sim = recording
    sites = [tuple(n[0, 1:]) for n in sim.navigation]
    still = [np.column_stack([n[:, 0], np.tile(n[0, 1:], (len(n), 1))]) for n in sim.navigation]
    kw = sim.arrays()
    del kw["navigation"]
    fixed = rr.estimate_arrays(sites=sites, **kw)
    moving = rr.estimate_arrays(navigation=still, **kw)
    assert fixed.pairs_used == moving.pairs_used == len(sim.plots[0])
    for k in fixed.order:
        assert close(fixed.value(k), moving.value(k)), k


def test_estimates_are_consistent_with_the_truth(paper):
    """MAP on the merged model, five seeds: the true values within 4σ, and the z² moderate."""
    z = []
    for seed in range(1, 6):
        sim = rr.simulate(paper, seed=seed)
        r = rr.estimate_arrays(model="merged", **sim.arrays())
        truth = sim.true_values["merged"]
        z.extend((r.value(k) - truth[k]) / r.sigma(k) for k in r.order)
    z = np.array(z)
    assert np.all(np.abs(z) < 4.0), z
    assert 0.3 < np.mean(z**2) < 2.5, np.mean(z**2)


def test_result_object(recording):
    rec, sim = recording
    r = rr.estimate_arrays(model="obem", compare=True, **sim.arrays())
    assert r.order[0] == "range_offset_1_m" and len(r.order) == 8
    assert r.covariance.shape == (8, 8)
    # The covariance in the keys' units: the sigmas are its diagonal's roots.
    for i, k in enumerate(r.order):
        assert close(np.sqrt(r.covariance[i, i]), r.sigma(k))
    assert r.nis.shape == (r.pairs_used,)
    assert r.fit in ("good", "poor")
    assert len(r.history["time_s"]) == len(r.history["range_offset_1_m"])
    assert "obem" in r.models and "merged" in r.models
    json.dumps(r.to_dict())
    assert r.summary


def test_pandas_if_installed(recording):
    pd = pytest.importorskip("pandas")
    _, sim = recording
    r = rr.estimate_arrays(**sim.arrays())
    df = r.to_dataframe()
    assert list(df.index) == list(r.estimates)
    assert isinstance(r.rectified_dataframe(0), pd.DataFrame)


def test_tracks_column(paper, tmp_path):
    """A 5th column of track ids: two tracks never pair with each other."""
    sim = rr.simulate(paper, seed=4)
    plots = [np.column_stack([p, np.zeros(len(p))]) for p in sim.plots]
    kw = sim.arrays()
    kw["plots"] = plots
    one = rr.estimate_arrays(**kw)
    base = rr.estimate_arrays(**sim.arrays())
    assert one.estimates == base.estimates
    # Radar 2's plots on another track: nothing pairs.
    plots[1][:, 4] = 1.0
    with pytest.raises(rr.RegistrationInputError, match="no plot pairs"):
        rr.estimate_arrays(**kw)


def test_without_rectification(recording):
    _, sim = recording
    r = rr.estimate_arrays(rectify=False, **sim.arrays())
    assert r.rectified == []
    assert r.estimates == rr.estimate_arrays(**sim.arrays()).estimates


def test_arrays_are_not_changed(recording):
    _, sim = recording
    before = [p.copy() for p in sim.plots]
    rr.estimate_arrays(**sim.arrays())
    for a, b in zip(before, sim.plots):
        np.testing.assert_array_equal(a, b)


def test_warnings_are_raised(recording):
    """A plot far beyond the radar horizon is suspected of a unit mistake, as a warning."""
    _, sim = recording
    plots = [p.copy() for p in sim.plots]
    plots[0][:, 1] *= 10.0  # a scale mistake: ranges beyond the radar horizon
    kw = sim.arrays()
    kw["plots"] = plots
    with pytest.warns(RuntimeWarning) as caught:
        try:
            rr.estimate_arrays(**kw)
        except (rr.RegistrationInputError, rr.EstimationError):
            pass
    texts = [str(w.message) for w in caught]
    assert any("range" in t and "plots[0]" in t for t in texts), texts
    # Arrays are named by row, not by a file's line.
    assert any("plots[0], row " in t for t in texts), texts
    assert not any("plots[0]:" in t for t in texts), texts


def test_own_timing_and_a_clock_offset(tmp_path):
    """Radars that do not scan together (async-three-targets), radar 2's clock 0.8 s ahead:
    ``timing="own"`` with ``clock_offsets=True`` from arrays gives the estimate of the
    configuration ``simulate`` wrote, ``time_offset_2_s`` among them and within 3 sigma of
    0.8 s."""
    scenario = tmp_path / "clock.toml"
    # Radar 2's section is the file's last: its clock 0.8 s ahead.
    scenario.write_text((SCENARIOS / "async-three-targets.toml").read_text()
                        + "\nclock_offset_s = 0.8\n")
    sim = rr.simulate(scenario, seed=3, out=tmp_path / "rec")
    config = tmp_path / "rec" / "estimate.toml"
    written = load_toml(config)
    assert written["timing"] == "own" and written["clock_offsets"] is True
    from_config = rr.estimate(config)
    args = sim.arrays()
    del args["pairing_tolerance_s"]
    r = rr.estimate_arrays(**args, model=written["model"], timing="own",
                           target_process_noise=written["target_process_noise"],
                           clock_offsets=True)
    for res in (from_config, r):
        assert res.timing == "own"
        assert res.pairs_used == 0
        assert res.plots_used == sum(len(p) for p in sim.plots) - 3  # each track's first
        assert list(res.clock_offsets) == ["time_offset_2_s"]
        # Every plot's NIS at the estimate, NaN for each track's first plot.
        nis = np.asarray(res.nis)
        assert nis.shape == (sum(len(p) for p in sim.plots),)
        assert np.isnan(nis).sum() == 3
        assert 2.0 < np.nanmean(nis) < 4.0, np.nanmean(nis)
    assert r.estimates.keys() == from_config.estimates.keys()
    for k, (v, s) in r.estimates.items():
        v0, s0 = from_config.estimates[k]
        assert v == pytest.approx(v0, rel=1e-9, abs=1e-12) and s == pytest.approx(s0, rel=1e-9), k
    v, s, alone = r.clock_offsets["time_offset_2_s"]
    assert r.estimates["time_offset_2_s"] == (v, s)
    assert abs(v - 0.8) <= 3 * s, (v, s)
    assert 0 < alone < s
    assert r.to_dict()["clock_offsets"]["time_offset_2_s"] == [v, s, alone]


def test_own_timing_options_are_checked(recording):
    _, sim = recording
    with pytest.raises(rr.RegistrationInputError, match="clock_offsets applies to timing"):
        rr.estimate_arrays(**sim.arrays(), clock_offsets=True)
    with pytest.raises(rr.RegistrationInputError, match="target_process_noise"):
        rr.estimate_arrays(**sim.arrays(), timing="own", target_process_noise=[1.0, -1.0])
    with pytest.raises(rr.RegistrationInputError, match="unknown timing"):
        rr.estimate_arrays(**sim.arrays(), timing="later")
    with pytest.raises(rr.RegistrationInputError, match="clock_offsets must be True or False"):
        rr.estimate_arrays(**sim.arrays(), timing="own", clock_offsets=1)


def test_truth_fields_are_keyed_as_the_estimates():
    """simulate's truth_fields use biases.toml's keys (one spelling of every bias): each model's
    true values are among them, with the same first-order value where the model is linear in
    them, and the clock offset of radar 2 is radar 2's clock minus radar 1's."""
    sim = rr.simulate(str(SCENARIOS / "async-two-ships.toml"), seed=1)
    fields = sim.truth_fields
    assert fields["range_offset_1_m"] == 300.0
    assert fields["azimuth_minus_yaw_2_deg"] == fields["azimuth_2_deg"] - fields["yaw_2_deg"]
    assert fields["time_offset_2_s"] == 0.0 and "time_offset_1_s" not in fields
    for model, values in sim.true_values.items():
        assert set(values) <= set(fields), (model, set(values) - set(fields))
    for k, v in sim.true_values["obem"].items():
        assert abs(v - fields[k]) <= 1e-12 * max(1.0, abs(v)), k
    used = set().union(*(set(v) for v in sim.true_values.values()))
    assert used | {"time_offset_2_s"} == set(fields)


def test_the_readme_example_runs_in_any_folder(tmp_path, monkeypatch):
    """The README's Python block, as written, in an empty folder (it names a built-in scenario)."""
    readme = (pathlib.Path(__file__).resolve().parents[3] / "README.md").read_text()
    block = readme.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
    assert list(tmp_path.iterdir()) == []


def test_every_estimator_of_the_catalogue_runs():
    """ESTIMATORS is the library's list, and each name estimates the recording."""
    assert set(rr.ESTIMATORS) == {"map", "ml", "ukf", "srukf", "kalman"}
    sim = rr.simulate(str(SCENARIOS / "paper-2013.toml"), seed=2)
    for name in rr.ESTIMATORS:
        r = rr.estimate_arrays(**sim.arrays(), model="obem", estimator=name)
        assert r.estimator == name, (name, r.estimator)
