"""The tree stays formatted and lint-clean (ruff for Python, clang-format for C++)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(args):
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=False)


def _ruff():
    ruff = Path(sys.executable).with_name("ruff")
    if not ruff.exists():
        pytest.skip("ruff is not installed in this environment (the dev extra)")
    return str(ruff)


def test_python_is_lint_clean():
    result = _run([_ruff(), "check", "python", "tests/python"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_python_is_formatted():
    result = _run([_ruff(), "format", "--check", "python", "tests/python"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_cpp_is_formatted():
    clang_format = shutil.which("clang-format")
    if clang_format is None:
        pytest.skip("clang-format is not installed (scripts/setup installs it)")
    sources = sorted(
        str(p.relative_to(ROOT))
        for folder in ("cpp", "bindings", "tests/cpp")
        for p in (ROOT / folder).rglob("*.[ch]pp")
    )
    result = _run([clang_format, "--dry-run", "--Werror", *sources])
    assert result.returncode == 0, result.stderr[:4000]
