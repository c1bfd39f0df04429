"""docs/python.md runs: its ```python blocks, in order, in one namespace, in a fresh folder.

A block that raises fails the test, named by its number and first line; the
blocks carry their own assertions (vmf's error against the baselines, files
that round-trip), so a walkthrough that runs but shows something false fails
too.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import REPO

DOC = REPO / "docs" / "python.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fences, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.DOTALL | re.MULTILINE)


def test_python_md_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """Every block of docs/python.md runs without raising; the files it says it writes exist."""
    blocks = python_blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) >= 10, f"expected the walkthrough's blocks in {DOC}, found {len(blocks)}"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__python_md__"}
    for i, block in enumerate(blocks, 1):
        first = block.strip().splitlines()[0]
        try:
            exec(compile(block, f"{DOC}:block{i}", "exec"), namespace)
        except Exception as e:  # noqa: BLE001 - any failure of a block fails the test
            pytest.fail(f"docs/python.md block {i} ({first!r}) raised {type(e).__name__}: {e}", pytrace=False)
    for name in ["knit.exr", "knit.png", "knit.preview.png", "knit.flbake", "b1_vmf.exr", "b1_vmf.png", "b1_vmf.json"]:
        assert (tmp_path / name).is_file(), f"docs/python.md should have written {name}"
    out = capsys.readouterr().out
    assert "ValueError: k: K = 0 is out of range" in out and "FileNotFoundError: missing.flbake" in out


def test_python_blocks_are_found() -> None:
    """The extraction takes fenced ```python blocks only, not ```sh or inline code."""
    text = "a\n```python\nx = 1\n```\n```sh\nls\n```\n`y`\n```python\ny = 2\nz = 3\n```\n"
    assert python_blocks(text) == ["x = 1\n", "y = 2\nz = 3\n"]
