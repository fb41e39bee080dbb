"""Type stubs for ``collisense._native``, the Rust extension of collisense.

Equation numbers are those of Haddadin, De Luca, Albu-Schaeffer, "Robot Collisions: A Survey
on Detection, Isolation, and Identification", IEEE T-RO 33(6), 2017. Every array input is
read as ``numpy.asarray(x, float64)``; bad shapes or values raise ``ValueError`` naming the
argument, an unknown link name raises ``KeyError``, model errors raise ``CollisenseError``.
A ``Model`` may be shared between threads (batch calls release the GIL); a monitor keeps
state, so give each thread its own: one used from two threads at once raises
``RuntimeError`` ("Already borrowed").
"""

from __future__ import annotations

from os import PathLike
from typing import Literal, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

_Vec = NDArray[np.float64]
_Mat = NDArray[np.float64]
_Mask = NDArray[np.bool_]
_Torque = Literal["motor", "tau_m", "joint", "tau_j"]
_Gain = float | ArrayLike

class CollisenseError(Exception):
    """A collisense model or input error (the Rust message)."""

# ---------------------------------------------------------------------------
# model
# ---------------------------------------------------------------------------

@final
class Model:
    """A fixed-base robot loaded from URDF (up to 64 movable joints) with its dynamics."""

    @staticmethod
    def from_urdf(path: str | PathLike[str], profile: str | PathLike[str] | None = None) -> Model:
        """Loads a URDF (and optionally a robot profile TOML); raises CollisenseError."""
    @property
    def dof(self) -> int:
        """Number of movable joints n."""
    @property
    def joint_names(self) -> list[str]:
        """Movable joint names in model order (depth-first URDF tree order)."""
    @property
    def link_names(self) -> list[str]:
        """Every URDF link name (depth-first order)."""
    @property
    def name(self) -> str:
        """The URDF robot name."""
    @property
    def total_mass(self) -> float:
        """Total mass of the moving bodies [kg]."""
    @property
    def gravity_vector(self) -> _Vec:
        """Gravity vector in the world frame (3,)."""
    @property
    def position_limits(self) -> _Mat:
        """Lower and upper position limits (n, 2) (infinite for continuous joints)."""
    def rnea(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> _Vec:
        """Inverse dynamics tau = M(q) qdd + C(q, qd) qd + g(q) (n,)."""
    def gravity(self, q: ArrayLike) -> _Vec:
        """Gravity torques g(q) (n,)."""
    def mass_matrix(self, q: ArrayLike) -> _Mat:
        """Joint-space inertia M(q) (n, n), full and symmetric (+ diag(B) for a rigid profile's motor inertias)."""
    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> _Mat:
        """Christoffel-consistent Coriolis matrix C(q, qd) (n, n) with Mdot = C + C^T (2)."""
    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> _Vec:
        """Coriolis and centrifugal torques C(q, qd) qd (n,)."""
    def coriolis_transpose_qd(self, q: ArrayLike, qd: ArrayLike) -> _Vec:
        """C(q, qd)^T qd (12) (n,)."""
    def momentum(self, q: ArrayLike, qd: ArrayLike) -> _Vec:
        """Generalized momentum p = M(q) qd (9) (n,)."""
    def beta(self, q: ArrayLike, qd: ArrayLike) -> _Vec:
        """beta = g(q) - C(q, qd)^T qd (43) (n,)."""
    def aba(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> _Vec:
        """Forward dynamics qdd = M^-1 (tau - C qd - g) (n,)."""
    def jacobian(self, q: ArrayLike, link: str, point: ArrayLike | None = None) -> _Mat:
        """Geometric Jacobian (6, n) of `link` at its origin or `point` (link frame), linear rows first."""
    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """Kinetic energy T = 1/2 qd^T M qd (7)."""
    def potential_energy(self, q: ArrayLike) -> float:
        """Potential energy of gravity U_g(q) of the moving bodies (7)."""
    def forward_kinematics(self, q: ArrayLike) -> dict[str, _Mat]:
        """World poses (4, 4) of every link, keyed by link name."""

# ---------------------------------------------------------------------------
# monitoring methods (Tables I and II)
# ---------------------------------------------------------------------------

@final
class MomentumObserver:
    """Generalized momentum observer (44)-(46): rdot = K_O (tau_ext - r) (47); torque='joint' gives (67)."""

    def __init__(
        self,
        model: Model,
        gain: _Gain,
        dt: float,
        torque: _Torque = "motor",
        integration: Literal["trapezoid", "zoh", "zero_order_hold"] = "trapezoid",
    ) -> None:
        """Gains K_O [1/s] (float or (n,), > 0), nominal sample time dt [s]."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises (r = 0)."""
    def step(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: float | None = None, tau_f: ArrayLike | None = None) -> _Vec:
        """One sample (time t, or the last time + dt) -> the residual r (n,)."""
    def run(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: ArrayLike | None = None, tau_f: ArrayLike | None = None) -> _Mat:
        """Residuals (T, n) for (T, n) inputs, equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""
    @property
    def gain(self) -> _Vec:
        """The gains K_O (n,)."""
    @property
    def residual(self) -> _Vec:
        """The last residual r (n,)."""

@final
class VelocityObserver:
    """Joint velocity observer (37)-(38): rdot = K_O M^-1(q) (tau_ext - r) (41)."""

    def __init__(self, model: Model, gain: _Gain, dt: float, torque: _Torque = "motor") -> None:
        """Gains K_O (float or (n,), > 0), nominal sample time dt [s]."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises."""
    def step(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: float | None = None, tau_f: ArrayLike | None = None) -> _Vec:
        """One sample -> the residual r (n,)."""
    def run(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: ArrayLike | None = None, tau_f: ArrayLike | None = None) -> _Mat:
        """Residuals (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""
    @property
    def acceleration(self) -> _Vec:
        """The acceleration estimate qdd = M^-1 (tau - n + r) (37) at the last sample (n,); zero until the second sample."""

@final
class TotalMomentumObserver:
    """Total momentum observer (69)-(70) of flexible-joint robots (theta_dot, tau_m; no torque sensor)."""

    def __init__(self, model: Model, gain: _Gain, dt: float, motor_inertia: _Gain) -> None:
        """Gains K_O and reflected motor inertias B (15) (float or (n,), > 0)."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises."""
    def step(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        theta_dot: ArrayLike,
        tau_m: ArrayLike,
        t: float | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Vec:
        """One sample -> the residual r (n,)."""
    def run(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        theta_dot: ArrayLike,
        tau_m: ArrayLike,
        t: ArrayLike | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Mat:
        """Residuals (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class MotorFrictionObserver:
    """Motor-side residual estimating the motor friction tau_F,theta (ref. [67])."""

    def __init__(self, model: Model, gain: _Gain, dt: float, motor_inertia: _Gain) -> None:
        """Gains K_O and reflected motor inertias B (float or (n,), > 0)."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises."""
    def step(self, theta_dot: ArrayLike, tau_m: ArrayLike, tau_j: ArrayLike, t: float | None = None) -> _Vec:
        """One sample -> the friction estimate tau_F,theta (n,)."""
    def run(self, theta_dot: ArrayLike, tau_m: ArrayLike, tau_j: ArrayLike, t: ArrayLike | None = None) -> _Mat:
        """Friction estimates (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class EnergyObserver:
    """Energy observer (26) (form='total') or its kinetic form (28): scalar filtered external power (27)."""

    def __init__(
        self,
        model: Model,
        gain: float,
        dt: float,
        form: Literal["kinetic", "total"] = "kinetic",
        torque: _Torque = "motor",
        integration: Literal["trapezoid", "zoh", "zero_order_hold"] = "trapezoid",
    ) -> None:
        """Scalar gain k_O > 0, nominal sample time dt [s]."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises."""
    def step(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: float | None = None, tau_f: ArrayLike | None = None) -> float:
        """One sample -> the scalar residual r."""
    def run(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, t: ArrayLike | None = None, tau_f: ArrayLike | None = None) -> _Vec:
        """Residuals (T,) for (T, n) inputs, equal to a loop of step(); all or nothing."""

@final
class DirectEstimation:
    """Direct estimation (31): tau_ext = M qdd + C qd + g - tau, qdd measured or differentiated."""

    def __init__(self, model: Model, dt: float, torque: _Torque = "motor", cutoff_hz: float | None = None) -> None:
        """cutoff_hz=None: qdd is measured (required); otherwise qd is differentiated and filtered (a qdd given is refused)."""
    @property
    def measured_qdd(self) -> bool:
        """True when qdd is measured (an input of step and run), False when qd is differentiated."""
    def reset(self) -> None:
        """Forgets the state."""
    def step(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        t: float | None = None,
        qdd: ArrayLike | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Vec:
        """One sample -> tau_ext estimate (n,)."""
    def run(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        t: ArrayLike | None = None,
        qdd: ArrayLike | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Mat:
        """Estimates (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class InverseDynamics:
    """Inverse dynamics method (33)-(34): tau_ext = NE(q_d, qd_d, qdd_d) - tau."""

    def __init__(self, model: Model, dt: float, torque: _Torque = "motor") -> None:
        """The method driven by `torque`."""
    def reset(self) -> None:
        """Nothing to forget (algebraic)."""
    def step(
        self,
        q_des: ArrayLike,
        qd_des: ArrayLike,
        qdd_des: ArrayLike,
        tau: ArrayLike,
        t: float | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Vec:
        """One sample of the desired trajectory and the torque -> tau_ext estimate (n,)."""
    def run(
        self,
        q_des: ArrayLike,
        qd_des: ArrayLike,
        qdd_des: ArrayLike,
        tau: ArrayLike,
        t: ArrayLike | None = None,
        tau_f: ArrayLike | None = None,
    ) -> _Mat:
        """Estimates (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class AbsoluteTorque:
    """Absolute motor (or joint) torque of Tables I and II: mu = tau."""

    def __init__(self, model: Model, dt: float, torque: _Torque = "motor") -> None:
        """Monitors `torque`."""
    def reset(self) -> None:
        """Nothing to forget."""
    def step(self, tau: ArrayLike, t: float | None = None) -> _Vec:
        """One sample -> mu = tau (n,)."""
    def run(self, tau: ArrayLike, t: ArrayLike | None = None) -> _Mat:
        """mu (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class TorqueChange:
    """Motor (or joint) torque change of Tables I and II: mu = d tau/dt, optionally low-pass filtered."""

    def __init__(self, model: Model, dt: float, torque: _Torque = "motor", cutoff_hz: float = 0.0) -> None:
        """Differentiates `torque`, filtered at cutoff_hz (0: unfiltered)."""
    def reset(self) -> None:
        """Forgets the state; the next sample initialises (mu = 0)."""
    def step(self, tau: ArrayLike, t: float | None = None) -> _Vec:
        """One sample -> mu = tau_dot (n,)."""
    def run(self, tau: ArrayLike, t: ArrayLike | None = None) -> _Mat:
        """mu (T, n), equal to a loop of step(); all or nothing."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

@final
class TorqueTube:
    """Motor (or joint) torque tube of Tables I and II: record reference runs, then mu = tau_ref(t) - tau."""

    def __init__(self, model: Model, dt: float, capacity: int = 100000, torque: _Torque = "motor") -> None:
        """A tube holding up to `capacity` reference points (its memory grows as it records)."""
    def start_run(self) -> None:
        """Starts a run (recording or monitoring); time restarts at the next sample."""
    def finish_run(self) -> None:
        """Ends a recorded run."""
    def record(self, tau: ArrayLike, t: float | None = None) -> None:
        """Records a reference sample."""
    def step(self, tau: ArrayLike, t: float | None = None) -> _Vec:
        """Monitors a sample: mu = tau_ref(t) - tau (n,)."""
    @property
    def half_width(self) -> _Vec:
        """Half width of the recorded band at the last monitored sample (n,)."""
    def __len__(self) -> int:
        """Number of recorded reference points."""

@final
class LinkStateEstimator:
    """Link state of elastic joints (25): q = theta - K_J^-1 tau_J, qd = theta_dot - K_J^-1 tau_J_dot."""

    def __init__(self, model: Model, stiffness: _Gain, dt: float, cutoff_hz: float = 0.0) -> None:
        """Joint stiffness K_J (float or (n,), > 0); tau_J_dot filtered at cutoff_hz (0: unfiltered)."""
    def reset(self) -> None:
        """Forgets the state."""
    def step(self, theta: ArrayLike, theta_dot: ArrayLike, tau_j: ArrayLike, t: float | None = None) -> tuple[_Vec, _Vec]:
        """(q, qd) estimates (n,), (n,) from theta, theta_dot, tau_j."""
    def joint_torque(self, theta: ArrayLike, q: ArrayLike) -> _Vec:
        """Joint torque of a series elastic joint from its two encoders (Sec. VI): tau_J = K_J (theta - q) (n,)."""

@final
class FrictionCorrection:
    """Friction correction tau_F^ = F_c tanh(v / v_s) + F_v v (Sec. V) on the low-passed link velocity v; feed it to a monitor as tau_f."""

    def __init__(
        self,
        model: Model,
        coulomb: _Gain,
        dt: float,
        viscous: _Gain = 0.0,
        smoothing: float = 0.02,
        velocity_filter_hz: float = 5.0,
    ) -> None:
        """Coulomb levels F_c [N m] and viscous coefficients F_v [N m s/rad] (float or (n,), >= 0), smoothing velocity v_s [rad/s] and velocity low pass [Hz] (> 0), nominal sample time dt [s]."""
    def reset(self) -> None:
        """Forgets the velocity filter; the next sample initialises it."""
    def step(self, qd: ArrayLike, t: float | None = None) -> _Vec:
        """One link velocity qd (time t, or the last time + dt) -> tau_F^ (n,)."""
    def run(self, qd: ArrayLike, t: ArrayLike | None = None) -> _Mat:
        """tau_F^ (T, n) for velocities (T, n) with optional timestamps t (T,), equal to a loop of step(); all or nothing."""
    @property
    def coulomb(self) -> _Vec:
        """The Coulomb levels F_c [N m] (n,)."""
    @property
    def viscous(self) -> _Vec:
        """The viscous coefficients F_v [N m s/rad] (n,)."""
    @property
    def dt(self) -> float:
        """Nominal sample time used when no time is given."""

class _FrictionParameters(TypedDict):
    coulomb: _Vec
    viscous: _Vec
    samples: NDArray[np.int64]
    rms: _Vec

@final
class FrictionFit:
    """Least-squares fit of -mu = F_c sgn(v) + F_v v per joint from the residual mu of a collision-free run without friction correction."""

    def __init__(self, model: Model, dt: float, min_speed: float = 0.05, velocity_filter_hz: float = 5.0) -> None:
        """Skips samples with low-passed |v| < min_speed [rad/s] (> 0); velocity low pass [Hz] (> 0); nominal sample time dt [s]."""
    def add(self, qd: ArrayLike, mu: ArrayLike, t: ArrayLike | None = None) -> None:
        """Adds velocities qd and residuals mu (T, n) (optional timestamps t (T,)); all or nothing: a refused batch leaves the fit as it was."""
    def new_run(self) -> None:
        """Starts another run (a new recording): forgets the velocity filter and the last time, keeps the sums."""
    def solve(self) -> _FrictionParameters:
        """The fit so far: coulomb, viscous (clamped at 0), samples used (int) and residual rms [N m], each (n,)."""

# ---------------------------------------------------------------------------
# detection (IV-A)
# ---------------------------------------------------------------------------

class _Detection(TypedDict):
    contact: bool
    contact_joints: _Mask
    contact_since: float | None
    collision: bool
    new_collision: bool
    collision_joints: _Mask
    collision_time: float | None

class _DetectionRun(TypedDict):
    contact: _Mask
    contact_joints: _Mask
    contact_since: float | None
    collision: _Mask
    new_collision: bool
    collision_joints: _Mask
    collision_time: float | None

@final
class Detector:
    """Two-level latched collision detection (IV-A) with debounce and motion-dependent thresholds."""

    def __init__(
        self,
        contact: ArrayLike,
        collision: float | ArrayLike | None = None,
        debounce: int = 1,
        accelerating: tuple[float | ArrayLike, float | ArrayLike] | None = None,
        acceleration_level: float | ArrayLike | None = None,
        speed_gain: float | ArrayLike | None = None,
    ) -> None:
        """Contact and collision levels (n,) (collision defaults to contact, and may not be below it)."""
    def reset(self) -> None:
        """Clears the latch; time may start again."""
    def step(self, mu: ArrayLike, t: float, qd: ArrayLike | None = None, qdd: ArrayLike | None = None) -> _Detection:
        """One sample of mu at time t -> detection state."""
    def run(self, mu: ArrayLike, t: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None) -> _DetectionRun:
        """A recording mu (T, n) at times t (T,) -> per-sample contact/collision (T,) and final state."""

def detect(mu: ArrayLike, threshold: float | ArrayLike) -> bool:
    """cd(mu) (54): True if |mu_i| > threshold_i on some joint."""

def calibrate_thresholds(mu: ArrayLike | list[ArrayLike] | tuple[ArrayLike, ...], margin: float | ArrayLike | None = None) -> _Vec:
    """Thresholds max|mu| + margin (54) per joint from collision-free residuals (T, n) or a list of runs."""

def high_pass_residual(mu: ArrayLike, gain: _Gain, dt: float) -> _Mat:
    """High-pass variant (55) of observer residuals (T, n): phi/(1-phi) (mu_k - mu_{k-1})."""

def difference_residual(inverse_dynamics: ArrayLike, mu: ArrayLike) -> _Vec:
    """Difference variant (56): the inverse-dynamics estimate (34) minus the residual (n,)."""

def filter_signal(x: ArrayLike, kind: Literal["low", "lowpass", "high", "highpass"], cutoff_hz: float, dt: float) -> _Mat:
    """First-order low- or high-pass filter per column of x (T, n) at sample time dt."""

def max_abs(mu: ArrayLike) -> _Vec:
    """Per-joint max |mu| of a (T, n) array (mu_max of IV-A)."""

# ---------------------------------------------------------------------------
# isolation (IV-B) and identification (IV-C)
# ---------------------------------------------------------------------------

class _Wrench(TypedDict):
    force: _Vec
    moment: _Vec
    point: _Vec
    rank: int
    condition: float
    damping: float
    force_bound: _Vec
    moment_bound: _Vec

class _WristWrench(_Wrench):
    local: _Wrench

class _Isolation(TypedDict):
    link: str | None
    consistent: bool
    joints: _Mask
    wrench: _Wrench | None
    line_point: _Vec | None
    line_direction: _Vec | None
    push: _Vec | None
    pull: _Vec | None

class _Payload(TypedDict):
    mass: float
    com: _Vec
    com_rank: int
    samples: int

def contact_link(model: Model, mu: ArrayLike, threshold: float | ArrayLike) -> tuple[str | None, bool, _Mask]:
    """Contact link (58) on trees: (link name or None, consistent, flagged joints (n,))."""

def line_of_action(force: ArrayLike, moment: ArrayLike) -> tuple[_Vec, _Vec] | None:
    """Line of action (63)-(64) of a pure force: (closest point r_d, unit direction), None for zero force."""

def contact_on_axis(force: ArrayLike, moment: ArrayLike, axis: ArrayLike) -> dict[str, float | _Vec] | None:
    """Contact point on a known axis (75)-(77) from a wrench about a point of it: {nu, point, lambda, error}, or None."""

def isolate(
    model: Model,
    q: ArrayLike,
    mu: ArrayLike,
    threshold: float | ArrayLike,
    capsules: bool = True,
    damping_on: bool = True,
) -> _Isolation:
    """Isolation pipeline (58), (61), (63)-(64), Fig. 5: link, wrench, line of action, push/pull points."""

def external_wrench(
    model: Model,
    q: ArrayLike,
    link: str,
    mu: ArrayLike,
    point: ArrayLike | None = None,
    threshold: float | ArrayLike | None = None,
    damping_on: bool = True,
) -> _Wrench:
    """External wrench (65) (J_c^T)^# mu at the origin of `link` or `point` (link frame), world-aligned."""

def virtual_wrist_sensor(
    model: Model,
    q: ArrayLike,
    link: str,
    mu: ArrayLike,
    threshold: float | ArrayLike | None = None,
    damping_on: bool = True,
) -> _WristWrench:
    """Virtual wrist force/torque sensor (66) at the frame of `link`: world-aligned wrench plus `local`."""

def estimate_payload(model: Model, q: ArrayLike, mu: ArrayLike, link: str) -> _Payload:
    """Payload mass and COM (link frame) at `link` from residuals (T, n) at configurations (T, n)."""

# ---------------------------------------------------------------------------
# recordings (MCAP)
# ---------------------------------------------------------------------------

def read_mcap(path: str | PathLike[str]) -> dict:
    """A recording as numpy arrays: joint_state, monitors, ground_truth, events, joint_names, channels, truncated."""

def write_mcap(
    path: str | PathLike[str],
    joint_names: list[str],
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    tau_m: ArrayLike | None = None,
    tau_j: ArrayLike | None = None,
    theta: ArrayLike | None = None,
    theta_dot: ArrayLike | None = None,
    residuals: dict[str, ArrayLike] | None = None,
    ros2: bool = False,
    joint_states: Literal["json", "cdr"] = "json",
) -> None:
    """Joint states (t (T,), q, qd (T, n), optional motor side and torques) and residuals {name: (T, n) or (T,)} to MCAP; joint_states="cdr" writes them as collisense_msgs/msg/JointState (CDR)."""
