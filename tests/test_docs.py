"""The docs' formulas are valid TeX: every $...$ and $$...$$ of docs/derivation.md (generated) and
docs/paper.md parses with matplotlib's mathtext, a TeX subset (a double subscript, an unknown command or an
unbalanced brace fails there)."""
import re
from pathlib import Path

import pytest

mathtext = pytest.importorskip("matplotlib.mathtext", reason="matplotlib is needed to parse the docs' TeX")

DOCS = Path(__file__).resolve().parents[1] / "docs"
DOCUMENTS = ("derivation.md", "paper.md")


def formulas(markdown):
    """The TeX of every $$...$$ and $...$ in markdown, code blocks and code spans left out."""
    prose = re.sub(r"```.*?```|`[^`\n]*`", "", markdown, flags=re.S)
    display = re.findall(r"\$\$(.+?)\$\$", prose, flags=re.S)
    inline = re.findall(r"\$([^$\n]+?)\$", re.sub(r"\$\$.+?\$\$", "", prose, flags=re.S))
    return [f.strip() for f in display + inline]


def test_formulas_are_found_in_a_sample():
    sample = "a $x_1$ b\n\n$$\ny = \\frac{1}{2}\n$$\n`$HOME` and\n```sh\necho $PATH $x\n```\n"
    assert formulas(sample) == ["y = \\frac{1}{2}", "x_1"]


@pytest.mark.parametrize("name", DOCUMENTS)
def test_every_formula_parses_with_mathtext(name):
    found = formulas((DOCS / name).read_text(encoding="utf-8"))
    assert found, f"docs/{name}: no formula"
    parser = mathtext.MathTextParser("path")
    failures = []
    for formula in found:
        try:
            parser.parse(f"${formula}$")
        except ValueError as error:
            failures.append(f"{formula}\n    {str(error).strip().splitlines()[-1]}")
    assert not failures, f"docs/{name}: {len(failures)} of {len(found)} formulas do not parse:\n" + "\n".join(failures)
