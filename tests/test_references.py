import numpy as np
import pytest

from crane_control import equations as eq
from crane_control.references import PositionReference, RopeProfile, TransferReference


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


# ---------------------------------------------------------------------------
# the smooth rest-to-rest transfer
# ---------------------------------------------------------------------------
_S9 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])  # s(tau), an independent evaluation


def test_transfer_polynomial_meets_its_boundary_conditions():
    """s(0) = 0, s(1) = 1, and s', s'', s''', s'''' vanish at both ends: the profile is C^4."""
    assert _S9(0.0) == 0.0 and _S9(1.0) == pytest.approx(1.0, abs=1e-12)
    for k in range(1, 5):
        assert _S9.deriv(k)(0.0) == 0.0
        assert _S9.deriv(k)(1.0) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("distance", "duration", "t_start"), [(0.6, 2.0, 0.0), (-1.3, 0.7, 0.4), (25.0, 12.0, 3.0)])
def test_transfer_derivatives_are_the_polynomial_derivatives(distance, duration, t_start):
    ref = TransferReference(distance, duration, t_start)
    t = np.concatenate([np.linspace(t_start - 1.0, t_start + duration + 1.0, 401), [t_start, ref.t_end]])
    tau = np.clip((t - t_start) / duration, 0.0, 1.0)
    got = np.array([ref.derivatives(ti) for ti in t]).T
    for k in range(5):
        expected = distance * _S9.deriv(k)(tau) / duration**k if k else distance * _S9(tau)
        scale = abs(distance) * 630.0 / duration**k
        np.testing.assert_allclose(got[k], expected, rtol=0, atol=1e-12 * scale)
    # value, rate and the vectorised call are the same law
    np.testing.assert_array_equal(ref(t), got[0])
    np.testing.assert_array_equal([ref.value(ti) for ti in t], got[0])
    np.testing.assert_array_equal([ref.rate(ti) for ti in t], got[1])
    assert ref.value(t_start - 0.1) == 0.0 and ref.value(ref.t_end + 0.1) == distance == ref.r_final


def test_transfer_derivatives_match_finite_differences():
    ref = TransferReference(0.6, 1.5, 0.25)
    h = 1e-6
    for t in np.linspace(0.3, 1.7, 15):
        lo, hi = np.array(ref.derivatives(t - h)), np.array(ref.derivatives(t + h))
        np.testing.assert_allclose((hi - lo)[:4] / (2 * h), np.array(ref.derivatives(t))[1:], rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"distance": float("nan")}, ValueError, "distance = nan must be finite"),
    ({"distance": "0.6"}, TypeError, "distance must be a real number"),
    ({"duration": 0.0}, ValueError, r"duration = 0.0 s must be > 0"),
    ({"duration": -1.0}, ValueError, r"duration = -1.0 s must be > 0"),
    ({"duration": True}, TypeError, "duration must be a real number"),
    ({"t_start": -0.5}, ValueError, r"t_start = -0.5 s must be >= 0"),
    ({"t_start": float("inf")}, ValueError, "t_start = inf must be finite"),
])
def test_transfer_reference_rejects_bad_values(kwargs, error, match):
    with pytest.raises(error, match=match):
        TransferReference(**kwargs)


def test_transfer_reference_is_plain_data():
    import dataclasses

    ref = TransferReference(np.float64(0.5), 2, np.int64(1))
    assert dataclasses.asdict(ref) == {"distance": 0.5, "duration": 2.0, "t_start": 1.0}
    assert all(type(v) is float for v in dataclasses.asdict(ref).values())
    with pytest.raises(dataclasses.FrozenInstanceError):
        ref.distance = 1.0
