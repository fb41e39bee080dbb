"""The monitoring classes of collisense (Table I/II of Haddadin, De Luca, Albu-Schaeffer,
IEEE T-RO 2017): run() == a loop of step(), reset(), argument validation with naming errors,
all-or-nothing run(), and the physics of the observers on a small ideal simulation.

Equation numbers are the survey's.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

cs = pytest.importorskip("collisense")

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "robots"
LWR4 = ASSETS / "lwr4.urdf"
PLANAR3 = ASSETS / "planar_3r.urdf"

DT = 1e-3
#: Reflected motor inertias B of the lwr4 profile (link side) [kg m^2].
B_LWR = np.array([16.0, 16.0, 8.0, 8.0, 2.0, 2.0, 2.0])
#: Joint stiffness K_J of the lwr4 profile [N m/rad].
K_LWR = np.array([10000.0, 10000.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0])


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def names_argument(message: str, arg: str) -> bool:
    """True if `arg` appears in `message` as a whole identifier (not as part of `tau_m`)."""
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(arg)}(?![A-Za-z0-9_])", message) is not None


def names_row(message: str, k: int) -> bool:
    return re.search(rf"\brow {k}\b", message) is not None


@pytest.fixture(scope="module")
def lwr():
    return cs.Model.from_urdf(str(LWR4))


def trajectory(model, T: int, seed: int = 0, t0: float = 0.0, dt: float = DT) -> dict:
    """Smooth, in-range samples of every signal a monitor can read, keyed by argument name."""
    rng = np.random.default_rng(seed)
    n = model.dof
    lim = model.position_limits
    centre = 0.5 * (lim[:, 0] + lim[:, 1]) + rng.uniform(-0.3, 0.3, n)
    amp = rng.uniform(0.05, 0.3, n)
    w = rng.uniform(2.0, 8.0, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    t = t0 + dt * np.arange(T)
    s = np.sin(w * t[:, None] + ph)
    c = np.cos(w * t[:, None] + ph)
    q = centre + amp * s
    qd = amp * w * c
    qdd = -amp * w**2 * s
    tau_ext = 0.5 * np.sin(3.0 * t[:, None] + np.arange(n))
    tau_j = np.array([model.rnea(q[k], qd[k], qdd[k]) for k in range(T)]) - tau_ext
    tau_f = 0.2 * np.cos(5.0 * t[:, None] + np.arange(n))
    theta_dot = qd + 0.01 * np.cos(7.0 * t[:, None])
    tau_m = tau_j + B_LWR[:n] * qdd + tau_f
    return {
        "t": t,
        "q": q,
        "qd": qd,
        "qdd": qdd,
        "tau": tau_j,
        "tau_j": tau_j,
        "tau_m": tau_m,
        "tau_f": tau_f,
        "theta_dot": theta_dot,
        "q_des": q + 1e-3 * s,
        "qd_des": qd + 1e-3 * c,
        "qdd_des": qdd,
    }


def irregular_times(T: int, seed: int = 1, t0: float = 0.25) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return t0 + np.concatenate([[0.0], np.cumsum(DT * rng.uniform(0.3, 2.5, T - 1))])


@dataclass
class Spec:
    """How to build one monitor and call it: positional signals, keyword signals."""

    id: str
    make: Callable
    args: tuple
    kw: tuple = ()
    required_kw: tuple = ()
    scalar: bool = False
    timed: bool = True  # stateful: refuses a time that does not advance
    range_arg: str = "tau"  # an argument whose range the core checks (effort limits)

    @property
    def required(self) -> tuple:
        return self.args + self.required_kw

    @property
    def every(self) -> tuple:
        return self.args + self.kw

    def step(self, obj, data, k, t=None, drop=()):
        pos = [data[a][k] for a in self.args]
        kws = {a: data[a][k] for a in self.kw if a not in drop}
        return obj.step(*pos, t=t, **kws)

    def run(self, obj, data, t=None, rows=slice(None), drop=()):
        pos = [data[a][rows] for a in self.args]
        kws = {a: data[a][rows] for a in self.kw if a not in drop}
        return obj.run(*pos, t=t, **kws)

    def loop(self, obj, data, t=None, rows=None):
        T = len(data["q"]) if rows is None else rows
        out = []
        for k in range(T):
            out.append(self.step(obj, data, k, t=None if t is None else float(t[k])))
        return np.array(out)


SPECS = [
    Spec("momentum-motor-trapezoid", lambda m: cs.MomentumObserver(m, 50.0, DT), ("q", "qd", "tau"), ("tau_f",)),
    Spec(
        "momentum-joint-zoh",
        lambda m: cs.MomentumObserver(m, np.linspace(20, 80, m.dof), DT, torque="joint", integration="zoh"),
        ("q", "qd", "tau"),
        ("tau_f",),
    ),
    Spec("velocity-motor", lambda m: cs.VelocityObserver(m, 30.0, DT), ("q", "qd", "tau"), ("tau_f",)),
    Spec("velocity-joint", lambda m: cs.VelocityObserver(m, np.linspace(10, 40, m.dof), DT, torque="joint"), ("q", "qd", "tau"), ("tau_f",)),
    Spec(
        "total-momentum",
        lambda m: cs.TotalMomentumObserver(m, 40.0, DT, B_LWR[: m.dof]),
        ("q", "qd", "theta_dot", "tau_m"),
        ("tau_f",),
        range_arg="tau_m",
    ),
    Spec(
        "motor-friction",
        lambda m: cs.MotorFrictionObserver(m, 60.0, DT, B_LWR[: m.dof]),
        ("theta_dot", "tau_m", "tau_j"),
        range_arg="tau_m",
    ),
    Spec("energy-kinetic", lambda m: cs.EnergyObserver(m, 25.0, DT), ("q", "qd", "tau"), ("tau_f",), scalar=True),
    Spec("energy-total", lambda m: cs.EnergyObserver(m, 25.0, DT, form="total"), ("q", "qd", "tau"), ("tau_f",), scalar=True),
    Spec("energy-joint", lambda m: cs.EnergyObserver(m, 25.0, DT, form="kinetic", torque="joint"), ("q", "qd", "tau"), ("tau_f",), scalar=True),
    Spec(
        "direct-measured",
        lambda m: cs.DirectEstimation(m, DT),
        ("q", "qd", "tau"),
        ("qdd", "tau_f"),
        required_kw=("qdd",),
    ),
    Spec("direct-differentiated", lambda m: cs.DirectEstimation(m, DT, cutoff_hz=30.0), ("q", "qd", "tau"), ("tau_f",)),
    Spec("direct-raw-difference", lambda m: cs.DirectEstimation(m, DT, torque="joint", cutoff_hz=0.0), ("q", "qd", "tau"), ("tau_f",)),
    Spec("inverse-dynamics", lambda m: cs.InverseDynamics(m, DT), ("q_des", "qd_des", "qdd_des", "tau"), ("tau_f",), timed=False),
    Spec("absolute-motor", lambda m: cs.AbsoluteTorque(m, DT), ("tau",), timed=False),
    Spec("absolute-joint", lambda m: cs.AbsoluteTorque(m, DT, torque="joint"), ("tau",), timed=False),
    Spec("torque-change", lambda m: cs.TorqueChange(m, DT), ("tau",)),
    Spec("torque-change-filtered", lambda m: cs.TorqueChange(m, DT, torque="joint", cutoff_hz=25.0), ("tau",)),
]
SPEC_IDS = [s.id for s in SPECS]

T = 60


@pytest.fixture(scope="module")
def data(lwr):
    return trajectory(lwr, T, seed=7)


def out_shape(spec, n, rows):
    return (rows,) if spec.scalar else (rows, n)


# ---------------------------------------------------------------------------
# (a) run() == loop of step()
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
@pytest.mark.parametrize("times", ["implicit", "regular", "irregular"])
def test_run_equals_step_loop(lwr, data, spec, times):
    t = {"implicit": None, "regular": 0.5 + DT * np.arange(T), "irregular": irregular_times(T)}[times]
    a, b = spec.make(lwr), spec.make(lwr)
    ran = spec.run(a, data, t=t)
    looped = spec.loop(b, data, t=t)
    assert ran.shape == out_shape(spec, lwr.dof, T)
    assert ran.dtype == np.float64
    assert np.array_equal(ran, looped)
    assert np.all(np.isfinite(ran))
    # and the two objects are in the same state afterwards
    k = 3
    assert np.array_equal(
        np.asarray(spec.step(a, data, k, t=None if t is None else float(t[-1] + 0.01))),
        np.asarray(spec.step(b, data, k, t=None if t is None else float(t[-1] + 0.01))),
    )


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_run_in_pieces_and_mixed_with_step(lwr, data, spec):
    t = irregular_times(T, seed=3)
    whole = spec.run(spec.make(lwr), data, t=t)
    obj = spec.make(lwr)
    first = spec.run(obj, data, t=t[:20], rows=slice(0, 20))
    middle = np.array([spec.step(obj, data, k, t=float(t[k])) for k in range(20, 35)])
    last = spec.run(obj, data, t=t[35:], rows=slice(35, T))
    assert np.array_equal(np.concatenate([first, middle, last]), whole)
    # implicit clock: continues at last + dt across run/step boundaries
    whole = spec.run(spec.make(lwr), data)
    obj = spec.make(lwr)
    first = spec.run(obj, data, rows=slice(0, 30))
    rest = np.array([spec.step(obj, data, k) for k in range(30, T)])
    assert np.array_equal(np.concatenate([first, rest]), whole)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_run_accepts_non_contiguous_and_lists(lwr, data, spec):
    t = irregular_times(T)
    ref = spec.run(spec.make(lwr), data, t=t)
    fortran = {k: np.asfortranarray(v) if v.ndim == 2 else v for k, v in data.items()}
    assert np.array_equal(spec.run(spec.make(lwr), fortran, t=t), ref)
    # a strided view (every row of a twice-as-wide array)
    strided = {}
    for k, v in data.items():
        if v.ndim == 2:
            wide = np.zeros((v.shape[0], 2 * v.shape[1]))
            wide[:, ::2] = v
            strided[k] = wide[:, ::2]
            assert not strided[k].flags.c_contiguous
        else:
            strided[k] = v
    assert np.array_equal(spec.run(spec.make(lwr), strided, t=list(t)), ref)
    # empty batch
    empty = spec.run(spec.make(lwr), data, t=t[:0], rows=slice(0, 0))
    assert empty.shape == out_shape(spec, lwr.dof, 0)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_first_sample_and_dt_property(lwr, data, spec):
    obj = spec.make(lwr)
    if not spec.scalar:  # EnergyObserver has no dt getter (see the stubs)
        assert obj.dt == DT
    first = np.asarray(spec.step(obj, data, 0))
    if spec.id.startswith(("momentum", "velocity", "total", "motor", "energy", "torque-change")):
        # the first accepted sample initialises the residual (r = 0)
        assert np.all(first == 0.0)


# ---------------------------------------------------------------------------
# (b) reset()
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_reset_returns_to_initial_behaviour(lwr, data, spec):
    fresh_implicit = spec.run(spec.make(lwr), data)
    fresh_explicit = spec.run(spec.make(lwr), data, t=DT * np.arange(T))
    obj = spec.make(lwr)
    other = trajectory(lwr, 25, seed=11, t0=3.0)
    spec.run(obj, other, t=other["t"])  # history up to t = 3.024
    obj.reset()
    assert np.array_equal(spec.run(obj, data), fresh_implicit)  # clock restarts at 0
    obj.reset()
    # explicit times earlier than before the reset are accepted again
    assert np.array_equal(spec.loop(obj, data, t=DT * np.arange(T)), fresh_explicit)
    obj.reset()
    obj.reset()  # idempotent
    assert np.array_equal(spec.run(obj, data), fresh_implicit)


def test_momentum_observer_properties_and_reset(lwr, data):
    gain = np.linspace(20, 80, lwr.dof)
    o = cs.MomentumObserver(lwr, gain, DT)
    assert np.array_equal(o.gain, gain)
    assert np.array_equal(cs.MomentumObserver(lwr, 7.5, DT).gain, np.full(lwr.dof, 7.5))
    assert np.array_equal(o.residual, np.zeros(lwr.dof))
    r = o.run(data["q"], data["qd"], data["tau"])
    assert np.array_equal(o.residual, r[-1])
    o.reset()
    assert np.array_equal(o.residual, np.zeros(lwr.dof))
    assert np.array_equal(o.gain, gain)


# ---------------------------------------------------------------------------
# (c) validation: naming errors, all-or-nothing run
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_step_wrong_shape_names_argument(lwr, data, spec):
    for arg in spec.every:
        for bad in (data[arg][0][:-1], np.append(data[arg][0], 0.0), data[arg][:2], "abc"):
            obj = spec.make(lwr)
            d = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in data.items()}
            d[arg] = [bad]
            with pytest.raises(ValueError) as e:
                spec.step(obj, d, 0)
            assert names_argument(str(e.value), arg), (arg, str(e.value))


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_step_non_finite_names_argument_and_keeps_state(lwr, data, spec):
    obj, twin = spec.make(lwr), spec.make(lwr)
    for k in range(5):
        spec.step(obj, data, k)
        spec.step(twin, data, k)
    for arg in spec.every:
        for bad_value in (np.nan, np.inf, -np.inf):
            row = data[arg][5].copy()
            row[2] = bad_value
            with pytest.raises(ValueError) as e:
                spec.step(obj, _with_row(data, arg, 5, row), 5)
            assert names_argument(str(e.value), arg), (arg, str(e.value))
    assert np.array_equal(np.asarray(spec.step(obj, data, 5)), np.asarray(spec.step(twin, data, 5)))


def _with_row(data, arg, k, row):
    d = dict(data)
    d[arg] = data[arg].copy()
    d[arg][k] = row
    return d


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_step_missing_required_argument(lwr, data, spec):
    for arg in spec.required:
        obj = spec.make(lwr)
        pos = [None if a == arg else data[a][0] for a in spec.args]
        kws = {a: (None if a == arg else data[a][0]) for a in spec.kw}
        with pytest.raises(ValueError) as e:
            obj.step(*pos, **kws)
        assert names_argument(str(e.value), arg), (arg, str(e.value))
        # same in run()
        pos = [None if a == arg else data[a] for a in spec.args]
        kws = {a: (None if a == arg else data[a]) for a in spec.kw}
        with pytest.raises(ValueError) as e:
            obj.run(*pos, **kws)
        assert names_argument(str(e.value), arg), (arg, str(e.value))
    for arg in spec.required_kw:
        # simply omitting a required keyword (qdd without cutoff_hz) is a ValueError too
        obj = spec.make(lwr)
        with pytest.raises(ValueError) as e:
            spec.step(obj, data, 0, drop=(arg,))
        assert names_argument(str(e.value), arg)
    # optional signals may be None
    obj = spec.make(lwr)
    pos = [data[a][0] for a in spec.args]
    kws = {a: (data[a][0] if a in spec.required_kw else None) for a in spec.kw}
    obj.step(*pos, **kws)


def test_optional_tau_f_none_equals_zero(lwr, data):
    a = cs.MomentumObserver(lwr, 50.0, DT)
    b = cs.MomentumObserver(lwr, 50.0, DT)
    zeros = np.zeros_like(data["tau"])
    assert np.array_equal(a.run(data["q"], data["qd"], data["tau"]), b.run(data["q"], data["qd"], data["tau"], tau_f=zeros))
    # and tau_f is subtracted from the driving torque
    c = cs.MomentumObserver(lwr, 50.0, DT)
    d = cs.MomentumObserver(lwr, 50.0, DT)
    r1 = c.run(data["q"], data["qd"], data["tau"], tau_f=data["tau_f"])
    r2 = d.run(data["q"], data["qd"], data["tau"] - data["tau_f"])
    assert np.allclose(r1, r2, rtol=0, atol=1e-10)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_step_out_of_range_names_argument(lwr, data, spec):
    """A value outside the physical range (effort x 3, limits + tolerance) is refused with a
    ValueError naming the Python argument, and the monitor is untouched."""
    obj, twin = spec.make(lwr), spec.make(lwr)
    for k in range(3):
        spec.step(obj, data, k)
        spec.step(twin, data, k)
    checks = [(spec.range_arg, 1e5), (spec.range_arg, -1e5)]
    if "q" in spec.args:
        checks.append(("q", 10.0))
    if "qd" in spec.args:
        checks.append(("qd", 100.0))
    unnamed = []
    for arg, value in checks:
        row = data[arg][3].copy()
        row[0] = value
        with pytest.raises(ValueError) as e:
            spec.step(obj, _with_row(data, arg, 3, row), 3)
        if not names_argument(str(e.value), arg):
            unnamed.append((arg, str(e.value)))
    assert np.array_equal(np.asarray(spec.step(obj, data, 3)), np.asarray(spec.step(twin, data, 3)))
    assert not unnamed, f"ValueError does not name the argument: {unnamed}"


@pytest.mark.parametrize("spec", [s for s in SPECS if s.timed], ids=[s.id for s in SPECS if s.timed])
def test_step_time_not_advancing_names_t(lwr, data, spec):
    obj, twin = spec.make(lwr), spec.make(lwr)
    spec.step(obj, data, 0, t=1.0)
    spec.step(twin, data, 0, t=1.0)
    unnamed = []
    for bad in (np.nan, np.inf, 1.0, 0.5):
        with pytest.raises(ValueError) as e:
            spec.step(obj, data, 1, t=bad)
        if not names_argument(str(e.value), "t"):
            unnamed.append((bad, str(e.value)))
    assert np.array_equal(np.asarray(spec.step(obj, data, 1, t=1.001)), np.asarray(spec.step(twin, data, 1, t=1.001)))
    assert not unnamed, f"ValueError does not name t: {unnamed}"


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_run_wrong_shapes_name_argument(lwr, data, spec):
    n = lwr.dof
    for arg in spec.every:
        for bad in (data[arg][:, :-1], np.c_[data[arg], data[arg][:, :1]], data[arg][0], np.zeros((T, n, 1)), "abc"):
            obj = spec.make(lwr)
            d = dict(data)
            d[arg] = bad
            with pytest.raises(ValueError) as e:
                spec.run(obj, d)
            assert names_argument(str(e.value), arg), (arg, np.shape(bad), str(e.value))
        if len(spec.every) > 1:
            # rows that do not match the other signals: the error names one of the two
            # mismatching arguments (the binding cannot tell which one is wrong)
            obj = spec.make(lwr)
            d = dict(data)
            d[arg] = data[arg][:-1]
            with pytest.raises(ValueError) as e:
                spec.run(obj, d)
            msg = str(e.value)
            assert any(names_argument(msg, a) for a in spec.every), msg
            assert str(T - 1) in msg and str(T) in msg, msg
    for bad_t in (data["t"][:-1], np.zeros((T, 1)), np.zeros(T + 1)):
        with pytest.raises(ValueError) as e:
            spec.run(spec.make(lwr), data, t=bad_t)
        assert names_argument(str(e.value), "t"), str(e.value)


def _bad_row_cases(spec, data):
    """(description, modified data, times, bad row, argument to be named or None)."""
    k = 17
    cases = []
    for arg in spec.every:
        for value in (np.nan, np.inf):
            d = dict(data)
            d[arg] = data[arg].copy()
            d[arg][k, 1] = value
            cases.append((f"{arg}={value}", d, None, k, arg))
    d = dict(data)
    d[spec.range_arg] = data[spec.range_arg].copy()
    d[spec.range_arg][k, 0] = 1e5
    cases.append(("out-of-range", d, None, k, None))
    if spec.timed:
        t = 0.2 + DT * np.arange(T)
        t[k] = t[k - 1]
        cases.append(("time-repeats", data, t, k, None))
        t = 0.2 + DT * np.arange(T)
        t[k] = np.nan
        cases.append(("time-nan", data, t, k, None))
    return cases


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_run_bad_row_is_all_or_nothing(lwr, data, spec):
    for what, bad, t, k, arg in _bad_row_cases(spec, data):
        for prefix_times in (None, 0.1 + DT * np.arange(5)):
            obj, twin = spec.make(lwr), spec.make(lwr)
            spec.run(obj, data, t=prefix_times, rows=slice(0, 5))
            spec.run(twin, data, t=prefix_times, rows=slice(0, 5))
            run_t = t
            if prefix_times is not None and t is None:
                run_t = 0.2 + DT * np.arange(T)
            with pytest.raises(ValueError) as e:
                spec.run(obj, bad, t=run_t)
            msg = str(e.value)
            if what != "time-nan":  # a NaN timestamp may be refused by the t check before the rows
                assert names_row(msg, k), (what, msg)
            else:
                assert names_row(msg, k) or names_argument(msg, "t"), (what, msg)
            if arg is not None:
                assert names_argument(msg, arg), (what, msg)
            # the observer is exactly as before the call: next step equals the twin's
            nt = None if prefix_times is None else 0.3
            assert np.array_equal(np.asarray(spec.step(obj, data, 5, t=nt)), np.asarray(spec.step(twin, data, 5, t=nt))), what
            nt2 = None if prefix_times is None else 0.3 + DT * (1 + np.arange(10))
            assert np.array_equal(spec.run(obj, data, t=nt2, rows=slice(6, 16)), spec.run(twin, data, t=nt2, rows=slice(6, 16))), what


def test_constructor_errors_name_the_parameter(lwr):
    n = lwr.dof
    B = B_LWR[:n]
    cases = [
        ("gain", lambda: cs.MomentumObserver(lwr, 0.0, DT)),
        ("gain", lambda: cs.MomentumObserver(lwr, -1.0, DT)),
        ("gain", lambda: cs.MomentumObserver(lwr, np.nan, DT)),
        ("gain", lambda: cs.MomentumObserver(lwr, np.ones(n - 1), DT)),
        ("gain", lambda: cs.MomentumObserver(lwr, np.r_[np.ones(n - 1), 0.0], DT)),
        ("dt", lambda: cs.MomentumObserver(lwr, 1.0, 0.0)),
        ("dt", lambda: cs.MomentumObserver(lwr, 1.0, -1e-3)),
        ("dt", lambda: cs.MomentumObserver(lwr, 1.0, np.inf)),
        ("torque", lambda: cs.MomentumObserver(lwr, 1.0, DT, torque="link")),
        ("integration", lambda: cs.MomentumObserver(lwr, 1.0, DT, integration="euler")),
        ("gain", lambda: cs.VelocityObserver(lwr, 0.0, DT)),
        ("torque", lambda: cs.VelocityObserver(lwr, 1.0, DT, torque="x")),
        ("dt", lambda: cs.VelocityObserver(lwr, 1.0, 0.0)),
        ("gain", lambda: cs.TotalMomentumObserver(lwr, -2.0, DT, B)),
        ("motor_inertia", lambda: cs.TotalMomentumObserver(lwr, 2.0, DT, np.zeros(n))),
        ("motor_inertia", lambda: cs.TotalMomentumObserver(lwr, 2.0, DT, B[:-1])),
        ("motor_inertia", lambda: cs.MotorFrictionObserver(lwr, 2.0, DT, -B)),
        ("gain", lambda: cs.MotorFrictionObserver(lwr, 0.0, DT, B)),
        ("dt", lambda: cs.MotorFrictionObserver(lwr, 1.0, 0.0, B)),
        ("gain", lambda: cs.EnergyObserver(lwr, 0.0, DT)),
        ("gain", lambda: cs.EnergyObserver(lwr, np.nan, DT)),
        ("form", lambda: cs.EnergyObserver(lwr, 1.0, DT, form="potential")),
        ("torque", lambda: cs.EnergyObserver(lwr, 1.0, DT, torque="x")),
        ("dt", lambda: cs.EnergyObserver(lwr, 1.0, -1.0)),
        ("cutoff_hz", lambda: cs.DirectEstimation(lwr, DT, cutoff_hz=-1.0)),
        ("cutoff_hz", lambda: cs.DirectEstimation(lwr, DT, cutoff_hz=np.nan)),
        ("dt", lambda: cs.DirectEstimation(lwr, 0.0)),
        ("torque", lambda: cs.InverseDynamics(lwr, DT, torque="x")),
        ("dt", lambda: cs.InverseDynamics(lwr, np.nan)),
        ("torque", lambda: cs.AbsoluteTorque(lwr, DT, torque="x")),
        ("cutoff_hz", lambda: cs.TorqueChange(lwr, DT, cutoff_hz=-3.0)),
        ("dt", lambda: cs.TorqueChange(lwr, 0.0)),
        ("capacity", lambda: cs.TorqueTube(lwr, DT, capacity=0)),
        # negative: a ValueError like the others (it was pyo3's OverflowError)
        ("capacity", lambda: cs.TorqueTube(lwr, DT, capacity=-1)),
        ("torque", lambda: cs.TorqueTube(lwr, DT, torque="x")),
        ("dt", lambda: cs.TorqueTube(lwr, 0.0)),
        ("stiffness", lambda: cs.LinkStateEstimator(lwr, 0.0, DT)),
        ("stiffness", lambda: cs.LinkStateEstimator(lwr, K_LWR[:-1], DT)),
        ("cutoff_hz", lambda: cs.LinkStateEstimator(lwr, K_LWR, DT, cutoff_hz=-1.0)),
        ("dt", lambda: cs.LinkStateEstimator(lwr, K_LWR, 0.0)),
    ]
    for name, make in cases:
        with pytest.raises(ValueError) as e:
            make()
        assert names_argument(str(e.value), name), (name, str(e.value))


# ---------------------------------------------------------------------------
# TorqueTube and LinkStateEstimator (step only)
# ---------------------------------------------------------------------------


def test_torque_tube_reference_band(lwr):
    n = lwr.dof
    tube = cs.TorqueTube(lwr, 0.01, capacity=100)
    base = lambda t: np.outer(np.sin(t), np.linspace(1, 2, n)) + 3.0  # noqa: E731
    t_rec = 0.01 * np.arange(20)
    tube.start_run()
    for tk, tau in zip(t_rec, base(t_rec)):
        tube.record(tau)  # implicit clock: 0, dt, 2dt, ...
    tube.finish_run()
    assert len(tube) == 20
    # a second run 0.4 N m higher widens the band at the nearest recorded times (shifted clock)
    tube.start_run()
    for tk, tau in zip(t_rec, base(t_rec) + 0.4):
        tube.record(tau, t=5.0 + tk)
    tube.finish_run()
    assert len(tube) == 20
    centre = base(t_rec) + 0.2
    tube.start_run()
    for k, tk in enumerate(t_rec):
        tau = centre[k] - 0.1 * (k % 3)
        mu = tube.step(tau, t=100.0 + tk)
        assert np.allclose(mu, 0.1 * (k % 3), atol=1e-12)
        assert np.allclose(tube.half_width, 0.2, atol=1e-12)
    # linear interpolation between recorded points, held past the end
    tube.start_run()
    tube.step(np.zeros(n), t=0.0)
    mu = tube.step(np.zeros(n), t=0.015)
    assert np.allclose(mu, 0.5 * (centre[1] + centre[2]), atol=1e-12)
    mu = tube.step(np.zeros(n), t=10.0)
    assert np.allclose(mu, centre[-1], atol=1e-12)


def test_torque_tube_time_must_advance_within_a_run(lwr):
    """Every run's time must advance, as for every monitor: a later run's sample that went
    back used to widen the band at the wrong point (the search only ran forward), and step()
    took any time. The nearest point is found by a binary search, so a jump costs nothing."""
    n = lwr.dof
    tube = cs.TorqueTube(lwr, 1e-3, capacity=10, torque="joint")
    for k in range(5):
        tube.record(np.full(n, float(k)), t=1e-3 * k)
    tube.finish_run()
    tube.start_run()
    tube.record(np.zeros(n), t=0.0)
    tube.record(np.full(n, 4.0), t=4e-3)
    with pytest.raises(ValueError):
        tube.record(np.full(n, -50.0), t=1e-3)  # back in time: refused, band untouched
    tube.finish_run()
    tube.start_run()
    tube.step(np.zeros(n), t=0.0)
    for k in range(5):  # no sample widened the band: half width 0 everywhere
        tube.step(np.full(n, float(k)), t=1e-3 * k + 1e-4 if k else 1e-5)
        assert np.array_equal(tube.half_width, np.zeros(n)), k
    with pytest.raises(ValueError):
        tube.step(np.zeros(n), t=1e-3)
    # A later run's sample widens the point nearest in time, whatever the jump.
    tube.start_run()
    tube.record(np.full(n, 2.0), t=0.0)
    tube.record(np.full(n, 7.0), t=3.1e-3)  # nearest: the point at 3 ms (tau = 3)
    tube.finish_run()
    tube.start_run()
    tube.step(np.zeros(n), t=0.0)
    tube.step(np.full(n, 5.0), t=3e-3)
    assert np.allclose(tube.half_width, 2.0, rtol=0, atol=1e-12)


def test_torque_tube_memory_grows_as_it_records(lwr):
    """The tube's storage (1 kB a point: 64 joints' band) grows towards the capacity as a
    first run records, so the largest capacity costs nothing up front; past the first storage
    the tube answers as one whose capacity was exact."""
    n = lwr.dof
    big = cs.TorqueTube(lwr, 1e-3, capacity=10_000_000)  # used to reserve 10 GB here
    exact = cs.TorqueTube(lwr, 1e-3, capacity=3000)
    taus = np.sin(np.arange(3000)[:, None] * 1e-3 * np.arange(1, n + 1)) * 5.0
    for tube in (big, exact):
        for tau in taus:
            tube.record(tau)
        tube.finish_run()
        assert len(tube) == 3000
    # Grown 1024 -> 2048 -> 3000 points, and no further.
    full = cs.TorqueTube(lwr, 1e-3, capacity=3000)
    for tau in taus:
        full.record(tau)
    with pytest.raises(ValueError, match="full"):
        full.record(taus[0])
    assert len(full) == 3000
    for tube in (big, exact):
        tube.start_run()
    probe = taus[::-1] * 0.5
    np.testing.assert_array_equal(
        np.array([big.step(tau) for tau in probe]), np.array([exact.step(tau) for tau in probe])
    )


def test_torque_tube_step_is_repeatable_and_validates(lwr):
    n = lwr.dof
    tube = cs.TorqueTube(lwr, 0.01, capacity=5, torque="joint")
    with pytest.raises(ValueError):
        tube.step(np.zeros(n))  # nothing recorded
    for k in range(5):
        tube.record(np.full(n, float(k)))
    with pytest.raises(ValueError):
        tube.record(np.zeros(n))  # full
    tube.finish_run()
    assert len(tube) == 5
    taus = np.linspace(0, 1, 7)[:, None] * np.ones(n)
    tube.start_run()
    first = [tube.step(tau) for tau in taus]
    tube.start_run()
    second = [tube.step(tau) for tau in taus]
    assert np.array_equal(np.array(first), np.array(second))
    twin = cs.TorqueTube(lwr, 0.01, capacity=5, torque="joint")
    for k in range(5):
        twin.record(np.full(n, float(k)))
    twin.finish_run()
    twin.start_run()
    assert np.array_equal(np.array([twin.step(tau) for tau in taus]), np.array(first))
    for bad, arg in ((np.zeros(n - 1), "tau"), (np.r_[np.zeros(n - 1), np.nan], "tau")):
        with pytest.raises(ValueError) as e:
            tube.step(bad)
        assert names_argument(str(e.value), arg), str(e.value)
        with pytest.raises(ValueError) as e:
            tube.record(bad)
        assert names_argument(str(e.value), arg), str(e.value)
    with pytest.raises(ValueError) as e:
        tube.step(np.zeros(n), t=np.nan)
    assert names_argument(str(e.value), "t")


def test_torque_tube_record_non_advancing_time_names_t(lwr):
    n = lwr.dof
    tube = cs.TorqueTube(lwr, 0.01)
    tube.record(np.zeros(n), t=0.0)
    tube.record(np.zeros(n), t=0.1)
    with pytest.raises(ValueError) as e:
        tube.record(np.zeros(n), t=0.05)
    assert len(tube) == 2
    assert names_argument(str(e.value), "t"), str(e.value)


def test_torque_tube_out_of_range_names_tau(lwr):
    n = lwr.dof
    tube = cs.TorqueTube(lwr, 0.01)
    with pytest.raises(ValueError) as e:
        tube.record(np.full(n, 1e5))
    assert names_argument(str(e.value), "tau"), str(e.value)


def test_link_state_estimator(lwr):
    n = lwr.dof
    est = cs.LinkStateEstimator(lwr, K_LWR, DT)
    t = irregular_times(30)
    q = 0.1 * np.sin(t)[:, None] + np.linspace(0, 0.5, n)
    qd = 0.1 * np.cos(t)[:, None] * np.ones(n)
    rate = np.linspace(-20, 30, n)
    tau_j = 5.0 + np.outer(t, rate)  # a torque ramp: its difference quotient is exact
    theta = q + tau_j / K_LWR
    theta_dot = qd + rate / K_LWR
    out = [est.step(theta[k], theta_dot[k], tau_j[k], t=float(t[k])) for k in range(30)]
    qs = np.array([o[0] for o in out])
    qds = np.array([o[1] for o in out])
    assert np.allclose(qs, q, atol=1e-12)
    # first sample: no rate yet; afterwards the exact rate of the ramp
    assert np.allclose(qds[0], theta_dot[0], atol=0)
    assert np.allclose(qds[1:], qd[1:], atol=1e-9)
    # reset -> initial behaviour; implicit clock
    est.reset()
    fresh = cs.LinkStateEstimator(lwr, K_LWR, DT)
    for k in range(10):
        a = est.step(theta[k], theta_dot[k], tau_j[k])
        b = fresh.step(theta[k], theta_dot[k], tau_j[k])
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    # filtered variant is repeatable after reset
    f = cs.LinkStateEstimator(lwr, 3000.0, DT, cutoff_hz=20.0)
    first = [f.step(theta[k], theta_dot[k], tau_j[k])[1] for k in range(10)]
    f.reset()
    second = [f.step(theta[k], theta_dot[k], tau_j[k])[1] for k in range(10)]
    assert np.array_equal(np.array(first), np.array(second))


def test_link_state_estimator_validation_keeps_state(lwr):
    n = lwr.dof
    est, twin = cs.LinkStateEstimator(lwr, K_LWR, DT), cs.LinkStateEstimator(lwr, K_LWR, DT)
    x = np.linspace(0.1, 0.7, n)
    for e in (est, twin):
        e.step(x, x, x, t=0.0)
    args = {"theta": x, "theta_dot": x, "tau_j": x}
    for arg in args:
        for bad in (x[:-1], np.r_[x[:-1], np.nan], np.r_[x[:-1], np.inf]):
            a = dict(args)
            a[arg] = bad
            with pytest.raises(ValueError) as e:
                est.step(a["theta"], a["theta_dot"], a["tau_j"], t=0.001)
            assert names_argument(str(e.value), arg), str(e.value)
    with pytest.raises(ValueError) as e:
        est.step(x, x, x, t=np.nan)
    assert names_argument(str(e.value), "t")
    with pytest.raises(ValueError) as e:
        est.step(x, x, x + 1, t=0.0)  # does not advance
    message = str(e.value)
    a = est.step(x, x, x + 1, t=0.002)
    b = twin.step(x, x, x + 1, t=0.002)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert names_argument(message, "t"), message


# ---------------------------------------------------------------------------
# (d) physics
# ---------------------------------------------------------------------------

Q0 = np.array([0.2, 0.6, -0.3, -1.2, 0.4, 0.8, 0.1])
F_EXT = np.array([15.0, -10.0, 20.0])
CONTACT_LINK = "lwr_link_4"
CONTACT_POINT = np.array([0.06, 0.0, 0.1])
K_OBS = 150.0


@pytest.fixture(scope="module")
def simulation(lwr):
    """Ideal rigid lwr4 under a joint impedance controller with gravity compensation,
    tau = Kp (q0 - q) - Kd qd + g(q) (Kp, Kd scaled by diag M(q0)), hit at t = 50 ms by a
    constant force at a point of lwr_link_4, tau_ext = J(q)[:3]^T f. RK4 at 1e-4 s, sampled
    every 10 steps. Two reference filters are integrated with the plant:
    z' = 150 (tau_ext - z) (the observer's ideal 1/(1 + s/150)) and
    w' = 150 (qd^T tau_ext - w) (the energy observer's ideal response)."""
    m, n = lwr, lwr.dof
    M0 = np.diag(m.mass_matrix(Q0))
    Kp, Kd = 400.0 * M0, 2 * 0.7 * 20.0 * M0

    def tau_ext(q, on):
        return m.jacobian(q, CONTACT_LINK, CONTACT_POINT)[:3].T @ F_EXT if on else np.zeros(n)

    def control(q, qd):
        return Kp * (Q0 - q) - Kd * qd + m.gravity(q)

    def deriv(x, on):
        q, qd, z, w = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n]
        te = tau_ext(q, on)
        qdd = m.aba(q, qd, control(q, qd) + te)
        return np.concatenate([qd, qdd, K_OBS * (te - z), [K_OBS * (qd @ te - w)]])

    h, steps, on_at, every = 1e-4, 6000, 500, 10
    x = np.concatenate([Q0, np.zeros(n), np.zeros(n), [0.0]])
    rec = {k: [] for k in ("q", "qd", "qdd", "tau", "tau_ext", "z", "w")}
    for i in range(steps + 1):
        on = i >= on_at
        if i % every == 0:
            q, qd = x[:n].copy(), x[n : 2 * n].copy()
            tau, te = control(q, qd), tau_ext(q, on)
            rec["q"].append(q)
            rec["qd"].append(qd)
            rec["tau"].append(tau)
            rec["tau_ext"].append(te)
            rec["qdd"].append(m.aba(q, qd, tau + te))
            rec["z"].append(x[2 * n : 3 * n].copy())
            rec["w"].append(x[3 * n])
        if i == steps:
            break
        k1 = deriv(x, on)
        k2 = deriv(x + 0.5 * h * k1, on)
        k3 = deriv(x + 0.5 * h * k2, on)
        k4 = deriv(x + h * k3, on)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = {k: np.array(v) for k, v in rec.items()}
    out["t"] = DT * np.arange(len(out["q"]))
    return out


def test_simulation_is_sane(simulation):
    s = simulation
    assert np.abs(s["tau_ext"]).max() > 5.0
    assert np.all(s["tau_ext"][:50] == 0.0) and np.all(s["tau_ext"][51:, 0] != 0.0)
    assert np.abs(s["q"] - Q0).max() < 0.1  # the robot yields but stays near q0
    assert np.abs(s["qd"]).max() > 0.05  # and really moves


@pytest.mark.parametrize("explicit_t", [False, True])
def test_momentum_observer_tracks_first_order_filter(lwr, simulation, explicit_t):
    s = simulation
    obs = cs.MomentumObserver(lwr, K_OBS, DT)
    r = obs.run(s["q"], s["qd"], s["tau"], t=s["t"] if explicit_t else None)
    scale = np.abs(s["tau_ext"]).max()
    assert np.abs(r - s["z"]).max() <= 0.01 * scale
    # no false alarm before the contact, and the estimate settles on tau_ext
    assert np.abs(r[:50]).max() <= 1e-3 * scale
    assert np.abs(r[-1] - s["tau_ext"][-1]).max() <= 0.01 * scale


def test_momentum_observer_joint_torque_and_friction_input(lwr, simulation):
    """torque='joint' with tau_j is the link-side observer (67); a friction estimate passed
    as tau_f is removed from the driving torque."""
    s = simulation
    scale = np.abs(s["tau_ext"]).max()
    r = cs.MomentumObserver(lwr, K_OBS, DT, torque="joint").run(s["q"], s["qd"], s["tau"])
    assert np.abs(r - s["z"]).max() <= 0.01 * scale
    fr = 0.5 * np.ones_like(s["tau"])
    r = cs.MomentumObserver(lwr, K_OBS, DT).run(s["q"], s["qd"], s["tau"] + fr, tau_f=fr)
    assert np.abs(r - s["z"]).max() <= 0.01 * scale


def test_momentum_observer_zoh_with_held_torque(lwr):
    """integration='zoh' is exact for a torque held over the sample interval (the commanded
    torque of a 1 kHz controller): rest with a held step of the commanded torque."""
    n = lwr.dof
    q = Q0.copy()
    g = lwr.gravity(q)
    tau_ext = np.linspace(-2, 2, n)
    # at rest, tau = g - tau_ext is held from sample 0 on; each interval's average is exact
    obs = cs.MomentumObserver(lwr, K_OBS, DT, integration="zoh")
    r = obs.run(np.tile(q, (200, 1)), np.zeros((200, n)), np.tile(g - tau_ext, (200, 1)))
    k = np.arange(200)[:, None]
    assert np.allclose(r, (1 - np.exp(-K_OBS * DT * k)) * tau_ext, rtol=0, atol=1e-10)


def test_direct_estimation_and_inverse_dynamics_are_exact(lwr, simulation):
    s = simulation
    d = cs.DirectEstimation(lwr, DT).run(s["q"], s["qd"], s["tau"], qdd=s["qdd"])
    assert np.allclose(d, s["tau_ext"], rtol=0, atol=1e-9)
    # the inverse dynamics method is exact under perfect tracking (32)
    i = cs.InverseDynamics(lwr, DT).run(s["q"], s["qd"], s["qdd"], s["tau"])
    assert np.allclose(i, s["tau_ext"], rtol=0, atol=1e-9)
    # differentiated acceleration: close once the transient at the impact has passed
    dd = cs.DirectEstimation(lwr, DT, cutoff_hz=0.0).run(s["q"], s["qd"], s["tau"])
    scale = np.abs(s["tau_ext"]).max()
    assert np.abs(dd[300:] - s["tau_ext"][300:]).max() <= 0.05 * scale


@pytest.mark.parametrize("form", ["kinetic", "total"])
def test_energy_observer_tracks_external_power(lwr, simulation, form):
    s = simulation
    e = cs.EnergyObserver(lwr, K_OBS, DT, form=form).run(s["q"], s["qd"], s["tau"])
    power = np.einsum("ij,ij->i", s["qd"], s["tau_ext"])
    assert np.abs(e - s["w"]).max() <= 0.01 * np.abs(power).max()


def test_velocity_observer_in_simulation_settles(lwr, simulation):
    s = simulation
    v = cs.VelocityObserver(lwr, 50.0, DT).run(s["q"], s["qd"], s["tau"])
    scale = np.abs(s["tau_ext"]).max()
    assert np.abs(v[:50]).max() <= 1e-3 * scale
    assert np.abs(v[-1] - s["tau_ext"][-1]).max() <= 0.01 * scale


def test_energy_observer_zero_when_at_rest(lwr):
    n = lwr.dof
    rng = np.random.default_rng(5)
    # kinetic form: qd = 0 -> no kinetic energy and no power, whatever q and tau do
    q = Q0 + 0.3 * np.sin(np.arange(100) * 0.05)[:, None]
    tau = rng.uniform(-20, 20, (100, n))
    e = cs.EnergyObserver(lwr, 30.0, DT).run(q, np.zeros((100, n)), tau)
    assert np.array_equal(e, np.zeros(100))
    # total form: constant q, qd = 0 -> constant energy, zero power
    e = cs.EnergyObserver(lwr, 30.0, DT, form="total").run(np.tile(Q0, (100, 1)), np.zeros((100, n)), tau)
    assert np.allclose(e, 0.0, rtol=0, atol=1e-12)
    assert cs.EnergyObserver(lwr, 30.0, DT).step(Q0, np.zeros(n), tau[0]) == 0.0


def test_velocity_observer_converges_at_rest(lwr):
    n = lwr.dof
    tau_ext = np.array([3.0, -5.0, 1.0, 2.0, -0.5, 0.3, 0.1])
    tau = lwr.gravity(Q0) - tau_ext
    Tn = 4000
    v = cs.VelocityObserver(lwr, 60.0, DT).run(np.tile(Q0, (Tn, 1)), np.zeros((Tn, n)), np.tile(tau, (Tn, 1)))
    assert np.allclose(v[-1], tau_ext, rtol=0, atol=1e-6 * np.abs(tau_ext).max())
    # monotone decay of the error norm in the M^-1-weighted sense is not required; the
    # error must shrink overall
    err = np.linalg.norm(v - tau_ext, axis=1)
    assert err[-1] < 1e-3 * err[1] and err[500] < err[1]
    # the momentum observer at rest is the exact first-order step response
    m = cs.MomentumObserver(lwr, K_OBS, DT).run(np.tile(Q0, (100, 1)), np.zeros((100, n)), np.tile(tau, (100, 1)))
    k = np.arange(100)[:, None]
    assert np.allclose(m, (1 - np.exp(-K_OBS * DT * k)) * tau_ext, rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def flexible(lwr):
    """Algebraic samples of a flexible-joint robot (14)-(17) with theta_dot = qd:
    M qdd + C qd + g = tau_J + tau_ext, B theta_ddot + tau_J = tau_m - tau_F."""
    m, n = lwr, lwr.dof
    t = DT * np.arange(1500)
    w = np.linspace(1.0, 3.0, n)
    q = Q0 + 0.2 * np.sin(w * t[:, None])
    qd = 0.2 * w * np.cos(w * t[:, None])
    qdd = -0.2 * w**2 * np.sin(w * t[:, None])
    tau_ext = np.array([2.0, -3.0, 1.0, 0.5, 0.2, -0.1, 0.05])
    coulomb = np.array([3.0, 3.0, 1.5, 1.5, 0.8, 0.8, 0.8])
    viscous = np.array([5.0, 5.0, 2.5, 2.5, 1.0, 1.0, 1.0])

    def friction(tt):
        v = 0.2 * w * np.cos(w * tt[:, None])
        return coulomb + viscous * v

    tau_f = friction(t)
    tau_j = np.array([m.rnea(q[k], qd[k], qdd[k]) for k in range(len(t))]) - tau_ext
    tau_m = tau_j + B_LWR * qdd + tau_f
    # reference: the ideal first-order filter K/(s+K) of the true friction, integrated
    # accurately between samples (the signal is known in closed form)
    K = 80.0
    sub = 40
    ref = np.zeros_like(tau_f)
    for k in range(1, len(t)):
        s = t[k - 1] + (np.arange(sub) + 0.5) * DT / sub
        weights = K * np.exp(-K * (t[k] - s)) * DT / sub
        ref[k] = np.exp(-K * DT) * ref[k - 1] + weights @ friction(s)
    return {"t": t, "q": q, "qd": qd, "tau_j": tau_j, "tau_m": tau_m, "tau_f": tau_f, "tau_ext": tau_ext, "K": K, "ref": ref}


def test_motor_friction_observer_converges_to_friction(lwr, flexible):
    f = flexible
    est = cs.MotorFrictionObserver(lwr, f["K"], DT, B_LWR).run(f["qd"], f["tau_m"], f["tau_j"])
    scale = np.abs(f["tau_f"]).max()
    assert np.abs(est - f["ref"]).max() <= 0.01 * scale
    assert np.abs(est[-200:] - f["tau_f"][-200:]).max() <= 0.05 * scale  # after the transient


def test_total_momentum_observer_with_and_without_friction(lwr, flexible):
    f = flexible
    K = f["K"]
    scale = np.abs(f["tau_ext"]).max()
    k = np.arange(len(f["t"]))[:, None]
    ideal = (1 - np.exp(-K * DT * k)) * f["tau_ext"]
    tot = cs.TotalMomentumObserver(lwr, K, DT, B_LWR)
    r = tot.run(f["q"], f["qd"], f["qd"], f["tau_m"], tau_f=f["tau_f"])
    assert np.abs(r - ideal).max() <= 0.01 * scale
    # without the friction estimate it sees tau_ext - tau_F (the survey's remark on (70))
    r_nf = cs.TotalMomentumObserver(lwr, K, DT, B_LWR).run(f["q"], f["qd"], f["qd"], f["tau_m"])
    assert np.abs(r_nf - (ideal - f["ref"])).max() <= 0.01 * np.abs(f["tau_f"]).max()
    # consistency: the three first-order residuals are linear in (y, u), so
    # total(no tau_f) = link momentum (tau_J) - motor friction estimate, to rounding
    link = cs.MomentumObserver(lwr, K, DT, torque="joint").run(f["q"], f["qd"], f["tau_j"])
    fric = cs.MotorFrictionObserver(lwr, K, DT, B_LWR).run(f["qd"], f["tau_m"], f["tau_j"])
    assert np.allclose(r_nf, link - fric, rtol=0, atol=1e-8)
    assert np.abs(link - ideal).max() <= 0.01 * scale


def test_torque_change_and_absolute_torque_values(lwr):
    n = lwr.dof
    t = irregular_times(40)
    slope = np.linspace(-50, 50, n)
    tau = 1.0 + np.outer(t, slope)
    rate = cs.TorqueChange(lwr, DT).run(tau, t=t)
    assert np.array_equal(rate[0], np.zeros(n))
    assert np.allclose(rate[1:], slope, rtol=1e-9, atol=1e-9)
    # filtered at 25 Hz: a first-order approach to the constant slope
    rate = cs.TorqueChange(lwr, DT, cutoff_hz=25.0).run(tau, t=t)
    assert np.all(np.abs(rate[1:]) <= np.abs(slope) + 1e-9)
    assert np.allclose(rate[-1], slope, rtol=0.2)
    assert np.array_equal(cs.AbsoluteTorque(lwr, DT).run(tau), tau)
    assert np.array_equal(cs.AbsoluteTorque(lwr, DT, torque="joint").step(tau[3]), tau[3])


def test_planar_robot_observer_smoke():
    """A small model with different n works the same way (no lwr-specific sizes)."""
    m = cs.Model.from_urdf(str(PLANAR3))
    n = m.dof
    q = np.tile([0.3, -0.5, 0.2], (50, 1))
    tau_ext = np.array([0.4, -0.2, 0.1])
    tau = np.tile(m.gravity(q[0]) - tau_ext, (50, 1))
    r = cs.MomentumObserver(m, 100.0, DT).run(q, np.zeros((50, n)), tau)
    assert r.shape == (50, n)
    k = np.arange(50)[:, None]
    assert np.allclose(r, (1 - np.exp(-0.1 * k)) * tau_ext, atol=1e-12)


def test_direct_estimation_first_samples_are_not_a_false_torque(lwr):
    """Differentiated, the direct estimation knows no acceleration at its first sample: it
    gives zero there (it gave -M qdd, several N m for an arm already accelerating), and its
    filter starts at the first difference (it started at zero and decayed over 8 ms). An arm
    at constant acceleration with the model's own torque is estimated at zero throughout."""
    n = lwr.dof
    dt = 1e-3
    t = dt * np.arange(40)
    qdd = np.array([2.0, 2.0, 1.0, 1.0, 0.0, 0.0, 0.0])[:n]
    q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])[:n]
    qd0 = np.full(n, 0.3)
    q = q0 + np.outer(t, qd0) + 0.5 * np.outer(t**2, qdd)
    qd = qd0 + np.outer(t, qdd)
    tau = np.array([lwr.rnea(q[k], qd[k], qdd) for k in range(len(t))])
    for cutoff in [0.0, 20.0]:
        est = cs.DirectEstimation(lwr, dt, torque="joint", cutoff_hz=cutoff)
        mu = est.run(q, qd, tau, t=t)
        assert np.array_equal(mu[0], np.zeros(n)), cutoff
        assert np.abs(mu).max() < 1e-9, (cutoff, np.abs(mu).max())
        est.reset()
        assert np.array_equal(est.run(q, qd, tau, t=t), mu), "reset starts over"
        # A measured qdd it does not read is refused, not silently dropped.
        with pytest.raises(ValueError, match="qdd: this DirectEstimation differentiates qd"):
            est.run(q, qd, tau, t=t, qdd=np.tile(qdd, (len(t), 1)))
        with pytest.raises(ValueError, match="qdd: this DirectEstimation differentiates qd"):
            est.step(q[0], qd[0], tau[0], t=1.0, qdd=qdd)


def test_monitors_refuse_steps_too_short_to_divide_by_and_absurd_gains(lwr):
    """A step below 1 ns is refused as not advancing (a subnormal one made 1/dt infinite and
    the residual nan for good), and a gain above 1e9 1/s is refused (1e306 overflowed the
    velocity observer to nan)."""
    n = lwr.dof
    q, qd, tau = np.zeros(n), np.zeros(n), np.array(lwr.gravity(np.zeros(n)))
    for make in [lambda: cs.MomentumObserver(lwr, 25.0, 1e-3), lambda: cs.VelocityObserver(lwr, 25.0, 1e-3)]:
        obs = make()
        obs.step(q, qd, tau, t=0.0)
        for bad in [1e-309, 5e-10]:
            with pytest.raises(ValueError):
                obs.step(q, qd, tau, t=bad)
        r = obs.step(q, qd, tau, t=1e-3)
        assert np.all(np.isfinite(r)), r
    for gain in [1e10, 1e306]:
        for cls in [cs.MomentumObserver, cs.VelocityObserver]:
            with pytest.raises(ValueError, match="gain"):
                cls(lwr, gain, 1e-3)
    cs.MomentumObserver(lwr, 1e9, 1e-3)  # the largest gain is taken


def test_out_of_range_errors_say_which_limit():
    """The message names the rule the value broke: the joint limits widened by 0.5 rad for
    positions, 10x the velocity or effort limit for the rest (it said "10x" for all)."""
    m = cs.Model.from_urdf(str(ASSETS / "panda.urdf"))
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    tau = m.gravity(q)
    cases = [
        ({"q": 3, "v": 0.6}, r"q\[3\] = 0.6 is out of range \(more than 0.5 rad beyond the model's joint limits\)"),
        ({"qd": 0, "v": 1e3}, r"qd\[0\] = 1000(\.0)? is out of range \(beyond 10x the model's velocity limit\)"),
        ({"tau": 1, "v": 1e6}, r"tau\[1\] = 1000000(\.0)? is out of range \(beyond 10x the model's effort limit\)"),
    ]
    for edit, pattern in cases:
        args = {"q": q.copy(), "qd": np.zeros(7), "tau": tau.copy()}
        (key, j), v = next((k, i) for k, i in edit.items() if k != "v"), edit["v"]
        args[key][j] = v
        mo = cs.MomentumObserver(m, 50.0, 1e-3)
        with pytest.raises(ValueError, match=pattern):
            mo.step(args["q"], args["qd"], args["tau"], t=0.0)
    # The motor velocity is a velocity (it was described against the effort limit).
    theta_dot = np.zeros(7)
    theta_dot[0] = 1e4
    tm = cs.TotalMomentumObserver(m, 50.0, 1e-3, 2.0)
    with pytest.raises(ValueError, match=r"theta_dot\[0\] = 10000(\.0)? is out of range \(beyond 10x the model's velocity limit\)"):
        tm.step(q, np.zeros(7), theta_dot, tau, t=0.0)


def test_link_state_estimator_joint_torque_of_a_series_elastic_joint():
    """tau_J = K_J (theta - q) from two encoders (Sec. VI), the inverse of the link position
    estimate (25)."""
    lwr = cs.Model.from_urdf(str(LWR4))
    k = np.linspace(500.0, 2000.0, 7)
    est = cs.LinkStateEstimator(lwr, k, DT)
    theta = np.linspace(-0.3, 0.3, 7)
    tau = np.linspace(10.0, -5.0, 7)
    q, _ = est.step(theta, np.zeros(7), tau, t=0.0)
    np.testing.assert_allclose(est.joint_torque(theta, q), tau, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="q"):
        est.joint_torque(theta, q[:-1])


def test_velocity_observer_acceleration_estimate():
    """qdd = M^-1 (tau - n + r) (37) follows the true link acceleration once r has converged
    to tau_ext, without differentiating qd (the end of Sec. III-D)."""
    m = cs.Model.from_urdf(str(ASSETS / "panda.urdf"))
    vo = cs.VelocityObserver(m, 50.0, DT)
    tau_ext = np.linspace(2.0, -1.0, 7)
    w = 0.8 + 0.2 * np.arange(7)
    worst, peak = 0.0, 0.0
    for k in range(3000):
        t = k * DT
        q = 0.3 + 0.4 * np.sin(w * t) + np.array([0, 0, 0, -2.0, 0, 1.8, 0])
        qd = 0.4 * w * np.cos(w * t)
        qdd = -0.4 * w**2 * np.sin(w * t)
        tau = m.rnea(q, qd, qdd) - tau_ext
        vo.step(q, qd, tau, t=t)
        if k == 0:
            assert np.all(vo.acceleration == 0.0)
        if t >= 1.0:
            worst = max(worst, np.abs(vo.acceleration - qdd).max())
            peak = max(peak, np.abs(qdd).max())
    assert worst < 0.01 * peak, (worst, peak)
