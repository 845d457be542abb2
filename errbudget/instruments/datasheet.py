"""Model-file error sources from fitted gyro noise terms (a datasheet's numbers).

:func:`sources_from_terms` turns the IEEE Std 952 terms of
:func:`errbudget.instruments.allan.fit_noise_terms` into ready-to-paste
``[[sources]]`` entries, with values written in the display units of a gyro
datasheet (deg/√h, deg/h, deg/h/√h) and the SI numbers beside them.
"""

from __future__ import annotations

from .. import units
from ..errors import InputError
from .allan import GM_PEAK_TAU_RATIO, GM_SIGMA_PER_B, NoiseTerms

#: Channels whose unit is a rate (rad/s); the display units below assume one.
RATE_CHANNELS = ("float_torque", "float_torque_inertial")


def _fmt(x: float, digits: int) -> str:
    return f"{x:.{digits}g}"


def sources_from_terms(terms: NoiseTerms, *, acts_on: str = "float_torque", name_prefix: str = "gyro",
                       axis: str | None = None, significant_digits: int = 4) -> list[dict]:
    """Model-file ``[[sources]]`` entries for fitted noise terms.

    =====================  ============  =====================================================
    term                   kind          value (display unit)
    =====================  ============  =====================================================
    angle random walk N    white         N, deg/√h: the root PSD (the report's quality figure Q)
    bias instability B     gauss_markov  σ = 1.0760 B, deg/h, and correlation_time τ_c, s
    rate random walk K     random_walk   K, deg/h/√h
    =====================  ============  =====================================================

    A flicker (1/f) bias instability has no finite-state model; it is replaced by
    the first-order Gauss–Markov process whose Allan-deviation peak sits on the
    flat minimum of the fitted curve, at τ_flat (:attr:`NoiseTerms.tau_flat`) with
    the height √(2 ln2/π) B = 0.66428 B. The Gauss–Markov Allan deviation (see
    :func:`gauss_markov_allan_variance`) peaks at τ = 1.89262 τ_c with 0.617364 σ,
    hence

        τ_c = τ_flat / 1.89262,   σ = (0.664282 / 0.617364) B = 1.07600 B.

    Terms that fitted to zero give no entry; a rate ramp has no model-file kind
    and gives none either (it is deterministic: add it by hand if needed).

    Parameters
    ----------
    terms : NoiseTerms
        The fit from :func:`fit_noise_terms`.
    acts_on : {"float_torque", "float_torque_inertial"}
        The rate channel the gyro drifts act on. ``"float_torque_inertial"``
        (type 1's two equatorial gyros, fixed in inertial space) writes
        ``axis = "xy"``: the same noise on both gyros, the only form in which a
        time-invariant model carries their white, random-walk and Gauss–Markov
        drift exactly for any correlation time (see docs/model-file.md).
    name_prefix : str
        Start of each source name, e.g. ``"gyro"`` → ``"gyro angle random walk"``.
    axis : {"x", "y", "z"} or "xy", optional
        The axis key for three-axis models; ``"xy"`` (the default) and only it
        with ``"float_torque_inertial"``.
    significant_digits : int
        Digits written in the value strings (1–17).

    Returns
    -------
    list of dict
        One dict per source with the model-file keys (``name``, ``acts_on``,
        [``axis``], ``kind``, ``value`` [, ``correlation_time``]) as strings, and
        ``si``: a dict of the SI numbers (``value``, ``unit``, and
        ``correlation_time`` in s for the Gauss–Markov entry).

    Raises
    ------
    InputError
        For a channel that is not a rate, a bad axis or digit count.
    """
    if not isinstance(terms, NoiseTerms):
        raise InputError(f"expected NoiseTerms, found {type(terms).__name__}", field="terms")
    if acts_on not in RATE_CHANNELS:
        raise InputError(f"expected a rate channel ({', '.join(RATE_CHANNELS)}), found {acts_on!r}",
                         field="acts_on")
    if acts_on == "float_torque_inertial":
        if axis not in (None, "xy"):
            raise InputError(f"expected 'xy' for float_torque_inertial (both equatorial gyros: the noise kinds of an "
                             f"inertially fixed gyro are exact only as the pair), found {axis!r}", field="axis")
        axis = "xy"
    elif axis is not None and axis not in ("x", "y", "z"):
        raise InputError(f"expected 'x', 'y' or 'z', found {axis!r}", field="axis")
    if not isinstance(significant_digits, int) or not 1 <= significant_digits <= 17:
        raise InputError(f"expected an integer from 1 to 17, found {significant_digits!r}",
                         field="significant_digits")
    if not isinstance(name_prefix, str):
        raise InputError(f"expected a string, found {name_prefix!r}", field="name_prefix")
    d = significant_digits
    head = {"acts_on": acts_on} | ({"axis": axis} if axis is not None else {})

    def entry(term, kind, value_text, si, **extra):
        name = f"{name_prefix} {term}".strip()
        return {"name": name, **head, "kind": kind, "value": value_text, **extra, "si": si}

    out = []
    n = terms.angle_random_walk
    if n > 0:
        out.append(entry("angle random walk", "white", f"{_fmt(n * units.factor('rad/s**0.5', 'deg/h**0.5'), d)} deg/sqrt(h)",
                         {"value": n, "unit": "rad/s**0.5"}))
    b = terms.bias_instability
    if b > 0:
        sigma = GM_SIGMA_PER_B * b                      # σ_GM · 0.617364 = 0.664282 · B
        tau_c = terms.tau_flat / GM_PEAK_TAU_RATIO      # the GM peak at τ_flat
        out.append(entry("bias instability", "gauss_markov", f"{_fmt(sigma * units.factor('rad/s', 'deg/h'), d)} deg/h",
                         {"value": sigma, "unit": "rad/s", "correlation_time": tau_c},
                         correlation_time=f"{_fmt(tau_c, d)} s"))
    k = terms.rate_random_walk
    if k > 0:
        out.append(entry("rate random walk", "random_walk", f"{_fmt(k * units.factor('rad/s**1.5', 'deg/h**1.5'), d)} deg/h/sqrt(h)",
                         {"value": k, "unit": "rad/s**1.5"}))
    return out
