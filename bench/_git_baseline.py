"""The package as it was at an earlier commit, for benches that time the old code beside this tree
(DESIGN.md §7: the baseline measured in the same run)."""

from __future__ import annotations

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def baseline_tree(rev: str, root: Path) -> Path:
    """The ``sts_monitor`` package of commit ``rev``, exported once (``git archive``) into ``root``;
    returns the folder to put on ``PYTHONPATH``."""
    dest = root / f"baseline_src_{rev}"
    if not (dest / "sts_monitor").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "sts_monitor"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest
