"""The README's quickstart runs as written: every ```python block, in order, each in a fresh namespace and in a
temporary working folder (so nothing is written into the checkout)."""
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_the_readme_has_a_python_quickstart():
    assert BLOCKS, "README.md holds no ```python block"


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_every_readme_python_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[index], f"README.md python block {index + 1}", "exec"), {"__name__": "readme"})
