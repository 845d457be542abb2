"""The figures of docs/ are what ``python benchmarks/docs_figures.py`` draws, byte for byte.

Oracle: the committed PNGs. After a change to a plot (or to what it plots), this fails until the
figures are regenerated with that one command and committed. The command lines quoted in the docs
are those the script runs, so a reader who copies one gets the committed figure.
"""
from __future__ import annotations

import pathlib
import re
import runpy
import shlex

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SCRIPT = runpy.run_path(str(ROOT / "benchmarks" / "docs_figures.py"))
FIGURES, argv, draw = SCRIPT["FIGURES"], SCRIPT["argv"], SCRIPT["draw"]
HINT = "regenerate with: python benchmarks/docs_figures.py"


def test_every_docs_figure_has_its_command():
    assert sorted(p.name for p in DOCS.glob("*.png")) == sorted(FIGURES)
    text = "\n".join(p.read_text() for p in DOCS.glob("*.md"))
    for name in FIGURES:
        assert f"]({name})" in text, f"{name} is not shown in docs/*.md"
    # a command line the docs quote for a figure is the script's, word for word
    quoted = re.findall(r"errbudget ([^`\n]*--plot docs/([\w-]+\.png)[^`\n]*)", text)
    assert len(quoted) >= 5
    for line, name in quoted:
        assert shlex.split(line) == argv(name, f"docs/{name}"), line
    assert "python benchmarks/docs_figures.py" in text


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIGURES))
def test_docs_figure_is_reproduced_by_the_command(name, tmp_path):
    import matplotlib
    import matplotlib.image

    new = draw(name, tmp_path)
    committed = DOCS / name
    if matplotlib.__version__ != SCRIPT["MATPLOTLIB"]:
        # another matplotlib may place a pixel differently: the same picture size at least
        assert matplotlib.image.imread(new).shape == matplotlib.image.imread(committed).shape, HINT
        pytest.skip(f"figures drawn with matplotlib {SCRIPT['MATPLOTLIB']}, found {matplotlib.__version__}")
    assert new.read_bytes() == committed.read_bytes(), f"docs/{name} is stale; {HINT}"
