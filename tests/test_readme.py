"""The README is a user guide that stays true: its example runs, its commands are CI's, its paths exist."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_LINES = 250
"""Issue 29: the README is a user guide; results and lab notes live in docs/."""
EVALUATE_RTOL = 1e-6
"""evaluate(plan.x) re-computes the plan's own fitness (same model, same x): equal to float32 rounding."""


def _section(title: str) -> str:
    return README.read_text().split(f"## {title}", 1)[1].split("\n## ", 1)[0]


def test_readme_api_example_runs(tmp_path, monkeypatch, capsys):
    section = _section("API in a dozen lines")
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the API section must hold exactly one python example"
    code = [ln for ln in blocks[0].splitlines() if ln.strip()]
    assert len(code) <= 12, f"the API example has {len(code)} lines of code, more than a dozen"
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme_example"})
    out = capsys.readouterr().out.split()
    assert len(out) == 6, out  # grasp found, d_mm, fitness | evaluate's fitness | wall grasp found, simulated success
    assert out[0] == "True"  # the model found a grasp of the bowl on the table
    assert float(out[2]) > 0.0  # the plan grasps something
    assert abs(float(out[3]) - float(out[2])) <= EVALUATE_RTOL * float(out[2])  # evaluate(x) = the plan's fitness
    assert out[4] == "True"  # the wall example finds a grasp (issue 28: it printed False)
    assert out[5] == "True"  # the example's plan succeeds in C MuJoCo by the paper's rule
    assert (tmp_path / "plan.png").stat().st_size > 10_000


def test_readme_is_a_short_guide():
    n = len(README.read_text().splitlines())
    assert n <= MAX_LINES, f"README.md has {n} lines (at most {MAX_LINES}: move details to docs/)"


def test_readme_commands_are_the_ones_ci_runs():
    text = README.read_text()
    commands = re.findall(r"```bash\n(python3 -m venv .*?)\n```", _section("Two commands"))
    assert len(commands) == 2, "the two commands: install + demo, install + tests"
    assert commands[0].endswith("pip install . && scoopjax demo")
    ci = (ROOT / ".ci" / "run").read_text()
    assert commands[1] in ci.splitlines(), "the README's test command must be the line .ci/run runs"
    assert "python -m scoopjax.dataset" not in text  # gone with issue 29: `scoopjax dataset`


def test_readme_paths_exist():
    # Every repository path the README names (docs pages, benchmarks, notebooks, CONTRIBUTING) exists.
    text = README.read_text()
    paths = set(re.findall(r"`((?:docs|benchmarks|notebooks|tests|models)/[\w./-]+|CONTRIBUTING\.md)`", text))
    paths |= set(re.findall(r"\]\(((?:docs|benchmarks)/[\w./-]+)(?:#[\w-]*)?\)", text))
    assert len(paths) >= 10
    missing = sorted(p for p in paths if not (ROOT / p).exists())
    assert not missing, missing


def _subparsers():
    import argparse

    from scoopjax.cli import build_parser
    from scoopjax.cli import dataset as dataset_cli

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parsers = dict(sub.choices)
    parsers["dataset"] = dataset_cli.build_parser()  # it parses its own options
    return parsers


def test_readme_command_table_names_real_commands_and_options():
    """Issue 28: every command in the README's table exists, and every option it names is one
    that command accepts (an option renamed in the CLI and not in the README fails here)."""
    rows = [ln for ln in _section("Command line").splitlines() if ln.startswith("| `scoopjax")]
    assert len(rows) >= 7
    parsers = _subparsers()
    checked = 0
    for row in rows:
        cell = row.split("|")[1] + row.split("|")[2]
        for cmd, rest in re.findall(r"`scoopjax (\w[\w-]*)([^`]*)`", cell):
            if cmd.startswith("-"):
                continue
            assert cmd in parsers or cmd == "COMMAND", (cmd, row)
            if cmd == "COMMAND":
                continue
            known = {o for a in parsers[cmd]._actions for o in a.option_strings}
            for opt in re.findall(r"(?<![\w-])(--[a-z][\w-]*)", rest + cell):
                assert opt in known, f"the README names {opt} for `scoopjax {cmd}`, which has no such option"
                checked += 1
    assert checked >= 20


def test_readme_demo_command_prints_and_writes_what_it_says(tmp_path):
    """The first of the two commands, as a user runs it (the installed entry point, a fresh
    folder): it plans the metal bowl, prints the plan in degrees and mm with GRASP FOUND, exits 0
    and writes the files the README names."""
    import shutil
    import subprocess
    import sys

    text = _section("Two commands")
    folder, stem, *exts = re.search(r"writes `(\w+)/(\w+)\.\{(\w+),(\w+)\}`", text).groups()
    assert "metal bowl" in text
    exe = shutil.which("scoopjax") or str(pathlib.Path(sys.executable).with_name("scoopjax"))
    r = subprocess.run([exe, "demo"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "metal_bowl" in r.stdout and "GRASP FOUND" in r.stdout and "NO GRASP" not in r.stdout
    assert " deg" in r.stdout and " mm" in r.stdout
    for ext in exts:
        f = tmp_path / folder / f"{stem}.{ext}"
        assert f.stat().st_size > 100, f


def test_readme_built_in_scenes_are_grasped(tmp_path, monkeypatch, capsys):
    """Issue 28: the built-in scenes the README's table names as examples of `scoopjax grasp SCENE`
    are grasped with the defaults (``wall:banana`` found no grasp at seeds 1 and 2 before the
    command retried with the larger search; ``object:candy_tube`` never did and was replaced)."""
    from scoopjax import cli

    row = next(ln for ln in _section("Command line").splitlines() if ln.startswith("| `scoopjax grasp"))
    scenes = re.findall(r"`((?:table|wall|object|box):\w+)`", row)
    assert len(scenes) == 4, scenes
    monkeypatch.chdir(tmp_path)
    for scene in scenes:
        for seed in (("0", "1") if scene.startswith("wall") else ("0",)):
            rc = cli.main(["grasp", scene, "--seed", seed, "--json", "", "--png", ""])
            out = capsys.readouterr().out
            assert rc == 0 and "GRASP FOUND" in out and "NO GRASP FOUND" not in out, (scene, seed, out)


def test_readme_tells_how_to_reach_the_viewer_safely():
    """Issue 30: the viewer listens on loopback; the README says how to view it from elsewhere
    (an SSH tunnel to the viewer's default port) and that ``--host`` exposes it."""
    text = README.read_text()
    view = _subparsers()["view"]
    port = next(a.default for a in view._actions if "--port" in a.option_strings)
    host = next(a.default for a in view._actions if "--host" in a.option_strings)
    assert host == "127.0.0.1" and "127.0.0.1" in text
    assert f"ssh -N -L {port}:localhost:{port}" in text and f"http://localhost:{port}" in text
    assert "--host" in text and "docs/security.md" in text
