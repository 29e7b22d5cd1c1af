"""Type stubs of the native module `radar_registration._core` (use the functions of
`radar_registration`, which wrap these and return result objects)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class RegistrationInputError(ValueError):
    """Bad input: a file, line, column, key, array row or option, and what is allowed."""

class EstimationError(RuntimeError):
    """The estimator could not give an estimate for these data."""

class Surveyed:
    """A validated configuration and its surveyed recording (files or arrays)."""

Array2 = npt.NDArray[np.float64]

def survey_config(config: str) -> Surveyed: ...
def survey_arrays(
    plots: Sequence[Array2],
    navigation: Sequence[Optional[Array2]],
    sites: Sequence[Optional[Tuple[float, float, float]]],
    sigmas: Sequence[Tuple[float, float, float]],
    options: Dict[str, Any],
    names: Optional[List[str]] = None,
) -> Surveyed: ...
def estimate(surveyed: Surveyed, compare: bool = False, rectify: bool = True) -> Dict[str, Any]: ...
def estimate_into(
    config: str, out: str, compare: bool = False, rectify: bool = True
) -> Dict[str, Any]: ...
def observability(surveyed: Surveyed) -> Dict[str, Any]: ...
def crlb(surveyed: Surveyed, at: Optional[Dict[str, float]] = None) -> Dict[str, Any]: ...
def simulate(scenario: str, seed: Optional[int] = None, out: Optional[str] = None) -> Dict[str, Any]: ...
