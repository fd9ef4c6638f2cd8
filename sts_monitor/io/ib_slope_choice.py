"""Which Input Bounds slope ``fit`` and ``evaluate`` use, and the population prior read from the reference data.

Definition 2.2 of Holmes et al. 2020 (``paper``) is the default; ``band`` is the narrowest
enclosing band (:mod:`sts_monitor.core.basin.input_bounds_band`); ``prior`` takes the slope from the
33 published Input Bounds controllers (:func:`~sts_monitor.core.calibration.population_prior.population_slope`,
the median published ``K / m`` of the strategy times the subject's mass) and the offsets from the
subject's own trials -- what a session of 4-10 rises can support. The reference data are those of
Holmes et al. 2020, doi 10.7302/mhjr-k798 (CC BY 4.0), in the plain format of ``shared/reference/sts_sb``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]


class SlopeChoiceError(StsMonitorError):
    """The population prior cannot be read (no reference folder, unknown strategy)."""


@dataclass(frozen=True)
class SlopeOptions:
    """``--ib-slope`` and, for ``prior``, the sts_sb reference folder."""

    ib_slope: str = "paper"
    reference_dir: Path | None = None


def prior_slopes(options: SlopeOptions, groups: Iterable[tuple[str, str, float]]) -> dict[tuple[str, str], FloatArray]:
    """The prior slope ``(201, 2, 4)`` of every ``(subject, strategy, mass_kg)``; empty unless ``ib_slope`` is prior.

    Raises
    ------
    SlopeChoiceError
        When the reference folder is not given or cannot be read.
    """
    if options.ib_slope != "prior":
        return {}
    if options.reference_dir is None or not Path(options.reference_dir).is_dir():
        raise SlopeChoiceError(f"--ib-slope prior: reference folder not found: {options.reference_dir}")
    from sts_monitor.core.basin.reference_data import StsSbReference
    from sts_monitor.core.calibration.population_prior import population_slope

    try:
        ref = StsSbReference(options.reference_dir)
        return {(sub, st): population_slope(ref, st, mass) for sub, st, mass in groups}
    except (OSError, KeyError, ValueError, StsMonitorError) as exc:
        raise SlopeChoiceError(f"--ib-slope prior: cannot read the population prior from "
                               f"{options.reference_dir}: {exc}") from None
