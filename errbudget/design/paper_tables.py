"""The numeric tables of the report, regenerated from the engine.

Each function returns a :class:`ReportTable`: the rows as computed, the
report's printed value beside each computed one with their ratio, the
constants used (the report uses g = 9.8 m/s² in section 1 and g = 10 m/s² in
section 4), how each number was obtained, and notes where the exact model and
the report differ.

==========  ================================================  ===================================
table       what                                              how it is computed here
==========  ================================================  ===================================
1.1         height-variation bound 3 Δr/r · v/√(rg)           closed form (eq. 1.17, reference 3):
                                                              **not** from the engine, which
                                                              assumes constant height (3.1, 2)
1.2         Schuler-tuning displacement h vs radius of        model algebra: J_P = m K² and the
            gyration K                                        tuning condition J_P = m r h (1.16)
4.21        peak error of a velocity step v0 with mistuning   engine: the velocity-step response,
            δ                                                 J_P kept, max over 0..2 h
Example 2   cut-off frequency ω_o = 1/T and the equivalent    engine: ``tuning.lag`` = T, peak
            mistuning δ = ω_s T                               error / (v0/√(Rg))
4.22        unbalance m h, torque capacity T = m h a_max,     T: eq. 4.26 (algebra); M0: engine,
            allowed pendulum friction M0                      the pendulum-torque response
==========  ================================================  ===================================

Printed precision
-----------------
A printed value such as ``2.5e-5`` or ``0.16`` is taken to be exact to half a
unit of its last significant digit; trailing zeros of an integer are not
significant (``100`` means 1e2 to one digit, as the report rounds). A computed
value *agrees* when it lies within that half unit of the printed one.

References
----------
K. J. Åström, *Inertial Navigation Systems with Three Single Axis Gyros and a
Physical Pendulum*, TTN report 600203, KTH, 1960: tables 1.1, 1.2, 4.21, 4.22
and the table of Example 2 in section 4.21.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from decimal import Decimal

from ..errors import InputError
from ..model.modelfile import load, shipped_models
from ..model.parameters import Earth, Model, Pendulum, Source
from ..plant.singleaxis import schuler_poles
from .metrics import peak, window_mean

#: The report's radius of the Earth, m (1.12, 1.14, 4.21).
R_EARTH = 6.4e6
#: g of section 1 (1.12, Table 1.1), m/s².
G_SECTION1 = 9.8
#: g of section 4 (Table 4.21), m/s².
G_SECTION4 = 10.0
#: Window of the peak searches (the mission window; more than one Schuler period), s.
WINDOW = (0.0, 7200.0)
#: 1 arcsec in rad (the report rounds it to 5e-6 rad, 1.14).
ARCSEC = math.pi / 648000.0
#: 1 N m in dyn cm.
NM_TO_DYNCM = 1e7

#: Cells where the exact model and the printed table disagree beyond rounding:
#: (table id, row label, quantity) -> explanation. None found so far; the test
#: asserts every other compared cell agrees.
KNOWN_ERRATA: dict[tuple[str, str, str], str] = {}


def printed_precision(text: str) -> float:
    """Half a unit of the last significant digit of a printed number.

    Examples
    --------
    >>> printed_precision("2.5e-5"), printed_precision("0.002"), printed_precision("100")
    (5e-07, 0.0005, 50.0)
    """
    d = Decimal(text.strip())
    sign, digits, exponent = d.as_tuple()
    if exponent >= 0:
        # an integer such as 5000: trailing zeros are not significant
        stripped = text.strip().lstrip("+-")
        mantissa = stripped.split("e")[0].split("E")[0]
        zeros = len(mantissa) - len(mantissa.rstrip("0")) if mantissa.rstrip("0") else 0
        exponent = exponent + zeros
    return float(Decimal(5) * Decimal(10) ** (exponent - 1))


@dataclass(frozen=True)
class Comparison:
    """One computed cell beside the report's printed value.

    Attributes
    ----------
    row : str
        Row label, e.g. ``"delta=1e-3, v0=400 m/s"``.
    quantity : str
        Column name without unit.
    unit : str
        Unit of ``computed`` and ``printed``.
    computed, printed : float
        Values in ``unit``.
    printed_text : str
        The printed value as printed (in ``unit`` unless ``printed_as`` says otherwise).
    tolerance : float
        Half a unit of the printed value's last digit, in ``unit``.
    """

    row: str
    quantity: str
    unit: str
    computed: float
    printed: float
    printed_text: str
    tolerance: float

    @property
    def ratio(self) -> float:
        """computed / printed."""
        return self.computed / self.printed

    @property
    def agrees(self) -> bool:
        """Whether the computed value rounds to the printed one."""
        return abs(self.computed - self.printed) <= self.tolerance * (1 + 1e-9)


@dataclass(frozen=True)
class ReportTable:
    """A report table regenerated.

    Attributes
    ----------
    id : str
        The report's number: ``"1.1"``, ``"1.2"``, ``"4.21"``, ``"example-2"``, ``"4.22"``.
    title : str
    method : str
        How the numbers were obtained (engine, model algebra, or closed form).
    constants : tuple of (str, float, str)
        ``(name, value, unit)`` of the constants used (g, r …).
    rows : tuple of dict
        Column header (``snake_case [unit]``) -> value, in column order.
    comparisons : tuple of Comparison
    notes : tuple of str
        Printed under the Markdown table.
    meta_columns : tuple of str
        Columns only in the CSV (constants, method, auxiliary values).
    """

    id: str
    title: str
    method: str
    constants: tuple[tuple[str, float, str], ...]
    rows: tuple[dict, ...]
    comparisons: tuple[Comparison, ...] = ()
    notes: tuple[str, ...] = ()
    meta_columns: tuple[str, ...] = field(default=())

    @property
    def slug(self) -> str:
        """File stem: ``table_1_1``, ``table_example_2``."""
        return "table_" + self.id.replace(".", "_").replace("-", "_")

    @property
    def disagreements(self) -> tuple[Comparison, ...]:
        """Compared cells that do not round to the printed value."""
        return tuple(c for c in self.comparisons if not c.agrees)

    def frame(self, *, with_meta: bool = True):
        """The rows as a :class:`pandas.DataFrame` (constant columns dropped unless ``with_meta``)."""
        import pandas as pd

        frame = pd.DataFrame(list(self.rows))
        if not with_meta:
            frame = frame.drop(columns=[c for c in self.meta_columns if c in frame.columns])
        return frame


class _Rows:
    """Builds rows and records comparisons."""

    def __init__(self, table_id: str, meta: dict):
        self.table_id = table_id
        self.meta = meta
        self.rows: list[dict] = []
        self.comparisons: list[Comparison] = []
        self.csv_only: list[str] = []   # per-row columns kept out of the Markdown

    def new(self, **cells) -> dict:
        row = dict(cells)
        self.rows.append(row)
        return row

    def compare(self, row: dict, label: str, quantity: str, unit: str, computed: float, printed_text: str,
                *, printed_scale: float = 1.0, tag: str = "") -> None:
        """Add ``quantity [unit]``, ``quantity_printed [unit]`` and ``quantity[_tag]_ratio [1]``.

        ``printed_scale`` converts the printed number to ``unit`` (e.g. Å -> m);
        ``tag`` tells apart the ratios of one quantity compared in two units.
        """
        printed = float(printed_text) * printed_scale
        tol = printed_precision(printed_text) * printed_scale
        row[f"{quantity} [{unit}]"] = computed
        row[f"{quantity}_printed [{unit}]"] = printed
        ratio = f"{quantity}_{tag}_ratio [1]" if tag else f"{quantity}_ratio [1]"
        if ratio in row:  # pragma: no cover - a programming error in a table definition
            raise ValueError(f"duplicate column {ratio!r}")
        row[ratio] = computed / printed
        self.comparisons.append(Comparison(label, quantity, unit, computed, printed, printed_text, tol))

    def finish(self) -> tuple[tuple[dict, ...], tuple[Comparison, ...], tuple[str, ...]]:
        for row in self.rows:
            row.update(self.meta)
        return tuple(self.rows), tuple(self.comparisons), tuple(self.meta) + tuple(self.csv_only)


def base_model() -> Model:
    """The shipped type-1 paper model, the starting point of the engine tables."""

    return load(shipped_models()["type1-paper"])


def _engine_model(base: Model, *, gravity: float, mistuning: float = 0.0, lag: float = 0.0,
                  unbalance: float | None = None, source: Source) -> Model:
    pend = base.pendulum if unbalance is None else replace(base.pendulum, unbalance=unbalance)
    return replace(base, earth=replace(base.earth, gravity=gravity, radius=R_EARTH),
                   tuning=replace(base.tuning, mistuning=mistuning, lag=lag), pendulum=pend,
                   sources=(source,))


def _disagreement_notes(comparisons) -> list[str]:
    notes = []
    for c in comparisons:
        if not c.agrees:
            notes.append(f"Beyond rounding: {c.row}, {c.quantity}: computed {c.computed:.4g} {c.unit}, "
                         f"printed {c.printed_text} (ratio {c.ratio:.4f}).")
    return notes


def table_1_1() -> ReportTable:
    """Table 1.1: bound on the vertical error of a height variation Δr at speed v, |ψ| < 3 Δr/r · v/√(rg).

    A closed form (eq. 1.17, derived in the report's reference 3), not computed
    by the engine: the single-axis model assumes constant height.
    """
    r, g = R_EARTH, G_SECTION1
    printed = {  # delta_r -> (v=20: rad, arcsec), (v=400: rad, arcsec)
        10.0: (("1.2e-8", "0.002"), ("2.4e-7", "0.05")),
        1e2: (("1.2e-7", "0.02"), ("2.4e-6", "0.5")),
        1e3: (("1.2e-6", "0.2"), ("2.4e-5", "5")),
        1e4: (("1.2e-5", "2"), ("2.4e-4", "50")),
        1e5: (("1.2e-4", "20"), ("2.4e-3", "500")),
    }
    b = _Rows("1.1", {"g [m/s^2]": g, "r [m]": r, "method": "closed form eq. 1.17 (not the engine)"})
    for dr, per_v in printed.items():
        for v, (p_rad, p_sec) in zip((20.0, 400.0), per_v):
            bound = 3.0 * dr / r * v / math.sqrt(r * g)          # |psi| < 3 (dr/r) v / sqrt(r g)   (1.17)
            label = f"delta_r={dr:g} m, v={v:g} m/s"
            row = b.new(**{"delta_r [m]": dr, "v [m/s]": v})
            b.compare(row, label, "psi_bound", "rad", bound, p_rad, tag="rad")
            b.compare(row, label, "psi_bound", "arcsec", bound / ARCSEC, p_sec, tag="arcsec")
    rows, comps, meta = b.finish()
    notes = [
        "Closed form (eq. 1.17, from the report's reference 3), computed as printed; the single-axis engine "
        "assumes constant height (assumption 2 of 3.1) and cannot compute this bound.",
        "The report's arcsec column uses 1\" ~ 5e-6 rad (exact 4.848e-6 rad), so it runs about 3 % below its "
        "rad column; every cell still rounds to the printed digit.",
        *_disagreement_notes(comps),
    ]
    return ReportTable("1.1", "Vertical-indication error bound from height variations, perfect Schuler tuning",
                       "closed form eq. 1.17 (reference 3), not the engine", (("g", g, "m/s^2"), ("r", r, "m")),
                       rows, comps, tuple(notes), meta)


def table_1_2() -> ReportTable:
    """Table 1.2: the displacement h that Schuler-tunes a bare pendulum of radius of gyration K.

    Model algebra: with J_P = m K² the tuning condition J_P = m r h (1.16) gives
    h = K²/r, independent of the mass and of g.
    """

    r = R_EARTH
    mass = 1.0  # kg; h does not depend on it
    scale = {"Å": 1e-10, "µm": 1e-6, "mm": 1e-3, "m": 1.0}
    printed = [(1e-2, "0.16", "Å"), (1e-1, "16", "Å"), (1.0, "0.16", "µm"), (10.0, "16", "µm"),
               (1e2, "1.6", "mm"), (1e3, "0.16", "m"), (1e4, "16", "m")]
    b = _Rows("1.2", {"r [m]": r, "method": "model algebra: J_P = m K^2 = m r h (eq. 1.16)"})
    earth = Earth(radius=r)
    for k, text, unit in printed:
        pend = Pendulum(moment_of_inertia=mass * k**2)                 # J_P = m K^2
        h = pend.moment_of_inertia / (mass * earth.radius)            # J_P = m r h   (1.16)
        row = b.new(**{"radius_of_gyration [m]": k})
        b.compare(row, f"K={k:g} m", "h", "m", h, text, printed_scale=scale[unit])
        row["printed_as"] = f"{text} {unit}"
    rows, comps, meta = b.finish()
    notes = [
        "Model algebra, not a simulation: a bare pendulum (A = 0) is Schuler-tuned when J_P = m r h (1.16); with "
        "J_P = m K^2, h = K^2 / r. No g enters.",
        "The report writes µ for micrometre.",
        "Check of the text of 1.14: h = 1 cm needs K = sqrt(r h) = 253 m (\"of the order of 250 m\").",
        *_disagreement_notes(comps),
    ]
    return ReportTable("1.2", "Schuler-tuning displacement h against the radius of gyration K",
                       "model algebra (tuning condition 1.16)", (("r", r, "m"),), rows, comps, tuple(notes), meta)


def _velocity_step(value: float) -> Source:
    return Source(name="velocity step", acts_on="velocity_step", kind="deterministic", value=value, unit="m/s")


def table_4_21(base: Model | None = None) -> ReportTable:
    """Table 4.21: maximum navigation error ε10 of a velocity step v0 with mistuning δ.

    Engine: the model's velocity-step response with A = (m r h − J_P)(1 − δ),
    J_P kept, its maximum over the mission window 0..2 h; g = 10 m/s², r = 6.4e6 m.
    """

    base = base_model() if base is None else base
    g = G_SECTION4
    printed = {1e-2: (("2.5e-5", "5"), ("5e-4", "100")), 1e-3: (("2.5e-6", "0.5"), ("5e-5", "10")),
               1e-4: (("2.5e-7", "0.05"), ("5e-6", "1")), 1e-5: (("2.5e-8", "0.005"), ("5e-7", "0.1"))}
    b = _Rows("4.21", {"g [m/s^2]": g, "r [m]": R_EARTH,
                       "method": "engine: velocity-step response, max over 0..2 h"})
    worst = 0.0
    for delta, per_v in printed.items():
        for v0, (p_rad, p_sec) in zip((20.0, 400.0), per_v):
            model = _engine_model(base, gravity=g, mistuning=delta, source=_velocity_step(v0))
            pk = peak(model, "nav_error", *WINDOW)
            label = f"delta={delta:g}, v0={v0:g} m/s"
            row = b.new(**{"mistuning [1]": delta, "v0 [m/s]": v0})
            b.compare(row, label, "eps10", "rad", pk.value, p_rad, tag="rad")
            b.compare(row, label, "eps10", "arcsec", pk.value / ARCSEC, p_sec, tag="arcsec")
            row["t_peak [s]"] = pk.time
            shortcut = delta * v0 / math.sqrt(R_EARTH * g)              # eps10 = delta v0 / sqrt(R g)   (4.22)
            row["eps10_eq_4_22 [rad]"] = shortcut
            worst = max(worst, pk.value / shortcut)
    b.csv_only.append("eps10_eq_4_22 [rad]")
    rows, comps, meta = b.finish()
    gamma = base.pendulum.moment_of_inertia / (base.pendulum.unbalance * R_EARTH)
    notes = [
        f"Engine: model type1-paper with g = {g:g} m/s^2 (the report's value for this table), r = {R_EARTH:g} m, "
        f"m h = {base.pendulum.unbalance:g} kg m, J_P = {base.pendulum.moment_of_inertia:g} kg m^2 kept, only the "
        "velocity step as source; maximum of the response over 0..2 h (5 s grid, then refined).",
        "Exactly, eps10 = delta K v0 / (r sqrt(m g h (m r h - delta K))) with K = m r h - J_P, i.e. the report's "
        f"delta v0 / sqrt(R g) times (1 - gamma)/sqrt(1 - delta (1 - gamma)), gamma = J_P/(m r h) = {gamma:.3g}: "
        f"at most {worst:.5f} (delta = 1e-2), within the printed digits.",
        "The arcsec column uses 1\" ~ 5e-6 rad (exact 4.848e-6 rad): 2.5e-5 rad is 5.16\", printed 5\".",
        "The response is undamped, ~ delta v0/sqrt(R g) sin(omega t): |eps| reaches the same maximum every half "
        "period; t_peak is the first, pi/(2 omega) = 1250 s for delta = 1e-2 and 1257 s for small delta (the "
        "report: ~1250 s).",
        *_disagreement_notes(comps),
    ]
    return ReportTable("4.21", "Maximum navigation error eps10 from mistuning delta and a velocity step v0",
                       "engine (velocity-step response, J_P kept)", (("g", g, "m/s^2"), ("r", R_EARTH, "m")),
                       rows, comps, tuple(notes), meta)


def table_example_2(base: Model | None = None, *, v0: float = 20.0) -> ReportTable:
    """The table of Example 2 (4.21): cut-off frequency ω_o = 1/T and the equivalent mistuning δ = ω_s T.

    Engine: ``tuning.lag`` = T (A = (m r h − J_P)/(1 + pT)), mistuning 0, the
    peak velocity-step error over 0..2 h divided by v0/√(Rg); g = 10 m/s² (for
    which ω_s = 1/800 s⁻¹ exactly, as the example takes it).
    """

    base = base_model() if base is None else base
    g = G_SECTION4
    omega_s = math.sqrt(g / R_EARTH)
    printed = [(0.125, "0.02", "1e-2"), (1.25, "0.2", "1e-3"), (12.5, "2", "1e-4"), (125.0, "20", "1e-5")]
    b = _Rows("example-2", {"g [m/s^2]": g, "r [m]": R_EARTH, "v0 [m/s]": v0,
                            "method": "engine: tuning.lag = T, peak velocity-step error / (v0/sqrt(R g))"})
    for omega_o, p_hz, p_delta in printed:
        lag = 1.0 / omega_o
        model = _engine_model(base, gravity=g, lag=lag, source=_velocity_step(v0))
        pk = peak(model, "nav_error", *WINDOW)
        delta_equiv = pk.value / (v0 / math.sqrt(R_EARTH * g))         # delta = eps10 / (v0 / sqrt(R g))
        label = f"omega_o={omega_o:g} rad/s"
        row = b.new(**{"omega_o [rad/s]": omega_o, "lag [s]": lag})
        b.compare(row, label, "f_o", "Hz", omega_o / (2 * math.pi), p_hz)
        b.compare(row, label, "delta_equivalent", "1", delta_equiv, p_delta)
        row["delta_omega_s_t [1]"] = omega_s * lag                     # delta = omega_s T   (4.23)
        row["eps10 [rad]"] = pk.value                                   # eps10 ~ v0 T / r   (4.23)
        row["eps10_v0_t_over_r [rad]"] = v0 * lag / R_EARTH
        row["t_peak [s]"] = pk.time
    b.csv_only.append("eps10_v0_t_over_r [rad]")
    rows, comps, meta = b.finish()
    notes = [
        f"Engine: model type1-paper with tuning.lag = T, mistuning 0, g = {g:g} m/s^2 (omega_s = 1/800 s^-1 "
        f"exactly; the example uses omega_s ~ 1/800), a velocity step of {v0:g} m/s (the ratio does not depend on "
        "it), J_P kept.",
        "The peak is reached within microseconds of the step (after the fast pole 1/(gamma T)) and then decays "
        "slowly: eps(t) ~ (v0 T/r)(exp(-omega_s^2 T t/2) cos(omega_s t) - exp(-t/(gamma T))) (Example 2).",
        "p/sec in the report is cycles per second (Hz): f_o = omega_o / (2 pi).",
        *_disagreement_notes(comps),
    ]
    return ReportTable("example-2", "Cut-off frequency omega_o = 1/T of the differentiation and the equivalent "
                       "mistuning delta = omega_s T (Example 2 of 4.21)", "engine (tuning.lag = T)",
                       (("g", g, "m/s^2"), ("r", R_EARTH, "m"), ("v0", v0, "m/s")), rows, comps, tuple(notes), meta)


def _oscillation_period(model: Model) -> float:

    poles = schuler_poles(model)
    imag = sorted(p.imag for p in poles if p.imag > 1e-12)
    return 2 * math.pi / imag[0]


def table_4_22(base: Model | None = None) -> ReportTable:
    """Table 4.22: unbalance m h, torque capacity T = m h a_max and allowed pendulum friction M0.

    T is eq. 4.26 (algebra). M0 is from the engine's pendulum-torque response:
    undamped, a constant torque M0 gives ε(t) = (M0/mgh)(1 − cos ω_s t), which
    oscillates between 0 and 2 M0/mgh. The report's "steady-state" error
    ε20 = M0/mgh (4.25) is its time average; the table uses it. The allowed M0
    for a limit on the peak is half as large and is shown beside it.
    """

    base = base_model() if base is None else base
    g = G_SECTION4
    unit_torque = 1.0 / NM_TO_DYNCM   # 1 dyn cm, N m
    printed = {1e-4: ("0.0005", "0.005", "0.05", "5"), 1e-3: ("0.005", "0.05", "0.5", "50"),
               1e-2: ("0.05", "0.5", "5", "500"), 1e-1: ("0.5", "5", "50", "5000"),
               1.0: ("5", "50", "500", "50000")}
    b = _Rows("4.22", {"g [m/s^2]": g, "r [m]": R_EARTH,
                       "method": "T: eq. 4.26; M0: engine, pendulum-torque response (mean and peak)"})
    source = Source(name="pendulum friction", acts_on="pendulum_torque", kind="deterministic", value=unit_torque,
                    unit="dyn*cm", unit_scale=unit_torque)
    for mh, (p_t5, p_t50, p_m1, p_m100) in printed.items():
        label = f"mh={mh:g} kg m"
        row = b.new(**{"unbalance [kg*m]": mh})
        b.compare(row, label, "torque_capacity_a5", "N*m", mh * 5.0, p_t5)        # T = m h a_max   (4.26)
        b.compare(row, label, "torque_capacity_a50", "N*m", mh * 50.0, p_t50)
        model = _engine_model(base, gravity=g, unbalance=mh, source=source)
        period = _oscillation_period(model)
        mean = window_mean(model, "nav_error", 0.0, period)    # rad per dyn cm, time average over a period
        top = peak(model, "nav_error", *WINDOW).value          # rad per dyn cm, maximum
        for eps_arcsec, p_m, tag in ((1.0, p_m1, "1arcsec"), (100.0, p_m100, "100arcsec")):
            eps = eps_arcsec * ARCSEC
            b.compare(row, label, f"friction_{tag}", "dyn*cm", eps / mean, p_m)      # M0 = eps20 / (eps per dyn cm)
            row[f"friction_{tag}_peak [dyn*cm]"] = eps / top
        row["response_mean_per_torque [rad/(N*m)]"] = mean / unit_torque
        row["response_peak_per_torque [rad/(N*m)]"] = top / unit_torque
    b.csv_only += ["response_mean_per_torque [rad/(N*m)]", "response_peak_per_torque [rad/(N*m)]"]
    rows, comps, meta = b.finish()
    notes = [
        f"Engine: model type1-paper with perfect tuning, g = {g:g} m/s^2 (the report does not say; 9.8 gives "
        "2 % less friction, the same printed digits), m h varied, J_P kept, a constant pendulum friction torque.",
        "The undamped response to a constant torque M0 oscillates between 0 and 2 M0/(m g h). The printed M0 "
        "columns use the report's 'steady-state' eps20 = M0/(m g h) (4.25), which is the time average of the "
        "response over a Schuler period (computed here from the engine); a limit on the peak error allows half "
        "that friction (the _peak columns).",
        "The report converts 1\" ~ 5e-6 rad; with the exact 4.848e-6 rad the friction is 3 % lower, within the "
        "printed digit.",
        "Text of 4.22: an unbalance of 0.2 kg m (1 N m at 5 m/s^2) and \"second of an arc accuracy\" would by the "
        f"table's own rule allow M0 = {ARCSEC * 0.2 * g * NM_TO_DYNCM:.0f} dyn cm, not the printed \"less than "
        "50 dyn cm\" (that is the m h = 0.1 row, or the peak criterion at 0.2 kg m: "
        f"{ARCSEC * 0.2 * g * NM_TO_DYNCM / 2:.1f} dyn cm). See docs/errata.md.",
        *_disagreement_notes(comps),
    ]
    return ReportTable("4.22", "Unbalance m h, torque capacity T and allowed pendulum friction M0",
                       "T: eq. 4.26 (algebra); M0: engine (pendulum-torque response)",
                       (("g", g, "m/s^2"), ("r", R_EARTH, "m")), rows, comps, tuple(notes), meta)


#: Every table, in report order: id -> function.
TABLES = {"1.1": table_1_1, "1.2": table_1_2, "4.21": table_4_21, "example-2": table_example_2, "4.22": table_4_22}


def report_tables(ids=None) -> tuple[ReportTable, ...]:
    """The report's tables (all, or those whose ids are given), regenerated.

    Raises
    ------
    InputError
        For an unknown table id.
    """

    ids = list(TABLES) if not ids else list(ids)
    out = []
    base = None
    for i in ids:
        if i not in TABLES:
            raise InputError(f"unknown table {i!r}; expected one of {', '.join(TABLES)}", field="table")
        fn = TABLES[i]
        if i in ("4.21", "example-2", "4.22"):
            base = base_model() if base is None else base
            out.append(fn(base))
        else:
            out.append(fn())
    return tuple(out)
