"""Coarse alignment of a strongly tilted instrument frame: the maximum-likelihood attitude of noise-free
directions is the truth, for any attitude (a tilt of over 45 deg left all four level starts on a false
minimum at some attitudes, found while killing seed-31 coarse.coarse_alignment #74).

Oracles: the true rotation Rz(yaw) Ry(pitch) Rx(roll), written here, whose directions are measured exactly
(the fit's error is then 0); and TRIAD's defining properties (R b1 = n1, R b2 in the plane of n1, n2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.alignment.coarse import DOWN, CoarseMeasurements, coarse_alignment, earth_rate_direction, triad
from alignment_fixtures import ypr_rotation

LAT = math.radians(59.35)
OMEGA = 7.292115e-5



def _fits_the_truth(yaw, pitch, roll, lat=LAT):
    r = ypr_rotation(yaw, pitch, roll)
    n_w = earth_rate_direction(lat)
    res = coarse_alignment(CoarseMeasurements(r.T @ DOWN, r.T @ n_w * OMEGA, 1e-4, 3e-3), latitude=lat)
    assert res.error < 1e-12
    np.testing.assert_allclose(res.rotation, r, rtol=0, atol=1e-9)


@pytest.mark.parametrize("ypr", [(180, -45, 60), (165, -45, 60), (165, -45, 120), (165, 60, -45), (165, 60, 135)])
def test_the_attitudes_where_every_level_start_stopped_on_a_false_minimum(ypr):
    _fits_the_truth(*ypr)


@settings(max_examples=60, deadline=None)
@given(st.floats(-180, 180), st.floats(-85, 85), st.floats(-180, 180), st.floats(-80, 80))
def test_noise_free_directions_of_any_attitude_give_the_truth(yaw, pitch, roll, lat_deg):
    _fits_the_truth(yaw, pitch, roll, math.radians(lat_deg))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       st.floats(-180, 180), st.floats(-85, 85), st.floats(-180, 180))
def test_triad_maps_the_first_direction_exactly_and_the_second_into_its_plane(u, v, yaw, pitch, roll):
    b1, b2 = np.array(u), np.array(v)
    if np.linalg.norm(np.cross(b1, b2)) < 1e-3 * (np.linalg.norm(b1) * np.linalg.norm(b2) + 1e-300):
        return
    r = ypr_rotation(yaw, pitch, roll)
    got = triad(b1, b2, r @ b1, r @ b2)
    np.testing.assert_allclose(got @ got.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(got) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(got, r, atol=1e-9)
