"""Time laws: the seed's single cubic and the cubic that rests at every corner."""

import math

from davinci_trajectory.path import SuturePath
from davinci_trajectory.time_law import (CubicTimeLaw, make_time_law, RestAtCornersTimeLaw,
                                         time_at, TimeLawError)
import numpy as np
import pytest


def finite_difference_check(law, times, h=1e-6):
    for t in times:
        s, sd, sdd = law.evaluate(t)
        assert sd == pytest.approx((law.evaluate(t + h)[0] - law.evaluate(t - h)[0]) / (2 * h),
                                   rel=1e-6, abs=1e-9)
        assert sdd == pytest.approx((law.evaluate(t + h)[1] - law.evaluate(t - h)[1]) / (2 * h),
                                    rel=1e-5, abs=1e-6)


def test_cubic_endpoints_velocities_and_seed_formula():
    length, t_f = 44.8, 10.0
    law = CubicTimeLaw(length, t_f)
    assert law.evaluate(0.0) == (0.0, 0.0, 0.0)
    assert law.evaluate(t_f) == (length, 0.0, 0.0)
    assert law.evaluate(-1.0) == (0.0, 0.0, 0.0)
    assert law.evaluate(t_f + 3.0) == (length, 0.0, 0.0)     # held at the end
    s, sd, sdd = law.evaluate(t_f / 2)
    assert s == pytest.approx(length / 2)
    assert sd == pytest.approx(1.5 * length / t_f)
    assert sdd == pytest.approx(0.0, abs=1e-12)
    # Seed eqs. 59-60 (s_0 = 0, s_f = length).
    for t in (0.7, 3.3, 8.9):
        s, sd, sdd = law.evaluate(t)
        assert s == pytest.approx(3 / t_f**2 * length * t**2 - 2 / t_f**3 * length * t**3)
        assert sd == pytest.approx(6 / t_f**2 * length * t - 6 / t_f**3 * length * t**2)
        assert sdd == pytest.approx(6 / t_f**2 * length - 12 / t_f**3 * length * t)
    assert law.evaluate(1e-9)[1] == pytest.approx(0.0, abs=1e-6)
    finite_difference_check(law, np.linspace(0.1, 9.9, 13))


def test_rest_at_corners_rests_at_each_corner_and_sums_to_t_f():
    path = SuturePath(0.01, 0.008)
    corners = [c.s for c in path.corners()]
    t_f = 10.0
    law = make_time_law('rest_at_corners', path.length, t_f, corners)
    assert isinstance(law, RestAtCornersTimeLaw)
    assert law.rest_times[0] == 0.0 and law.rest_times[-1] == t_f
    durations = np.diff(law.rest_times)
    assert durations.sum() == pytest.approx(t_f, rel=1e-14)
    lengths = np.diff([0.0, *corners, path.length])
    np.testing.assert_allclose(durations / lengths, t_f / path.length, rtol=1e-12)
    for t_c, s_c in zip(law.rest_times[1:-1], corners):
        s, sd, _ = law.evaluate(t_c)
        assert s == pytest.approx(s_c, abs=1e-15)
        assert sd == 0.0
        # Approaching from either side, the speed goes to zero.
        assert abs(law.evaluate(t_c - 1e-7)[1]) < 1e-5
        assert abs(law.evaluate(t_c + 1e-7)[1]) < 1e-5
    # Equal peak speed on every stretch: 1.5 length / t_f at each stretch's middle.
    mids = 0.5 * (np.array(law.rest_times[:-1]) + np.array(law.rest_times[1:]))
    np.testing.assert_allclose([law.evaluate(t)[1] for t in mids],
                               1.5 * path.length / t_f, rtol=1e-12)
    assert law.evaluate(t_f) == (path.length, 0.0, 0.0)
    assert law.evaluate(t_f + 1.0) == (path.length, 0.0, 0.0)
    # Monotone and smooth inside the stretches.
    t = np.linspace(0.0, t_f, 2001)
    s = np.array([law.evaluate(x)[0] for x in t])
    assert np.all(np.diff(s) >= 0.0)
    inside = [x for x in np.linspace(0.05, 9.95, 40)
              if min(abs(x - r) for r in law.rest_times) > 1e-3]
    finite_difference_check(law, inside)


def test_time_at_inverts_the_law_and_errors():
    law = CubicTimeLaw(2.0, 4.0)
    for t in (0.5, 1.9, 3.2):
        assert time_at(law, law.evaluate(t)[0]) == pytest.approx(t, abs=1e-9)
    with pytest.raises(TimeLawError, match='t_f'):
        CubicTimeLaw(1.0, 0.0)
    with pytest.raises(TimeLawError, match='unknown time law'):
        make_time_law('quintic', 1.0, 1.0)
    with pytest.raises(TimeLawError, match='breakpoints'):
        RestAtCornersTimeLaw([0.0, 0.5, 0.5, 1.0], 1.0)
    assert math.isclose(make_time_law('cubic', 3.0, 2.0).evaluate(1.0)[0], 1.5)
