"""Gyro test records from CSV: an Allan-deviation table or raw rate samples, and their fit.

A record is a CSV file with one header row whose column names carry their unit
in brackets, ``name [unit]`` (the form errbudget writes), in one of two shapes:

* an Allan deviation: ``tau [s]`` and ``adev [UNIT]`` with UNIT any angular rate
  (``deg/h``, ``rad/s``, ``dph`` …), optionally the counts behind each point, which
  weight the fit and give the record for the bootstrap SDs: ``clusters``, the
  number of **non-overlapping** clusters M = ⌊n/m⌋ of m samples in the record of n
  (what errbudget writes), or ``differences``, the number of **overlapping**
  cluster-pair differences n − 2m + 1 averaged (the fourth array of
  ``allantools.oadev``, often written ``ns``). From ``differences`` the record is
  recovered exactly (n − 2m + 1 is a straight line in τ = m Δt: its slope gives Δt,
  its intercept n), and M follows, so a table of the raw samples' Allan deviation
  with either column gives the same fit as the samples themselves. From
  ``clusters`` the record is taken as n = max(M τ)/τ₀ samples of τ₀, the smallest τ;
* raw rate samples: ``rate [UNIT]``, evenly spaced, with the sample rate given
  by the caller or by a ``time [s]`` column.

:func:`analyse_record` reads either, computes the overlapping Allan deviation of
raw samples (:func:`errbudget.instruments.allan.allan_deviation`), fits the IEEE
Std 952 terms and makes the model-file sources. Everything returned is SI.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass

import numpy as np

from .. import units
from ..errors import InputError
from ..model.files import read_text
from .allan import NoiseTerms, allan_deviation, fit_noise_terms
from .datasheet import sources_from_terms

#: Largest record read, bytes (about 10 million samples).
MAX_RECORD_SIZE = 256 << 20

_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z_ ]*?)\s*(?:\[([^\]]*)\])?\s*$")


@dataclass(frozen=True)
class AllanAnalysis:
    """An Allan-deviation curve, its IEEE Std 952 fit and the model-file sources.

    Attributes
    ----------
    source : str
        The file read.
    tau : numpy.ndarray
        Averaging times, s.
    adev : numpy.ndarray
        Allan deviation, rad/s.
    n_clusters : numpy.ndarray or None
        Clusters behind each point (None when the table did not give them).
    sample_rate : float or None
        Hz, for raw samples; None for a table.
    terms : NoiseTerms
        The fit.
    sources : list of dict
        Ready-to-paste ``[[sources]]`` entries
        (:func:`errbudget.instruments.datasheet.sources_from_terms`).
    """

    source: str
    tau: np.ndarray
    adev: np.ndarray
    n_clusters: np.ndarray | None
    sample_rate: float | None
    terms: NoiseTerms
    sources: list


def _columns(text: str, name: str) -> dict[str, tuple[str, list[str] | np.ndarray]]:
    """The columns of a record by lower-case name: ``(unit, values)``.

    A table of plain numbers (the usual raw log, up to millions of rows) is read by
    :func:`numpy.loadtxt` into float arrays (the floats Python's ``float`` gives);
    anything else, and every malformed table, by the :mod:`csv` module, line by
    line, whose checks name the line or the field at fault.
    """
    fast = _plain_numbers(text)
    if fast is not None:
        heads, data = fast
        cols = {}
        for i, head in enumerate(heads):
            m = _HEADER.match(head)
            key = m.group(1).strip().lower() if m else None
            if key is None or key in cols:
                break                                       # the careful reader words the error
            cols[key] = ((m.group(2) or "").strip(), data[:, i])
        else:
            return cols
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if any(c.strip() for c in r)]
    if len(rows) < 2:
        raise InputError("expected a header row and data rows", source=name)
    cols: dict[str, tuple[str, list[str]]] = {}
    for i, head in enumerate(rows[0]):
        m = _HEADER.match(head)
        if not m:
            raise InputError(f"expected column names of the form 'name [unit]', found {head!r}", source=name,
                             field=f"column {i + 1}")
        key = m.group(1).strip().lower()
        if key in cols:
            raise InputError(f"column {key!r} appears twice", source=name, field=key)
        values = []
        for j, row in enumerate(rows[1:], start=2):
            if len(row) != len(rows[0]):
                raise InputError(f"expected {len(rows[0])} fields, found {len(row)}", source=name,
                                 field=f"line {j}")
            values.append(row[i])
        cols[key] = ((m.group(2) or "").strip(), values)
    return cols


def _plain_numbers(text: str) -> tuple[list[str], np.ndarray] | None:
    """``(header names, data)`` when every line after the first non-blank one is comma-separated floats
    (blank lines skipped), as many as the header has names; else None."""
    start = 0
    while start < len(text) and text[start] in "\r\n":
        start += 1
    end = text.find("\n", start)
    header = text[start:] if end < 0 else text[start:end]
    if '"' in header or end < 0:
        return None
    heads = header.rstrip("\r").split(",")
    try:
        data = np.loadtxt(io.StringIO(text[end + 1:]), delimiter=",", ndmin=2, comments=None, dtype=float,
                          encoding=None)
    except ValueError:
        return None
    if data.shape[0] == 0 or data.shape[1] != len(heads):
        return None
    return heads, data


def _numbers(values: list[str] | np.ndarray, name: str, field: str) -> np.ndarray:
    if isinstance(values, np.ndarray):
        if not np.all(np.isfinite(values)):
            raise InputError("expected finite numbers, found nan or inf", source=name, field=field)
        return values
    try:
        out = np.array([float(v) for v in values])
    except ValueError:
        bad = next(v for v in values if not _is_float(v))
        raise InputError(f"expected numbers, found {bad!r}", source=name, field=field) from None
    if not np.all(np.isfinite(out)):
        raise InputError("expected finite numbers, found nan or inf", source=name, field=field)
    return out


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def _rate_factor(unit: str, name: str, field: str) -> float:
    if not unit:
        raise InputError("expected an angular-rate unit in the header, e.g. 'adev [deg/h]'", source=name,
                         field=field)
    try:
        return units.parse(f"1 {unit}", "rad/s", field=field)[0]
    except InputError as exc:
        raise exc.with_source(name) from None


def analyse_record(path, *, sample_rate: float | None = None, acts_on: str = "float_torque",
                   name_prefix: str = "gyro", axis: str | None = None) -> AllanAnalysis:
    """Read a gyro record (Allan-deviation table or raw rate samples) and fit its noise terms.

    Parameters
    ----------
    path : str or path-like
        The CSV file (see the module docstring for its columns).
    sample_rate : float, optional
        Hz, for raw samples without a ``time [s]`` column.
    acts_on : str
        The rate channel the sources act on (``float_torque`` or ``float_torque_inertial``).
    name_prefix : str
        Start of each source name.
    axis : {"x", "y", "z", "xy"}, optional
        The gyro axis of a three-axis model, written as each source's ``axis`` key
        (:func:`errbudget.instruments.datasheet.sources_from_terms`).

    Returns
    -------
    AllanAnalysis

    Raises
    ------
    InputError
        For a file that is not a readable CSV record of one of the two shapes, a
        unit that is not an angular rate, or a missing or inconsistent sample rate.

    Examples
    --------
    >>> import math, tempfile, os
    >>> n = 1e-3 * math.pi / 180 / 60                    # 0.001 deg/sqrt(h) in rad/sqrt(s)
    >>> rows = "".join(f"{t},{n / math.sqrt(t)!r}\\n" for t in (1, 2, 4, 8, 16, 32))
    >>> with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as fh:
    ...     _ = fh.write("tau [s],adev [rad/s]\\n" + rows)
    >>> result = analyse_record(fh.name)
    >>> round(result.terms.angle_random_walk / n, 3)
    1.0
    >>> os.unlink(fh.name)
    """
    name = str(path)
    text = read_text(path, what="record", max_size=MAX_RECORD_SIZE)
    cols = _columns(text, name)
    if "tau" in cols and "adev" in cols:
        tau_unit, tau_text = cols["tau"]
        tau = _numbers(tau_text, name, "tau") * (units.parse(f"1 {tau_unit or 's'}", "s", field="tau")[0])
        adev_unit, adev_text = cols["adev"]
        adev = _numbers(adev_text, name, "adev") * _rate_factor(adev_unit, name, "adev")
        if sample_rate is not None:
            raise InputError("--sample-rate applies to raw rate samples, not to an Allan-deviation table",
                             source=name, field="sample_rate")
        clusters, record = _table_record(cols, tau, name)
        try:
            terms = fit_noise_terms(tau, adev, n_clusters=clusters, **record)
        except InputError as exc:
            raise exc.with_source(name) from None
        rate_hz = None
    elif "rate" in cols:
        rate_unit, rate_text = cols["rate"]
        rate = _numbers(rate_text, name, "rate") * _rate_factor(rate_unit, name, "rate")
        rate_hz = _sample_rate(cols, sample_rate, name)
        try:
            dev = allan_deviation(rate, rate_hz)
            terms = fit_noise_terms(dev.tau, dev.adev, n_clusters=dev.n_clusters, samples=rate.size,
                                    sample_rate=rate_hz)
        except InputError as exc:
            raise exc.with_source(name) from None
        tau, adev, clusters = dev.tau, dev.adev, dev.n_clusters
    else:
        raise InputError(f"expected columns 'tau [s]' and 'adev [UNIT]', or 'rate [UNIT]'; found "
                         f"{', '.join(cols)}", source=name)
    sources = sources_from_terms(terms, acts_on=acts_on, name_prefix=name_prefix, axis=axis)
    return AllanAnalysis(source=name, tau=tau, adev=adev, n_clusters=clusters, sample_rate=rate_hz,
                         terms=terms, sources=sources)


def _table_record(cols, tau: np.ndarray, name: str) -> tuple[np.ndarray | None, dict]:
    """The non-overlapping cluster counts of a table and its record (``samples``, ``sample_rate``) when
    they can be had (see the module docstring); ``(None, {})`` without a count column."""
    if "clusters" in cols and "differences" in cols:
        raise InputError("give 'clusters' (non-overlapping) or 'differences' (overlapping), not both", source=name,
                         field="clusters")
    if "differences" in cols:
        diffs = _numbers(cols["differences"][1], name, "differences")
        if tau.size < 2 or np.any(diffs < 1) or np.any(diffs != np.round(diffs)):
            raise InputError("expected whole counts >= 1 of overlapping differences, n - 2m + 1, at 2 or more tau",
                             source=name, field="differences")
        slope, intercept = np.polyfit(tau, diffs, 1)          # n − 2m + 1 = (n + 1) − (2/Δt) τ
        dt = -2.0 / slope if slope < 0 else math.nan
        n = int(round(intercept - 1.0))
        m = tau / dt if math.isfinite(dt) else np.full_like(tau, math.nan)
        if not (math.isfinite(dt) and n >= 5 and np.all(np.abs(m - np.round(m)) < 1e-6 * np.maximum(m, 1))
                and np.all(np.round(m) >= 1) and np.all(n - 2 * np.round(m) + 1 == diffs)):
            raise InputError("expected the overlapping difference counts n - 2m + 1 of one record of n samples "
                             "(tau = m/f_s), as allantools.oadev gives them; found counts that no record has",
                             source=name, field="differences")
        m = np.round(m)
        return np.floor(n / m), {"samples": n, "sample_rate": 1.0 / dt}
    if "clusters" not in cols:
        return None, {}
    clusters = _numbers(cols["clusters"][1], name, "clusters")
    m = tau / tau[0]
    n = int(round(float(np.max(clusters * m)))) if clusters.size else 0
    whole = np.all(np.abs(m - np.round(m)) < 1e-6 * m) and np.all(2 * np.round(m) <= n - 1)
    if not whole or n < 5 or not np.all(clusters >= 2):
        return clusters, {}                                   # no record to simulate: linearised SDs
    return clusters, {"samples": n, "sample_rate": 1.0 / float(tau[0])}


def _sample_rate(cols, given: float | None, name: str) -> float:
    if "time" in cols:
        if given is not None:
            raise InputError("give the sample rate by --sample-rate or by a 'time [s]' column, not both",
                             source=name, field="sample_rate")
        t_unit, t_text = cols["time"]
        t = _numbers(t_text, name, "time") * units.parse(f"1 {t_unit or 's'}", "s", field="time")[0]
        step = np.diff(t)
        if t.size < 2 or not np.all(step > 0):
            raise InputError("expected strictly increasing times", source=name, field="time")
        dt = float(np.median(step))
        if np.max(np.abs(step - dt)) > 1e-6 * dt:
            raise InputError(f"expected evenly spaced samples, found steps from {step.min():g} to {step.max():g} s",
                             source=name, field="time")
        return 1.0 / dt
    if given is None:
        raise InputError("raw rate samples need --sample-rate or a 'time [s]' column", source=name,
                         field="sample_rate")
    if not (math.isfinite(given) and 0 < given <= 1e6):
        raise InputError(f"expected a sample rate from more than 0 to 1e6 Hz, found {given!r}", source=name,
                         field="sample_rate")
    return float(given)
