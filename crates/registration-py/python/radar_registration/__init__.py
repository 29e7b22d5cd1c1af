"""Multi-radar bias registration: the offset and attitude biases of radars on moving ships.

Radars measure range, azimuth and elevation with systematic errors: offset biases of the radar
(range, range gain, azimuth, elevation) and attitude biases of its stabilised platform (yaw,
pitch, roll). Radars watching the same targets can estimate them (Wang et al. 2013). This
package is the Rust toolkit ``radar-registration`` as numpy arrays in, estimates and bounds out;
the same code, validation and messages as the command line.

Conventions: azimuth from true North, clockwise, in degrees; elevation above the horizontal;
measured = true + bias; heights are ellipsoidal (WGS 84), metres; times in seconds on one clock.

Functions:

* :func:`estimate` -- what ``radar-registration estimate --config FILE`` does;
* :func:`estimate_arrays` -- the same from arrays (plots and navigation per radar);
* :func:`observability` -- what the geometry can and cannot separate;
* :func:`crlb` -- the Cramér-Rao bound of a model for a recording;
* :func:`simulate` -- one run of a scenario as arrays, with the true biases.

Estimators (``estimator=``): ``"map"`` (default: maximum a posteriori on the exact model),
``"ml"`` (maximum likelihood), ``"ukf"``, ``"srukf"`` (unscented filters on the exact model) and
``"kalman"`` (with ``linearisation="fused"``, ``"iterated"`` or ``"measured"``). Models
(``model=``): ``"obem"``, ``"aam"``, ``"merged"`` or a list of component keys such as
``["range_offset_1_m", "azimuth_minus_yaw_2_deg"]``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from ._core import EstimationError, RegistrationInputError

__version__ = _core.__version__

__all__ = [
    "estimate",
    "estimate_arrays",
    "observability",
    "crlb",
    "simulate",
    "Result",
    "Observability",
    "Bound",
    "Simulation",
    "RegistrationInputError",
    "EstimationError",
    "ESTIMATORS",
]

#: The estimators by name (``estimator=``).
#: The estimators' names, as ``estimate.toml`` spells them (the library's catalogue).
ESTIMATORS = tuple(_core.ESTIMATORS)

ArrayLike = Any


def _float_array(a: ArrayLike, name: str, columns: Sequence[int]) -> np.ndarray:
    """``a`` as a 2-D float64 array (no copy when it already is one)."""
    if a is None:
        raise RegistrationInputError(f"{name} is None: an array is expected")
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise RegistrationInputError(
            f"{name} must be an array of numbers: {e}"
        ) from None
    want = " or ".join(str(c) for c in columns)
    if arr.ndim != 2:
        raise RegistrationInputError(
            f"{name} must be a 2-D array with {want} columns, got shape {arr.shape}"
        )
    if arr.shape[1] not in columns:
        raise RegistrationInputError(
            f"{name} must have {want} columns, got an array of shape {arr.shape}"
        )
    return arr


def _triple(x: Any, name: str) -> Tuple[float, float, float]:
    try:
        v = tuple(float(y) for y in x)
    except (TypeError, ValueError):
        raise RegistrationInputError(
            f"{name} must be three numbers, got {x!r}"
        ) from None
    if len(v) != 3:
        raise RegistrationInputError(f"{name} must be three numbers, got {len(v)}")
    return v  # type: ignore[return-value]


def _radars(plots, navigation, sigmas, sites):
    if isinstance(plots, np.ndarray) or not isinstance(plots, (list, tuple)):
        raise RegistrationInputError(
            "plots must be a list with one (n, 4) or (n, 5) array per radar"
        )
    n = len(plots)
    p = [_float_array(a, f"plots[{k}]", (4, 5)) for k, a in enumerate(plots)]
    if navigation is None:
        navigation = [None] * n
    if sites is None:
        sites = [None] * n
    if sigmas is None or isinstance(sigmas, np.ndarray) and sigmas.ndim == 1:
        raise RegistrationInputError(
            "sigmas must give one (range_m, azimuth_deg, elevation_deg) per radar"
        )
    for what, v in (("navigation", navigation), ("sites", sites), ("sigmas", sigmas)):
        if len(v) != n:
            raise RegistrationInputError(
                f"{what} has {len(v)} entries but plots has {n}: give one per radar"
            )
    nav = [
        None if a is None else _float_array(a, f"navigation[{k}]", (4,))
        for k, a in enumerate(navigation)
    ]
    st = [None if s is None else _triple(s, f"sites[{k}]") for k, s in enumerate(sites)]
    sg = [_triple(s, f"sigmas[{k}]") for k, s in enumerate(sigmas)]
    return p, nav, st, sg


@dataclass
class Result:
    """An estimate: what ``radar-registration estimate`` writes, as Python values.

    Attributes:
        estimates: component key -> ``(value, sigma)`` in the key's unit (the keys of
            ``biases.toml``: ``range_offset_1_m``, ``range_gain_1``, ``azimuth_1_deg``, ...;
            with estimated clock offsets also ``time_offset_N_s``).
        order: the component keys in the order of :attr:`covariance`.
        covariance: the estimate's covariance in the units of the keys.
        covariance_internal: the same in m, 1 and rad.
        mean_nis: mean normalised innovation squared per pair (about 3 for two radars when the
            noise and the model fit the data).
        mean_nis_per_measurement: the same per scalar measurement (about 1).
        pairs_used: pairs (epochs) used, less those the outlier gate rejected (0 with
            ``timing="own"``, which pairs nothing).
        timing: ``"paired"`` or ``"own"`` (every plot at its own time).
        plots_used: with ``timing="own"``, the plots that updated the estimate (every plot but
            each track's first); ``None`` otherwise.
        clock_offsets: with estimated clock offsets, ``time_offset_N_s`` -> ``(value, sigma,
            sigma_if_biases_known)`` in seconds (radar N's clock minus radar 1's; the bias: plot
            time = true time + offset). Their covariance with the biases is not in
            :attr:`covariance`. A sigma far above ``sigma_if_biases_known`` says the data cannot
            tell the offset from the biases (a warning is raised at 10 times).
        rejected_pairs: number of pairs the gate rejected; :attr:`rejected` lists them.
        model, estimator: what was estimated, and by which estimator.
        fit: ``"good"`` or ``"poor"`` (the innovations against their chi-square band).
        rectified: per radar, a dict column name -> 1-D array: each plot rectified with the
            estimate, its covariance, latitude/longitude/height, ECEF and the fusion centre's
            ENU (``rectified_radarN.csv``'s columns, plus ``line``: the plot's row in its array
            or line in its file).
        nis: the NIS of every pair in the last pass; with timing "own", every plot's NIS given its
            track's earlier plots at the estimate (NaN for a track's first plot).
        history: ``time_s`` and per component its value and sigma over the last pass.
        biases_toml, biases_json: the texts the command line writes.
        models: with ``compare=True``, the model comparison table (``models.csv``) as text.
        messages: the notices and warnings (warnings are also raised as ``RuntimeWarning``).
    """

    estimates: Dict[str, Tuple[float, float]]
    order: List[str]
    covariance: np.ndarray
    covariance_internal: np.ndarray
    mean_nis: float
    mean_nis_per_measurement: float
    pairs_used: int
    rejected_pairs: int
    model: str
    estimator: str
    fit: str
    rectified: List[Dict[str, np.ndarray]]
    nis: np.ndarray
    history: Dict[str, Any]
    rejected: Dict[str, list]
    biases_toml: str
    biases_json: str
    summary: str
    models: Optional[str] = None
    messages: List[Tuple[bool, str]] = field(default_factory=list)
    timing: str = "paired"
    plots_used: Optional[int] = None
    clock_offsets: Dict[str, Tuple[float, float, float]] = field(default_factory=dict)

    @classmethod
    def _of(cls, d: Dict[str, Any]) -> "Result":
        j = json.loads(d["biases_json"])
        cov = j["covariance"]
        cols = d["rectified_columns"]
        rectified = [
            {c: np.ascontiguousarray(a[:, k]) for k, c in enumerate(cols)} for a in d["rectified"]
        ]
        order = list(cov["order"])
        history = {"time_s": d["history_time_s"]}
        for k, key in enumerate(order):
            history[key] = np.asarray(d["history_values"][k])
            history[key + "_sigma"] = np.asarray(d["history_sigmas"][k])
        est = j["estimates"]
        clocks = {
            k: (e["value"], e["sigma"], e["sigma_if_biases_known"])
            for k, e in est.items()
            if k not in order
        }
        keys = order + [k for k in est if k not in order]
        return cls(
            estimates={k: (est[k]["value"], est[k]["sigma"]) for k in keys},
            order=order,
            covariance=np.array(cov["units_of_keys"], dtype=np.float64),
            covariance_internal=np.array(cov["internal"], dtype=np.float64),
            mean_nis=j["mean_nis"],
            mean_nis_per_measurement=j["mean_nis_per_measurement"],
            pairs_used=j["pairs_used"],
            rejected_pairs=j["rejected_pairs"],
            model=j["model"],
            estimator=j["estimator"],
            fit=j["fit"],
            rectified=rectified,
            nis=d["nis"],
            history=history,
            rejected=d["rejected"],
            biases_toml=d["biases_toml"],
            biases_json=d["biases_json"],
            summary=d["summary"],
            models=d.get("models_csv"),
            messages=list(d["messages"]),
            timing=j["timing"],
            plots_used=j.get("plots_used"),
            clock_offsets=clocks,
        )

    def value(self, key: str) -> float:
        """The estimate of component ``key`` in its unit."""
        return self.estimates[key][0]

    def sigma(self, key: str) -> float:
        """The 1-sigma of component ``key`` in its unit."""
        return self.estimates[key][1]

    def to_dict(self) -> Dict[str, Any]:
        """Plain Python values (lists instead of arrays), e.g. for JSON."""
        return {
            "model": self.model,
            "estimator": self.estimator,
            "estimates": {k: list(v) for k, v in self.estimates.items()},
            "order": list(self.order),
            "covariance": self.covariance.tolist(),
            "covariance_internal": self.covariance_internal.tolist(),
            "mean_nis": self.mean_nis,
            "mean_nis_per_measurement": self.mean_nis_per_measurement,
            "pairs_used": self.pairs_used,
            "rejected_pairs": self.rejected_pairs,
            "fit": self.fit,
            "timing": self.timing,
            "plots_used": self.plots_used,
            "clock_offsets": {k: list(v) for k, v in self.clock_offsets.items()},
        }

    def to_dataframe(self):
        """The estimates as a pandas DataFrame (key, value, sigma); needs pandas."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_dataframe needs pandas: pip install pandas") from None
        return pd.DataFrame(
            [(k, v, s) for k, (v, s) in self.estimates.items()],
            columns=["key", "value", "sigma"],
        ).set_index("key")

    def rectified_dataframe(self, radar: int):
        """Radar ``radar``'s (0-based) rectified plots as a pandas DataFrame; needs pandas."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("rectified_dataframe needs pandas: pip install pandas") from None
        return pd.DataFrame(self.rectified[radar])


@dataclass
class Observability:
    """What a recording's geometry lets a model separate (``radar-registration observability``).

    Attributes:
        order: the component keys; rank: the numerical rank of the Fisher-information Gramian;
        full_rank: whether every component is observable; eigenvalues: of the scaled Gramian,
        ascending; condition_number; null_directions: ``(label, [(key, coefficient)])`` of each
        unobservable combination; expected_sigma / prior_sigma: key -> 1-sigma after all pairs
        (first order) and before; weakest: the least determined combinations
        ``(posterior/prior ratio, combination)``; gramian: the raw weighted Gramian (m, 1, rad);
        text: the report the command line prints.
    """

    order: List[str]
    model: str
    rank: int
    full_rank: bool
    eigenvalues: np.ndarray
    condition_number: float
    tolerance: float
    pairs: int
    first_full_rank_at: Optional[int]
    null_directions: List[Tuple[str, List[Tuple[str, float]]]]
    expected_sigma: Dict[str, float]
    prior_sigma: Dict[str, float]
    weakest: List[Tuple[float, str]]
    gramian: np.ndarray
    text: str
    messages: List[Tuple[bool, str]] = field(default_factory=list)

    def __str__(self) -> str:
        return self.text


@dataclass
class Bound:
    """The Cramér-Rao bound of a model for a recording.

    The Fisher information of the biases with every epoch's target a nuisance, evaluated at the
    biases ``at`` (default zero) and at the target positions the plots give at those biases.

    Attributes:
        order: the component keys; crlb: the bound (covariance) in the units of the keys, or
        ``None`` when the information is singular (an unobservable model); bayesian: the bound
        with the prior, ``(J + P0^-1)^-1``; information: ``J`` in m, 1, rad; epochs: pairs used;
        skipped: pairs whose plots do not determine the target.
    """

    order: List[str]
    crlb: Optional[np.ndarray]
    bayesian: np.ndarray
    information: np.ndarray
    epochs: int
    skipped: int
    messages: List[Tuple[bool, str]] = field(default_factory=list)

    def sigma(self, bayesian: bool = False) -> Dict[str, float]:
        """Key -> the bound's 1-sigma (``nan`` where the CRLB does not exist)."""
        m = self.bayesian if bayesian else self.crlb
        if m is None:
            return {k: float("nan") for k in self.order}
        return {k: float(np.sqrt(m[i, i])) for i, k in enumerate(self.order)}


@dataclass
class Simulation:
    """One simulated run of a scenario (run 0), ready for :func:`estimate_arrays`.

    Attributes:
        plots: per radar an (n, 4) array ``time_s, range_m, azimuth_deg, elevation_deg`` (a 5th
            column ``track`` with several targets); navigation: per radar its ship's (m, 4)
            ``time_s, lat_deg, lon_deg, height_m``; sigmas: per radar ``(range_m, azimuth_deg,
            elevation_deg)``; names: the ships; true_values: model name (``offsets``, ``obem``,
            ``merged``, ``aam``) -> component key -> true value in the key's unit (the merged
            model's angles stated exactly); truth_fields: every bias of every radar under
            the key of ``biases.toml`` (``range_offset_1_m``, ..., ``time_offset_2_s``: the
            values of ``truth.toml``'s ``[radarN]`` tables); pairing_tolerance_s and the priors the simulator writes into its
            ``estimate.toml``; truth_toml, estimate_toml: the texts ``simulate`` writes.
    """

    plots: List[np.ndarray]
    navigation: List[np.ndarray]
    sigmas: List[Tuple[float, float, float]]
    names: List[str]
    true_values: Dict[str, Dict[str, float]]
    truth_fields: Dict[str, float]
    pairing_tolerance_s: float
    prior_range_m: float
    prior_range_gain: float
    prior_angle_deg: float
    seed: int
    scenario: str
    truth_toml: str
    estimate_toml: str

    def arrays(self) -> Dict[str, Any]:
        """The keyword arguments of :func:`estimate_arrays` for this run (with its priors and
        pairing tolerance)."""
        return {
            "plots": self.plots,
            "navigation": self.navigation,
            "sigmas": self.sigmas,
            "pairing_tolerance_s": self.pairing_tolerance_s,
            "prior_range_m": self.prior_range_m,
            "prior_range_gain": self.prior_range_gain,
            "prior_angle_deg": self.prior_angle_deg,
        }


def estimate(config_path: str, out: Optional[str] = None, compare: bool = False,
             rectify: bool = True) -> Result:
    """What ``radar-registration estimate --config CONFIG`` does, returning a :class:`Result`.

    ``out``: also write the command line's output folder there (``biases.toml``,
    ``rectified_radarN.csv``, figures, ...), atomically. ``compare``: also score every candidate
    model (``estimate --compare``). ``rectify=False`` leaves :attr:`Result.rectified` empty
    (saves memory on long recordings). Bad input raises :class:`RegistrationInputError` (a
    ``ValueError``) with the command line's message: file, line, column or key.
    """
    if out is None:
        d = _core.estimate(_core.survey_config(str(config_path)), compare, rectify)
    else:
        d = _core.estimate_into(str(config_path), str(out), compare, rectify)
    return Result._of(d)


def estimate_arrays(
    plots: Sequence[ArrayLike],
    navigation: Optional[Sequence[Optional[ArrayLike]]] = None,
    sigmas: Optional[Sequence[Sequence[float]]] = None,
    model: Union[str, Sequence[str]] = "obem",
    estimator: Optional[str] = None,
    sites: Optional[Sequence[Optional[Sequence[float]]]] = None,
    linearisation: Optional[str] = None,
    pairing_tolerance_s: float = 0.5,
    prior_range_m: Optional[float] = None,
    prior_range_gain: Optional[float] = None,
    prior_angle_deg: Optional[float] = None,
    gate: Optional[float] = None,
    names: Optional[Sequence[str]] = None,
    compare: bool = False,
    rectify: bool = True,
    timing: Optional[str] = None,
    target_process_noise: Optional[Sequence[float]] = None,
    clock_offsets: bool = False,
    prior_clock_offset_s: Optional[float] = None,
) -> Result:
    """The biases of two or more radars from arrays.

    Args:
        plots: per radar an (n, 4) array ``time_s, range_m, azimuth_deg, elevation_deg``, or
            (n, 5) with a track id (an integer per target; plots of different tracks are never
            paired). Rows in time order (strictly increasing without tracks, per track with).
        navigation: per radar its ship's (m, 4) array ``time_s, lat_deg, lon_deg, height_m``
            (ellipsoidal), covering every plot time; ``None`` for a radar on a fixed site.
        sigmas: per radar its noise ``(range_m, azimuth_deg, elevation_deg)``.
        model: ``"obem"``, ``"aam"``, ``"merged"`` or a list of component keys.
        estimator: one of :data:`ESTIMATORS` (default ``"map"``).
        sites: per radar ``(lat_deg, lon_deg, height_m)`` of a fixed site, or ``None``.
        linearisation: the Kalman filter's: ``"fused"``, ``"iterated"`` or ``"measured"``.
        pairing_tolerance_s: plots of one track closer in time than this form an epoch.
        prior_range_m, prior_range_gain, prior_angle_deg: prior 1-sigma (zero mean).
        gate: the outlier gate's probability of rejecting a good pair (0: no gate).
        names: a name per radar, for messages.
        compare: also score every candidate model (see :attr:`Result.models`).
        rectify: rectify every plot (:attr:`Result.rectified`); ``False`` saves the memory of
            24 columns per plot on long recordings.
        timing: ``"paired"`` (the default: plots of the radars within ``pairing_tolerance_s``
            taken as simultaneous) or ``"own"`` (every plot at its own time: the joint
            smoother, MAP over the biases and every track's trajectory; for radars that do not
            scan together; no gate, estimator ``"map"``).
        target_process_noise: with ``timing="own"``, the targets' white-noise acceleration,
            m^2/s^3 per axis (east, north, up); default ``(1, 1, 0.1)``.
        clock_offsets: with ``timing="own"``, also estimate radars 2..'s clock offsets against
            radar 1's (:attr:`Result.clock_offsets`, keys ``time_offset_N_s``).
        prior_clock_offset_s: their prior 1-sigma (default 5 s).

    The arrays are read in place when they are C- or F-ordered float64 (no copy). Errors name
    the array, row (0-based) and column, or the option, and say what is allowed.
    """
    if not isinstance(clock_offsets, bool):
        raise RegistrationInputError(f"clock_offsets must be True or False, got {clock_offsets!r}")
    if target_process_noise is not None:
        target_process_noise = [float(q) for q in target_process_noise]
    surveyed = _survey(plots, navigation, sigmas, sites, names, None, model=model,
                       estimator=estimator, linearisation=linearisation,
                       pairing_tolerance_s=pairing_tolerance_s, prior_range_m=prior_range_m,
                       prior_range_gain=prior_range_gain, prior_angle_deg=prior_angle_deg,
                       gate=gate, timing=timing, target_process_noise=target_process_noise,
                       clock_offsets=True if clock_offsets else None,
                       prior_clock_offset_s=prior_clock_offset_s)
    return Result._of(_core.estimate(surveyed, compare, rectify))


def _survey(plots, navigation, sigmas, sites, names, config, **options):
    """The native survey of a configuration file or of arrays with options."""
    if config is not None:
        if plots is not None:
            raise RegistrationInputError("give either config or plots, not both")
        return _core.survey_config(str(config))
    p, nav, st, sg = _radars(plots, navigation, sigmas, sites)
    estimator = options.get("estimator")
    if estimator is not None and not isinstance(estimator, str):
        raise RegistrationInputError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    model = options.get("model")
    if isinstance(model, (list, tuple)):
        options["model"] = list(model)
    return _core.survey_arrays(p, nav, st, sg, options, None if names is None else list(names))


def _of(cls, d: Dict[str, Any]):
    return cls(**{k: d[k] for k in cls.__dataclass_fields__})


def observability(
    plots: Optional[Sequence[ArrayLike]] = None,
    navigation: Optional[Sequence[Optional[ArrayLike]]] = None,
    sigmas: Optional[Sequence[Sequence[float]]] = None,
    model: Union[str, Sequence[str]] = "obem",
    sites: Optional[Sequence[Optional[Sequence[float]]]] = None,
    pairing_tolerance_s: float = 0.5,
    prior_range_m: Optional[float] = None,
    prior_range_gain: Optional[float] = None,
    prior_angle_deg: Optional[float] = None,
    names: Optional[Sequence[str]] = None,
    config: Optional[str] = None,
) -> Observability:
    """The observability report (rank, eigenvalues, named null directions, expected 1-sigma)
    of a recording given as arrays (the inputs of :func:`estimate_arrays`) or as a
    configuration file (``config=``, what ``radar-registration observability`` reads)."""
    surveyed = _survey(plots, navigation, sigmas, sites, names, config, model=model,
                       pairing_tolerance_s=pairing_tolerance_s, prior_range_m=prior_range_m,
                       prior_range_gain=prior_range_gain, prior_angle_deg=prior_angle_deg)
    return _of(Observability, _core.observability(surveyed))


def crlb(
    plots: Optional[Sequence[ArrayLike]] = None,
    navigation: Optional[Sequence[Optional[ArrayLike]]] = None,
    sigmas: Optional[Sequence[Sequence[float]]] = None,
    model: Union[str, Sequence[str]] = "obem",
    sites: Optional[Sequence[Optional[Sequence[float]]]] = None,
    pairing_tolerance_s: float = 0.5,
    prior_range_m: Optional[float] = None,
    prior_range_gain: Optional[float] = None,
    prior_angle_deg: Optional[float] = None,
    names: Optional[Sequence[str]] = None,
    at: Optional[Dict[str, float]] = None,
    config: Optional[str] = None,
) -> Bound:
    """The Cramér-Rao bound of ``model`` for a recording (arrays, or ``config=``), at the
    biases ``at`` (component key -> value in the key's unit; missing keys are 0), e.g. an
    estimate's values: ``crlb(..., at={k: result.value(k) for k in result.order})``."""
    surveyed = _survey(plots, navigation, sigmas, sites, names, config, model=model,
                       pairing_tolerance_s=pairing_tolerance_s, prior_range_m=prior_range_m,
                       prior_range_gain=prior_range_gain, prior_angle_deg=prior_angle_deg)
    return _of(Bound, _core.crlb(surveyed, at))


def simulate(scenario_path: str, seed: Optional[int] = None,
             out: Optional[str] = None) -> Simulation:
    """Run 0 of a scenario file (the ``scenarios/*.toml`` format), or of a built-in scenario by
    name (``"paper-2013"``, ``"async-clock"``, ... when no file has that path), as arrays with the
    true biases; ``seed`` replaces the scenario's. ``out``: also write the recording there as
    ``radar-registration simulate`` does (CSV files, ``estimate.toml``, ``truth.toml``)."""
    return _of(Simulation, _core.simulate(str(scenario_path), seed,
                                          None if out is None else str(out)))
