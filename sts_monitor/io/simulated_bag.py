"""A simulated session written as a bag: the synthesiser's session (:mod:`sts_monitor.core.synth`) into MCAP.

:func:`simulate_to_bag` draws and simulates the session of a
:class:`~sts_monitor.core.synth.session_plan.SessionConfig` with the cached nominal motions
(:mod:`sts_monitor.core.synth.nominal_provider`) and writes it with
:func:`sts_monitor.io.session_writer.write_session`; what ``sts-monitor simulate`` runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable
from typing import Any

from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import session_simulation as ss
from sts_monitor.core.synth import session_statistics as sst
from sts_monitor.core.synth.nominal_provider import make_cached_provider
from sts_monitor.io.session_writer import write_session

Progress = Callable[[str, int, int], None]
"""``(stage, done, total)``: the progress display of the simulation and of the writing."""


@dataclass
class SimulatedBag:
    """The simulated session, what :func:`write_session` reported and the simulation's wall time."""

    session: ss.SimulatedSession
    written: dict[str, Any]  # write_session's summary (trial ids, outcomes, stamps)
    simulate_s: float  # wall time of the simulation (without writing) [s]

    def summary(self) -> dict[str, Any]:
        """The session's statistics (:func:`session_simulation.summarize`) with the trials written and timings."""
        s = ss.summarize(self.session)
        s.update({"config": self.session.config.as_dict(), "trials": self.written["trials"],
                  "simulate_s": round(self.simulate_s, 2), "nominal_durations_s": self.session.nominal_durations,
                  "skipped": self.session.skipped, "excluded": self.session.excluded,
                  "published_comparison": sst.as_json(self.comparisons())})
        return s

    def comparisons(self) -> list[sst.Comparison]:
        """The session's statistics beside Holmes et al. 2020's (:mod:`session_statistics`, issue 16)."""
        return sst.comparisons(self.session)


def simulate_to_bag(config: sp.SessionConfig, out: Path, cache_dir: Path | None, max_degree: int = so.MAX_DEGREE,
                    frame_rate: float = 480.0, marker_noise: tuple[float, float] | None = None,
                    progress: Progress | None = None, workers: int = 2) -> SimulatedBag:
    """Simulate the session of ``config`` (nominal motions cached in ``cache_dir``) and write it to ``out``.

    ``workers`` processes optimise the missing nominal motions and simulate the subjects' trials; the
    session does not depend on it."""
    t0 = time.monotonic()
    provider = make_cached_provider(cache_dir, max_degree, config, workers=workers)
    session = ss.simulate_session(config, provider, progress=progress, shifted=provider.shifted, workers=workers)
    simulate_s = time.monotonic() - t0
    written = write_session(session, out, progress=progress, frame_rate=frame_rate, marker_noise=marker_noise)
    return SimulatedBag(session, written, simulate_s)
