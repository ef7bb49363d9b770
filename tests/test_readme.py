"""The README's Python examples run as written (in a scratch folder with the shipped problems)."""

from __future__ import annotations

import os
import re
from paths import ROOT

BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 2


def test_the_readme_python_examples_run(tmp_path, monkeypatch):
    """One namespace for all blocks, in order: a later block uses what an earlier one made."""
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, block in enumerate(BLOCKS):
        exec(compile(block, f"README.md python block {i + 1}", "exec"), namespace)  # noqa: S102 - our own README
    assert (tmp_path / "results" / "larby_two_link_gamma10.json").is_file()
    assert namespace["report"].passed and namespace["sim"] is not None
    assert os.path.samefile(namespace["path"], tmp_path / "results" / "larby_two_link_gamma10.json")
