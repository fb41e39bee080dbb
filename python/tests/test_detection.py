"""Detection (IV-A), isolation (IV-B) and identification (IV-C) in Python: detect /
calibrate_thresholds (54), the high-pass (55) and difference (56) variants, filter_signal,
the two-level latched Detector, contact_link (58) on chains and trees, isolate (61)-(64),
external_wrench (65), virtual_wrist_sensor (66) and payload estimation (Fig. 17).

Equation numbers are those of Haddadin, De Luca, Albu-Schaeffer, IEEE T-RO 2017.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

cs = pytest.importorskip("collisense")

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "robots"


def names_argument(message: str, arg: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(arg)}(?![A-Za-z0-9_])", message) is not None


@pytest.fixture(scope="module")
def lwr():
    return cs.Model.from_urdf(str(ASSETS / "lwr4.urdf"))


@pytest.fixture(scope="module")
def hand():
    return cs.Model.from_urdf(str(ASSETS / "panda_hand.urdf"))


# ---------------------------------------------------------------------------
# detect / calibrate_thresholds / max_abs (54)
# ---------------------------------------------------------------------------


def test_detect_scalar_and_per_joint_thresholds():
    mu = np.array([0.5, -2.0, 1.0])
    assert cs.detect(mu, 1.5) is True
    assert cs.detect(mu, 2.0) is False  # strict: |mu_i| > threshold_i
    assert cs.detect(mu, [1.0, 2.5, 1.5]) is False
    assert cs.detect(mu, np.array([0.4, 2.5, 1.5])) is True
    assert cs.detect(-mu, np.array([1.0, 1.9, 1.5])) is True  # symmetric
    assert cs.detect(np.zeros(3), 0.0) is False
    assert cs.detect([0.0, 1e-12], 0.0) is True


def test_detect_errors_name_the_argument():
    for mu, th, arg in [
        (np.array([0.0, np.nan]), 1.0, "mu"),
        (np.array([0.0, np.inf]), 1.0, "mu"),
        (np.zeros(2), -1.0, "threshold"),
        (np.zeros(2), np.nan, "threshold"),
        (np.zeros(2), np.ones(3), "threshold"),
        (np.zeros(2), [1.0, -1.0], "threshold"),
        (np.zeros((2, 2)), 1.0, "mu"),
        (np.zeros(0), 1.0, "mu"),
    ]:
        with pytest.raises(ValueError) as e:
            cs.detect(mu, th)
        assert names_argument(str(e.value), arg), (arg, str(e.value))


def test_calibrate_thresholds_single_run_and_list_of_runs():
    rng = np.random.default_rng(0)
    runs = [rng.normal(0, s, (200, 4)) for s in (0.5, 1.0, 2.0)]
    mx = np.max([np.abs(r).max(axis=0) for r in runs], axis=0)
    assert np.array_equal(cs.calibrate_thresholds(runs), mx)
    assert np.array_equal(cs.calibrate_thresholds(tuple(runs)), mx)
    assert np.array_equal(cs.calibrate_thresholds(runs[1]), np.abs(runs[1]).max(axis=0))
    assert np.allclose(cs.calibrate_thresholds(runs, margin=0.25), mx + 0.25, rtol=0, atol=1e-15)
    margin = np.array([0.1, 0.2, 0.3, 0.4])
    th = cs.calibrate_thresholds(runs, margin=margin)
    assert np.allclose(th, mx + margin, rtol=0, atol=1e-15)
    # runs of different lengths are fine; the collision-free data never trips the thresholds
    short = [runs[0][:7], runs[2]]
    th = cs.calibrate_thresholds(short)
    for r in short:
        assert not any(cs.detect(row, th) for row in r)
    bump = runs[2][0].copy()
    bump[3] = th[3] * 1.01
    assert cs.detect(bump, th)
    assert np.array_equal(cs.max_abs(runs[2]), np.abs(runs[2]).max(axis=0))
    assert np.array_equal(cs.max_abs(np.zeros((0, 3))), np.zeros(3))


def test_calibrate_thresholds_errors():
    good = np.ones((5, 3))
    cases = [
        ([good, np.ones((4, 2))], "mu[1]"),
        ([good, np.array([[1.0, np.nan, 0.0]])], "mu[1]"),
        (np.array([[1.0, 2.0, np.inf]]), "mu"),
        ([], "mu"),
        (np.zeros((0, 3)), "mu"),  # no rows: zero thresholds would flag every sample
        ([np.zeros((0, 3)), np.zeros((0, 3))], "mu"),
        (np.ones(3), "mu"),
    ]
    for mu, arg in cases:
        with pytest.raises(ValueError) as e:
            cs.calibrate_thresholds(mu)
        assert arg in str(e.value), (arg, str(e.value))
    with pytest.raises(ValueError) as e:
        cs.calibrate_thresholds([good, np.array([[1.0, np.nan, 0.0]])])
    assert "row 0" in str(e.value)
    for margin in (-0.1, np.nan, np.ones(2)):
        with pytest.raises(ValueError) as e:
            cs.calibrate_thresholds(good, margin=margin)
        assert names_argument(str(e.value), "margin"), str(e.value)


# ---------------------------------------------------------------------------
# high-pass (55) and difference (56) variants, filter_signal
# ---------------------------------------------------------------------------


def test_high_pass_residual_matches_formula():
    rng = np.random.default_rng(1)
    mu = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    gain = np.array([20.0, 100.0, 500.0])
    dt = 1e-3
    hp = cs.high_pass_residual(mu, gain, dt)
    phi = np.exp(-gain * dt)
    expected = np.vstack([np.zeros(3), phi / (1 - phi) * np.diff(mu, axis=0)])
    assert hp.shape == mu.shape
    assert np.allclose(hp, expected, rtol=1e-12, atol=1e-12)
    # scalar gain for every joint
    assert np.allclose(cs.high_pass_residual(mu, 100.0, dt)[:, 1], hp[:, 1], rtol=1e-14, atol=0)


def test_high_pass_of_observer_step_response_is_the_complement(lwr):
    """(55): for the exactly discretised residual of a constant tau_ext, mu' = tau_ext - mu."""
    n = lwr.dof
    q = np.array([0.2, 0.6, -0.3, -1.2, 0.4, 0.8, 0.1])
    tau_ext = np.linspace(-3, 3, n)
    K, dt, T = 80.0, 1e-3, 120
    mu = cs.MomentumObserver(lwr, K, dt).run(np.tile(q, (T, 1)), np.zeros((T, n)), np.tile(lwr.gravity(q) - tau_ext, (T, 1)))
    hp = cs.high_pass_residual(mu, K, dt)
    assert np.allclose(hp[1:], tau_ext - mu[1:], rtol=0, atol=1e-9)


def test_high_pass_residual_errors():
    for mu, gain, arg in [
        (np.ones(3), 1.0, "mu"),
        (np.ones((4, 2)), 0.0, "gain"),
        (np.ones((4, 2)), -5.0, "gain"),
        (np.ones((4, 2)), np.ones(3), "gain"),
    ]:
        with pytest.raises(ValueError) as e:
            cs.high_pass_residual(mu, gain, 1e-3)
        assert names_argument(str(e.value), arg), (arg, str(e.value))


def test_high_pass_residual_refuses_bad_dt():
    """dt must be finite and > 0 (as in filter_signal): a silently all-zero mu' would hide
    every collision."""
    mu = np.arange(6.0).reshape(3, 2)
    for dt in (0.0, -1e-3, np.nan, np.inf):
        with pytest.raises(ValueError) as e:
            cs.high_pass_residual(mu, 1.0, dt)
        assert names_argument(str(e.value), "dt"), str(e.value)


def test_max_abs_does_not_drop_non_finite_samples():
    """A NaN residual sample must not be silently ignored by mu_max (calibrate_thresholds
    refuses it): either a ValueError naming mu or a NaN in that joint's entry."""
    mu = np.array([[np.nan, 1.0], [0.5, 2.0]])
    try:
        out = cs.max_abs(mu)
    except ValueError as e:
        assert names_argument(str(e), "mu")
        return
    assert np.isnan(out[0]), f"max_abs({mu.tolist()}) = {out.tolist()}: the NaN was dropped"
    assert out[1] == 2.0


def test_array_functions_accept_nested_lists():
    """Every (T, n) input is documented as 'as given or converted by numpy.asarray'."""
    x = [[1.0, -2.0], [3.0, 0.5], [-4.0, 1.0]]
    a = np.array(x)
    calls = {
        "max_abs": (lambda v: cs.max_abs(v)),
        "high_pass_residual": (lambda v: cs.high_pass_residual(v, 2.0, 0.1)),
        "filter_signal": (lambda v: cs.filter_signal(v, "low", 5.0, 0.01)),
        "calibrate_thresholds": (lambda v: cs.calibrate_thresholds([a, v])),
        "Detector.run": (lambda v: cs.Detector([1.0, 1.0]).run(v, [0.0, 1.0, 2.0])["collision"]),
    }
    failures = []
    for name, call in calls.items():
        try:
            if not np.array_equal(call(x), call(a)):
                failures.append(f"{name}: differs")
        except ValueError as e:
            failures.append(f"{name}: {e}")
    assert not failures, failures


def test_difference_residual():
    a = np.array([1.0, -2.0, 3.0])
    b = np.array([0.5, 0.5, -1.0])
    assert np.array_equal(cs.difference_residual(a, b), a - b)
    with pytest.raises(ValueError) as e:
        cs.difference_residual(a[:2], b)
    assert "inverse_dynamics" in str(e.value)
    with pytest.raises(ValueError) as e:
        cs.difference_residual(a, np.array([0.0, np.nan, 1.0]))
    assert names_argument(str(e.value), "mu")


def test_filter_signal_step_response():
    dt, fc = 1e-3, 10.0
    x = np.zeros((300, 2))
    x[100:, 0] = 1.0
    x[:, 1] = 2.0  # constant from the first sample: no start-up transient
    low = cs.filter_signal(x, "low", fc, dt)
    high = cs.filter_signal(x, "high", fc, dt)
    a = np.exp(-2 * np.pi * fc * dt)
    j = np.arange(200)
    assert np.allclose(low[:100, 0], 0.0, atol=0)
    assert np.allclose(low[100:, 0], 1 - a ** (j + 1), rtol=0, atol=1e-12)
    assert np.allclose(low[:, 1], 2.0, rtol=0, atol=1e-12)
    assert np.allclose(low + high, x, rtol=0, atol=1e-12)  # complementary
    # time constant: 63 % one time constant 1/(2 pi fc) after the step (the sample of the
    # step itself is the first interval of the piecewise-constant input)
    k63 = 100 + int(round(1 / (2 * np.pi * fc) / dt)) - 1
    assert abs(low[k63, 0] - (1 - np.exp(-1))) < 0.01
    assert np.array_equal(cs.filter_signal(x, "lowpass", fc, dt), low)
    assert np.array_equal(cs.filter_signal(x, "highpass", fc, dt), high)


def test_filter_signal_errors():
    x = np.ones((5, 2))
    with pytest.raises(ValueError) as e:
        cs.filter_signal(x, "band", 1.0, 1e-3)
    assert names_argument(str(e.value), "kind")
    for fc, dt, arg in [(0.0, 1e-3, "cutoff_hz"), (-1.0, 1e-3, "cutoff_hz"), (1.0, 0.0, "dt"), (np.nan, 1e-3, "cutoff_hz")]:
        with pytest.raises(ValueError) as e:
            cs.filter_signal(x, "low", fc, dt)
        assert names_argument(str(e.value), arg), str(e.value)
    with pytest.raises(ValueError) as e:
        cs.filter_signal(np.ones(5), "low", 1.0, 1e-3)
    assert names_argument(str(e.value), "x")


# ---------------------------------------------------------------------------
# Detector: two levels, latch, debounce, motion-dependent thresholds
# ---------------------------------------------------------------------------

KEYS = {"contact", "contact_joints", "contact_since", "collision", "new_collision", "collision_joints", "collision_time"}


def test_detector_two_levels_and_latch():
    d = cs.Detector([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])
    s = d.step(np.zeros(3), 0.0)
    assert set(s) == KEYS
    assert not s["contact"] and not s["collision"] and s["contact_since"] is None and s["collision_time"] is None
    s = d.step(np.array([0.0, -1.5, 0.0]), 0.1)  # between the levels: contact only
    assert s["contact"] and not s["collision"]
    assert s["contact_joints"].dtype == bool and s["contact_joints"].tolist() == [False, True, False]
    assert s["contact_since"] == 0.1
    s = d.step(np.array([0.0, -1.5, 0.0]), 0.2)
    assert s["contact_since"] == 0.1
    s = d.step(np.array([0.0, 0.5, 2.5]), 0.3)  # above the upper level on joint 2
    assert s["collision"] and s["new_collision"]
    assert s["collision_time"] == 0.3
    assert s["collision_joints"].tolist() == [False, False, True]
    assert s["contact_joints"].tolist() == [False, False, True]
    assert s["contact_since"] == 0.1  # the contact episode goes on
    s = d.step(np.zeros(3), 0.4)  # back to zero: latched
    assert s["collision"] and not s["new_collision"] and s["collision_time"] == 0.3
    assert not s["contact"] and s["contact_since"] is None
    s = d.step(np.array([3.0, 0.0, 0.0]), 0.5)  # another joint crosses while latched
    assert s["collision"] and not s["new_collision"] and s["collision_time"] == 0.3
    assert s["collision_joints"].tolist() == [True, False, True]
    for k in range(5):
        assert d.step(np.zeros(3), 0.6 + k)["collision"]
    d.reset()
    s = d.step(np.zeros(3), 10.0)
    assert not s["collision"] and s["collision_time"] is None and not s["collision_joints"].any()
    s = d.step(np.array([0.0, 2.1, 0.0]), 10.1)
    assert s["new_collision"] and s["collision_time"] == 10.1 and s["collision_joints"].tolist() == [False, True, False]


def test_detector_single_level_and_equal_to_threshold():
    d = cs.Detector(1.0 * np.ones(2))  # collision defaults to the contact level
    s = d.step(np.array([1.0, -1.0]), 0.0)  # exactly at the level: not above
    assert not s["contact"] and not s["collision"]
    s = d.step(np.array([1.0 + 1e-9, 0.0]), 0.001)
    assert s["contact"] and s["collision"] and s["collision_time"] == 0.001


def test_detector_debounce_and_first_crossing_time():
    d = cs.Detector([1.0, 1.0], [2.0, 2.0], debounce=3)
    t = 0.0
    # two samples above, then one below: no collision
    for mu in ([3.0, 0.0], [3.0, 0.0], [0.0, 0.0]):
        s = d.step(np.array(mu), t)
        t += 0.01
        assert not s["collision"]
    # three consecutive samples on joint 1: collision at the time of the first of them
    times = []
    for k in range(3):
        times.append(t)
        s = d.step(np.array([0.0, -3.0]), t)
        t += 0.01
        assert s["collision"] == (k == 2)
    assert s["new_collision"] and s["collision_time"] == times[0]
    assert s["collision_joints"].tolist() == [False, True]


def test_detector_collision_time_is_earliest_debounced_crossing():
    d = cs.Detector([0.5, 0.5], [1.0, 1.0], debounce=2)
    seq = [([2.0, 0.0], 0.0), ([2.0, 2.0], 0.1), ([2.0, 2.0], 0.2)]
    out = [d.step(np.array(mu), t) for mu, t in seq]
    assert out[1]["new_collision"] and out[1]["collision_time"] == 0.0
    assert out[1]["collision_joints"].tolist() == [True, False]
    assert out[2]["collision_joints"].tolist() == [True, True]
    # debounce 0 behaves as 1; a negative one is a ValueError (it was pyo3's OverflowError)
    d0 = cs.Detector([0.5], [1.0], debounce=0)
    assert d0.step(np.array([1.5]), 0.0)["collision"]
    with pytest.raises(ValueError, match="debounce"):
        cs.Detector([0.5], [1.0], debounce=-1)


def test_detector_speed_gain():
    d = cs.Detector([1.0, 1.0], [2.0, 2.0], speed_gain=[2.0, 0.0])
    s = d.step(np.array([1.5, 0.0]), 0.0, qd=np.array([0.5, 0.0]))  # level 1 + 2*0.5 = 2
    assert not s["contact"]
    s = d.step(np.array([1.5, 0.0]), 0.1, qd=np.array([-0.2, 0.0]))  # level 1.4
    assert s["contact"] and not s["collision"]
    s = d.step(np.array([2.5, 0.0]), 0.2, qd=np.array([0.3, 5.0]))  # upper 2.6
    assert not s["collision"]
    s = d.step(np.array([0.0, 1.5]), 0.3, qd=np.array([0.0, 100.0]))  # joint 1 has no speed term
    assert s["contact"]
    s = d.step(np.array([2.5, 0.0]), 0.4)  # qd omitted = 0
    assert s["collision"] and s["collision_time"] == 0.4


def test_detector_accelerating_thresholds():
    d = cs.Detector(
        [1.0, 1.0], [2.0, 2.0], accelerating=([3.0, 3.0], [5.0, 5.0]), acceleration_level=[10.0, 10.0]
    )
    fast = np.array([0.0, -20.0])  # any joint above its level switches the thresholds
    s = d.step(np.array([2.5, 0.0]), 0.0, qdd=fast)
    assert not s["contact"] and not s["collision"]
    s = d.step(np.array([4.0, 0.0]), 0.1, qdd=fast)
    assert s["contact"] and not s["collision"]
    s = d.step(np.array([4.0, 0.0]), 0.2, qdd=np.array([5.0, 5.0]))  # steady: 4 > 2
    assert s["collision"] and s["collision_time"] == 0.2
    d.reset()
    s = d.step(np.array([6.0, 0.0]), 0.3, qdd=fast)
    assert s["collision"] and s["collision_time"] == 0.3


def test_detector_run_equals_step_loop():
    rng = np.random.default_rng(3)
    T, n = 400, 3
    mu = np.cumsum(rng.normal(0, 0.05, (T, n)), axis=0)
    qd = rng.normal(0, 1, (T, n))
    qdd = rng.normal(0, 10, (T, n))
    t = np.cumsum(rng.uniform(0.5e-3, 2e-3, T))
    make = lambda: cs.Detector([0.3, 0.4, 0.5], [0.6, 0.8, 1.0], debounce=2, accelerating=([0.5, 0.6, 0.7], [1, 1, 1.2]), acceleration_level=15.0, speed_gain=0.05)  # noqa: E731
    for with_motion in (False, True):
        a, b = make(), make()
        if with_motion:
            r = a.run(mu, t, qd, qdd)
            steps = [b.step(mu[k], float(t[k]), qd[k], qdd[k]) for k in range(T)]
        else:
            r = a.run(mu, t)
            steps = [b.step(mu[k], float(t[k])) for k in range(T)]
        assert r["contact"].dtype == bool and r["contact"].shape == (T,)
        assert r["collision"].dtype == bool and r["collision"].shape == (T,)
        assert r["contact"].tolist() == [s["contact"] for s in steps]
        assert r["collision"].tolist() == [s["collision"] for s in steps]
        last = steps[-1]
        for key in ("contact_since", "collision_time", "new_collision"):
            assert r[key] == last[key], key
        for key in ("contact_joints", "collision_joints"):
            assert np.array_equal(r[key], last[key]), key
        assert r["collision"].any()  # the random walk does cross
        first = int(np.argmax(r["collision"]))
        assert r["collision"][first:].all()  # latched
        assert r["collision_time"] <= t[first]


def test_detector_run_and_step_agree_on_non_finite_mu():
    """run() and step() must treat a non-finite mu the same way (refused with a ValueError
    naming it, or counted as a crossing)."""
    mu = np.zeros((3, 2))
    mu[1, 0] = np.nan
    t = np.array([0.0, 0.1, 0.2])
    d = cs.Detector([1.0, 1.0])
    try:
        d.step(mu[1], 0.1)
        step_raised = None
    except ValueError as e:
        step_raised = str(e)
    if step_raised is not None:
        fresh = cs.Detector([1.0, 1.0])
        with pytest.raises(ValueError) as e:
            fresh.run(mu, t)
        assert names_argument(str(e.value), "mu") and "row 1" in str(e.value), str(e.value)
        # all or nothing: the latch is not set by the refused batch
        assert not fresh.step(np.zeros(2), 1.0)["collision"]
    else:
        a, b = cs.Detector([1.0, 1.0]), cs.Detector([1.0, 1.0])
        r = a.run(mu, t)
        assert r["collision"].tolist() == [b.step(mu[k], float(t[k]))["collision"] for k in range(3)]


def test_detector_run_refuses_non_finite_speeds_as_step_does():
    """A nan in qd made the levels nan, which count as crossings, so run() latched a collision
    no joint saw (step() refused it); a nan qdd silently dropped the accelerating levels. Both
    are refused, naming the argument and the row, and the refused batch leaves no trace."""
    mu = np.zeros((3, 2))
    t = np.array([0.0, 0.1, 0.2])
    for arg in ["qd", "qdd"]:
        bad = np.zeros((3, 2))
        bad[1, 0] = np.nan
        d = cs.Detector([1.0, 1.0], accelerating=([2.0, 2.0], [3.0, 3.0]), acceleration_level=5.0)
        with pytest.raises(ValueError, match=rf"{arg}: row 1 column 0 is not finite"):
            d.run(mu, t, **{arg: bad})
        with pytest.raises(ValueError, match=arg):
            d.step(mu[1], 0.1, **{arg: bad[1]})
        assert not d.run(mu, t)["collision"].any()


def test_detector_refuses_time_going_back_until_reset():
    """The latch keeps the time of the first crossing: time may not go back (equal times are
    fine), in step() or within or across run() batches, until reset()."""
    d = cs.Detector([1.0])
    d.step(np.zeros(1), 1.0)
    d.step(np.zeros(1), 1.0)
    with pytest.raises(ValueError, match="goes back from 1.0 to 0.5"):
        d.step(np.array([5.0]), 0.5)
    with pytest.raises(ValueError, match=r"t: row 0"):
        d.run(np.array([[5.0], [5.0]]), np.array([0.5, 2.0]))
    with pytest.raises(ValueError, match=r"t: row 2 goes back"):
        d.run(np.array([[0.0], [0.0], [5.0]]), np.array([1.0, 1.5, 1.2]))
    assert not d.step(np.zeros(1), 3.0)["collision"], "the refused batches left no trace"
    d.reset()
    r = d.run(np.array([[5.0], [0.0]]), np.array([0.0, 0.1]))
    assert r["collision_time"] == 0.0


def test_detector_levels_are_ordered():
    """The collision level may not be below the contact level (contact would then miss what
    collision saw), nor the accelerating pair's; acceleration_level alone switches nothing."""
    for make, arg in [
        (lambda: cs.Detector([1.0, 2.0], [1.5, 1.5]), "collision"),
        (lambda: cs.Detector([1.0], accelerating=([3.0], [2.0]), acceleration_level=1.0), "accelerating"),
        (lambda: cs.Detector([1.0], acceleration_level=1.0), "acceleration_level"),
    ]:
        with pytest.raises(ValueError, match=arg):
            make()
    cs.Detector([1.0, 2.0], [1.0, 2.0])  # equal levels are one level


def test_detector_refuses_non_finite_time():
    d = cs.Detector([1.0])
    with pytest.raises(ValueError) as e:
        d.step(np.array([5.0]), np.nan)
    assert names_argument(str(e.value), "t"), str(e.value)
    with pytest.raises(ValueError) as e:
        cs.Detector([1.0]).run(np.array([[0.0], [5.0]]), np.array([0.0, np.inf]))
    assert names_argument(str(e.value), "t"), str(e.value)


def test_detector_errors_name_the_argument():
    cases = [
        ("contact", lambda: cs.Detector([1.0, -1.0])),
        ("contact", lambda: cs.Detector([1.0, np.nan])),
        ("contact", lambda: cs.Detector(np.zeros(0))),
        ("collision", lambda: cs.Detector([1.0, 1.0], [1.0, 1.0, 1.0])),
        ("collision", lambda: cs.Detector([1.0, 1.0], -2.0)),
        ("acceleration_level", lambda: cs.Detector([1.0], accelerating=([1.0], [2.0]))),
        ("accelerating[0]", lambda: cs.Detector([1.0], accelerating=([-1.0], [2.0]), acceleration_level=1.0)),
        ("speed_gain", lambda: cs.Detector([1.0, 1.0], speed_gain=[1.0])),
    ]
    for arg, make in cases:
        with pytest.raises(ValueError) as e:
            make()
        assert arg in str(e.value), (arg, str(e.value))
    d = cs.Detector([1.0, 1.0])
    for kwargs, arg in [
        ({"mu": np.zeros(3), "t": 0.0}, "mu"),
        ({"mu": np.array([0.0, np.nan]), "t": 0.0}, "mu"),
        ({"mu": np.zeros(2), "t": 0.0, "qd": np.zeros(3)}, "qd"),
        ({"mu": np.zeros(2), "t": 0.0, "qdd": np.zeros(1)}, "qdd"),
    ]:
        with pytest.raises(ValueError) as e:
            d.step(**kwargs)
        assert names_argument(str(e.value), arg), (arg, str(e.value))
    for args, arg in [
        ((np.zeros((4, 3)), np.arange(4.0)), "mu"),
        ((np.zeros((4, 2)), np.arange(3.0)), "t"),
        ((np.zeros((4, 2)), np.arange(4.0), np.zeros((3, 2))), "qd"),
        ((np.zeros((4, 2)), np.arange(4.0), None, np.zeros((4, 1))), "qdd"),
    ]:
        with pytest.raises(ValueError) as e:
            d.run(*args)
        assert names_argument(str(e.value), arg), (arg, str(e.value))


# ---------------------------------------------------------------------------
# contact link (58) on a chain and on a tree
# ---------------------------------------------------------------------------

LWR_BODIES = ["lwr_link_1", "lwr_link_2", "lwr_link_3", "lwr_link_4", "lwr_link_5", "lwr_link_6", "lwr_link_7"]


def random_q(model, rng, shrink=0.8):
    lim = model.position_limits
    return rng.uniform(shrink * lim[:, 0], shrink * lim[:, 1])


def test_contact_link_on_chain(lwr):
    rng = np.random.default_rng(4)
    n = lwr.dof
    for trial in range(30):
        k = trial % n
        link = LWR_BODIES[k]
        q = random_q(lwr, rng)
        f = rng.normal(0, 20, 3)
        mu = lwr.jacobian(q, link, rng.uniform(-0.05, 0.05, 3))[:3].T @ f
        if abs(mu[k]) < 1e-3:
            continue  # force through the joint axis: (58) cannot see joint k
        name, consistent, joints = cs.contact_link(lwr, mu, 1e-9)
        assert name == link
        assert consistent is True
        assert joints.dtype == bool and joints.shape == (n,)
        assert not joints[k + 1 :].any()  # structurally zero beyond the contact link (57)
        assert joints[k]
    # the flange is fixed to link 7
    q = random_q(lwr, rng)
    mu = lwr.jacobian(q, "lwr_flange", [0.05, 0.0, 0.0])[:3].T @ np.array([1.0, 2.0, 3.0])
    assert cs.contact_link(lwr, mu, 1e-9)[0] == "lwr_link_7"
    # nothing above threshold
    name, consistent, joints = cs.contact_link(lwr, 0.01 * np.ones(n), 0.1)
    assert name is None and consistent is True and not joints.any()
    # per-joint thresholds: only joints above their own level count
    mu = np.array([0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.0])
    name, _, joints = cs.contact_link(lwr, mu, [0.1, 0.1, 0.1, 0.6, 0.1, 0.1, 0.1])
    assert name == "lwr_link_3" and joints.tolist() == [True, True, True, False, False, False, False]
    # a chain is always consistent
    mu = np.zeros(n)
    mu[[0, 5]] = 1.0
    assert cs.contact_link(lwr, mu, 0.1)[:2] == ("lwr_link_6", True)


def test_contact_link_on_tree(hand):
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.7, 0.02, 0.02])
    f = np.array([1.0, 2.0, -3.0])
    left = hand.jacobian(q, "panda_leftfinger", [0.0, 0.01, 0.02])[:3].T @ f
    right = hand.jacobian(q, "panda_rightfinger", [0.0, -0.01, 0.02])[:3].T @ f
    name, consistent, joints = cs.contact_link(hand, left, 1e-9)
    assert (name, consistent) == ("panda_leftfinger", True)
    assert joints.tolist() == [True] * 8 + [False]
    name, consistent, joints = cs.contact_link(hand, right, 1e-9)
    assert (name, consistent) == ("panda_rightfinger", True)
    assert joints.tolist() == [True] * 7 + [False, True]
    # joints flagged on both fingers do not lie on one path from the base
    name, consistent, joints = cs.contact_link(hand, left + right, 1e-9)
    assert consistent is False
    assert joints[7] and joints[8]
    mu = np.zeros(9)
    mu[[7, 8]] = 1.0
    assert cs.contact_link(hand, mu, 0.1)[1] is False
    # a contact on the hand (fixed to link 8, fixed to link 7): consistent, the arm's last body
    hand_mu = hand.jacobian(q, "panda_hand", [0.0, 0.03, 0.05])[:3].T @ f
    name, consistent, joints = cs.contact_link(hand, hand_mu, 1e-9)
    assert consistent is True and name == "panda_link7" and not joints[7:].any()


def test_contact_link_errors(lwr):
    with pytest.raises(ValueError) as e:
        cs.contact_link(lwr, np.zeros(6), 0.1)
    assert names_argument(str(e.value), "mu")
    with pytest.raises(ValueError) as e:
        cs.contact_link(lwr, np.zeros(7), -0.1)
    assert names_argument(str(e.value), "threshold")


# ---------------------------------------------------------------------------
# line of action (63)-(64)
# ---------------------------------------------------------------------------


def test_line_of_action():
    rng = np.random.default_rng(5)
    for _ in range(20):
        f = rng.normal(0, 10, 3)
        r = rng.normal(0, 1, 3)
        point, direction = cs.line_of_action(f, np.cross(r, f))
        d = f / np.linalg.norm(f)
        assert np.allclose(direction, d, rtol=0, atol=1e-14)
        assert np.allclose(point, r - (r @ d) * d, rtol=0, atol=1e-12)  # closest point to the origin
        assert abs(point @ d) < 1e-12
        # any point of the line gives the same line
        p2, d2 = cs.line_of_action(f, np.cross(r + 3.0 * d, f))
        assert np.allclose(p2, point, atol=1e-12) and np.allclose(d2, d, atol=1e-14)
    assert cs.line_of_action(np.zeros(3), np.ones(3)) is None
    for args, arg in [((np.zeros(2), np.zeros(3)), "force"), ((np.ones(3), [0.0, np.nan, 0.0]), "moment")]:
        with pytest.raises(ValueError) as e:
            cs.line_of_action(*args)
        assert names_argument(str(e.value), arg)


# ---------------------------------------------------------------------------
# isolation and identification on random contacts
# ---------------------------------------------------------------------------

#: outer collision cylinders of lwr4.urdf (link frame): (centre z, radius, half length). On
#: link 7 the tool flange of lwr_flange (r 0.045 m, 0.078 + 0.03 m up) is the outer surface:
#: it encloses link 7's own small disc once cylinders are rounded into capsules.
CYLINDERS = {"lwr_link_6": (0.0, 0.06, 0.05), "lwr_link_7": (0.108, 0.045, 0.03)}


def well_conditioned_q(model, link, point, rng):
    for _ in range(100):
        q = random_q(model, rng)
        s = np.linalg.svd(model.jacobian(q, link, point), compute_uv=False)
        if s.min() > 2e-2:
            return q
    raise AssertionError("no well-conditioned configuration found")


def surface_contact(rng, link, on_cap=False):
    """A point on the collision cylinder of `link` (link frame), its outward normal and an
    inward force direction (link frame)."""
    zc, r, h = CYLINDERS[link]
    if on_cap:
        rho, a = r * np.sqrt(rng.uniform(0, 0.8)), rng.uniform(0, 2 * np.pi)
        p = np.array([rho * np.cos(a), rho * np.sin(a), zc + h])
        normal = np.array([0.0, 0.0, 1.0])
    else:
        a = rng.uniform(0, 2 * np.pi)
        p = np.array([r * np.cos(a), r * np.sin(a), zc + rng.uniform(-0.8, 0.8) * h])
        normal = np.array([np.cos(a), np.sin(a), 0.0])
    tangent = rng.normal(size=3)
    tangent -= (tangent @ normal) * normal
    direction = -normal + 0.6 * tangent / np.linalg.norm(tangent) * rng.uniform(0, 1)
    return p, normal, direction / np.linalg.norm(direction)


@pytest.mark.parametrize("capsules", [False, True])
def test_isolate_random_contacts_on_distal_links(lwr, capsules):
    rng = np.random.default_rng(6 + capsules)
    checked = 0
    for trial in range(24):
        link = ["lwr_link_6", "lwr_link_7"][trial % 2]
        on_cap = (not capsules) and trial % 3 == 0
        p, _, d_local = surface_contact(rng, link, on_cap)
        q = well_conditioned_q(lwr, link, p, rng)
        pose = lwr.forward_kinematics(q)[link]
        R, o = pose[:3, :3], pose[:3, 3]
        p_world = R @ p + o
        f = R @ d_local * rng.uniform(5, 40)
        mu = lwr.jacobian(q, link, p)[:3].T @ f
        k = lwr.link_names.index(link) - 1
        if abs(mu[k]) < 1e-4:
            continue
        iso = cs.isolate(lwr, q, mu, 1e-9, capsules=capsules, damping_on=False)
        assert iso["link"] == link and iso["consistent"] is True
        assert iso["joints"][: k + 1].all() and not iso["joints"][k + 1 :].any()
        w = iso["wrench"]
        assert w["rank"] == 6 and w["damping"] == 0.0
        assert np.allclose(w["point"], o, rtol=0, atol=1e-12)  # at the link frame (61)
        assert np.allclose(w["force"], f, rtol=0, atol=1e-8 * np.linalg.norm(f))
        assert np.allclose(w["moment"], np.cross(p_world - o, f), rtol=0, atol=1e-8 * np.linalg.norm(f))
        # the line of action passes through the true contact point, along the force
        lp, ld = iso["line_point"], iso["line_direction"]
        assert np.allclose(ld, f / np.linalg.norm(f), rtol=0, atol=1e-9)
        off = (p_world - lp) - ((p_world - lp) @ ld) * ld
        assert np.linalg.norm(off) < 1e-8
        # the force pushes: the entry point A is the contact point, B lies further along
        assert iso["push"] is not None and iso["pull"] is not None
        assert np.allclose(iso["push"], p_world, rtol=0, atol=1e-8), (link, on_cap)
        assert (iso["pull"] - iso["push"]) @ ld > 0
        # the same wrench from external_wrench at the link frame
        ew = cs.external_wrench(lwr, q, link, mu, threshold=1e-9, damping_on=False)
        for key in ("force", "moment", "point"):
            assert np.allclose(ew[key], w[key], rtol=0, atol=1e-12), key
        # damping does not act on a well-conditioned Jacobian
        iso_d = cs.isolate(lwr, q, mu, 1e-9, capsules=capsules)
        assert np.allclose(iso_d["push"], iso["push"], rtol=0, atol=1e-10)
        checked += 1
    assert checked >= 18


def test_isolate_proximal_links_and_no_contact(lwr):
    """On links with fewer than 6 joints only part of the wrench is identifiable: the
    minimum-norm estimate still reproduces the residual, J_i^T F = mu, and no line of action
    or contact point is claimed from it."""
    rng = np.random.default_rng(8)
    for k, link in enumerate(LWR_BODIES[:5]):
        q = random_q(lwr, rng)
        p = np.array([0.06, 0.0, 0.05])
        mu = lwr.jacobian(q, link, p)[:3].T @ rng.normal(0, 20, 3)
        iso = cs.isolate(lwr, q, mu, 1e-9, damping_on=False)
        assert iso["link"] == link
        w = iso["wrench"]
        J = lwr.jacobian(q, link)
        assert w["rank"] == np.linalg.matrix_rank(J, tol=1e-9) <= k + 1
        assert np.allclose(J.T @ np.r_[w["force"], w["moment"]], mu, rtol=0, atol=1e-9)
        # (61) loses information below rank 6: the minimum-norm wrench's line of action was
        # 3 cm (link 4) to 5 m (link 3) off the true point, so no line or point is given.
        assert iso["line_point"] is None and iso["push"] is None and iso["pull"] is None
    iso = cs.isolate(lwr, random_q(lwr, rng), np.zeros(7), 0.1)
    assert iso["link"] is None and iso["wrench"] is None
    assert iso["line_point"] is None and iso["push"] is None and iso["pull"] is None


def test_external_wrench_at_known_point_and_bounds(lwr):
    rng = np.random.default_rng(9)
    for trial in range(10):
        link = ["lwr_link_6", "lwr_link_7", "lwr_flange"][trial % 3]
        p = rng.uniform(-0.06, 0.06, 3)
        q = well_conditioned_q(lwr, link, p, rng)
        pose = lwr.forward_kinematics(q)[link]
        f = rng.normal(0, 20, 3)
        J = lwr.jacobian(q, link, p)
        mu = J[:3].T @ f
        th = np.full(7, 0.05)
        w = cs.external_wrench(lwr, q, link, mu, point=p, threshold=th, damping_on=False)
        assert w["rank"] == 6 and w["damping"] == 0.0 and np.isfinite(w["condition"])
        assert np.allclose(w["point"], pose[:3, :3] @ p + pose[:3, 3], rtol=0, atol=1e-12)
        assert np.allclose(w["force"], f, rtol=0, atol=1e-8 * np.linalg.norm(f))
        assert np.allclose(w["moment"], 0.0, rtol=0, atol=1e-8 * np.linalg.norm(f))  # a pure force
        # the bound holds for every residual error within the thresholds
        for _ in range(20):
            delta = rng.uniform(-1, 1, 7) * th
            w2 = cs.external_wrench(lwr, q, link, mu + delta, point=p, damping_on=False)
            assert np.all(np.abs(w2["force"] - w["force"]) <= w["force_bound"] + 1e-12)
            assert np.all(np.abs(w2["moment"] - w["moment"]) <= w["moment_bound"] + 1e-12)
        assert np.all(w["force_bound"] > 0)
        wd = cs.external_wrench(lwr, q, link, mu, point=list(p))
        assert np.allclose(wd["force"], f, rtol=0, atol=1e-6 * np.linalg.norm(f))


def test_external_wrench_errors(lwr):
    q = np.full(7, 0.3)
    with pytest.raises(KeyError):
        cs.external_wrench(lwr, q, "no_such_link", np.zeros(7))
    with pytest.raises(ValueError) as e:
        cs.external_wrench(lwr, q, "lwr_link_0", np.zeros(7))  # the fixed base
    assert "lwr_link_0" in str(e.value)
    for kwargs, arg in [
        ({"mu": np.zeros(6)}, "mu"),
        ({"mu": np.r_[np.zeros(6), np.nan]}, "mu"),
        ({"mu": np.zeros(7), "point": np.zeros(2)}, "point"),
        ({"mu": np.zeros(7), "threshold": -1.0}, "threshold"),
    ]:
        with pytest.raises(ValueError) as e:
            cs.external_wrench(lwr, q, "lwr_link_6", **kwargs)
        assert names_argument(str(e.value), arg), (arg, str(e.value))
    with pytest.raises(ValueError) as e:
        cs.external_wrench(lwr, q[:6], "lwr_link_6", np.zeros(7))
    assert names_argument(str(e.value), "q")
    with pytest.raises(ValueError) as e:
        cs.isolate(lwr, q, np.zeros(7), np.ones(6))
    assert names_argument(str(e.value), "threshold")


# ---------------------------------------------------------------------------
# virtual wrist sensor (66) and payload (Fig. 17)
# ---------------------------------------------------------------------------

MASS = 2.4
COM = np.array([0.01, -0.02, 0.05])  # flange frame


def payload_samples(model, rng, count):
    g = model.gravity_vector
    Q, MU, poses = [], [], []
    for _ in range(count):
        q = well_conditioned_q(model, "lwr_flange", None, rng)
        pose = model.forward_kinematics(q)["lwr_flange"]
        F = MASS * g
        M = np.cross(pose[:3, :3] @ COM, F)
        mu = model.jacobian(q, "lwr_flange").T @ np.r_[F, M]
        Q.append(q)
        MU.append(mu)
        poses.append(pose)
    return np.array(Q), np.array(MU), poses


def test_virtual_wrist_sensor_static_payload(lwr):
    rng = np.random.default_rng(10)
    Q, MU, poses = payload_samples(lwr, rng, 4)
    F = MASS * lwr.gravity_vector
    for q, mu, pose in zip(Q, MU, poses):
        R = pose[:3, :3]
        w = cs.virtual_wrist_sensor(lwr, q, "lwr_flange", mu)
        assert np.allclose(w["force"], F, rtol=0, atol=1e-9)
        assert np.allclose(w["moment"], np.cross(R @ COM, F), rtol=0, atol=1e-9)
        assert np.allclose(w["point"], pose[:3, 3], rtol=0, atol=1e-12)
        assert w["rank"] == 6
        loc = w["local"]
        assert np.allclose(loc["force"], R.T @ F, rtol=0, atol=1e-9)
        assert np.allclose(loc["moment"], np.cross(COM, R.T @ F), rtol=0, atol=1e-9)
        w_th = cs.virtual_wrist_sensor(lwr, q, "lwr_flange", mu, threshold=0.1)
        assert np.all(w_th["force_bound"] > 0) and np.all(w_th["local"]["force_bound"] > 0)


def test_estimate_payload_static_2_4_kg(lwr):
    rng = np.random.default_rng(11)
    Q, MU, _ = payload_samples(lwr, rng, 5)
    est = cs.estimate_payload(lwr, Q, MU, "lwr_flange")
    assert abs(est["mass"] - MASS) <= 1e-6 * MASS
    assert est["samples"] == 5
    assert est["com_rank"] == 3
    assert np.allclose(est["com"], COM, rtol=0, atol=1e-6)
    # one orientation: the COM component along gravity is not observable, the mass is
    one = cs.estimate_payload(lwr, Q[:1], MU[:1], "lwr_flange")
    assert abs(one["mass"] - MASS) <= 1e-6 * MASS
    assert one["com_rank"] == 2 and one["samples"] == 1
    # the observable part of the COM (perpendicular to gravity in the flange frame) is right
    g_local = np.linalg.solve(lwr.forward_kinematics(Q[0])["lwr_flange"][:3, :3], lwr.gravity_vector)
    g_local /= np.linalg.norm(g_local)
    perp = lambda v: v - (v @ g_local) * g_local  # noqa: E731
    assert np.allclose(perp(one["com"]), perp(COM), rtol=0, atol=1e-6)


def test_wrist_sensor_and_payload_on_rotated_tool_frame(hand):
    """panda_hand_tcp is rotated by -45 deg about z and offset from the last moving body."""
    rng = np.random.default_rng(13)
    c, mass = np.array([0.01, 0.02, 0.03]), 1.3
    F = mass * hand.gravity_vector
    Q, MU = [], []
    for _ in range(4):
        q = random_q(hand, rng, 0.6)
        q[7:] = 0.02
        pose = hand.forward_kinematics(q)["panda_hand_tcp"]
        R = pose[:3, :3]
        mu = hand.jacobian(q, "panda_hand_tcp").T @ np.r_[F, np.cross(R @ c, F)]
        w = cs.virtual_wrist_sensor(hand, q, "panda_hand_tcp", mu, damping_on=False)
        assert np.allclose(w["force"], F, atol=1e-9) and np.allclose(w["point"], pose[:3, 3], atol=1e-12)
        assert np.allclose(w["local"]["force"], R.T @ F, atol=1e-9)
        assert np.allclose(w["local"]["moment"], np.cross(c, R.T @ F), atol=1e-9)
        Q.append(q)
        MU.append(mu)
    est = cs.estimate_payload(hand, np.array(Q), np.array(MU), "panda_hand_tcp")
    assert abs(est["mass"] - mass) <= 1e-6 * mass
    assert est["com_rank"] == 3 and np.allclose(est["com"], c, atol=1e-6)


def test_estimate_payload_errors(lwr):
    rng = np.random.default_rng(12)
    Q, MU, _ = payload_samples(lwr, rng, 3)
    with pytest.raises(ValueError) as e:
        cs.estimate_payload(lwr, Q, MU[:2], "lwr_flange")
    assert names_argument(str(e.value), "mu")
    bad = MU.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError) as e:
        cs.estimate_payload(lwr, Q, bad, "lwr_flange")
    assert "row 1" in str(e.value)
    with pytest.raises(ValueError) as e:
        cs.estimate_payload(lwr, Q[:, :6], MU, "lwr_flange")
    assert names_argument(str(e.value), "q")
    with pytest.raises(ValueError):
        cs.estimate_payload(lwr, Q[:0], MU[:0], "lwr_flange")
    with pytest.raises(ValueError):
        cs.estimate_payload(lwr, Q, MU, "lwr_link_0")
    with pytest.raises(KeyError):
        cs.estimate_payload(lwr, Q, MU, "gripper")
    with pytest.raises(KeyError):
        cs.virtual_wrist_sensor(lwr, Q[0], "gripper", MU[0])


def test_contact_on_axis():
    """(75)-(77): a force through a point of the axis is found there with no error; a line
    passing the axis at 2 cm gives that error; a line parallel to the axis gives None."""
    for x, f in [(0.187, [0.0, 0.0, -9.81]), (0.437, [3.0, -2.0, 5.0])]:
        p = np.array([x, 0.0, 0.0])
        c = cs.contact_on_axis(f, np.cross(p, f), [1.0, 0.0, 0.0])
        assert abs(c["nu"] - x) < 1e-12 and c["error"] < 1e-12
        np.testing.assert_allclose(c["point"], p, atol=1e-12)
    p = np.array([0.3, 0.0, 0.02])
    f = np.array([0.0, 4.0, 0.0])
    c = cs.contact_on_axis(f, np.cross(p, f), [2.0, 0.0, 0.0])
    assert abs(c["nu"] - 0.3) < 1e-12 and abs(c["error"] - 0.02) < 1e-12
    np.testing.assert_allclose(c["point"], [0.3, 0.0, 0.0], atol=1e-12)
    assert cs.contact_on_axis([5.0, 0.0, 0.0], np.cross([0.0, 0.1, 0.0], [5.0, 0.0, 0.0]), [1.0, 0.0, 0.0]) is None
    assert cs.contact_on_axis(np.zeros(3), np.ones(3), [1.0, 0.0, 0.0]) is None
    with pytest.raises(ValueError, match="axis"):
        cs.contact_on_axis(f, f, [1.0, 0.0])
