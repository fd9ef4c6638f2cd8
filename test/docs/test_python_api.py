"""docs/python_api.md runs as written: its Python blocks, top to bottom, in one namespace (issue 15, 8)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "python_api.md"


def test_python_api_page_runs(tmp_path: Path, monkeypatch) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for i, code in enumerate(blocks):
            exec(compile(code, f"{DOC.name} block {i + 1}", "exec"), ns)
    text = out.getvalue()
    assert "balance states" in text and "CoM from markers" in text
    assert ns["result"].states and not ns["result"].all_invalid
    assert set(ns["tables"]) == {"balance_states", "alerts", "events", "trials"}
    assert len(ns["states"]["t_s"]) == len(ns["result"].states)
    assert ns["paths"]["balance_states"].is_file()
    hip = ns["positions"][0, 4]
    assert abs(hip[0] + 0.150) < 1e-9 and abs(hip[2] - 0.520) < 1e-9 and abs(hip[1] - 0.100) < 1e-9
