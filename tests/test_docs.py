"""The documentation runs as written: README and tutorial code blocks, the API reference
(Sphinx, warnings as errors), and the citation metadata."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


@pytest.mark.parametrize("doc", ["README.md", "docs/tutorial.md"])
def test_code_blocks_run_as_written(doc, tmp_path, monkeypatch):
    """Every ```python block, in order, in one session, from an empty folder (so a block
    that writes results/ writes there)."""
    blocks = _python_blocks(ROOT / doc)
    assert blocks, f"{doc} has no python blocks"
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "__docs__"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{doc}[block {k}]", "exec"), ns)   # noqa: S102 - the docs' own code


def test_api_reference_builds_without_warnings(tmp_path):
    """The API reference from the docstrings, built as CI builds it: warnings are errors."""
    pytest.importorskip("sphinx")
    src = tmp_path / "api"
    shutil.copytree(ROOT / "docs" / "api", src, ignore=shutil.ignore_patterns("generated", "_build"))
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
                          str(src), str(tmp_path / "html")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-4000:]
    assert (tmp_path / "html" / "generated" / "chainsplit.numerics.poisson.html").exists()


def test_citation_and_license():
    import chainsplit
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(r'^version: "(.*)"$', cff, re.M).group(1) == chainsplit.__version__
    assert "Bouchaud" in cff and "MIT" in cff
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
