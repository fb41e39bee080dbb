"""The friction correction tau_F^ (Sec. V of Haddadin, De Luca, Albu-Schaeffer, IEEE T-RO
2017) and its least-squares fit from a collision-free run, through the Python bindings:
the law through the velocity low pass, run() == a loop of step(), recovery of known
parameters, all-or-nothing batches, argument validation, and an observer whose residual
loses a simulated friction once it is given the correction as tau_f.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

cs = pytest.importorskip("collisense")

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "robots"
PLANAR2 = ASSETS / "planar_2r.urdf"

DT = 1e-3
#: Coulomb levels F_c [N m] and viscous coefficients F_v [N m s/rad] of the tests.
FC = np.array([0.5, 1.2])
FV = np.array([0.3, 0.8])


@pytest.fixture(scope="module")
def model():
    # The profile has no friction: the model's rnea is friction free, so every friction
    # torque in the tests is "unmodelled".
    return cs.Model.from_urdf(str(PLANAR2), str(ASSETS / "planar_2r.profile.toml"))


def law(qd, fc=FC, fv=FV, smoothing=0.02):
    """tau_F^ = F_c tanh(v / v_s) + F_v v."""
    return fc * np.tanh(np.asarray(qd) / smoothing) + fv * np.asarray(qd)


def sinusoidal_velocity(T: int, dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """(t (T,), qd (T, 2)): both joints reverse several times, speeds up to 0.4 rad/s."""
    t = dt * np.arange(T)
    qd = np.column_stack([0.4 * np.cos(1.3 * t), 0.3 * np.sin(0.7 * t)])
    return t, qd


def friction_residual(qd):
    """The residual of a friction-free observer on a robot with friction: mu = -tau_F."""
    return -(FC * np.sign(qd) + FV * qd)


# ---------------------------------------------------------------------------
# FrictionCorrection
# ---------------------------------------------------------------------------


def test_correction_equals_the_law_once_the_filter_settles(model):
    c = cs.FrictionCorrection(model, FC, DT, viscous=FV)
    assert np.array_equal(c.coulomb, FC) and np.array_equal(c.viscous, FV) and c.dt == DT
    c.step([0.0, 0.0])  # start at rest: the held velocity has to pass the low pass
    assert np.array_equal(c.step([0.0, 0.0]), [0.0, 0.0])
    held = np.array([0.1, -0.01])  # joint 2 inside the tanh's smoothing band
    for _ in range(2000):
        out = c.step(held)
    # 2 s at 5 Hz: the filter's memory of the start is exp(-2 pi 5 2) ~ 1e-27, below rounding.
    np.testing.assert_allclose(out, law(held), rtol=1e-12, atol=0)
    assert out[0] > 0 > out[1]
    # A scalar coefficient applies to every joint; viscous defaults to 0.
    d = cs.FrictionCorrection(model, 0.7, DT)
    assert np.array_equal(d.coulomb, [0.7, 0.7]) and np.array_equal(d.viscous, [0.0, 0.0])
    # Through the low pass a velocity step reaches 1 - 1/e after 1 / (2 pi f) (purely viscous).
    e = cs.FrictionCorrection(model, 0.0, 1e-4, viscous=1.0, velocity_filter_hz=5.0)
    e.step([0.0, 0.0])
    steps = round(1.0 / (2 * np.pi * 5.0) / 1e-4)
    out = e.run(np.ones((steps, 2)))[-1]
    np.testing.assert_allclose(out, 1.0 - np.exp(-1.0), atol=2e-3)


def test_correction_run_equals_a_loop_of_step(model):
    rng = np.random.default_rng(3)
    T = 400
    qd = 0.3 * np.cumsum(rng.normal(size=(T, 2)), axis=0) / np.sqrt(T)
    times = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, T))  # irregular timestamps
    for t in (None, times):
        a = cs.FrictionCorrection(model, FC, DT, viscous=FV, smoothing=0.05, velocity_filter_hz=8.0)
        b = cs.FrictionCorrection(model, FC, DT, viscous=FV, smoothing=0.05, velocity_filter_hz=8.0)
        ra = a.run(qd, t=t)
        rb = np.array([b.step(qd[k], t=None if t is None else t[k]) for k in range(T)])
        assert ra.shape == (T, 2)
        assert np.array_equal(ra, rb)
        # the clock and the filter continue across calls: two halves are the whole
        h = cs.FrictionCorrection(model, FC, DT, viscous=FV, smoothing=0.05, velocity_filter_hz=8.0)
        halves = np.vstack([
            h.run(qd[: T // 2], t=None if t is None else t[: T // 2]),
            h.run(qd[T // 2 :], t=None if t is None else t[T // 2 :]),
        ])
        assert np.array_equal(halves, ra)
    # reset forgets the filter and the clock: the same run again gives the same output
    a.reset()
    assert np.array_equal(a.run(qd, t=times), ra)


def test_correction_refused_run_leaves_it_as_it_was(model):
    a = cs.FrictionCorrection(model, FC, DT, viscous=FV)
    twin = cs.FrictionCorrection(model, FC, DT, viscous=FV)
    _, qd = sinusoidal_velocity(200)
    a.run(qd[:100])
    twin.run(qd[:100])
    bad = qd[100:].copy()
    bad[37, 1] = np.nan
    with pytest.raises(ValueError, match=r"row 37: qd\[1\] is not finite"):
        a.run(bad)
    with pytest.raises(ValueError, match=r"row 0: t: the sample time must advance"):
        a.run(qd[100:], t=np.zeros(100))  # t = 0 is before the last sample (0.099)
    with pytest.raises(ValueError, match=r"qd\[0\] is not finite"):
        a.step([np.nan, 0.0])
    assert np.array_equal(a.run(qd[100:]), twin.run(qd[100:]))


# ---------------------------------------------------------------------------
# FrictionFit
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(("filter_hz", "tol_c", "tol_v"), [(5.0, 5e-3, 1e-2), (50.0, 5e-4, 1e-3)])
def test_fit_recovers_coulomb_and_viscous_friction(model, filter_hz, tol_c, tol_v):
    _, qd = sinusoidal_velocity(20000)
    mu = friction_residual(qd)
    fit = cs.FrictionFit(model, DT, min_speed=0.05, velocity_filter_hz=filter_hz)
    fit.add(qd, mu)
    p = fit.solve()
    assert set(p) == {"coulomb", "viscous", "samples", "rms"}
    assert np.issubdtype(p["samples"].dtype, np.integer) and p["samples"].shape == (2,)
    # The synthetic mu follows the raw velocity, the fit regresses on the low-passed one
    # (lag tau = 1 / (2 pi f) = 32 ms at 5 Hz): a per-sample mismatch of about
    # F_v tau |vdot| <= 0.8 * 0.032 * 0.21 ~ 5e-3 N m at 5 Hz, ten times less at 50 Hz
    # (the lag, 1.7e-2 rad/s at most, stays below min_speed, so no sample has a wrong
    # sign). The mismatch is in quadrature with v and mostly averages out over the
    # several periods (observed: 8e-4 / 2e-3 on F_c / F_v at 5 Hz); the tolerances keep a
    # margin of about 5 and scale with the lag, and are far below what a swapped or
    # dropped term would give (0.3 N m and more).
    np.testing.assert_allclose(p["coulomb"], FC, atol=tol_c, rtol=0)
    np.testing.assert_allclose(p["viscous"], FV, atol=tol_v, rtol=0)
    # most samples are above min_speed (|v| < 0.05 for ~10 % of a 0.3-0.4 rad/s sine)
    assert (p["samples"] > 15000).all() and (p["samples"] <= 20000).all()
    # the residual rms is the mismatch above, not more
    lag = 1.0 / (2 * np.pi * filter_hz)
    bound = FV * lag * np.array([0.4 * 1.3, 0.3 * 0.7])
    assert (p["rms"] > 0).all() and (p["rms"] <= bound).all(), (p["rms"], bound)


def test_fit_in_batches_equals_one_batch(model):
    t, qd = sinusoidal_velocity(3000)
    mu = friction_residual(qd)
    whole = cs.FrictionFit(model, DT)
    whole.add(qd, mu)
    parts = cs.FrictionFit(model, DT)
    for k in range(0, 3000, 700):  # the clock continues: t = None resumes at last + dt
        parts.add(qd[k : k + 700], mu[k : k + 700])
    # explicit times override the nominal dt (accumulated like the clock: 0, dt, dt + dt, ...)
    timed = cs.FrictionFit(model, 0.5)
    timed.add(qd, mu, t=np.concatenate([[0.0], np.cumsum(np.full(len(t) - 1, DT))]))
    a, b, c = whole.solve(), parts.solve(), timed.solve()
    for key in a:
        assert np.array_equal(a[key], b[key]), key
        assert np.array_equal(a[key], c[key]), key
    # no sample: zero friction
    empty = cs.FrictionFit(model, DT).solve()
    assert np.array_equal(empty["samples"], [0, 0]) and not empty["coulomb"].any()


def test_fit_new_run_joins_recordings(model):
    """Two recordings, each with time from 0: add() refuses the second until new_run();
    then the fit equals the sums of both (samples add up)."""
    _, qd = sinusoidal_velocity(2000)
    mu = friction_residual(qd)
    fit = cs.FrictionFit(model, DT)
    t = DT * np.arange(1000)
    fit.add(qd[:1000], mu[:1000], t=t)
    with pytest.raises(ValueError, match="must advance"):
        fit.add(qd[1000:], mu[1000:], t=t)
    one = fit.solve()
    fit.new_run()
    fit.add(qd[1000:], mu[1000:], t=t)
    both = fit.solve()
    alone = cs.FrictionFit(model, DT)
    alone.add(qd[1000:], mu[1000:], t=t)
    assert np.array_equal(both["samples"], one["samples"] + alone.solve()["samples"])


def test_fit_refused_batch_leaves_the_fit_as_it_was(model):
    _, qd = sinusoidal_velocity(2000)
    mu = friction_residual(qd)
    fit = cs.FrictionFit(model, DT)
    fit.add(qd[:1000], mu[:1000])
    before = fit.solve()
    bad = mu[1000:].copy()
    bad[7, 1] = np.nan  # rows 0..6 are fine and would be pushed first
    with pytest.raises(ValueError, match=r"row 7: mu\[1\] is not finite"):
        fit.add(qd[1000:], bad)
    after = fit.solve()
    for key in before:
        assert np.array_equal(before[key], after[key]), key
    bad_qd = qd[1000:].copy()
    bad_qd[500, 0] = np.inf
    with pytest.raises(ValueError, match=r"row 500: qd\[0\] is not finite"):
        fit.add(bad_qd, mu[1000:])
    times = DT * np.arange(1000, 2000)
    times[300] = times[299]  # time does not advance at row 300
    with pytest.raises(ValueError, match=r"row 300: t: the sample time must advance"):
        fit.add(qd[1000:], mu[1000:], t=times)
    with pytest.raises(ValueError, match=r"mu: expected shape \(1000, 2\)"):
        fit.add(qd[1000:], mu[1000:1500])
    after = fit.solve()
    for key in before:
        assert np.array_equal(before[key], after[key]), key
    # and the filter and the clock are as they were too: finishing the run gives the fit
    # of a run that never saw the refused batches
    fit.add(qd[1000:], mu[1000:])
    clean = cs.FrictionFit(model, DT)
    clean.add(qd, mu)
    for key, value in clean.solve().items():
        assert np.array_equal(fit.solve()[key], value), key


# ---------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"coulomb": -0.1}, "coulomb: must be finite and >= 0"),
        ({"coulomb": [0.5, -0.1]}, "coulomb: must be finite and >= 0"),
        ({"coulomb": [0.5, np.nan]}, r"coulomb\[1\] is not finite"),
        ({"coulomb": np.inf}, "coulomb: must be finite and >= 0"),
        ({"coulomb": [0.5, 0.5, 0.5]}, r"coulomb: expected shape \(2,\)"),
        ({"coulomb": 0.5, "viscous": -1.0}, "viscous: must be finite and >= 0"),
        ({"coulomb": 0.5, "viscous": [0.1, np.nan]}, r"viscous\[1\] is not finite"),
        ({"coulomb": 0.5, "smoothing": 0.0}, "smoothing velocity must be finite and > 0"),
        ({"coulomb": 0.5, "velocity_filter_hz": np.inf}, "velocity filter must be finite and > 0"),
        ({"coulomb": 0.5, "velocity_filter_hz": -5.0}, "velocity filter must be finite and > 0"),
        ({"coulomb": 0.5, "dt": 0.0}, "dt: must be finite and > 0"),
    ],
)
def test_correction_refuses_bad_parameters(model, kwargs, message):
    kwargs = {"dt": DT, **kwargs}
    with pytest.raises(ValueError, match=message):
        cs.FrictionCorrection(model, **kwargs)


def test_zero_friction_is_allowed_and_gives_zero(model):
    c = cs.FrictionCorrection(model, 0.0, DT, viscous=[0.0, 0.0])
    assert np.array_equal(c.run(np.ones((5, 2))), np.zeros((5, 2)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"min_speed": 0.0}, "minimum speed must be finite and > 0"),
        ({"min_speed": np.nan}, "minimum speed must be finite and > 0"),
        ({"velocity_filter_hz": -1.0}, "velocity filter must be finite and > 0"),
        ({"dt": np.nan}, "dt: must be finite and > 0"),
    ],
)
def test_fit_refuses_bad_parameters(model, kwargs, message):
    kwargs = {"dt": DT, **kwargs}
    with pytest.raises(ValueError, match=message):
        cs.FrictionFit(model, **kwargs)


def test_bad_samples_raise_value_error(model):
    c = cs.FrictionCorrection(model, FC, DT)
    with pytest.raises(ValueError, match=r"qd: expected shape \(2,\)"):
        c.step([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="t: must be finite"):
        c.step([0.1, 0.2], t=np.nan)
    with pytest.raises(ValueError, match=r"t: expected shape \(3,\)"):
        c.run(np.zeros((3, 2)), t=np.zeros(4))
    fit = cs.FrictionFit(model, DT)
    with pytest.raises(ValueError, match=r"qd: expected shape \(T, 2\)"):
        fit.add(np.zeros((3, 3)), np.zeros((3, 2)))


# ---------------------------------------------------------------------------
# end to end: the observer with the correction
# ---------------------------------------------------------------------------


def test_momentum_observer_with_the_correction_removes_the_friction(model):
    T = 3000
    t = DT * np.arange(T)
    v = np.array([0.5, -0.3])
    q = np.array([0.2, 0.4]) + t[:, None] * v
    qd = np.tile(v, (T, 1))
    # The robot: tau = M qdd + C qd + g + tau_F (1) with qdd = 0, no contact; Coulomb and
    # viscous friction with a hard sign. At |v| >= 0.3 rad/s = 15 v_s, tanh(v / v_s)
    # differs from sgn(v) by < 1e-12, so the correction can cancel it.
    friction = FC * np.sign(qd) + FV * qd
    tau = np.array([model.rnea(q[k], qd[k], np.zeros(2)) for k in range(T)]) + friction

    plain = cs.MomentumObserver(model, 50.0, DT).run(q, qd, tau)
    tau_f = cs.FrictionCorrection(model, FC, DT, viscous=FV).run(qd)
    corrected = cs.MomentumObserver(model, 50.0, DT).run(q, qd, tau, tau_f=tau_f)

    # With K_O = 50/s the residual has converged after 1 s (exp(-50) ~ 2e-22). On exact
    # samples the observer is exact up to the trapezoid rule's error (observed ~6e-10).
    settled = slice(1000, None)
    # uncorrected, the friction shows up as an "external" torque mu -> -tau_F ...
    np.testing.assert_allclose(plain[settled], -friction[settled], atol=1e-6, rtol=0)
    assert np.abs(plain[-1]).min() > 0.6
    # ... and with tau_f it is gone (from the first sample: the filter starts at v).
    assert np.abs(corrected).max() < 1e-6
    # the fit from the uncorrected residual at one speed gives the total level as Coulomb
    # (one speed: the regressors are collinear, F_c = F_c + F_v |v|, F_v = 0)
    fit = cs.FrictionFit(model, DT)
    fit.add(qd[settled], plain[settled])
    p = fit.solve()
    np.testing.assert_allclose(p["coulomb"], FC + FV * np.abs(v), atol=1e-6)
    assert np.array_equal(p["viscous"], [0.0, 0.0])
