"""Type-2 tuning schemes (i), (ii), (iii) of report 3.33 on the shipped type2-paper model.

The oracle of every pole test is the characteristic polynomial of the pendulum loop written out by
hand from eqs. 3.33' and 3.36, D(p) = (J_P + A(p)) p^2 + m g h, times the denominator of A(p):

* schemes (ii), (iii): A = K/(1 + pT)  (S = 1: they meet 3.34 identically; report 4.21 Example 2)
      J_P T p^3 + (J_P + K) p^2 + m g h T p + m g h
* scheme (i), spring-restrained float: A = H^2 / ((aJ p^2 + c p + k)(1 + pT)), k = H^2/K (eq. 3.35
  as a torque per radian, errata 4)
      J_P aJ T p^5 + J_P (aJ + cT) p^4 + (J_P (c + kT) + m g h aJ T) p^3
      + (J_P k + H^2 + m g h (aJ + cT)) p^2 + m g h (c + kT) p + m g h k

type2-paper: r = 6.4e6 m, g = 9.8 m/s^2, m h = 0.2 kg m, J_P = 1e-2 kg m^2, T = 0.8 s,
H = 1e5 g cm^2/s = 0.01 kg m^2/s, aJ = 1000 g cm^2 = 1e-4 kg m^2, c = 0.1 N m s/rad (the default).
"""

import functools
import math
import pathlib
import re
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from errbudget.cli import cli, main
from errbudget.errors import ModelError
from errbudget.model.modelfile import load, shipped_models
from errbudget.model.parameters import Tuning
from errbudget.plant.singleaxis import (
    CHANNELS,
    SCHEME_I_MAX_TUNING_ERROR,
    build_plant,
    channel_plant,
    check_scheme_i,
    scheme_i_tuning_error,
    schuler_poles,
)

R, G, MH, JP, T = 6.4e6, 9.8, 0.2, 1e-2, 0.8
H, AJ, C = 0.01, 1e-4, 0.1
WS = math.sqrt(G / R)
MRH = MH * R
K = MRH - JP
MGH = MH * G
KS = H**2 / K  # tuned spring, N m/rad (7.8125e-11)


@functools.lru_cache(maxsize=1)
def paper_model():
    return load(shipped_models()["type2-paper"])


def paper(coupling="iii", **gyro):
    base = paper_model()
    return replace(base, gyro=replace(base.gyro, coupling=coupling, **gyro))


def scheme_ii_iii_poly(t=T):
    return np.array([JP * t, JP + K, MGH * t, MGH])


def scheme_i_poly(h=H, aj=AJ, c=C, k=None, t=T):
    k = h**2 / K if k is None else k
    return np.array([JP * aj * t, JP * (aj + c * t), JP * (c + k * t) + MGH * aj * t,
                     JP * k + h**2 + MGH * (aj + c * t), MGH * (c + k * t), MGH * k])


def same_roots(found, expected, rtol):
    found = np.sort_complex(np.asarray(found, dtype=complex))
    expected = np.sort_complex(np.asarray(expected, dtype=complex))
    assert found.shape == expected.shape
    assert np.all(np.abs(found - expected) <= rtol * np.abs(expected)), (found, expected)


def test_paper_parameters():
    m = paper()
    assert (m.earth.radius, m.earth.gravity, m.pendulum.unbalance, m.pendulum.moment_of_inertia) == (R, G, MH, JP)
    assert m.tuning.lag == T and m.tuning.mistuning == 0.0
    assert m.gyro.angular_momentum == pytest.approx(H, rel=1e-12, abs=0)
    assert m.gyro.float_inertia == pytest.approx(AJ, rel=1e-12, abs=0)
    assert m.gyro.float_damping == C and m.gyro.float_spring is None


@pytest.mark.parametrize("coupling", ["ii", "iii"])
def test_schemes_ii_iii_poles(coupling):
    m = paper(coupling)
    expected = np.roots(scheme_ii_iii_poly())
    same_roots(schuler_poles(m), expected, 1e-9)
    for ch in ("velocity_step", "pendulum_torque", "initial_tilt"):
        same_roots(channel_plant(m, ch).poles(), expected, 1e-9)
    # report 4.21 Example 2 (gamma << 1, gamma ws^2 T^2 << 1): p^2 + ws^2 T p + ws^2 and p = -1/(gamma T)
    gamma = JP / MRH
    slow = expected[np.abs(expected) < 1]
    assert np.allclose(np.abs(slow.imag), WS, rtol=1e-6, atol=0)
    assert np.allclose(slow.real, -WS**2 * T / 2, rtol=1e-3, atol=0)
    assert np.min(expected.real) == pytest.approx(-1 / (gamma * T), rel=1e-6, abs=0)
    build_plant(m)  # accepted


def test_scheme_i_poles_have_no_schuler_pair():
    m = paper("i")
    expected = np.roots(scheme_i_poly())
    same_roots(schuler_poles(m), expected, 1e-7)
    same_roots(channel_plant(m, "velocity_step").poles(), expected, 1e-7)
    # every pole is stable ...
    assert np.all(expected.real < 0)
    # ... and each is one of the loose pieces, not a Schuler pair (approximations ~1e-3):
    # float spring/damping corner -k/c, float -c/aJ, lag -1/T, the bare pendulum +-j sqrt(mgh/J_P)
    real = np.sort(expected[np.abs(expected.imag) == 0].real)
    assert real == pytest.approx([-C / AJ, -1 / T, -KS / C], rel=2e-3, abs=0)
    osc = expected[expected.imag > 0]
    assert osc.size == 1 and osc[0].imag == pytest.approx(math.sqrt(MGH / JP), rel=1e-3, abs=0)
    assert np.all((np.abs(expected) > 100 * WS) | (np.abs(expected) < WS / 100))


def test_scheme_i_linear_response_is_the_bare_pendulum_swing():
    # Why the budget printed 417 rad at 10 min: without a synthesised inertia the velocity step is an
    # angular impulse m h v on J_P, eps ~ m h v / sqrt(J_P m g h) sin(sqrt(mgh/J_P) t) = 571 rad amplitude.
    from scipy.linalg import expm

    plant = channel_plant(paper("i"), "velocity_step")
    v = 400.0
    n = plant.a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n:] = plant.a, plant.b
    t = np.linspace(0.0, 2 * math.pi / math.sqrt(MGH / JP), 401)
    eps = np.array([(plant.c @ expm(aug * tk)[:n, n:]).item() * v for tk in t])
    assert np.max(np.abs(eps)) == pytest.approx(MH * v / math.sqrt(JP * MGH), rel=1e-2, abs=0)


def test_scheme_i_tuning_error_closed_form():
    # S(j ws) = k / (k - aJ ws^2 + j c ws): 1 - S = 1 - 6.3e-7 j for the paper's float
    err = scheme_i_tuning_error(paper("i"))
    s = KS / (KS - AJ * WS**2 + 1j * C * WS)
    assert err == pytest.approx(1 - s, rel=1e-12, abs=0)
    assert abs(1 - err) == pytest.approx(KS / (C * WS), rel=1e-5, abs=0)  # 6.3e-7
    # undamped float: S = k/(k - aJ ws^2), k/aJ = 0.51 ws^2 < ws^2, so S < 0 and |1 - S| = 2.04
    undamped = scheme_i_tuning_error(paper("i", float_damping=0.0))
    assert undamped == pytest.approx(1 - KS / (KS - AJ * WS**2), rel=1e-12, abs=0)
    assert undamped.real > 2


def test_scheme_i_paper_float_is_refused():
    with pytest.raises(ModelError) as info:
        build_plant(paper("i"))
    assert info.value.field == "gyro.coupling"
    assert "use gyro.coupling = 'ii' or 'iii'" in info.value.message
    # the undamped float without lag is refused too: its slow mode (x = p^2 of
    # J_P aJ x^2 + (J_P k + H^2 + mgh aJ) x + mgh k) is at 7.2e-4 rad/s, not ws = 1.24e-3 rad/s
    m = replace(paper("i", float_damping=0.0), tuning=Tuning(lag=0.0))
    x = np.roots([JP * AJ, JP * KS + H**2 + MGH * AJ, MGH * KS])
    slow = math.sqrt(-np.max(x))
    assert slow == pytest.approx(7.2e-4, rel=1e-2, abs=0)
    same_roots(schuler_poles(m), np.roots(scheme_i_poly(c=0.0, t=0.0)), 1e-7)
    with pytest.raises(ModelError, match="does not Schuler-tune"):
        check_scheme_i(m)


def test_scheme_i_fast_stiff_float_is_a_schuler_loop():
    # H = 1 kg m^2/s, aJ = 1e-20 kg m^2, c = 1e-18 N m s/rad, T = 0: |1 - S(j ws)| ~ (c ws + aJ ws^2)/k = 1.6e-15;
    # D(p)(aJ p^2 + c p + k) has the Schuler pair +-j ws (to ~1e-9) and the float-pendulum nutation
    h, aj, c = 1.0, 1e-20, 1e-18
    m = replace(paper("i", angular_momentum=h, float_inertia=aj, float_damping=c), tuning=Tuning(lag=0.0))
    assert abs(scheme_i_tuning_error(m)) < 1e-12 < SCHEME_I_MAX_TUNING_ERROR
    poly = scheme_i_poly(h=h, aj=aj, c=c, t=0.0)
    expected = np.roots(poly[1:])  # T = 0: the p^5 coefficient vanishes
    same_roots(schuler_poles(m), expected, 1e-6)
    slow = expected[np.abs(expected) < 1]
    # exact tuning: p^2 = -mgh/(J_P + K) = -ws^2
    assert np.allclose(np.abs(slow.imag), math.sqrt(MGH / (JP + K)), rtol=1e-9, atol=0)
    build_plant(m)


def test_every_channel_of_scheme_i_has_the_scheme_i_loop():
    m = paper("i")
    expected = np.roots(scheme_i_poly())
    for ch in CHANNELS["type2"]:
        poles = channel_plant(m, ch).poles()
        if ch == "float_torque":  # eq. 3.38: the loop times the integrator 1/(Hp)
            assert np.min(np.abs(poles)) == 0.0
            poles = poles[np.abs(poles) > 0]
        same_roots(poles, expected, 1e-6)


# --- command line --------------------------------------------------------------------------------------------

REASON = re.compile(r"^errbudget: \S+t2i\.toml: gyro\.coupling: scheme 'i' \(spring-restrained float\) does not "
                    r"Schuler-tune this pendulum: at omega_s = 0\.001237 rad/s the float delivers \|S\| = 6\.3e-07 "
                    r"of the tuned inertia K .* use gyro\.coupling = 'ii' or 'iii' .*$")


@pytest.fixture
def scheme_i_file(tmp_path) -> pathlib.Path:
    text = shipped_models()["type2-paper"].read_text(encoding="utf-8")
    assert text.count('coupling = "iii"') == 1
    path = tmp_path / "t2i.toml"
    path.write_text(text.replace('coupling = "iii"', 'coupling = "i"'), encoding="utf-8")
    return path


def test_cli_runner_scheme_i_refused(scheme_i_file):
    result = CliRunner().invoke(cli, ["budget", str(scheme_i_file)])
    # the click group maps an ErrbudgetError to its exit status and one line on stderr
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1
    assert REASON.match(result.stderr.rstrip("\n")), result.stderr


def test_main_scheme_i_exit_2_one_line(scheme_i_file, capsys):
    with pytest.raises(SystemExit) as info:
        main(["budget", str(scheme_i_file)])
    assert info.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and REASON.match(err.rstrip("\n")), err


def test_cli_runner_scheme_iii_unchanged():
    result = CliRunner().invoke(cli, ["budget", "type2-paper", "--format", "csv"])
    assert result.exit_code == 0, result.output
    assert "velocity" in result.stdout


def test_type2_3axis_refuses_scheme_i_instead_of_ignoring_it(tmp_path):
    text = shipped_models()["type2-3axis"].read_text(encoding="utf-8")
    assert text.count('coupling = "iii"') == 1
    path = tmp_path / "t23i.toml"
    path.write_text(text.replace('coupling = "iii"', 'coupling = "i"'), encoding="utf-8")
    with pytest.raises(ModelError) as info:
        load(path)
    assert info.value.field == "gyro.coupling"
    assert info.value.one_line().endswith("expected gyro.coupling = 'ii' or 'iii', found 'i'")
    path.write_text(text.replace('coupling = "iii"', 'coupling = "ii"'), encoding="utf-8")
    assert load(path).gyro.coupling == "ii"
