"""Alignment results as Markdown, CSV or JSON text (display units live here)."""

from __future__ import annotations

import json
import math

import numpy as np

from ..alignment import STATE_NAMES, AlignmentResult, missing_values
from ..units import convert
from .writers import csv_text

ARCSEC = convert(1.0, "rad", "arcsec")   # display unit, from the one units module
NAMES = ("tilt_x", "tilt_y", "azimuth")


def _f(x: float, unit: float = ARCSEC) -> str:
    return "n/a" if not math.isfinite(x) else f"{x * unit:.4g}"


def render_alignment(result, fmt: str) -> str:
    """``fmt`` is ``md``, ``csv`` or ``json``; see :func:`alignment_json`."""
    if fmt == "json":
        return json.dumps(alignment_json(result), indent=1, allow_nan=False) + "\n"
    k, c = result.kalman, result.classical
    if fmt == "csv":
        columns = [("time [s]", [float(t) for t in k.times_s])]
        for label, std in (("kalman", k.std_rad), ("classical", c.std_rad)):
            columns += [(f"{label}_{name}_sd [rad]", [float(v) for v in std[:, j]]) for j, name in enumerate(NAMES)]
        return csv_text(columns)
    if fmt != "md":
        raise ValueError(f"render_alignment: expected fmt md, csv or json, found {fmt!r}")
    cfg = result.config
    why = missing_values(result)
    settling = why.get("settling") or f"{_f(c.settling_time_s, 1.0)} s"
    reached = "none" if "kalman_time" in why else f"{_f(result.kalman_time_to_classical_limit_s, 1.0)} s"
    if "speedup" in why:
        speedup = f"no speed-up over the classical loop: {why['speedup'].removeprefix('none: ')}"
    else:
        speedup = f"speed-up over the classical loop: {_f(result.speedup, 1.0)}x"
    out = [f"# Alignment ({result.method})", "",
           f"duration {cfg.duration:g} s, pick-off every {cfg.measurement_interval:g} s, "
           + (f"S_z = {cfg.gyrocompass_coupling:g} (z drive, type 2)" if c.drive == "z" else
            f"S_p = {cfg.gyrocompass_coupling:g} (polar-axis drive, type 1; S_z = S_p |sin L| = {c.effective_coupling:.4g})")
           + f", tau = {cfg.damping_time_constant:g} s, couplings {c.couplings}", "",
           "## Classical gyrocompass loop (report 5.5)", "", f"- {c.stability}",
           "", "| pole [1/s] | time constant [s] |", "|---|---|"]
    for p, tc in zip(c.poles, c.time_constants):
        out.append(f"| {p.real:+.6g} {p.imag:+.6g}j | {tc:.6g} |")
    out += ["", "Report's determinant (cubic) poles: "
            + ", ".join(f"{p.real:+.4g}{p.imag:+.4g}j" for p in c.report_poles), ""]
    if c.responses:
        out += [f"| source | steady tilt_x [arcsec] | steady tilt_y [arcsec] | steady azimuth [arcsec] | "
                f"SD at {cfg.duration:g} s: tilt_x | tilt_y | azimuth [arcsec] |", "|---|---|---|---|---|---|---|"]
        for r in c.responses:
            out.append(f"| {r.name} | " + " | ".join(_f(v) for v in r.steady_rad + r.sd_at_duration_rad) + " |")
        out.append("| **bias-limited SD** | " + " | ".join(_f(v) for v in c.steady_sd_rad) + " | | | |")
        out += ["", f"- azimuth error per m/s northward: {_f(c.azimuth_per_north_velocity)} arcsec/(m/s)",
                f"- settling (azimuth SD within 10 % of its limit): {settling}"]
    out += ["", "## Kalman fine alignment", "", "| time [s] | tilt_x SD [arcsec] | tilt_y SD [arcsec] | "
            "azimuth SD [arcsec] |", "|---|---|---|---|"]
    n = len(k.times_s)
    for i in sorted({0, n // 8, n // 4, n // 2, n - 1}):
        out.append(f"| {k.times_s[i]:g} | " + " | ".join(_f(v) for v in k.std_rad[i]) + " |")
    out += ["", "| | tilt_x | tilt_y | azimuth |", "|---|---|---|---|",
            "| bias limit [arcsec] | " + " | ".join(_f(v) for v in k.limit_sd_rad) + " |",
            "| classical steady [arcsec] | " + " | ".join(_f(v) for v in c.steady_sd_rad) + " |", "",
            f"- Kalman reaches the classical azimuth limit (+10 %) at {reached}; {speedup}"]
    if result.simulation is not None:
        s = result.simulation
        err = s.truth[-1, :3] - s.estimate[-1, :3]
        sd = [math.sqrt(s.covariance[-1, i, i]) for i in range(3)]
        out += ["", "### Simulated run (seeded, noisy pick-off samples)", "",
                "| | tilt_x | tilt_y | azimuth |", "|---|---|---|---|",
                "| truth [arcsec] | " + " | ".join(_f(v) for v in s.truth[-1, :3]) + " |",
                "| estimate [arcsec] | " + " | ".join(_f(v) for v in s.estimate[-1, :3]) + " |",
                "| error / SD | " + " | ".join(f"{e / d:+.3g}" for e, d in zip(err, sd)) + " |"]
    if result.coarse is not None:
        sd = [math.sqrt(result.coarse.covariance[i, i]) for i in range(3)]
        out += ["", "## Coarse alignment (gtsam)", "",
                "predicted SD [arcsec]: " + ", ".join(f"{nm} {_f(v)}" for nm, v in zip(NAMES, sd))]
    return "\n".join(out) + "\n"


def _num(x: float):
    return None if not math.isfinite(x) else float(x)


def alignment_json(result: AlignmentResult) -> dict:
    """The JSON document of ``errbudget align --format json``.

    Keys: ``times_s``, ``std_rad`` {tilt_x, tilt_y, azimuth} (Kalman SD at each
    time), ``gyrocompass`` {poles_per_s [[re, im] …], stable, …}, and more.
    """
    k, c = result.kalman, result.classical
    doc = {
        "times_s": [float(t) for t in k.times_s],
        "std_rad": {name: [float(v) for v in k.std_rad[:, i]] for i, name in enumerate(STATE_NAMES)},
        "gyrocompass": {
            "poles_per_s": [[float(p.real), float(p.imag)] for p in c.poles],
            "stable": bool(c.stable),
            "stability": c.stability,
            "couplings": c.couplings,
            "drive": c.drive,
            "effective_coupling": float(c.effective_coupling),
            "report_poles_per_s": [[float(p.real), float(p.imag)] for p in c.report_poles],
            "steady_sd_rad": {n: _num(v) for n, v in zip(STATE_NAMES, c.steady_sd_rad)},
            "settling_time_s": _num(c.settling_time_s),
            "azimuth_per_north_velocity_rad_per_m_s": _num(c.azimuth_per_north_velocity),
            "std_rad": {n: [float(v) for v in c.std_rad[:, i]] for i, n in enumerate(STATE_NAMES)},
            "times_s": [float(t) for t in c.times_s],
            "sources": [{"name": r.name, "channel": r.channel,
                         "steady_rad": dict(zip(STATE_NAMES, map(float, r.steady_rad))),
                         "sd_at_duration_rad": dict(zip(STATE_NAMES, map(_num, r.sd_at_duration_rad)))}
                        for r in c.responses],
        },
        "kalman": {
            "final_covariance_rad2": k.final_covariance.tolist(),
            "bias_limit_sd_rad": dict(zip(STATE_NAMES, map(float, k.limit_sd_rad))),
            "states": list(k.states),
            "time_to_classical_limit_s": _num(result.kalman_time_to_classical_limit_s),
            "speedup_vs_classical": _num(result.speedup),
        },
    }
    if result.simulation is not None:
        s = result.simulation
        doc["simulation"] = {
            "times_s": [float(t) for t in s.times_s],
            "truth_rad": {n: [float(v) for v in s.truth[:, i]] for i, n in enumerate(STATE_NAMES)},
            "estimate_rad": {n: [float(v) for v in s.estimate[:, i]] for i, n in enumerate(STATE_NAMES)},
            "final_error_over_sd": {n: float((s.truth[-1, i] - s.estimate[-1, i]) / math.sqrt(s.covariance[-1, i, i]))
                                    for i, n in enumerate(STATE_NAMES)},
        }
    if result.coarse is not None:
        doc["coarse"] = {"covariance_rad2": result.coarse.covariance.tolist(),
                         "std_rad": dict(zip(STATE_NAMES, map(float, np.sqrt(np.diag(result.coarse.covariance)))))}
    return doc
