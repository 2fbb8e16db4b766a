"""The robot runs Python 3.8 (JetPack 5): every module of the package, and the smoke suite that
runs on the robot's architecture, is checked by vermin, which reads each file's syntax and its
use of the standard library against the version each feature appeared in, rather than trusting
the linter's target setting."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TARGET = "3.8"


def _vermin():
    path = shutil.which("vermin") or str(Path(sys.executable).with_name("vermin"))
    if not Path(path).exists():
        pytest.skip("vermin is not installed (the dev extra)")
    return path


def test_the_package_and_the_smoke_suite_need_no_newer_python():
    targets = [str(ROOT / "python" / "hexguide"), str(ROOT / "tests" / "smoke")]
    run = subprocess.run(
        [_vermin(), f"-t={TARGET}-", "--no-tips", "--violations", "--no-parse-comments", *targets],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr


def test_vermin_does_catch_a_newer_feature(tmp_path):
    # The check must be able to fail: a 3.10 match statement and a 3.9 str method are caught.
    sample = tmp_path / "newer.py"
    sample.write_text(
        "def f(x):\n    match x:\n        case 1:\n            return 'a'.removeprefix('a')\n"
    )
    run = subprocess.run(
        [_vermin(), f"-t={TARGET}-", "--no-tips", "--violations", str(sample)],
        capture_output=True,
        text=True,
    )
    assert run.returncode != 0
    assert "match" in run.stdout.lower() or "removeprefix" in run.stdout
