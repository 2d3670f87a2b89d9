"""docs/results.md is the output of benchmarks/results_doc.py on the committed benchmark JSON."""

from __future__ import annotations

import importlib.util
import json
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
_PATH = ROOT / "benchmarks" / "results_doc.py"


def _generator():
    spec = importlib.util.spec_from_file_location("results_doc", _PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_committed_results_page_is_the_generators_output():
    gen = _generator()
    committed = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    assert committed == gen.render(), "docs/results.md is out of date: run python benchmarks/results_doc.py"


def test_headline_counts_come_from_the_json():
    # Independent of the generator's code path: read the summary here and find its counts on the page.
    page = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    t3 = json.loads((ROOT / "benchmarks" / "results" / "table3_success_summary.json").read_text())
    for key in ("exp1", "exp2_wall", "exp2_table", "exp3_object", "exp3_box"):
        assert f"**{t3['counts'][key]['paper']}" in page, key


def test_every_link_on_the_page_exists():
    page = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    targets = re.findall(r"\]\((\.\./[^)#]+)\)", page)
    assert targets, "the page links its result files"
    missing = [t for t in targets if not (ROOT / "docs" / t).resolve().exists()]
    assert not missing, missing


def test_check_mode_reports_a_stale_page(tmp_path):
    gen = _generator()
    stale = tmp_path / "results.md"
    stale.write_text("# Results\n\nold\n", encoding="utf-8")
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{gen.BEGIN}\nold table\n{gen.END}\n\nafter\n", encoding="utf-8")
    args = ["--out", str(stale), "--readme", str(readme)]
    assert gen.main(["--check", *args]) == 1
    assert gen.main(args) == 0
    assert gen.main(["--check", *args]) == 0
    assert stale.read_text(encoding="utf-8") == gen.render()
    assert readme.read_text(encoding="utf-8") == f"# x\n\n{gen.BEGIN}\n{gen.readme_table()}\n{gen.END}\n\nafter\n"


def test_readme_results_table_is_the_generators_output():
    gen = _generator()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert gen.BEGIN in text and gen.END in text, "the README's results block markers"
    assert text == gen.update_readme(text), "README.md's results table is out of date: run python benchmarks/results_doc.py"
