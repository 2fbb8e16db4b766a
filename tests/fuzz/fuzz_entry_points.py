"""Coverage-guided fuzzing (atheris, libFuzzer) of the perception and planner entry points.

Each input picks an entry point and decodes the bytes into its arguments: clouds of any size
with arbitrary float32/float64 bit patterns, poses, grids, ellipses, the planner's state,
v_tgt, reference and obstacles, routes and grids for A*. A call must return or raise
ValueError/TypeError; anything else, or a crash, is a finding (libFuzzer keeps the input).

    make fuzz-atheris                  # 20000 runs
    python tests/fuzz/fuzz_entry_points.py -atheris_runs=100000 -max_len=4096

Findings and run counts are in docs/reliability.md.
"""

from __future__ import annotations

import sys
import warnings
from typing import Any, Callable, Dict, Tuple

import atheris

with atheris.instrument_imports():
    import numpy as np

    import hexguide as h


def _floats(fdp: atheris.FuzzedDataProvider, n: int, dtype: Any = np.float64) -> np.ndarray:
    raw = fdp.ConsumeBytes(n * np.dtype(dtype).itemsize)
    raw = raw + b"\0" * (n * np.dtype(dtype).itemsize - len(raw))
    return np.frombuffer(raw, dtype=dtype).copy()


def _pose(fdp: atheris.FuzzedDataProvider) -> Tuple[float, float, float]:
    return tuple(float(x) for x in _floats(fdp, 3))  # type: ignore[return-value]


def perception(fdp: atheris.FuzzedDataProvider) -> None:
    n = fdp.ConsumeIntInRange(0, 400)
    dtype = np.float32 if fdp.ConsumeBool() else np.float64
    cloud = _floats(fdp, 3 * n, dtype).reshape(n, 3)
    h.Perception().process(cloud, _pose(fdp))


def crop(fdp: atheris.FuzzedDataProvider) -> None:
    n = fdp.ConsumeIntInRange(0, 200)
    h.crop_points(_floats(fdp, 3 * n, np.float32).reshape(n, 3), _pose(fdp))


def grids(fdp: atheris.FuzzedDataProvider) -> None:
    ny, nx = fdp.ConsumeIntInRange(1, 40), fdp.ConsumeIntInRange(1, 40)
    grid = _floats(fdp, ny * nx, np.float32).reshape(ny, nx)
    res = float(_floats(fdp, 1)[0])
    slope = h.sobel_gradient(grid, res)
    binary = h.binarize(grid, slope, float(_floats(fdp, 1)[0]), float(_floats(fdp, 1)[0]))
    labels = h.grid_dbscan(binary, fdp.ConsumeIntInRange(0, 4), fdp.ConsumeIntInRange(0, 10))
    h.cluster_ellipses(labels, tuple(float(x) for x in _floats(fdp, 2)), res)


def ellipse(fdp: atheris.FuzzedDataProvider) -> None:
    n = fdp.ConsumeIntInRange(0, 30)
    h.min_bounding_ellipse(_floats(fdp, 2 * n).reshape(n, 2))


def planner(fdp: atheris.FuzzedDataProvider) -> None:
    m = h.FCMPC()
    z = m.config.horizon
    k = fdp.ConsumeIntInRange(0, 4)
    obstacles = _floats(fdp, 5 * k).reshape(k, 5)
    for _ in range(fdp.ConsumeIntInRange(1, 3)):
        solution = m.solve(
            _pose(fdp), _pose(fdp), _floats(fdp, 3 * (z + 1)).reshape(z + 1, 3), obstacles
        )
        assert np.isfinite(solution.inputs).all(), "non-finite command"


def barrier(fdp: atheris.FuzzedDataProvider) -> None:
    e = _floats(fdp, 5)
    h.cbf_robot(_pose(fdp), e, float(_floats(fdp, 1)[0]))
    h.cbf_user(_pose(fdp), e, float(_floats(fdp, 1)[0]), float(_floats(fdp, 1)[0]))


def route(fdp: atheris.FuzzedDataProvider) -> None:
    n = fdp.ConsumeIntInRange(1, 8)
    r = h.Route(_floats(fdp, 2 * n).reshape(n, 2))
    ref, _ = r.reference(_floats(fdp, 2), 10, 0.1, 0.4)
    assert np.isfinite(ref).all(), "non-finite reference"
    ny, nx = fdp.ConsumeIntInRange(1, 30), fdp.ConsumeIntInRange(1, 30)
    free = np.frombuffer(fdp.ConsumeBytes(ny * nx).ljust(ny * nx, b"\1"), np.uint8)
    free = (free.reshape(ny, nx) % 4) != 0
    cells = np.argwhere(free)
    if len(cells) >= 2:
        h.astar(free, tuple(int(c) for c in cells[0]), tuple(int(c) for c in cells[-1]))
    h.plan_route(
        ~free, _floats(fdp, 2), float(_floats(fdp, 1)[0]), _floats(fdp, 2), _floats(fdp, 2)
    )


TARGETS: Dict[str, Callable[[atheris.FuzzedDataProvider], None]] = {
    "Perception": perception,
    "crop_points": crop,
    "grids": grids,
    "min_bounding_ellipse": ellipse,
    "FCMPC": planner,
    "cbf": barrier,
    "Route": route,
}
NAMES = sorted(TARGETS)


def one_input(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    name = NAMES[fdp.ConsumeIntInRange(0, len(NAMES) - 1)]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            TARGETS[name](fdp)
    except (ValueError, TypeError):
        pass


def main() -> None:
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
