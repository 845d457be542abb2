"""Regenerate every figure of docs/ with the command the docs state for it.

    python benchmarks/docs_figures.py            # rewrite docs/*.png
    python benchmarks/docs_figures.py OUT_DIR    # write them into OUT_DIR instead (docs/ untouched)

Each figure is one ``errbudget ... --plot FILE.png`` run (in this process, through click's test runner,
from the checkout's root, ``--quiet``); :data:`FIGURES` is the list, and the docs quote these command lines.
The PNGs carry no date or version (:mod:`errbudget.render.plot`), so the same tree and the same
matplotlib give the same bytes: ``tests/test_docs_figures.py`` regenerates them and compares. Run it
from the checkout with ``PYTHONPATH=$PWD`` so that the checkout's package draws them.
"""
from __future__ import annotations

import contextlib
import pathlib
import sys

#: The checkout (commands name model files relative to it).
ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The matplotlib the committed figures were drawn with: another version may place a pixel differently.
MATPLOTLIB = "3.11.2"

_KALMAN = [("type1-paper", "nav_error 100 m every 100 min"), ("type2-paper", "nav_error 100 m every 100 min"),
           ("type1-3axis", "north,east 100 m every 55 min"), ("type2-3axis", "north,east 100 m every 55 min")]

#: file name in docs/ -> the errbudget arguments that draw it (the file given as ``{out}``).
FIGURES: dict[str, list[str]] = {
    **{f"kalman-{m}.png": ["filter", m, "--fix", fix, "--every", "5min", "--until", "24h", "--plot", "{out}"]
       for m, fix in _KALMAN},
    "alignment.png": ["align", "type2-3axis", "--duration", "30min", "--plot", "{out}"],
    "design-tornado.png": ["sensitivity", "type1-paper", "--plot", "{out}"],
    "design-pareto.png": ["optimize", "models/type1-3axis.toml", "--catalog", "models/catalogs/type1-3axis-parts.toml",
                          "--pareto", "--plot", "{out}"],
}


def argv(name: str, out: pathlib.Path | str) -> list[str]:
    """The arguments of figure ``name`` writing to ``out``."""
    return [str(out) if a == "{out}" else a for a in FIGURES[name]]


def draw(name: str, out_dir: pathlib.Path) -> pathlib.Path:
    """Draw figure ``name`` into ``out_dir``; returns its path. Raises RuntimeError if the command fails."""
    from click.testing import CliRunner

    from errbudget.cli import cli

    path = pathlib.Path(out_dir).resolve() / name
    with contextlib.chdir(ROOT):
        r = CliRunner().invoke(cli, ["-q", *argv(name, path)], prog_name="errbudget")
    if r.exit_code != 0:
        raise RuntimeError(f"errbudget {' '.join(argv(name, path))}: exit {r.exit_code}: {r.output}")
    return path


def main(args: list[str]) -> int:
    out_dir = pathlib.Path(args[0]) if args else ROOT / "docs"
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in FIGURES:
        print(draw(name, out_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
