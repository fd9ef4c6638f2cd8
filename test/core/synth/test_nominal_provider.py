"""The cached nominal-motion provider: file format and keys, reuse, feasibility check, session prefetch.

The optimiser itself is replaced by a recorder here (it takes minutes); what is tested is what the
provider adds around it: which motions it optimises, under which key it stores them and when it
trusts its cache.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import nominal_provider as npv
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import three_link_model as tlm


def _subjects(n: int) -> tuple[sp.SessionConfig, list[sp.SubjectSpec]]:
    cfg = sp.SessionConfig(seed=0, n_subjects=n, strategies=("N",))
    return cfg, sp.draw_subjects(cfg, lambda sex, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(sex, h, m)))


def _fake_optimiser(job: npv.OptimisationJob) -> npv.PathsDict:
    """The quick initial motion of the job's subject; ``meta`` says whether it was warm-started."""
    body = npv.body_of(job.subject)
    d = npv.paths_to_dict(mot.initial_paths(body, job.subject.seat_height, duration=1.6))
    d["meta"] = {"warm": job.template is not None, "template_body": list(job.template["body"]) if job.template else None}
    return d


@pytest.fixture
def fake_optimiser(monkeypatch: pytest.MonkeyPatch) -> list[npv.OptimisationJob]:
    calls: list[npv.OptimisationJob] = []

    def record(job: npv.OptimisationJob) -> npv.PathsDict:
        calls.append(job)
        return _fake_optimiser(job)

    monkeypatch.setattr(npv, "optimise_job", record)
    return calls


def test_paths_survive_the_json_round_trip() -> None:
    body = tlm.make_body("F", 1.62, 58.0)
    paths = mot.initial_paths(body, 0.45, duration=1.4)
    back = npv.paths_from_dict(json.loads(json.dumps(npv.paths_to_dict(paths))))
    for a, b in zip(paths.times + paths.values, back.times + back.values):
        np.testing.assert_array_equal(a, b)
    assert back.postures == paths.postures and back.seat_height == paths.seat_height


def test_cache_key_names_version_strategy_and_degree() -> None:
    _, (s,) = _subjects(1)
    k = npv.cache_key(s, "N", 7)
    assert json.loads(k)[0] == npv.CACHE_VERSION
    assert len({k, npv.cache_key(s, "QS", 7), npv.cache_key(s, "N", 5)}) == 3


def test_an_optimised_motion_is_stored_and_reused(tmp_path: Path, fake_optimiser: list, monkeypatch) -> None:
    monkeypatch.setattr(npv.so, "is_feasible", lambda body, paths, **kw: True)
    _, (s,) = _subjects(1)
    body = npv.body_of(s)
    first = npv.make_cached_provider(tmp_path, 7)(body, s, "N")
    key = npv.cache_key(s, "N", 7)
    path = tmp_path / (hashlib.sha256(key.encode()).hexdigest()[:20] + ".json")
    assert json.loads(path.read_text())["key"] == key
    again = npv.make_cached_provider(tmp_path, 7)(body, s, "N")  # a new provider: from the file
    assert len(fake_optimiser) == 1
    np.testing.assert_array_equal(first.values[0], again.values[0])


def test_an_infeasible_cached_motion_is_optimised_again(tmp_path: Path, fake_optimiser: list) -> None:
    _, (s,) = _subjects(1)
    provider = npv.make_cached_provider(tmp_path, 7)
    provider(npv.body_of(s), s, "N")  # the initial motion is not feasible (eqs. 8-11): never trusted
    provider(npv.body_of(s), s, "N")
    assert len(fake_optimiser) == 2


def test_a_failed_optimisation_names_subject_and_strategy(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kw: object) -> None:
        raise npv.so.OptimizationError("no feasible start")

    monkeypatch.setattr(npv.so, "optimize_nominal", refuse)
    _, (s,) = _subjects(1)
    with pytest.raises(npv.NominalMotionError, match=f"{s.subject} N failed: no feasible start"):
        npv.make_cached_provider(None, 7)(npv.body_of(s), s, "N")


def test_session_prefetch_warm_starts_the_others_from_the_first_subject(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(npv, "optimise_job", _fake_optimiser)  # forked pool workers inherit the patch
    monkeypatch.setattr(npv.so, "is_feasible", lambda body, paths, **kw: True)
    cfg, subjects = _subjects(2)
    provider = npv.make_cached_provider(tmp_path, 7, cfg, workers=1)
    second = provider(npv.body_of(subjects[1]), subjects[1], "N")
    ref = subjects[0]
    assert second.meta == {"warm": True, "template_body": [ref.sex, ref.height, ref.mass, ref.strength, ref.age]}
    keys = sorted(json.loads(f.read_text())["key"] for f in tmp_path.glob("*.json"))
    base = npv.cache_key(ref, "N", 7)
    assert keys == sorted([base, npv.cache_key(subjects[1], "N", 7) + "|warm:" + base])


def test_a_pace_without_feasible_motion_falls_back_to_the_median_pace(monkeypatch: pytest.MonkeyPatch) -> None:
    """Seed 2026's S01 found no feasible N motion at its brisk pace (T_c 0.057 s); the provider then
    optimises at the cohort's median pace and says so, instead of skipping the strategy."""
    from dataclasses import replace

    median = npv.so.strategy_weights("N")
    seen = []
    feasible_at_median = [True]

    def optimise(body, seat, strategy, template=None, weights=None, **kw):
        seen.append(weights)
        if weights != median or not feasible_at_median[0] or kw.get("n_grid"):
            raise npv.so.OptimizationError("no feasible start")
        paths = mot.initial_paths(body, seat, duration=1.6)
        return npv.so.OptimalMotion(body, strategy, paths)

    monkeypatch.setattr(npv.so, "optimize_nominal", optimise)
    _, (s,) = _subjects(1)
    brisk = replace(s, pace=(0.86, 1.0, 1.0))
    d = npv.optimise_job(npv.OptimisationJob(brisk, "N", 7))
    assert d["meta"]["pace_fallback"] is True
    assert seen[0] == npv.so.strategy_weights("N", 0.86) and seen[1] == median
    seen.clear()
    feasible_at_median[0] = False
    with pytest.raises(npv.NominalMotionError, match="no feasible start"):  # at the median pace: the fine grid only
        npv.optimise_job(npv.OptimisationJob(replace(s, pace=(1.0, 1.0, 1.0)), "N", 7))
    assert seen == [median, median]


def test_the_last_fallback_is_the_median_pace_on_a_finer_grid(monkeypatch: pytest.MonkeyPatch) -> None:
    """Seed 2026's S01 has no feasible MT motion at its pace nor at the median pace on the 121-point
    grid; on 241 points from a 2 s start it has (1.20 s). The provider tries that last and says so."""
    from dataclasses import replace

    median = npv.so.strategy_weights("MT")
    seen = []

    def optimise(body, seat, strategy, template=None, weights=None, **kw):
        seen.append((weights, kw.get("n_grid"), kw.get("starts")))
        if kw.get("n_grid") != npv.FALLBACK_GRID:
            raise npv.so.OptimizationError("no feasible start")
        return npv.so.OptimalMotion(body, strategy, mot.initial_paths(body, seat, duration=1.6))

    monkeypatch.setattr(npv.so, "optimize_nominal", optimise)
    _, (s,) = _subjects(1)
    d = npv.optimise_job(npv.OptimisationJob(replace(s, pace=(1.0, 0.93, 1.0)), "MT", 7))
    assert d["meta"]["pace_fallback"] is True and d["meta"]["fine_grid"] is True
    assert [w for w, _, _ in seen] == [npv.so.strategy_weights("MT", 0.93), median, median]
    assert seen[-1][1:] == (npv.FALLBACK_GRID, (npv.FALLBACK_START,))
