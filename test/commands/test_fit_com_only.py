"""`sts-monitor fit` and `evaluate` on a CoM-only session (no markers at all), issue 17 item 4.

The same analytic trials are written twice: with markers, and as /sts/com with the foot in the
TRIAL_START label. The CoM-only fit must take its basin origin from the label (or --foot-origin),
say so in the report, and give the same basins as the marker fit; every written basin holds its own
training trials (the fit's training check).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from sts_monitor.cli import main
from sts_monitor.io.profile import load_profile

BASINS = "fffb,naive"


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    from synth_session import default_trials, write_session

    d = tmp_path_factory.mktemp("comonly")
    trials = default_trials("S01", ("N",), n_nominal=6, n_pull=6, seed=8)
    return (write_session(d / "markers", trials, subject="S01", noise=0.0),
            write_session(d / "com", trials, subject="S01", com_only=True))


def _fit(bag, out, *extra):
    rc = main(["fit", str(bag), "--out", str(out), "--basins", BASINS, "--no-maps", "--workers", "1", "--quiet",
               "--max-order", "25", *extra])
    assert rc == 0
    return load_profile(out / "S01.npz"), (out / "fit_report.txt").read_text()


@pytest.fixture(scope="module")
def fits(sessions, tmp_path_factory):
    markers, com = sessions
    root = tmp_path_factory.mktemp("fits")
    return (_fit(markers, root / "m"), _fit(com, root / "c", "--com-source", "com"), root)


def test_com_only_fit_takes_the_origin_from_the_label_and_says_so(fits):
    (pm, _), (pc, rep), _ = fits
    assert "TRIAL_START foot.mtp_x_m" in rep and "toe (MTP) marker" not in rep
    assert pc.origin_lab == pytest.approx(pm.origin_lab, abs=1e-3)  # the label is where the toe marker was
    assert pc.foot.heel_x == pytest.approx(pm.foot.heel_x, abs=0.01)


def test_com_only_basins_match_the_marker_fit(fits):
    (pm, _), (pc, _), _ = fits
    for name in ("naive", "fffb"):
        bm, bc = pm.strategies["N"].basins[name], pc.strategies["N"].basins[name]
        half = np.abs(bm.generators).sum(axis=2)
        # centres within a fifth of the set's half-width in every coordinate and step (the CoM differs
        # only by the marker filter path)
        assert np.all(np.abs(bc.centers - bm.centers) <= 0.2 * half + 2e-3), name


def test_report_says_what_the_trials_support_and_checks_the_training_trials(fits):
    (_, rep_m), (_, rep_c), _ = fits
    for rep in (rep_m, rep_c):
        assert "what the trials support" in rep
        m = re.search(r"naive: holds (\d+)/(\d+) of its own training trials", rep)
        assert m and m.group(1) == m.group(2) and int(m.group(2)) >= 10
        assert "Input Bounds: slope and offsets estimated" in rep and "fffb: holds" in rep


def test_foot_origin_parameter_overrides_the_label(sessions, fits):
    _, com = sessions
    (_, _), (pc, _), root = fits
    p2, rep = _fit(com, root / "c2", "--com-source", "com", "--foot-origin", "0.33,0.02")
    assert "--foot-origin" in rep
    assert p2.origin_lab[0] == pytest.approx(0.33, abs=1e-6)
    # the whole basin moves by the origin shift in r_x (0.33 instead of the toe's 0.28 + shift)
    shift = pc.strategies["N"].basins["naive"].centers[0, 0] - p2.strategies["N"].basins["naive"].centers[0, 0]
    assert 0.0 < shift < 0.1


def test_com_only_leave_one_out_runs(fits, tmp_path):
    _, _, root = fits
    ev = tmp_path / "ev"
    assert main(["evaluate", "--fit-dir", str(root / "c"), "--out", str(ev), "--basins", "naive",
                 "--dilations", "1.0", "--workers", "1", "--quiet"]) == 0
    assert "Table 4" in (ev / "tallies.txt").read_text()


def test_markerless_session_without_origin_is_refused_by_name(tmp_path):
    from synth_session import default_trials, write_session

    trials = default_trials("S01", ("N",), n_nominal=5, n_pull=0, seed=9)
    bag = write_session(tmp_path / "nolabel", trials, subject="S01", com_only=True, foot_label=False)
    out = tmp_path / "f"
    main(["fit", str(bag), "--out", str(out), "--basins", "naive", "--no-maps", "--workers", "1", "--quiet",
          "--com-source", "com"])
    text = (out / "fit_report.txt").read_text()
    assert text.count("no 'toe' marker and no foot position") == 8  # every trial, by name
    assert "S01_N_nominal_01" in text


def test_five_rises_paper_slope_is_refused_loudly_and_the_prior_works(tmp_path, reference_dir):
    """Five unperturbed rises: Definition 2.2 interpolates them (a degenerate Input Bounds basin, not
    written, said in the report); the population prior slope gives one that holds its trials, and
    leave-one-out runs with folds of 4 training trials."""
    from synth_session import default_trials, write_session

    trials = default_trials("S01", ("N",), n_nominal=5, n_pull=0, seed=11)[:5]
    bag = write_session(tmp_path / "five", trials, subject="S01")
    p1, rep1 = _fit(bag, tmp_path / "paper", "--basins", "inputbounds,naive")
    assert "inputbounds" not in p1.strategies["N"].basins and "naive" in p1.strategies["N"].basins
    assert "inputbounds basin is degenerate and NOT written" in rep1
    ref = str(reference_dir)
    p2, rep2 = _fit(bag, tmp_path / "prior", "--basins", "inputbounds,naive", "--ib-slope", "prior",
                    "--reference-dir", ref)
    assert "inputbounds" in p2.strategies["N"].basins, rep2
    ev = tmp_path / "ev"
    assert main(["evaluate", "--fit-dir", str(tmp_path / "prior"), "--out", str(ev), "--basins", "inputbounds",
                 "--max-order", "25", "--workers", "1", "--quiet", "--ib-slope", "prior", "--reference-dir", ref]) == 0
    rows = (ev / "predictions.csv").read_text().splitlines()[1:]
    assert len([r for r in rows if ",inputbounds," in r]) == 5  # every fold of 4 judged its left-out rise


def test_prior_slope_needs_the_reference_folder(tmp_path, capsys):
    rc = main(["evaluate", "--fit-dir", str(tmp_path), "--out", str(tmp_path / "e"), "--ib-slope", "prior"])
    assert rc != 0
    assert "--reference-dir" in capsys.readouterr().err
