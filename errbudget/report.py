"""``errbudget report``: regenerate everything the project publishes under ``reports/``.

Layout of the output folder::

    README.md                  index: every table and budget, links, plots
    tables/table_<id>.csv|.md  the report's tables (:mod:`errbudget.design.paper_tables`)
    tables/tables.xlsx         every table in one workbook, a sheet each (:mod:`errbudget.render.xlsx`)
    budgets/<model>.csv|.md|.xlsx  the budget of every model file, at the default times (xlsx:
                               a sheet per output and the model's provenance)
    allocations/<model>.csv|.md  the component-accuracy table of every model file for each
                               of its ``[[requirements]]`` (:mod:`errbudget.design.allocate`)
    plots/<model>.png          each budget against time up to 24 h (:mod:`errbudget.render.plot`)

The folder is always one complete run's output: the run is written into a
sibling temporary folder (``.<name>.new-*``) and swapped in only when it is
complete (:func:`swap_in`): on Linux the two folders are exchanged in one
system call (``renameat2(RENAME_EXCHANGE)``), elsewhere the old folder is
renamed away (``.<name>.old-*``) and the new one renamed in; then the old one
is deleted. An interrupted run (an error, Ctrl-C, even SIGKILL) leaves the
previous report as it was (with two renames, a kill between them leaves the
folder missing and the previous report intact in ``.<name>.old-*``). Files of an
earlier run that this one does not write (those of a removed model) are gone;
files the report does not own (not matching :data:`OWNED`) are copied into the
new folder, so they survive. Every file is written deterministically (same
inputs, same bytes for the text files; the PNGs carry no date or version). The committed
``reports/`` is what this produces; ``tests/test_publish.py`` regenerates it and
compares the numbers of every CSV to :data:`COMPARE_RTOL` (times of peaks to
:data:`TIME_RTOL` or :data:`TIME_ATOL`).
"""

from __future__ import annotations

import ctypes.util
import errno
import os
import pathlib
import shutil
import sys
import tempfile
from dataclasses import dataclass
from fnmatch import fnmatchcase

from . import units
from .design.allocate import allocate
from .design import paper_tables
from .engine.budget import default_times, run_budget
from .engine.horizontal import horizontal_values
from .errors import InputError
from .model.modelfile import load, shipped_models
from .model.times import time_label
from .plant.mechanisation import outputs
from .provenance import provenance
from .render.budget import budget_columns, render_budget
from .render.output import make_dir, write_bytes, write_text
from .render.plot import DEFAULT_POINTS, plot_budget, plot_format, plot_times
from .render.tables import allocations_csv, allocations_markdown, table_csv, table_markdown
from .render.xlsx import frame_columns, split_by, xlsx_bytes

#: Relative tolerance to which a regenerated CSV must match the committed one.
COMPARE_RTOL = 1e-6
#: The same for the time of a peak (columns ``t_peak [s]``, ``*_time [s]``): the location of a flat
#: maximum is ill-conditioned (its error grows like the square root of the value's), so 1e-3.
TIME_RTOL = 1e-3
#: Absolute tolerance of a peak time, s. A peak reached within microseconds of t = 0 (the velocity steps of
#: Example 2, after the fast pole 1/(gamma T)) is located only to the rounding of its value: about 1e-8 s,
#: which is tens of per cent of such a time, and moves with the numpy/LAPACK build.
TIME_ATOL = 1e-7
#: Plot horizon of the published budgets and of ``errbudget plot``, s, for a model without ``[output]`` times.
PLOT_UNTIL = 86400.0


def plot_until(model) -> float:
    """The end of a model's plot, s: the last of its ``[output]`` times (its mission), else :data:`PLOT_UNTIL`."""
    own = model.extra.get("output")
    return float(own.last) if own is not None else PLOT_UNTIL


@dataclass(frozen=True)
class Published:
    """What :func:`publish` wrote: paths relative to the output folder."""

    out_dir: pathlib.Path
    files: tuple[str, ...]


def model_files(models_dir=None) -> list[pathlib.Path]:
    """The model files to publish: ``*.toml`` in ``models_dir`` (default: ``./models`` if it exists, else the
    models shipped in the package), sorted by name."""
    if models_dir is None:
        local = pathlib.Path("models")
        if local.is_dir():
            models_dir = local
        else:

            return list(shipped_models().values())
    folder = pathlib.Path(models_dir)
    if not folder.is_dir():

        raise InputError(f"expected a folder of model files, found {str(folder)!r}", field="models")
    return sorted(folder.glob("*.toml"))


def write_tables(out_dir, tables, formats=("csv", "md")) -> list[pathlib.Path]:
    """Write each report table as ``<out_dir>/table_<id>.<fmt>``; returns the paths written."""

    out = pathlib.Path(out_dir)
    make_dir(out)
    paths = []
    for t in tables:
        for fmt in formats:
            path = out / f"{t.slug}.{fmt}"
            write_text(path, table_csv(t) if fmt == "csv" else table_markdown(t, level=1))
            paths.append(path)
    return paths


def publish(out_dir, *, models_dir=None, plots: bool = True, progress=None) -> Published:
    """Regenerate the published reports into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    models_dir : path, optional
        Folder of model files (see :func:`model_files`).
    plots : bool
        Draw the PNG plots.
    progress : callable, optional
        ``progress(done, total)`` after the tables and after each model.

    Returns
    -------
    Published

    Raises
    ------
    InputError
        If a model file is invalid.
    """

    final = _target_dir(out_dir)
    models = [load(p) for p in model_files(models_dir)]   # fail on a bad model before writing anything
    make_dir(final.parent)
    try:
        out = pathlib.Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.new-"))
    except OSError as exc:
        raise InputError(f"cannot create a folder next to {str(out_dir)!r} ({exc.strerror})",
                         field="out-dir") from None
    try:
        _carry_over(final, out)
        for sub in ("tables", "budgets", "allocations", "plots"):
            make_dir(out / sub)
        written = _generate(out, models, plots=plots, progress=progress or (lambda done, total: None))
        swap_in(out, final)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return Published(final, tuple(written))


def _target_dir(out_dir) -> pathlib.Path:
    """The real output folder (through a symbolic link); refuses a file, the current folder or one above it."""

    final = pathlib.Path(os.path.realpath(out_dir))
    if final.exists() and not final.is_dir():
        raise InputError(f"expected a folder, found the file {str(out_dir)!r}", field="out-dir")
    cwd = pathlib.Path.cwd().resolve()
    if final == cwd or final in cwd.parents or final.parent == final:
        raise InputError(f"expected a folder of its own for the report, found {str(out_dir)!r} (the current folder "
                         "or one above it: the report replaces the whole folder)", field="out-dir")
    return final


def _owned(rel: str) -> bool:

    return rel == "README.md" or any(fnmatchcase(rel, pattern) for pattern in OWNED)


def _carry_over(old: pathlib.Path, new: pathlib.Path) -> None:
    """Copy the files of ``old`` that the report does not own into ``new`` (same relative paths)."""
    if not old.is_dir():
        return
    for path in sorted(old.rglob("*")):
        rel = path.relative_to(old).as_posix()
        if path.is_dir() and not path.is_symlink():
            continue
        if not _owned(rel):
            (new / rel).parent.mkdir(parents=True, exist_ok=True)
            if path.is_symlink():
                os.symlink(os.readlink(path), new / rel)
            else:
                shutil.copy2(path, new / rel)


def _exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Swap two paths in one system call (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):
        return False       # ENOSYS, EINVAL, EOPNOTSUPP: the file system cannot; use two renames
    raise OSError(err, os.strerror(err), str(b))


def swap_in(new: pathlib.Path, final: pathlib.Path) -> None:
    """Replace folder ``final`` by the complete folder ``new`` (a sibling).

    On Linux the two folders are exchanged in one system call, so ``final`` is
    never missing; elsewhere (or on a file system that cannot) the old one is
    renamed away and the new one renamed in. The old one is then deleted. The
    new folder gets the old one's permissions (else 0o777 less the umask).
    """
    try:
        mode = final.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o777 & ~umask
    os.chmod(new, mode)
    if not final.exists():
        os.rename(new, final)
        return
    if _exchange(new, final):          # ``new`` now holds the previous report
        shutil.rmtree(new, ignore_errors=True)
        return
    old = pathlib.Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.old-"))
    os.rmdir(old)                     # only the unique name is wanted
    os.rename(final, old)
    try:
        os.rename(new, final)
    except BaseException:
        os.rename(old, final)         # put the previous report back
        raise
    shutil.rmtree(old, ignore_errors=True)


def _generate(out: pathlib.Path, models, *, plots: bool, progress) -> list[str]:
    """Write every published file into ``out``; returns their relative paths."""

    written: list[str] = []

    def put(rel: str, text: str) -> None:
        write_text(out / rel, text)
        written.append(rel)

    def put_bytes(rel: str, data: bytes) -> None:
        write_bytes(out / rel, data)
        written.append(rel)

    tables = paper_tables.report_tables()
    for t in tables:
        put(f"tables/{t.slug}.csv", table_csv(t))
        put(f"tables/{t.slug}.md", table_markdown(t, level=1))
    if tables:
        sheets = {t.slug: frame_columns(t.frame(with_meta=True)) for t in tables}
        put_bytes("tables/tables.xlsx", xlsx_bytes(sheets, None))
    progress(1, len(models) + 1)

    budgets = []
    for m in models:
        stem = _stem(m)
        result = run_budget(m, default_times(m))
        put(f"budgets/{stem}.csv", render_budget(result, "csv"))
        put(f"budgets/{stem}.md", render_budget(result, "md"))
        put_bytes(f"budgets/{stem}.xlsx", xlsx_bytes(split_by(budget_columns(result), "output"), provenance(m)))
        if plots:
            plot_model(m, out / f"plots/{stem}.png", until=plot_until(m))
            written.append(f"plots/{stem}.png")
        requirements = tuple(m.extra.get("requirements", ()))
        if requirements and m.sources:
            allocations = [allocate(m, req) for req in requirements]
            put(f"allocations/{stem}.csv", allocations_csv(allocations))
            put(f"allocations/{stem}.md", allocations_markdown(allocations))
        budgets.append((m, stem, result, len(requirements) if m.sources else 0))
        progress(len(budgets) + 1, len(models) + 1)

    put("README.md", _index(tables, budgets, plots=plots))
    return written


#: Generated files (relative glob patterns) that :func:`publish` owns in its output folder.
OWNED = ("tables/table_*.csv", "tables/table_*.md", "tables/tables.xlsx", "budgets/*.csv", "budgets/*.md",
         "budgets/*.xlsx", "allocations/*.csv", "allocations/*.md", "plots/*.png")


def _stem(model) -> str:
    return pathlib.Path(model.path).stem if model.path and model.path != "<model>" else model.name


def _index(tables, budgets, *, plots: bool) -> str:
    import pandas as pd

    arcsec = units.convert(1.0, "rad", "arcsec")
    lines = ["# errbudget reports", "",
             "Generated by `errbudget report --out-dir reports/`; do not edit by hand. The numbers follow from "
             "the engine and the model files; `tests/test_publish.py` regenerates them and compares every CSV "
             f"to a relative tolerance of {COMPARE_RTOL:g} (the time of a peak to {TIME_RTOL:g}, or {TIME_ATOL:g} s).", "",
             "## The report's tables (Åström 1960)", "",
             "Each table beside the printed values, with ratios; see the notes in each file and "
             "[docs/errata.md](../docs/errata.md).", ""]
    rows = []
    for t in tables:
        ratios = [c.ratio for c in t.comparisons]
        rows.append({"table": f"[{t.id}](tables/{t.slug}.md) ([csv](tables/{t.slug}.csv))", "title": t.title,
                     "method": t.method,
                     "constants": ", ".join(f"{n} = {v:g} {u}" for n, v, u in t.constants),
                     "cells compared": len(t.comparisons),
                     "ratio range": f"{min(ratios):.4f} .. {max(ratios):.4f}" if ratios else "",
                     "beyond rounding": len(t.disagreements)})
    lines += [pd.DataFrame(rows).to_markdown(index=False), ""]
    lines += ["## Budgets of the model files", ""]
    rows = []
    for m, stem, result, _ in budgets:
        for o, output in enumerate(result.outputs):
            row = {"model": f"[{m.name}](budgets/{stem}.md) ([csv](budgets/{stem}.csv), "
                            f"[xlsx](budgets/{stem}.xlsx))",
                   "mechanisation": m.mechanisation, "sources": len(m.sources), "output": output}
            for k, t in enumerate(result.times):
                row[f"total @ {time_label(t)} [arcsec]"] = result.total_rms[k, o] * arcsec
            rows.append(row)
    lines += [pd.DataFrame(rows).to_markdown(index=False, floatfmt=".4g"), ""]
    with_reqs = [(m, stem, n) for m, stem, _, n in budgets if n]
    if with_reqs:
        lines += ["## Component accuracy for the model files' requirements", "",
                  "For each `[[requirements]]` entry (the ones `errbudget gate` checks): per source the largest "
                  "magnitude that alone meets it and an equal-share RSS allocation that meets it with equality "
                  "(`errbudget allocate`).", ""]
        lines += [f"- [{m.name}](allocations/{stem}.md) ([csv](allocations/{stem}.csv)): {n} requirement"
                  f"{'s' if n != 1 else ''}" for m, stem, n in with_reqs]
        lines.append("")
    if plots:
        lines += ["## Plots (each source's RMS contribution and the total, to 24 h)", ""]
        for m, stem, _, _ in budgets:
            lines += [f"### {m.name}", "", f"![{m.name}](plots/{stem}.png)", ""]
    return "\n".join(lines)


def plot_model(model, path, *, until: float = 86400.0, log: bool = False, requirements=(),
               points: int = DEFAULT_POINTS) -> None:
    """Run the budget of ``model`` on ``points`` times up to ``until`` s and draw it to ``path``,
    with ``requirements`` (:class:`~errbudget.model.requirements.Requirement`; none by default).

    Raises
    ------
    InputError
        For an unknown file suffix, a bad end time, or a requirement on an output the model lacks.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> plot_model(load_default(), "budget.png", until=4 * 3600.0)  # doctest: +SKIP
    """
    plot_format(path)  # fail before computing
    for req in requirements:
        req.check_outputs(outputs(model.mechanisation))
    result = run_budget(model, plot_times(until, points))

    stats = dict.fromkeys(req.statistic for req in requirements if req.horizontal)   # in order, once each
    horizontal = {stat: horizontal_values(model, result, stat) for stat in stats}
    plot_budget(result, path, log=log, requirements=requirements, horizontal=horizontal)
