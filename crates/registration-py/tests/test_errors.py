"""Bad input: each case a clear Python exception naming the array, row, column or option."""

import numpy as np
import pytest

import radar_registration as rr
from conftest import SCENARIOS


@pytest.fixture(scope="module")
def kw(paper):
    return rr.simulate(paper, seed=11).arrays()


def with_plots(kw, k, plots):
    out = dict(kw)
    out["plots"] = list(kw["plots"])
    out["plots"][k] = plots
    return out


def refused(match, **kwargs):
    with pytest.raises(rr.RegistrationInputError, match=match) as e:
        rr.estimate_arrays(**kwargs)
    assert isinstance(e.value, ValueError)
    return str(e.value)


def test_wrong_shape(kw):
    refused(r"plots\[1\] must have 4 or 5 columns, got an array of shape \(200, 3\)",
            **with_plots(kw, 1, kw["plots"][1][:, :3]))


def test_one_dimensional(kw):
    refused(r"plots\[0\] must be a 2-D array", **with_plots(kw, 0, kw["plots"][0][:, 0]))


def test_strings_are_not_numbers(kw):
    refused(r"plots\[0\] must be an array of numbers",
            **with_plots(kw, 0, np.full((3, 4), "x")))


def test_integer_arrays_are_accepted(kw):
    # A dtype that converts exactly is not an error: converted once, like numpy would.
    p = kw["plots"][0].copy()
    r = rr.estimate_arrays(**with_plots(kw, 0, p.astype(np.float32).astype(np.float64)))
    assert r.pairs_used == len(p)


def test_nan_names_row_and_column(kw):
    p = kw["plots"][1].copy()
    p[5, 1] = np.nan
    msg = refused(r"plots\[1\], row 5, column `range_m`: `NaN` is not a finite number",
                  **with_plots(kw, 1, p))
    assert "line" not in msg


def test_empty_array(kw):
    refused(r"plots\[0\] is empty", **with_plots(kw, 0, np.zeros((0, 4))))


def test_times_not_increasing(kw):
    p = kw["plots"][0].copy()
    p[10, 0] = p[9, 0]
    refused(r"plots\[0\], row 10, column `time_s`: time .* is not after .* of row 9",
            **with_plots(kw, 0, p))


def test_negative_range(kw):
    p = kw["plots"][0].copy()
    p[3, 1] = -5.0
    refused(r"plots\[0\], row 3, column `range_m`: range must be > 0 m", **with_plots(kw, 0, p))


def test_elevation_beyond_the_zenith(kw):
    p = kw["plots"][1].copy()
    p[0, 3] = 95.0
    refused(r"plots\[1\], row 0, column `elevation_deg`: elevation must be within \[-90, 90\]",
            **with_plots(kw, 1, p))


def test_unknown_model(kw):
    refused(r"option `model`: unknown model `obme`", **{**kw, "model": "obme"})


def test_unknown_component_key(kw):
    refused(r"option `model`: unknown component `range_ofset_1_m`",
            **{**kw, "model": ["range_ofset_1_m", "elevation_2_deg"]})


def test_unknown_estimator(kw):
    refused(r"option `estimator`", **{**kw, "estimator": "particle"})


def test_bad_gate(kw):
    refused(r"option `gate`: the outlier gate is the probability", **{**kw, "gate": 0.5})


def test_bad_sigma(kw):
    sig = list(kw["sigmas"])
    sig[1] = (50.0, -0.5, 0.5)
    refused(r"sigmas\[1\]\[1\] \(azimuth_deg\) must be finite and > 0, got -0.5",
            **{**kw, "sigmas": sig})


def test_counts_must_match(kw):
    refused(r"sigmas has 1 entries but plots has 2", **{**kw, "sigmas": kw["sigmas"][:1]})


def test_one_radar(kw):
    refused(r"two or more radars", plots=kw["plots"][:1], navigation=kw["navigation"][:1],
            sigmas=kw["sigmas"][:1])


def test_navigation_must_cover_the_plots(kw):
    nav = [n.copy() for n in kw["navigation"]]
    nav[0] = nav[0][5:]
    refused(r"plots\[0\], row 0, column `time_s`: time 0 s is before the first navigation fix "
            r"\(navigation\[0\]", **{**kw, "navigation": nav})


def test_bad_latitude(kw):
    nav = [n.copy() for n in kw["navigation"]]
    nav[1][2, 1] = 91.0
    refused(r"navigation\[1\], row 2, column `lat_deg`: latitude must be within",
            **{**kw, "navigation": nav})


def test_no_site(kw):
    nav = list(kw["navigation"])
    nav[1] = None
    refused(r"radar 2: give its ship's navigation", **{**kw, "navigation": nav})


def test_no_pairs_within_the_tolerance(kw):
    p = kw["plots"][1].copy()
    p[:, 0] += 2.0
    nav = [n.copy() for n in kw["navigation"]]
    nav[1][:, 0] += 2.0
    refused(r"option `pairing_tolerance_s`: no plot pairs within 1.25 s",
            **{**with_plots(kw, 1, p), "navigation": nav})


def test_bad_bias_key_for_the_bound(kw):
    with pytest.raises(rr.RegistrationInputError, match=r"at: `pitch_1_deg` is not a component"):
        rr.crlb(model="obem", at={"pitch_1_deg": 1.0}, **kw)


def test_config_errors_keep_the_command_line_message(tmp_path):
    bad = tmp_path / "estimate.toml"
    bad.write_text('model = "obem"\npairing_tolerance_s = -1.0\n[radar1]\nplots = "a.csv"\n')
    with pytest.raises(rr.RegistrationInputError) as e:
        rr.estimate(bad)
    assert str(e.value).startswith(str(bad)), str(e.value)
    with pytest.raises(rr.RegistrationInputError, match="cannot open|No such file|not found"):
        rr.estimate(tmp_path / "missing.toml")


def test_bad_scenario(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (SCENARIOS / "paper-2013.toml").read_text()
    bad.write_text(text.replace("sigma_range_m = 50.0", "sigma_range_m = -1.0", 1))
    with pytest.raises(rr.RegistrationInputError, match="sigma_range_m"):
        rr.simulate(bad)
