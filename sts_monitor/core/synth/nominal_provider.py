"""The nominal-motion provider of a session: optimised motions cached as JSON files, optimised in a pool.

A :data:`~sts_monitor.core.synth.session_simulation.NominalProvider` returns a subject's
optimised nominal motion (Norman-Gerum & McPhee: Bézier paths under eqs. 8-11) for a strategy.
:class:`CachedNominalProvider` keeps every motion it optimises in memory and, given a folder, as one
JSON file per motion, so a session, a bench or the simulated-subject node optimises each
(subject, strategy) once. Given the session's :class:`~sts_monitor.core.synth.session_plan.SessionConfig`,
its first call optimises every missing motion of the session at once in a pool of processes.

Foot-shift trials (:meth:`CachedNominalProvider.shifted`): the subject's nominal motion re-posed for
the moved feet (:func:`session_simulation.shifted_paths`) when it is feasible (eqs. 8-11 and the
strength on a 1 ms grid); otherwise re-optimised from it at the nominal's degree (a warm start;
one pass, no elevation -- the nominal motion's convergence is taken over). A foot position at which
no feasible motion is found raises :class:`NominalMotionError`: the session leaves its trials out,
as Holmes et al. left out the foot positions at which their subjects could not rise (§2.1.3).
"""

from __future__ import annotations

import hashlib
import json
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import session_simulation as ss
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.errors import StsMonitorError

CACHE_VERSION = "nominal-v7"  # bump whenever the optimiser or the model changes

PathsDict = dict[str, Any]
"""A :class:`~sts_monitor.core.synth.motion.MotionPaths` as JSON-ready lists (the cache file's content)."""

BodyArgs = tuple[str, float, float, float, float]
"""(sex, height [m], mass [kg], strength factor, age [y]): the arguments of :func:`three_link_model.make_body`."""


class NominalMotionError(StsMonitorError):
    """A subject's nominal motion could not be optimised (names the subject, strategy and cause)."""


@dataclass(frozen=True)
class OptimisationJob:
    """One (subject, strategy) for the pool; ``template`` (a warm start) carries its body as ``"body"``."""

    subject: sp.SubjectSpec
    strategy: str
    max_degree: int
    template: PathsDict | None = None
    foot_shift: float = 0.0


def cache_key(subject: sp.SubjectSpec, strategy: str, max_degree: int) -> str:
    """The cache key of a cold-started motion: everything the optimiser's result depends on."""
    return json.dumps([CACHE_VERSION, subject.sex, subject.height, subject.mass, subject.strength, subject.age,
                       subject.seat_height, strategy, max_degree,
                       so.strategy_weights(strategy, subject.pace_of(strategy)).__dict__])


def paths_to_dict(paths: mot.MotionPaths) -> PathsDict:
    """``paths`` as JSON-ready lists (inverse of :func:`paths_from_dict`)."""
    return {"times": [t.tolist() for t in paths.times], "values": [v.tolist() for v in paths.values],
            "seat_height": paths.seat_height, "postures": paths.postures.__dict__, "meta": paths.meta}


def paths_from_dict(d: PathsDict) -> mot.MotionPaths:
    """The motion stored by :func:`paths_to_dict`."""
    post = mot.Postures(**d["postures"])
    return mot.MotionPaths([np.array(t) for t in d["times"]], [np.array(v) for v in d["values"]],
                           d["seat_height"], post, d.get("meta", {}))


def body_of(subject: sp.SubjectSpec) -> tlm.ThreeLinkBody:
    """The three-link body of a simulated subject."""
    return ss.subject_body(subject)


def optimise_job(job: OptimisationJob) -> PathsDict:
    """Worker of the pool: optimise one (subject, strategy), warm-started when the job has a template.

    Raises
    ------
    NominalMotionError
        When :func:`optimizer.optimize_nominal` finds no feasible motion.
    """
    subject = job.subject
    template = None
    if job.template is not None:
        template = (tlm.make_body(*job.template["body"]), paths_from_dict(job.template))
    what = f"{subject.subject} {job.strategy}" + (f" feet {job.foot_shift:+.2f} m" if job.foot_shift else "")
    weights = so.strategy_weights(job.strategy, subject.pace_of(job.strategy))
    try:
        if job.foot_shift:  # re-optimised from the re-posed nominal at its degree (module docstring)
            assert template is not None
            res = so.optimize_nominal(body_of(subject), subject.seat_height, job.strategy, template=template,
                                      foot_shift=job.foot_shift, max_degree=max(template[1].degrees), starts=(),
                                      weights=weights)
        else:
            res = _nominal_with_pace_fallback(job, template, weights)
    except so.OptimizationError as exc:
        raise NominalMotionError(f"the optimisation of {what} failed: {exc}") from None
    return paths_to_dict(res.paths)


#: Last resort of :func:`_nominal_with_pace_fallback`: the median pace on a quadrature grid this fine
#: (twice the optimiser's 121 points), from one start of this duration [s].
FALLBACK_GRID = 241
FALLBACK_START = 2.0


def _nominal_with_pace_fallback(job: OptimisationJob, template: tuple[tlm.ThreeLinkBody, mot.MotionPaths] | None,
                                weights: so.CostWeights) -> so.OptimalMotion:
    """The nominal motion at the subject's pace; if none is feasible, at the cohort's median pace; if
    still none, at the median pace on a grid twice as fine.

    A brisk pace shrinks the speed constant steeply (``pace ** (1 / 0.26)``): seed 2026's S01 (pace
    0.86 for N, T_c 0.057 s) found no feasible N or MT motion from any of the three starts (every one
    ~1.1 s and outside eqs. 8-11 or the strength on the 1 ms grid), so its strategy would be skipped.
    At the median pace its N motion is feasible (1.28 s) but its MT motion is not (all three starts
    1.11-1.20 s, infeasible on the 1 ms grid: transients between the 121 quadrature points that the
    polish does not remove); on :data:`FALLBACK_GRID` points from a 2 s start it is (1.20 s,
    converged at degree 11; bench/synth_feasibility.py, 17 Dec 2026). ``meta["pace_fallback"]`` and
    ``meta["fine_grid"]`` say which fallback gave the motion.
    """
    subject = job.subject
    median = so.strategy_weights(job.strategy)
    try:
        return so.optimize_nominal(body_of(subject), subject.seat_height, job.strategy, template=template,
                                   max_degree=job.max_degree, weights=weights)
    except so.OptimizationError as exc:
        first = exc
    if median != weights:
        try:
            res = so.optimize_nominal(body_of(subject), subject.seat_height, job.strategy, template=template,
                                      max_degree=job.max_degree, weights=median)
            res.paths.meta["pace_fallback"] = True
            return res
        except so.OptimizationError as exc:
            first = exc
    try:
        res = so.optimize_nominal(body_of(subject), subject.seat_height, job.strategy, template=template,
                                  max_degree=job.max_degree, weights=median, n_grid=FALLBACK_GRID,
                                  starts=(FALLBACK_START,))
    except so.OptimizationError:
        raise first from None
    res.paths.meta.update(pace_fallback=median != weights, fine_grid=True)
    return res


class CachedNominalProvider:
    """A nominal-motion provider that stores optimised paths as JSON files in ``cache_dir``.

    With ``config``, the first call optimises every missing (subject, strategy) of the session at
    once in a pool of ``workers`` processes: per strategy the session's first subject is optimised
    from the slow initial motion and is the template; the others are warm-started from it
    (:func:`optimizer.optimize_nominal`, cold fallback). A warm-started motion's cache key holds its
    template's key, so the result does not depend on what the cache held before (same seed and
    options -> same motions). A cached motion is used only while it is feasible and lasts
    0.3-4.5 s; otherwise it is optimised again. A motion that cannot be optimised raises
    :class:`NominalMotionError` when the session asks for it (the others are kept).
    """

    def __init__(self, cache_dir: Path | None, max_degree: int, config: sp.SessionConfig | None = None,
                 workers: int = 2) -> None:
        self.cache_dir = cache_dir
        self.max_degree = max_degree
        self.config = config
        self.workers = workers
        self._memory: dict[str, PathsDict] = {}
        # (subject id, strategy) -> (key, template subject or None when it is the template itself)
        self._plan: dict[tuple[str, str], tuple[str, sp.SubjectSpec | None]] = {}
        self._failed: dict[tuple[str, str], str] = {}
        self._failed_shift: dict[tuple[str, str, float], str] = {}
        self._prefetched = config is None

    def __call__(self, body: tlm.ThreeLinkBody, subject: sp.SubjectSpec, strategy: str) -> mot.MotionPaths:
        """The nominal motion of ``subject`` for ``strategy`` (``body`` is the subject's; unused)."""
        if not self._prefetched:
            self._prefetched = True
            self._prefetch()
        if (subject.subject, strategy) in self._failed:
            raise NominalMotionError(self._failed[(subject.subject, strategy)])
        cached = self._load(subject, strategy)
        if cached is not None:
            return cached
        d = optimise_job(OptimisationJob(subject, strategy, self.max_degree))
        self._plan.pop((subject.subject, strategy), None)  # optimised cold: stored under its own key
        self._store(self._key_of(subject, strategy), d)
        return paths_from_dict(d)

    def shifted(self, body: tlm.ThreeLinkBody, subject: sp.SubjectSpec, strategy: str, foot_shift: float
                ) -> mot.MotionPaths:
        """The motion of a foot-shift trial (module docstring); raises :class:`NominalMotionError`."""
        if foot_shift == 0.0:
            return self(body, subject, strategy)
        nominal = self(body, subject, strategy)
        key = self._key_of(subject, strategy) + f"|shift:{foot_shift:+.4f}"
        if (subject.subject, strategy, foot_shift) in self._failed_shift:
            raise NominalMotionError(self._failed_shift[(subject.subject, strategy, foot_shift)])
        cached = self._load_key(key, subject)
        if cached is not None:
            return cached
        reposed = ss.shifted_paths(body, nominal, foot_shift)
        if so.is_feasible(body, reposed, dt=0.001):
            self._memory[key] = paths_to_dict(reposed)  # derived from the nominal: not worth a file
            return reposed
        job = self._shift_job(subject, strategy, foot_shift, nominal)
        try:
            d = optimise_job(job)
        except NominalMotionError as exc:
            self._failed_shift[(subject.subject, strategy, foot_shift)] = str(exc)
            raise
        self._store(key, d)
        return paths_from_dict(d)

    def _shift_job(self, subject: sp.SubjectSpec, strategy: str, foot_shift: float, nominal: mot.MotionPaths
                   ) -> OptimisationJob:
        body: BodyArgs = (subject.sex, subject.height, subject.mass, subject.strength, subject.age)
        return OptimisationJob(subject, strategy, self.max_degree, dict(paths_to_dict(nominal), body=body), foot_shift)

    def _key_of(self, subject: sp.SubjectSpec, strategy: str) -> str:
        planned = self._plan.get((subject.subject, strategy))
        if planned is not None and planned[1] is not None:
            return planned[0]
        return cache_key(subject, strategy, self.max_degree)

    def _file_of(self, key: str) -> Path | None:
        if self.cache_dir is None:
            return None
        return self.cache_dir / (hashlib.sha256(key.encode()).hexdigest()[:20] + ".json")

    def _store(self, key: str, d: PathsDict) -> None:
        self._memory[key] = d
        path = self._file_of(key)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(dict(d, key=key)))

    def _load(self, subject: sp.SubjectSpec, strategy: str) -> mot.MotionPaths | None:
        """The remembered or cached motion, if it is still feasible (else None)."""
        return self._load_key(self._key_of(subject, strategy), subject)

    def _load_key(self, key: str, subject: sp.SubjectSpec) -> mot.MotionPaths | None:
        d = self._memory.get(key)
        path = self._file_of(key)
        if d is None and path is not None and path.is_file():
            d = json.loads(path.read_text())
        if d is None:
            return None
        paths = paths_from_dict(d)
        body = body_of(subject)
        if 0.3 < ss.nominal_events(body, paths).duration < 4.5 and so.is_feasible(body, paths):
            self._memory[key] = d
            return paths
        return None

    def _prefetch(self) -> None:
        """Optimise the session's missing motions: templates and ready warm starts first, then the rest."""
        assert self.config is not None
        config = self.config
        subjects = sp.draw_subjects(config, lambda sex, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(sex, h, m)))
        ref = subjects[0]
        for st in config.strategies:
            base = cache_key(ref, st, self.max_degree)
            self._plan[(ref.subject, st)] = (base, None)
            for s in subjects[1:]:
                self._plan[(s.subject, st)] = (cache_key(s, st, self.max_degree) + "|warm:" + base, ref)
        cold = [OptimisationJob(ref, st, self.max_degree) for st in config.strategies if self._load(ref, st) is None]
        warm_needed = [(s, st) for st in config.strategies for s in subjects[1:] if self._load(s, st) is None]
        with ProcessPoolExecutor(max_workers=max(1, self.workers)) as pool:
            if cold or warm_needed:
                # first the missing templates together with the warm starts whose template is cached
                ready = [st for st in config.strategies if all(j.strategy != st for j in cold)]
                self._run_all(pool, cold + self._warm_jobs(ref, warm_needed, ready))
                done = [j.strategy for j in cold if (ref.subject, j.strategy) not in self._failed]
                self._run_all(pool, self._warm_jobs(ref, warm_needed, done))
            self._run_all(pool, self._shift_jobs(subjects))

    def _shift_jobs(self, subjects: list[sp.SubjectSpec]) -> list[OptimisationJob]:
        """Jobs for the session's foot positions whose re-posed nominal motion is infeasible."""
        assert self.config is not None
        jobs = []
        for s in subjects:
            body = body_of(s)
            for st in self.config.strategies:
                if (s.subject, st) in self._failed:
                    continue
                nominal = self._load(s, st)
                if nominal is None:
                    continue
                for shift in self.config.foot_shifts:
                    key = self._key_of(s, st) + f"|shift:{shift:+.4f}"
                    if shift == 0.0 or self._load_key(key, s) is not None:
                        continue
                    reposed = ss.shifted_paths(body, nominal, shift)
                    if so.is_feasible(body, reposed, dt=0.001):
                        self._memory[key] = paths_to_dict(reposed)
                    else:
                        jobs.append(self._shift_job(s, st, shift, nominal))
        return jobs

    def _warm_jobs(self, ref: sp.SubjectSpec, needed: list[tuple[sp.SubjectSpec, str]],
                   strategies: list[str]) -> list[OptimisationJob]:
        """Warm-start jobs of ``needed`` for ``strategies``, from ``ref``'s (now known) motions."""
        body: BodyArgs = (ref.sex, ref.height, ref.mass, ref.strength, ref.age)
        return [OptimisationJob(s, st, self.max_degree, dict(self._memory[self._key_of(ref, st)], body=body))
                for s, st in needed if st in strategies]

    def _run_all(self, pool: Executor, jobs: list[OptimisationJob]) -> None:
        """Run ``jobs`` in ``pool``, storing each result as it completes and remembering failures."""
        futures = {pool.submit(optimise_job, j): j for j in jobs}
        for fut in as_completed(futures):
            job = futures[fut]
            key = self._key_of(job.subject, job.strategy)
            if job.foot_shift:
                key += f"|shift:{job.foot_shift:+.4f}"
            try:
                self._store(key, fut.result())
            except NominalMotionError as exc:  # reported when the session asks for this motion
                if job.foot_shift:
                    self._failed_shift[(job.subject.subject, job.strategy, job.foot_shift)] = str(exc)
                else:
                    self._failed[(job.subject.subject, job.strategy)] = str(exc)


def make_cached_provider(cache_dir: Path | None, max_degree: int, config: sp.SessionConfig | None = None,
                         workers: int = 2) -> CachedNominalProvider:
    """A :class:`CachedNominalProvider` (see there); ``config`` enables the session-wide prefetch."""
    return CachedNominalProvider(cache_dir, max_degree, config, workers)
