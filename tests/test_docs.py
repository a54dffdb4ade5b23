"""The generated validation document is up to date with the model."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_validation_md_is_current(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "make_validation.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    fresh = (tmp_path / "validation.md").read_text(encoding="utf-8")
    committed = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    assert fresh == committed, "docs/validation.md is stale: run `make validation-doc`"
    assert len(list((tmp_path / "figures").glob("*.svg"))) == 4
