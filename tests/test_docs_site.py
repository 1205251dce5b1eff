"""The documentation site (mkdocs.yml, docs/, the API reference from the docstrings) builds
with ``mkdocs build --strict``: no broken link, no missing page, no docstring griffe cannot read."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_docs_site_builds_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="mkdocs is not installed (pip install -e '.[docs]'; .[dev] has it)")
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"),
                             "--site-dir", str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    for page in ("index.html", "getting-started/index.html", "api/envs/index.html", "api/algos/index.html",
                 "api/world/index.html", "api/zoning/index.html", "api/mission/index.html", "api/policies/index.html"):
        assert (tmp_path / "site" / page).exists(), page
    api = (tmp_path / "site" / "api" / "algos" / "index.html").read_text()
    assert "MAPPO" in api and "learn" in api  # rendered from the docstrings, not an empty page
