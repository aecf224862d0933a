"""The README's Python example runs as written."""

import re
from pathlib import Path


def test_readme_python_example_runs():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_developer_docs_point_only_at_files_in_the_repository():
    root = Path(__file__).resolve().parents[1]
    for doc in ("README.md", "DEVELOPERS.md"):
        text = (root / doc).read_text()
        assert "../" not in text, f"{doc} refers to a file outside the repository"
        for path in re.findall(r"`([\w./-]+\.(?:md|sh|py))`", text):
            if "/" in path or path.endswith(".md"):
                assert (root / path).exists(), f"{doc} names {path}, which the repository does not have"
