"""The README's example must keep working as the package changes."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README.md has no python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {})
    out = capsys.readouterr().out
    obstacles, tracks = map(int, re.match(r"(\d+) obstacles, (\d+) tracks", out).groups())
    assert obstacles >= 10 and tracks >= 10
