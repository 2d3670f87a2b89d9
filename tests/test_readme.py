"""The README's API example runs as written (so the first thing a new user copies works)."""

from __future__ import annotations

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_api_example_runs(tmp_path, monkeypatch, capsys):
    text = README.read_text()
    section = text.split("## API in a dozen lines", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the API section must hold exactly one python example"
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme_example"})
    out = capsys.readouterr().out.split()
    assert len(out) == 4  # d_mm, θR, fitness, simulated success
    assert out[-1] == "True"  # the example's plan succeeds in C MuJoCo (a finger on the bowl at the lift)
    assert float(out[2]) > 0.0  # the plan grasps something
    assert (tmp_path / "plan.png").stat().st_size > 10_000
