"""Fixtures of the command tests."""

from __future__ import annotations

import pytest

from sts_monitor.cli import main


@pytest.fixture(scope="module")
def fitted(small_session, tmp_path_factory):
    """The small analytic session fitted with FF+FB and naive basins (no maps), once per test module."""
    out = tmp_path_factory.mktemp("fit")
    rc = main(["fit", str(small_session), "--out", str(out), "--basins", "fffb,naive", "--no-maps",
               "--workers", "1", "--quiet"])
    assert rc == 0
    return out
