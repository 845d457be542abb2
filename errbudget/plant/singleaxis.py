"""The single-axis error models of both mechanisations (report sections 3–4).

Notation (report section 3): ``m h`` unbalance, ``J_P`` pendulum inertia about
the pivot, ``r`` radius, ``g`` gravity, ``K = m r h - J_P`` the synthesised
inertia of perfect Schuler tuning (eq. 1.25), ``p`` the Laplace variable. The
synthesised inertia actually realised is

.. math::  A(p) = \\frac{K (1 - \\delta)}{1 + pT}\\, S(p)

with mistuning ``delta`` (Example 1 of 4.21), differentiator lag ``T``
(Example 2) and, for type 2 with the spring-restrained float of scheme (i),
``S(p) = k / (aJ p^2 + c p + k)`` with the tuned spring ``k = H^2 / K``; ``S = 1``
for type 1 and for schemes (ii)/(iii), which satisfy the tuning condition 3.34
identically. With :math:`D(p) = (J_P + A(p)) p^2 + m g h` the navigation error
ε (rad) is, exactly — ``J_P`` is kept everywhere:

=================  ===========================================================  ========
channel            transfer function to ε                                       input
=================  ===========================================================  ========
velocity_step      :math:`p\\,(K - A)/(r D)` (eq. 4.21, input a velocity step)   m/s
pendulum_torque    :math:`1/D` (eq. 4.24)                                        N m
float_torque (1)   :math:`\\frac{J_P p^2 + mgh}{D}\\,T_p(p)\\,\\frac1p` (eq. 3.27)  rad/s
gimbal_torque (1)  :math:`\\frac{J_P p^2 + mgh}{D}\\,\\frac{1}{bJ (p^2+2\\zeta\\beta p+\\beta^2)}` N m
resolver (1)       :math:`(J_P p^2 + mgh)/D` (from 3.23 and 3.26)                rad
float_torque (2)   :math:`\\frac{J_P p^2 + mgh}{D}\\,\\frac1p` (eq. 3.38)          rad/s
initial_tilt       :math:`(J_P + A) p^2 / D` (loop at rest on a tilt ψ₀)         rad
gyro_g_drift       :math:`v\\,p\\,G_{ft}(p)`: the float-torque path times p, times  rad s/m
                   the velocity step v of the manoeuvre (drift k v δ(t))
=================  ===========================================================  ========

``T_p(p) = (2ζβp + β²)/(p² + 2ζβp + β²)`` is the closed space-reference loop
Y0/(1+Y0) with ``Y0 = (2ζβp + β²)/p²`` (see docs/errata.md: the printed
``Y0 = (p² + 2ζβp + β²)/p`` is not dimensionless). Float torques enter as drift
rates ``m/H`` (rad/s). Signs are chosen so that a positive constant input gives
a positive low-frequency error; the report's own signs differ between 3.27 and
4.31, and no RMS depends on them.

Each channel is realised block by block (pendulum loop, platform loop,
integrator) and the blocks are connected in series, so that no realisation
mixes the 100 rad/s platform poles with the 1/800 rad/s Schuler pair in one
companion matrix.
"""

from __future__ import annotations


import numpy as np

from ..errors import ModelError
from ..memo import Memo
from ..model.parameters import Model
from .channels import ACTS_ON_UNITS, SINGLE_AXIS_CHANNELS
from .gsensitive import manoeuvre_velocity
from .lti import LinearPlant, from_transfer_function, series, stack, trim_leading_zeros, unstable_root

#: Channels each single-axis mechanisation has (from the one registry).
CHANNELS = SINGLE_AXIS_CHANNELS
OUTPUTS = ("nav_error",)


def tuning_polynomials(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the realised synthesised inertia A(p), kg m².

    Returns
    -------
    num, den : numpy.ndarray
        Coefficients, highest power first.
    """
    k_perfect = model.kmr
    tun = model.tuning
    lag = np.array([tun.lag, 1.0]) if tun.lag > 0 else np.array([1.0])
    if model.mechanisation == "type2" and model.gyro.coupling == "i":
        g = model.gyro
        spring = g.float_spring if g.float_spring is not None else g.angular_momentum**2 / k_perfect
        # A = H^2 / (aJ p^2 + c p + k)   (eqs. 3.31-3.33' with tau = 0, J sigma(p) = c p + k)
        num = np.array([(1.0 - tun.mistuning) * g.angular_momentum**2])
        den = np.convolve(np.array([g.float_inertia, g.float_damping, spring]), lag)
    else:
        num = np.array([(1.0 - tun.mistuning) * k_perfect])
        den = lag
    return num, den


def loop_polynomials(model: Model) -> dict[str, np.ndarray]:
    """The polynomials every channel is built from.

    Returns
    -------
    dict
        ``dn`` = D(p)·D_A(p) (the characteristic polynomial of the pendulum loop),
        ``na``/``da`` = A(p), ``gyro_num`` = (J_P p² + mgh)·D_A(p).
    """
    jp = model.pendulum.moment_of_inertia
    mgh = model.pendulum.unbalance * model.earth.gravity
    na, da = tuning_polynomials(model)
    p2 = np.array([1.0, 0.0, 0.0])
    # D(p) D_A(p) = (J_P D_A + N_A) p^2 + m g h D_A
    inertia = np.polyadd(jp * da, na)
    dn = np.polyadd(np.convolve(inertia, p2), mgh * da)
    gyro_num = np.convolve(np.array([jp, 0.0, mgh]), da)
    return {"dn": dn, "na": na, "da": da, "inertia": inertia, "gyro_num": gyro_num}


def _tf(num, den, channel: str, prefix: str) -> LinearPlant:
    return from_transfer_function(num, den, input_name=channel, output_name="nav_error", state_prefix=prefix,
                                  input_unit=ACTS_ON_UNITS.get(channel, ""))


def channel_plant(model: Model, channel: str) -> LinearPlant:
    """The state-space path from one input channel to the navigation error.

    Parameters
    ----------
    model : Model
        A single-axis model (``mechanisation`` ``"type1"`` or ``"type2"``).
    channel : str
        One of :data:`CHANNELS` for the mechanisation.

    Returns
    -------
    LinearPlant
        SISO, input in :data:`~errbudget.plant.channels.ACTS_ON_UNITS`, output ε in rad.
    """
    mech = model.mechanisation
    if channel not in CHANNELS[mech]:
        raise ModelError(f"acts_on {channel!r} does not exist in a {mech} system; expected one of "
                         f"{', '.join(CHANNELS[mech])}")
    poly = loop_polynomials(model)
    dn, da, na = poly["dn"], poly["da"], poly["na"]
    r = model.earth.radius
    tag = channel[:3]
    if channel == "velocity_step":
        # p (K - A)/(r D) = p (K D_A - N_A) / (r D D_A)
        num = np.convolve(np.polyadd(model.kmr * da, -na), np.array([1.0, 0.0])) / r
        return _tf(num, dn, channel, f"{tag}_pend")
    if channel == "pendulum_torque":
        return _tf(da, dn, channel, f"{tag}_pend")
    if channel == "initial_tilt":
        return _tf(np.convolve(poly["inertia"], [1.0, 0.0, 0.0]), dn, channel, f"{tag}_pend")
    if channel == "gyro_g_drift":
        # drift k a(t) = k v delta(t): the float-torque path G_ft without its integrator 1/p, times v

        v = manoeuvre_velocity(model)
        pendulum = _tf(v * poly["gyro_num"], dn, channel, f"{tag}_pend")
        if mech == "type2":
            return pendulum
        plat = model.platform
        bw, zeta = plat.bandwidth, plat.damping
        platform = _tf([2 * zeta * bw, bw**2], [1.0, 2 * zeta * bw, bw**2], channel, f"{tag}_plat")
        return series(platform, pendulum)
    pendulum = _tf(poly["gyro_num"], dn, channel, f"{tag}_pend")
    if channel == "resolver":
        return pendulum
    integrator = _tf([1.0], [1.0, 0.0], channel, f"{tag}_int")
    if mech == "type2":  # float_torque of type 2: eq. 3.38
        return series(integrator, pendulum)
    plat = model.platform
    bw, zeta = plat.bandwidth, plat.damping
    loop_den = np.array([1.0, 2 * zeta * bw, bw**2])
    if channel == "float_torque":
        platform = _tf([2 * zeta * bw, bw**2], loop_den, channel, f"{tag}_plat")
        return series(series(integrator, platform), pendulum)
    if channel == "gimbal_torque":
        platform = _tf([1.0 / plat.gimbal_inertia], loop_den, channel, f"{tag}_plat")
        return series(platform, pendulum)
    raise ModelError(f"unknown channel {channel!r}")  # pragma: no cover - guarded above


#: Plants built lately, by what they depend on (:func:`build_plant`); sweeps of source magnitudes and the
#: checks of every grid point ask for the same plant again and again.
PLANT_CACHE_SIZE = 64
PLANTS = Memo(max_items=PLANT_CACHE_SIZE)


def build_plant(model: Model, channels: tuple[str, ...] | None = None) -> LinearPlant:
    """The single-axis error model with every channel of the mechanisation.

    The plant depends on the mechanisation, ``[earth]``, ``[pendulum]``, ``[tuning]``, ``[gyro]``,
    ``[platform]`` and the channels, and on the sources only through the manoeuvre's velocity
    step when the g-sensitive channel is built; the last :data:`PLANT_CACHE_SIZE` plants are kept by
    those values, their arrays read-only.

    Raises
    ------
    ModelError
        If the pendulum loop or the platform loop is unstable, or (``field="gyro.coupling"``) if a
        scheme (i) float is too slow to Schuler-tune the pendulum (:func:`check_scheme_i`).
    """
    mech = model.mechanisation
    if channels is None:   # the g-sensitive channel only when a source uses it (it needs the manoeuvre)
        used = any(s.acts_on == "gyro_g_drift" for s in model.sources)
        channels = tuple(ch for ch in CHANNELS[mech] if ch != "gyro_g_drift" or used)
    velocity = None
    if "gyro_g_drift" in channels:

        velocity = manoeuvre_velocity(model)
    key = (mech, model.earth, model.pendulum, model.tuning, model.gyro, model.platform, tuple(channels), velocity)
    plant = PLANTS.get(key)
    if plant is not None:
        return plant
    _check_loop(model)
    plant = stack([channel_plant(model, ch) for ch in channels])
    for array in (plant.a, plant.b, plant.c, plant.d):
        array.setflags(write=False)
    return PLANTS.put(key, plant)


def _check_loop(model: Model) -> None:
    dn = loop_polynomials(model)["dn"]
    worst = unstable_root(np.roots(trim_leading_zeros(dn)))
    if worst is not None:
        raise ModelError(f"the Schuler loop is unstable: pole at {worst.real:+.6g}{worst.imag:+.6g}j rad/s; "
                         "expected every pole in the closed left half-plane (check [tuning], [pendulum], [gyro])",
                         field="tuning")
    if model.mechanisation == "type2" and model.gyro.coupling == "i":
        check_scheme_i(model)
    if model.mechanisation == "type1":
        plat = model.platform
        if plat.bandwidth <= 0 or plat.damping <= 0:
            raise ModelError("the platform loop is unstable; expected bandwidth > 0 and damping > 0",
                             field="platform")


#: Largest |1 - S(j omega_s)| accepted for the spring-restrained float of scheme (i): the float must supply
#: the synthesised inertia in the Schuler band as a small departure from the tuning condition 3.34, not a
#: different loop. Any float that is fast and stiff compared with omega_s gives |1 - S| << 1.
SCHEME_I_MAX_TUNING_ERROR = 0.5


def float_factor(model: Model, p: complex) -> complex:
    """S(p) = (H^2/K)/(aJ p^2 + c p + k) of scheme (i): the fraction of the tuned inertia K the float delivers.

    ``k`` is ``gyro.float_spring`` (N m/rad), by default the tuned H^2/K of eq. 3.35 (see docs/errata.md, 4),
    so that S(0) = 1. The report's scheme (i) asks for S = 1 at every frequency (its sigma(p) = k - p^2
    cancels the float inertia); a real spring-restrained float gives S = 1 only for
    |aJ p^2 + c p| << k.
    """
    g = model.gyro
    tuned = g.angular_momentum**2 / model.kmr
    spring = g.float_spring if g.float_spring is not None else tuned
    return tuned / (g.float_inertia * p * p + g.float_damping * p + spring)


def scheme_i_tuning_error(model: Model) -> complex:
    """1 - S(j omega_s): the departure of a scheme (i) float from the tuning condition at the Schuler frequency.

    Dimensionless, complex: the real part is a mistuning (like ``tuning.mistuning``), the imaginary part a
    lag (like ``tuning.lag``, ~ j omega_s c/k). For the report's 1960 float (H = 0.01 kg m^2/s,
    aJ = 1e-4 kg m^2, c = 0.1 N m s/rad, k = H^2/K = 7.8e-11 N m/rad) it is 1 - 6.3e-7j: the float
    delivers almost none of K and there is no Schuler loop.
    """
    return 1.0 - float_factor(model, 1j * model.earth.schuler_rate)


def check_scheme_i(model: Model) -> None:
    """Refuse a scheme (i) gyro whose spring-restrained float cannot Schuler-tune the pendulum.

    Raises
    ------
    ModelError
        ``field="gyro.coupling"`` if ``|1 - S(j omega_s)| >= SCHEME_I_MAX_TUNING_ERROR``; the message
        gives the float's corner k/c and natural frequency sqrt(k/aJ) against omega_s and names the
        schemes that tune this pendulum.

    Notes
    -----
    The loop such a float gives is stable (every pole in the left half-plane), so the stability check
    cannot see it: it is the bare pendulum, sqrt(m g h/J_P) = 14 rad/s for the report's pendulum,
    and a 400 m/s velocity step swings it by m h v/sqrt(J_P m g h) = 571 rad in the linear model.
    """
    err = scheme_i_tuning_error(model)
    if abs(err) < SCHEME_I_MAX_TUNING_ERROR:
        return
    g = model.gyro
    ws = model.earth.schuler_rate
    spring = g.float_spring if g.float_spring is not None else g.angular_momentum**2 / model.kmr
    corner = spring / g.float_damping if g.float_damping > 0 else float("inf")
    natural = float(np.sqrt(spring / g.float_inertia))
    raise ModelError(
        f"scheme 'i' (spring-restrained float) does not Schuler-tune this pendulum: at omega_s = {ws:.4g} rad/s "
        f"the float delivers |S| = {abs(1 - err):.2g} of the tuned inertia K (|1 - S| = {abs(err):.3g}, expected "
        f"< {SCHEME_I_MAX_TUNING_ERROR:g}) because its corner k/c = {corner:.3g} rad/s and natural frequency "
        f"sqrt(k/aJ) = {natural:.3g} rad/s (k = {spring:.3g} N*m/rad) are not far above omega_s; use "
        f"gyro.coupling = 'ii' or 'iii' (or, for 'i', a float with k/c and sqrt(k/aJ) >> omega_s)",
        field="gyro.coupling")


def schuler_poles(model: Model) -> np.ndarray:
    """Poles of the pendulum loop D(p)·D_A(p) = 0, rad/s."""
    return np.roots(trim_leading_zeros(loop_polynomials(model)["dn"]))
