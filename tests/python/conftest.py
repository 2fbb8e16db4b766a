"""Fixtures shared by the Python tests."""

from __future__ import annotations

import os
import threading
from typing import Callable, List

import pytest
from hypothesis import settings

# The suite is a gate (make test, CI): the same examples on every run and every machine, so a
# run fails only for a change, never for a draw. HYPOTHESIS_PROFILE=explore draws afresh each run;
# the long fuzz run (make fuzz-long) explores too.
settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

ThreadRunner = Callable[[Callable[[], None], int], List[BaseException]]


def _run_in_threads(target: Callable[[], None], count: int) -> List[BaseException]:
    errors: List[BaseException] = []

    def run() -> None:
        try:
            target()
        except Exception as error:
            errors.append(error)

    threads = [threading.Thread(target=run) for _ in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors


@pytest.fixture
def run_in_threads() -> ThreadRunner:
    """Run a callable in several threads at once; returns the exceptions they raised."""
    return _run_in_threads
