"""The README is a front page: short, every path and figure it names there, its test command CI's.

Also the README's figures: each is one that docs/make_images.py draws, small, and the script runs
(slow: it runs the README's commands, a few minutes).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEST_COMMAND = 'pip install torch==2.13.0 && pip install -e ".[test,rl]" && python -m pytest -q -n auto'
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.skipif(not README.is_file(), reason="needs the source tree (README.md, docs/)")


def _readme() -> str:
    return README.read_text(encoding="utf-8")


def _make_images():
    spec = importlib.util.spec_from_file_location("make_images", ROOT / "docs" / "make_images.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_is_at_most_250_lines():
    assert len(_readme().splitlines()) <= 250


def test_the_readme_test_command_is_the_one_ci_runs():
    text = _readme()
    assert f"```bash\n{TEST_COMMAND}\n```" in text
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    # .ci/run runs it in steps (with the docs and dask extras too): torch first, then the suite.
    assert ci.index("torch==2.13.0") < ci.index("python -m pytest -q -n auto")


def test_every_path_the_readme_names_exists():
    text = _readme()
    paths = set(re.findall(r"`((?:docs|examples|benchmarks|tests)/[^`\s]*)`", text))
    paths |= set(re.findall(r"\]\(((?:docs|examples)/[^)\s]+)\)", text))
    assert len(paths) > 10, paths
    built = {"docs/_build/html/index.html"}  # what the documentation's build writes
    missing = sorted(p for p in paths - built if not (ROOT / p).exists())
    assert not missing, missing


def test_the_readme_holds_no_run_records():
    text = _readme()
    # no commit hashes (7 to 40 hex digits, letters and digits both), no timings in µs or ms
    words = re.findall(r"\b[0-9a-f]{7,40}\b", text)
    hashes = [w for w in words if re.search(r"[a-f]", w) and re.search(r"\d", w)]
    assert not hashes, hashes
    assert not re.search(r"\d\s*(?:µs|us|ms)\b", text)


def test_the_readme_figures_are_the_scripts_and_small():
    linked = re.findall(r"!\[[^\]]*\]\((docs/images/[^)]+\.png)\)", _readme())
    drawn = {f"docs/images/{name}" for name in (*_make_images().COMMANDS, "environment.png")}
    assert set(linked) == drawn
    for path in linked:
        data = (ROOT / path).read_bytes()
        assert data[:8] == PNG_MAGIC, path
        assert len(data) < 100 * 1024, (path, len(data))


def test_every_figure_of_the_results_pages_exists():
    for page in (ROOT / "docs" / "results").glob("*.md"):
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", page.read_text(encoding="utf-8")):
            assert (page.parent / target).resolve().is_file(), (page.name, target)


def test_the_landing_page_has_install_quick_start_and_the_results():
    text = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    for heading in ("## Install", "## Quick start", "## Contents"):
        assert heading in text
    assert "torch==2.13.0" in text
    toctree = text[text.index("```{toctree}"):]
    for entry in ("guide/index", "environments", "theory/index", "results/index", "api/index"):
        assert f"\n{entry}\n" in toctree, entry


@pytest.mark.slow
def test_make_images_draws_every_figure(tmp_path: Path):
    module = _make_images()
    assert module.main(["--out", str(tmp_path)]) == 0
    for name in ("tuning.png", "deviation.png", "environment.png", "trial_fit.png", "step_response.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) < 100 * 1024, name
