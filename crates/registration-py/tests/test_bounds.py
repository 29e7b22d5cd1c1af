"""observability() and crlb(): named null directions, bounds against the estimators."""

import numpy as np
import pytest

import radar_registration as rr


@pytest.fixture(scope="module")
def sim(paper):
    return rr.simulate(paper, seed=5)


def test_aam_cannot_separate_azimuth_from_yaw(sim):
    o = rr.observability(model="aam", **sim.arrays())
    assert len(o.order) == 14 and o.rank == 12 and not o.full_rank
    labels = sorted(label for label, _ in o.null_directions)
    assert labels == ["Δθ1 + Δφ1", "Δθ2 + Δφ2"], labels
    for _, coefficients in o.null_directions:
        keys = sorted(k for k, _ in coefficients)
        assert keys[0].startswith("azimuth_") and keys[1].startswith("yaw_"), keys
    assert "Δθ1 + Δφ1" in str(o)


def test_obem_is_observable_and_its_expected_sigma_is_below_the_prior(sim):
    o = rr.observability(model="obem", **sim.arrays())
    assert o.full_rank and o.rank == 8
    assert o.eigenvalues.shape == (8,) and np.all(np.diff(o.eigenvalues) >= 0)
    for k in o.order:
        assert 0 < o.expected_sigma[k] < o.prior_sigma[k], k


def test_config_and_arrays_give_the_same_report(recording):
    rec, sim = recording
    a = rr.observability(config=rec / "estimate.toml")
    b = rr.observability(model="obem", **sim.arrays())
    assert a.order == b.order and a.rank == b.rank
    np.testing.assert_allclose(a.gramian, b.gramian, rtol=1e-12)


def test_ml_covariance_is_the_bound_at_its_estimate(sim):
    """Maximum likelihood's covariance is the inverse Fisher information at its solution: the
    bound evaluated there (targets profiled) must agree with it."""
    r = rr.estimate_arrays(model="obem", estimator="ml", gate=0, **sim.arrays())
    assert r.estimator == "ml"
    b = rr.crlb(model="obem", at={k: r.value(k) for k in r.order}, **sim.arrays())
    assert b.order == r.order and b.epochs == r.pairs_used and b.skipped == 0
    np.testing.assert_allclose(np.sqrt(np.diag(b.crlb)), [r.sigma(k) for k in r.order],
                               rtol=1e-3)


def test_map_is_near_the_bayesian_bound_and_aam_has_no_crlb(sim):
    r = rr.estimate_arrays(model="obem", **sim.arrays())
    b = rr.crlb(model="obem", at={k: r.value(k) for k in r.order}, **sim.arrays())
    bayes = b.sigma(bayesian=True)
    crlb = b.sigma()
    for k in r.order:
        assert bayes[k] <= crlb[k] * (1 + 1e-9), k
        assert 0.8 < r.sigma(k) / bayes[k] < 1.25, (k, r.sigma(k), bayes[k])
    aam = rr.crlb(model="aam", **sim.arrays())
    assert aam.crlb is None
    assert np.all(np.isnan(list(aam.sigma().values())))
    assert np.all(np.isfinite(list(aam.sigma(bayesian=True).values())))


def test_bound_from_config_equals_bound_from_arrays(recording):
    rec, sim = recording
    a = rr.crlb(config=rec / "estimate.toml")
    b = rr.crlb(model="obem", **sim.arrays())
    np.testing.assert_allclose(a.information, b.information, rtol=1e-12)
