"""The README's quick code blocks run as a new user would paste them (from the repository root).

A block is quick when the line before its opening fence is `<!-- quick -->`. Each runs in bash
(-e, -u, pipefail) from the repository root and writes only under `outputs/` or `/tmp`. Blocks call
`.venv/bin/omniclone` as the README tells users to; this interpreter's bin folder is first on PATH.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
QUICK_MARK = "<!-- quick -->"
BLOCK = re.compile(r"^" + re.escape(QUICK_MARK) + r"\n```(?:bash|sh|console)?\n(.*?)^```", re.MULTILINE | re.DOTALL)


def quick_blocks(text: str) -> list[str]:
    """The bodies of the code blocks marked quick, in README order."""
    return [m.group(1) for m in BLOCK.finditer(text)]


def test_quick_block_parser_finds_marked_blocks_only():
    text = "x\n<!-- quick -->\n```bash\necho a\n```\n\n```bash\necho b\n```\n<!-- quick -->\n```\necho c\n```\n"
    assert quick_blocks(text) == ["echo a\n", "echo c\n"]


README_BLOCKS = quick_blocks((ROOT / "README.md").read_text())


def test_readme_has_quick_blocks():
    assert len(README_BLOCKS) >= 3, "the README marks too few blocks as quick"


@pytest.mark.parametrize("index", range(len(README_BLOCKS)))
def test_readme_quick_block_runs(index, tmp_path):
    block = README_BLOCKS[index]
    env = dict(os.environ, OMP_NUM_THREADS="1", PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"README quick block {index} failed:\n{block}\n--- stdout\n{result.stdout[-3000:]}\n--- stderr\n{result.stderr[-3000:]}"
