"""The built documentation renders its equations without a network.

A theory page of the HTML build (docs/_build/html, beside tests/ in a checkout: .ci/run builds it
before this test runs) is opened in headless Chromium with every host name unresolvable, so that
nothing can come from a CDN; after its scripts have run, the page's DOM must hold MathJax's typeset
equations (``mjx-container`` elements) and no equation left as TeX between ``\\(`` and ``\\)`` or
``\\[`` and ``\\]``. Skipped, saying why, where the build or Chromium (Debian's ``chromium``) is absent.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

BUILD = Path(os.environ.get("LUBBERLINE_DOCS_BUILD",
                            Path(__file__).resolve().parent.parent / "docs" / "_build" / "html"))
"""The HTML build (LUBBERLINE_DOCS_BUILD overrides where it is)."""

PAGES = ("theory/deviation.html", "theory/heeling-error.html")
"""Theory pages full of inline and displayed equations."""


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no headless Chromium here (Debian: apt-get install chromium)")


def rendered_dom(page: Path, tmp_path: Path) -> str:
    """The DOM of ``page`` after its scripts ran, from headless Chromium without any network."""
    command = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
               "--host-resolver-rules=MAP * ~NOTFOUND",  # no host resolves: offline
               f"--user-data-dir={tmp_path / 'profile'}", "--allow-file-access-from-files",
               "--virtual-time-budget=20000",  # the page's timers and scripts run to their end first
               "--dump-dom", page.as_uri()]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def _text_outside_scripts(dom: str) -> str:
    return re.sub(r"<(script|style)\b.*?</\1>", "", dom, flags=re.S | re.I)


@pytest.mark.parametrize("name", PAGES)
def test_a_theory_page_shows_typeset_equations_offline(name, tmp_path):
    page = BUILD / name
    if not page.is_file():
        pytest.skip(f"the documentation is not built ({page} is absent): "
                    "sphinx-build -b html docs docs/_build/html")
    source = page.read_text()
    assert "_static/mathjax/tex-chtml.js" in source  # MathJax from the build itself, not a CDN
    assert not re.search(r"<script[^>]+src=\"https?://[^\"]*mathjax", source, flags=re.I)
    equations = len(re.findall(r'class="math notranslate', source))  # Sphinx's inline and display math
    assert equations > 10  # the page has equations to typeset
    dom = rendered_dom(page, tmp_path)
    typeset = len(re.findall(r"<mjx-container\b", dom))
    assert typeset == equations, f"{typeset} typeset equations of the {equations} in the page's source"
    text = _text_outside_scripts(dom)
    assert "\\(" not in text and "\\[" not in text, "equations left as TeX"
    assert "<mjx-merror" not in dom, "MathJax could not typeset an equation"
