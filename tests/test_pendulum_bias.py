"""A pendulum torque given as an accelerometer-equivalent bias: M = b m h (b in m/s^2, m h the unbalance).

Hand conversion for the report's pendulum (m h = 0.2 kg m): 20 ug = 20e-6 * 9.80665 m/s^2 = 1.96133e-4 m/s^2,
M = 1.96133e-4 * 0.2 = 3.92266e-5 N m = 392.266 dyn cm (1 dyn cm = 1e-7 N m).
"""

import numpy as np
import pytest

from modelhelpers import make
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError

TIMES = np.array([0.0, 600.0, 3600.0, 4 * 3600.0])
PENDULUM = {"unbalance": "0.2 kg*m", "moment_of_inertia": "1e-2 kg*m^2"}


def _src(name, value, kind="random_constant", **extra):
    return {"name": name, "acts_on": "pendulum_torque", "kind": kind, "value": value, **extra}


@pytest.mark.parametrize("text", ["20 ug", "20 µg", "20 μg", "0.02 mg", "20 ug0"])
def test_acceleration_is_converted_with_the_unbalance(text):
    model = make("type1", pendulum=PENDULUM, sources=[_src("bias", text)])
    src = model.source("bias")
    assert src.value == pytest.approx(3.92266e-5, rel=1e-12)
    assert src.unit == text.split(" ", 1)[1]
    assert src.value / src.unit_scale == pytest.approx(float(text.split()[0]), rel=1e-12)


def test_mass_and_displacement_give_the_unbalance():
    model = make("type2", pendulum={"mass": "2 kg", "displacement": "0.1 m"}, sources=[_src("bias", "20 ug")])
    assert model.source("bias").value == pytest.approx(3.92266e-5, rel=1e-12)


@pytest.mark.parametrize("mechanisation, axis", [("type1", None), ("type2", None), ("type2-3axis", "x"),
                                                 ("type1-3axis", "y")])
def test_torque_and_equivalent_acceleration_give_identical_budgets(mechanisation, axis):
    extra = {"axis": axis} if axis else {}
    model = make(mechanisation, pendulum=PENDULUM, sources=[
        _src("as torque", "392.266 dyn*cm", **extra), _src("as acceleration", "20 ug", **extra),
        _src("white torque", "392.266 dyn*cm*sqrt(s)", kind="white", **extra),
        _src("white acceleration", "20 ug/√Hz", kind="white", **extra),
        _src("det torque", "-392.266 dyn*cm", kind="deterministic", **extra),
        _src("det acceleration", "-20 ug", kind="deterministic", **extra)])
    result = run_budget(model, TIMES)
    for a, b in (("as torque", "as acceleration"), ("white torque", "white acceleration"),
                 ("det torque", "det acceleration")):
        ra, rb = result.contribution(a).rms, result.contribution(b).rms
        assert np.abs(ra).max() > 0
        np.testing.assert_allclose(ra, rb, rtol=1e-12, atol=0)


def test_other_channels_do_not_take_an_acceleration():
    with pytest.raises(InputError, match=r"sources\.g\.value: expected 'rad/s' or 'N\*m', found '20 ug'"):
        make("type1", sources=[{"name": "g", "acts_on": "float_torque", "kind": "random_constant", "value": "20 ug"}])


@pytest.mark.parametrize("text", ["30 ug", "0.03 mg", "30 µg"])
def test_swept_acceleration_equals_the_model_files(text):
    from errbudget.model.keys import parse_value, resolve_key

    base = make("type1", pendulum=PENDULUM, sources=[_src("bias", "20 ug")])
    file_value = make("type1", pendulum=PENDULUM, sources=[_src("bias", text)]).source("bias").value
    pk = resolve_key(base, "sources.bias.value")
    assert parse_value(base, pk, text) == file_value == pytest.approx(30e-6 * 9.80665 * 0.2, rel=1e-12)
