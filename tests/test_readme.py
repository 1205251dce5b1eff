"""README.md: every ```python block runs as written, its first command lines are the ones CI
runs, and its links point at files of the repository."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"^```python\n(.*?)^```$", README, flags=re.S | re.M)

# One interpreter for all blocks (torch and TorchRL are imported once), each block in a fresh
# namespace, as if pasted into its own `python` session.
RUNNER = r"""
import json, sys, traceback
for i, code in enumerate(json.loads(sys.stdin.read())):
    try:
        exec(compile(code, f"<README.md python block {i + 1}>", "exec"), {"__name__": "__main__"})
    except BaseException:
        traceback.print_exc()
        sys.exit(f"README.md python block {i + 1} failed")
"""


def test_readme_has_python_snippets():
    assert len(BLOCKS) >= 3


def test_every_python_block_of_the_readme_runs(tmp_path):
    result = subprocess.run([sys.executable, "-c", RUNNER], input=json.dumps(BLOCKS), cwd=tmp_path, capture_output=True,
                            text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-8000:]


def test_readme_starts_with_the_install_lines_ci_runs():
    lines = README.splitlines()
    assert lines[2] == "```bash" and lines[5] == "```"
    assert lines[3].endswith("pip install -q -e . && python train.py")
    ci = (ROOT / ".ci" / "run").read_text()
    assert lines[4] in ci.splitlines(), "the README's test line and .ci/run's must be the same command"


def test_readme_links_point_at_files():
    for target in re.findall(r"\]\(([^)#\s]+)", README):
        if "://" not in target:
            assert (ROOT / target).exists(), target
