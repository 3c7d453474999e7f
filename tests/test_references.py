import numpy as np
import pytest

from crane_control import equations as eq
from crane_control.references import PositionReference, RopeProfile


def test_position_reference_eq29():
    ref = PositionReference()
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(ref(t), 0.6 * (1 - np.exp(-8.33 * t**3)), rtol=0, atol=1e-15)
    assert ref.value(-1.0) == 0.0
    assert ref.value(1.3) == pytest.approx(float(ref(1.3)), abs=1e-15)


def test_rope_profile_matches_finite_differences():
    rope = RopeProfile(0.6, 0.2, 0.5, 2.0)
    t = np.linspace(0.0, 3.0, 30001)
    l, ld, ldd = rope(t)
    assert l[0] == 0.6 and l[-1] == 0.2
    np.testing.assert_allclose(np.gradient(l, t)[1:-1], ld[1:-1], atol=2e-6)
    np.testing.assert_allclose(np.gradient(ld, t)[1:-1], ldd[1:-1], atol=5e-4)
    # velocity and acceleration vanish at both ends (smooth start and stop)
    for tt in (0.5, 2.5):
        _, v, a = rope.value(tt)
        assert abs(v) < 1e-12 and abs(a) < 1e-9
    assert rope.bounds == (0.2, 0.6)


def test_compiled_and_plain_reference_agree():
    for t in np.linspace(-0.5, 3.0, 37):
        assert eq.rope_profile(0.6, 0.2, 0.0, 2.0, t) == pytest.approx(
            eq.rope_profile.py_func(0.6, 0.2, 0.0, 2.0, t), abs=1e-15)
        assert eq.position_reference(0.6, 8.33, t) == pytest.approx(
            eq.position_reference.py_func(0.6, 8.33, t), abs=1e-15)


@pytest.mark.parametrize("kwargs", [dict(l_start=-0.1), dict(l_end=float("nan")), dict(duration=0.0),
                                    dict(t_start=-1.0)])
def test_rope_profile_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        RopeProfile(**kwargs)


def test_position_reference_rejects_bad_rate():
    with pytest.raises(ValueError, match="rate"):
        PositionReference(rate=0.0)
