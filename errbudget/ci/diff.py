"""``errbudget diff``: two budgets (``budget --format json``) side by side, for CI regression gates.

Per output, source (and total) and time: the old and the new RMS, the change
new - old and the ratio new / old; the model parameters that differ between the
two provenances (:mod:`errbudget.provenance`). A total that grows by more than
the tolerance, ``new > old (1 + tolerance)``, is a regression. Two budgets of
different outputs or output times cannot be compared
(:class:`~errbudget.errors.InputError`, exit 2, saying which differ).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from ..errors import InputError
from ..model.files import read_text
from .baseline import DEFAULT_TOLERANCE, parse_tolerance  # noqa: F401 - one tolerance policy for diff and gate --baseline

#: Name of the total's rows (as in the budget CSV).
TOTAL = "total"


@dataclass(frozen=True)
class DiffRow:
    """One output, source and time of both budgets (RMS in rad; None where a budget lacks the source)."""

    output: str
    source: str
    time: float
    old: float | None
    new: float | None

    @property
    def change(self) -> float | None:
        """new - old, rad."""
        return None if self.old is None or self.new is None else self.new - self.old

    @property
    def ratio(self) -> float | None:
        """new / old (inf for growth from 0, None where undefined)."""
        if self.old is None or self.new is None:
            return None
        if self.old == 0:
            return 1.0 if self.new == 0 else math.inf
        return self.new / self.old

    @property
    def is_total(self) -> bool:
        return self.source == TOTAL


@dataclass(frozen=True)
class ParamChange:
    """A model parameter that differs between the two provenances (SI; None where one model lacks it).

    ``file_unit`` is the unit the (new, else old) model file writes it in ("" when it gives none, or
    for a default), ``old_in_file_unit`` and ``new_in_file_unit`` the values in it (None where absent).
    """

    key: str
    old: object
    new: object
    unit: str
    file_unit: str = ""
    old_in_file_unit: float | None = None
    new_in_file_unit: float | None = None


@dataclass(frozen=True)
class BudgetDiff:
    """The comparison of two budgets.

    Attributes
    ----------
    old_name, new_name : str
        Where the two budgets came from (file names).
    model_old, model_new : str
        Their model names.
    tolerance : float
        Allowed growth of a total, fraction.
    rows : tuple of DiffRow
        Per output, source (then the total) and time.
    params : tuple of ParamChange
        Changed model parameters (empty when the provenances agree or one is missing).
    notes : tuple of str
        E.g. that a budget has no provenance.
    files : tuple of (str or None, str or None)
        ``(model_path, model_sha256)`` of the old and the new budget's provenance.
    """

    old_name: str
    new_name: str
    model_old: str
    model_new: str
    tolerance: float
    rows: tuple[DiffRow, ...]
    params: tuple[ParamChange, ...]
    notes: tuple[str, ...] = ()
    files: tuple[tuple[str | None, str | None], ...] = ()

    def exceeds(self, row: DiffRow) -> bool:
        """Whether ``row`` is a total that grew by more than the tolerance."""
        return row.is_total and row.old is not None and row.new is not None and \
            row.new > row.old * (1.0 + self.tolerance)

    @property
    def regressions(self) -> tuple[DiffRow, ...]:
        """The totals that grew by more than the tolerance."""
        return tuple(r for r in self.rows if self.exceeds(r))

    @property
    def passed(self) -> bool:
        return not self.regressions


def load_document(path) -> dict:
    """Read an errbudget ``budget --format json`` output.

    Raises
    ------
    InputError
        If the file cannot be read, is not JSON, or not a budget (naming the missing key).
    """

    text = read_text(path, what="budget JSON file", max_size=1 << 28)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:   # not JSON, or an integer of > 4300 digits
        raise InputError(f"not JSON ({exc}); expected the output of 'errbudget budget --format json'",
                         source=str(path)) from None
    check_document(doc, str(path))
    return doc


def check_document(doc, name: str) -> None:
    """Raise :class:`InputError` unless ``doc`` has the shape of ``budget --format json``."""
    expected = "expected the output of 'errbudget budget --format json'"
    if not isinstance(doc, dict):
        raise InputError(f"not an errbudget budget: {expected}", source=name)
    for key, kind in (("times_s", list), ("outputs", list), ("sources", list), ("total_rms_rad", dict)):
        if not isinstance(doc.get(key), kind):
            raise InputError(f"not an errbudget budget (no {key!r} {kind.__name__}): {expected}", source=name)
    n = len(doc["times_s"])
    series = [(f"total_rms_rad.{o}", doc["total_rms_rad"].get(o)) for o in doc["outputs"]]
    for i, s in enumerate(doc["sources"]):
        if not isinstance(s, dict) or not isinstance(s.get("name"), str) or not isinstance(s.get("rms_rad"), dict):
            raise InputError(f"not an errbudget budget (sources[{i}] has no name and rms_rad): {expected}",
                             source=name)
        series += [(f"sources[{i}].rms_rad.{o}", s["rms_rad"].get(o)) for o in doc["outputs"]]
    for where, values in series:
        if not (isinstance(values, list) and len(values) == n
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
            raise InputError(f"not an errbudget budget ({where}: expected {n} numbers, one per time): {expected}",
                             source=name)
        bad = next((k for k, v in enumerate(values) if not (math.isfinite(v) and v >= 0)), None)
        if bad is not None:   # a NaN compares false with every tolerance: the diff would pass it (fail open)
            raise InputError(f"{where}[{bad}]: expected a finite RMS >= 0, found {values[bad]!r}; a budget never "
                             "writes one: regenerate the file with 'errbudget budget --format json'", source=name)


def _comparable(old: dict, new: dict, old_name: str, new_name: str) -> None:
    if list(old["outputs"]) != list(new["outputs"]):
        raise InputError(f"not comparable: different outputs ({old_name}: {', '.join(old['outputs'])}; "
                         f"{new_name}: {', '.join(new['outputs'])})", field="outputs")
    t_old, t_new = [float(t) for t in old["times_s"]], [float(t) for t in new["times_s"]]
    if t_old != t_new:
        only_old = [f"{t:g} s" for t in t_old if t not in t_new]
        only_new = [f"{t:g} s" for t in t_new if t not in t_old]
        what = "; ".join(p for p in (f"only in {old_name}: {', '.join(only_old)}" if only_old else "",
                                     f"only in {new_name}: {', '.join(only_new)}" if only_new else "") if p)
        raise InputError(f"not comparable: different output times ({what or 'in a different order'})",
                         field="times_s")


def _flatten(resolved: dict) -> dict[str, tuple[object, str]]:
    """A resolved model as ``dotted key -> (value, SI unit)``; sources and requirements by name / index."""
    units = resolved.get("units", {})
    out: dict[str, tuple[object, str]] = {}
    for key, value in resolved.items():
        if key in ("units", "file_units", "sources", "requirements"):
            continue
        if isinstance(value, dict):
            out.update({f"{key}.{k}": (v, units.get(f"{key}.{k}", "")) for k, v in value.items()})
        else:
            out[key] = (value, "")
    for s in resolved.get("sources", ()):
        for k, v in s.items():
            if k != "name" and not k.endswith("_unit"):
                out[f"sources.{s['name']}.{k}"] = (v, s.get(f"{k}_unit", ""))
    for i, r in enumerate(resolved.get("requirements", ())):
        for k, v in r.items():
            if not k.endswith("_unit"):
                out[f"requirements[{i}].{k}"] = (v, r.get(f"{k}_unit", ""))
    return out


def _in_file_unit(value, unit: str, written: dict | None):
    """``value`` (SI) in the file unit ``unit``, by the document's own ``si_per_unit`` when it writes
    that unit (None when it does not, or for a non-number)."""
    if not written or written.get("unit") != unit or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) / written["si_per_unit"]


def changed_parameters(old: dict | None, new: dict | None) -> tuple[ParamChange, ...]:
    """The parameters of two resolved models (:func:`errbudget.provenance.resolved_model`) that differ,
    each also in the unit its model file writes it in (``file_units``, the new file's first)."""
    a, b = _flatten(old or {}), _flatten(new or {})
    fa, fb = (old or {}).get("file_units", {}), (new or {}).get("file_units", {})
    keys = list(a) + [k for k in b if k not in a]
    out = []
    for k in keys:
        if a.get(k, (None,))[0] == b.get(k, (None,))[0]:
            continue
        before, after = a.get(k, (None, ""))[0], b.get(k, (None, ""))[0]
        unit = (fb.get(k) or fa.get(k) or {}).get("unit", "")
        out.append(ParamChange(k, before, after, (a.get(k) or b.get(k))[1], unit,
                               _in_file_unit(before, unit, fa.get(k) or fb.get(k)),
                               _in_file_unit(after, unit, fb.get(k) or fa.get(k))))
    return tuple(out)


def _series(doc: dict) -> dict[tuple[str, str], list[float]]:
    out = {}
    for s in doc["sources"]:
        for o in doc["outputs"]:
            out[(o, s["name"])] = [float(v) for v in s["rms_rad"][o]]
    for o in doc["outputs"]:
        out[(o, TOTAL)] = [float(v) for v in doc["total_rms_rad"][o]]
    return out


def diff_budgets(old: dict, new: dict, *, tolerance: float = DEFAULT_TOLERANCE, old_name: str = "OLD",
                 new_name: str = "NEW") -> BudgetDiff:
    """Compare two budget documents (``budget --format json``, parsed).

    Parameters
    ----------
    old, new : dict
        The documents.
    tolerance : float
        Allowed growth of a total, fraction (0.05 = 5 %).
    old_name, new_name : str
        Names used in messages.

    Returns
    -------
    BudgetDiff

    Raises
    ------
    InputError
        If a document is not a budget, or the two have different outputs or times.
    """
    check_document(old, old_name)
    check_document(new, new_name)
    _comparable(old, new, old_name, new_name)
    a, b = _series(old), _series(new)
    times = [float(t) for t in old["times_s"]]
    rows = []
    for o in old["outputs"]:
        names = [s for (out, s) in a if out == o and s != TOTAL]
        names += [s for (out, s) in b if out == o and s != TOTAL and s not in names]
        for name in [*names, TOTAL]:
            va, vb = a.get((o, name)), b.get((o, name))
            rows += [DiffRow(o, name, t, va[k] if va else None, vb[k] if vb else None) for k, t in enumerate(times)]
    notes = []
    prov = [(d.get("provenance") or {}).get("resolved_model") for d in (old, new)]
    for p, name in zip(prov, (old_name, new_name)):
        if p is None:
            notes.append(f"{name} has no provenance: the changed parameters are not known")
    params = changed_parameters(*prov) if all(p is not None for p in prov) else ()
    files = tuple(((d.get("provenance") or {}).get("model_path"), (d.get("provenance") or {}).get("model_sha256"))
                  for d in (old, new))
    return BudgetDiff(old_name=old_name, new_name=new_name, model_old=str(old.get("model", "")),
                      model_new=str(new.get("model", "")), tolerance=float(tolerance), rows=tuple(rows),
                      params=params, notes=tuple(notes), files=files)
