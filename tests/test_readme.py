"""The documentation stays true: the README's first commands, and every Python block runs.

Each Markdown file's Python blocks run in order in one namespace, as the story a reader
follows, in a temporary working directory.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: A block whose first line is ``# name.py`` is a file the reader saves, not code to run.
_FILE_BLOCK = re.compile(r"# ([\w.-]+\.py)\n")
MARKDOWN = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _blocks(path: Path, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", path.read_text(), flags=re.S | re.M)


#: The documents that hold Python examples (the others are prose and tables only).
DOCUMENTS = [path for path in MARKDOWN if _blocks(path, "python")]


def test_readme_and_the_guides_have_examples():
    names = {path.name for path in DOCUMENTS}
    assert {"README.md", "scenarios.md", "execution.md", "teleop.md"} <= names


def test_first_block_holds_the_two_fresh_machine_commands():
    first = _blocks(ROOT / "README.md", "bash")[0].strip().splitlines()
    assert (
        first[0]
        == "uv run python -m mj_manipulator --robot franka --scenario recycling --run sort_all"
    )
    assert first[1].startswith("uv run") and "pytest tests/" in first[1]


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_python_blocks_run_in_order(document: Path, tmp_path, monkeypatch):
    blocks = _blocks(document, "python")
    pytest.importorskip("py_trees")  # the behaviour-tree examples need the bt extra
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": f"doc_{document.stem}"}
    for index, code in enumerate(blocks):
        file_name = _FILE_BLOCK.match(code)
        if file_name:  # "# my_task.py" on the first line: the block is a file to save
            Path(file_name.group(1)).write_text(code)
            continue
        label = f"{document.name} python block {index + 1}"
        exec(compile(code, label, "exec"), namespace)
