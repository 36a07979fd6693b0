"""The README's promises: its Python example runs verbatim and prints a handle pose; its links resolve."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "print_handle_pose.py"


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    return blocks[0]


def test_the_readme_example_is_the_example_file():
    assert _readme_example().strip() in EXAMPLE.read_text()  # the file adds only its docstring


def test_the_readme_example_prints_a_handle_pose_found_by_the_camera():
    out = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = re.findall(r"\[\s*\[?([-\d. ]+)\]", out.stdout)
    matrix = [[float(v) for v in r.split()] for r in rows[:4]]
    assert len(matrix) == 4 and all(len(r) == 4 for r in matrix), out.stdout
    assert matrix[3] == [0.0, 0.0, 0.0, 1.0], out.stdout
    assert 0.3 < matrix[0][3] < 0.8 and abs(matrix[1][3]) < 0.5, out.stdout  # base frame: ahead, within reach
    assert re.search(r"^ok \(\w+\) axis at .* lever \d+\.\d cm", out.stdout, flags=re.M), out.stdout


def test_every_relative_link_in_the_readme_and_docs_resolves():
    missing = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not missing, missing
