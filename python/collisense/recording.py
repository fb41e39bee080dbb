"""Recordings in Python: replay any monitor over an MCAP recording (ours, or any
sensor_msgs/JointState MCAP), and plot a recording in one call."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ._native import read_mcap

__all__ = ["replay", "select_joints", "plot_recording"]

_TORQUE_ARGS = {"MomentumObserver", "VelocityObserver", "EnergyObserver", "DirectEstimation"}


def _load(recording: str | Path | Mapping[str, Any]) -> Mapping[str, Any]:
    return read_mcap(recording) if isinstance(recording, (str, Path)) else recording


def select_joints(recording: Mapping[str, Any], joints: Sequence[str]) -> dict[str, np.ndarray]:
    """The joint states of a recording (as `read_mcap` gives them) with the columns of the
    joints named `joints`, in that order: a ROS bag may list the joints in another order than
    the robot's model, or add a gripper's. A joint the recording lacks, or lists twice, is a
    ValueError that names it; a recording without joint names is taken to be in the order of
    `joints`. Arrays with no columns (a recording without motor torques, say) stay empty."""
    js = recording["joint_state"]
    have = list(recording.get("joint_names") or [])
    joints = list(joints)
    twice = [j for j in joints if have.count(j) > 1]
    if twice:
        raise ValueError(f"recording: joint {twice[0]!r} appears twice in it ({have})")
    width = len(have) if have else len(joints)
    out: dict[str, np.ndarray] = {}
    for k, v in js.items():
        v = np.asarray(v)
        if k != "t" and v.ndim == 2 and v.shape[1] not in (0, width):
            raise ValueError(f"recording: {k} has {v.shape[1]} columns for {width} joints")
        out[k] = v
    if not have or have == joints:
        return out
    missing = [j for j in joints if j not in have]
    if missing:
        raise ValueError(f"recording: it has no joint {missing} (its joints are {have})")
    cols = [have.index(j) for j in joints]
    return {k: (v[:, cols] if k != "t" and v.ndim == 2 and v.shape[1] else v) for k, v in out.items()}


def replay(
    recording: str | Path | Mapping[str, Any],
    monitor: Any,
    torque: str = "tau_j",
    joints: Sequence[str] | None = None,
) -> np.ndarray:
    """Runs `monitor` (a collisense monitor object with `run`) over the joint states of a
    recording and returns its output, (T, n) or (T,) for scalar monitors. `torque` picks the
    recorded torque fed as `tau` ("tau_j" or "tau_m"), whatever the monitor's own `torque`
    setting (which only names what its `tau` is); the TotalMomentumObserver and the
    MotorFrictionObserver get the motor signals they need. A DirectEstimation that takes a
    measured qdd cannot be replayed (recordings carry no qdd): give it cutoff_hz. `joints`
    (the monitor's model's `joint_names`) takes the recording's joints by name, in the
    model's order (see `select_joints`); without it, they are used in the order recorded."""
    rec = _load(recording)
    if len(rec["joint_state"]["t"]) == 0:
        raise ValueError("recording: no joint states")
    if torque not in ("tau_j", "tau_m"):
        raise ValueError(f"torque: expected 'tau_j' or 'tau_m', got {torque!r}")
    js = rec["joint_state"] if joints is None else select_joints(rec, joints)
    kind = type(monitor).__name__
    t = js["t"]
    if kind == "TotalMomentumObserver":
        return monitor.run(js["q"], js["qd"], js["theta_dot"], js["tau_m"], t=t)
    if kind == "MotorFrictionObserver":
        return monitor.run(js["theta_dot"], js["tau_m"], js["tau_j"], t=t)
    if kind in ("AbsoluteTorque", "TorqueChange"):
        return monitor.run(js[torque], t=t)
    if kind == "DirectEstimation" and monitor.measured_qdd:
        raise TypeError(
            "monitor: a DirectEstimation on a measured qdd cannot be replayed (recordings carry no qdd); give it cutoff_hz"
        )
    if kind in _TORQUE_ARGS:
        return monitor.run(js["q"], js["qd"], js[torque], t=t)
    raise TypeError(f"monitor: {kind} cannot be replayed from joint states alone")


def plot_recording(
    recording: str | Path | Mapping[str, Any],
    monitor: str | None = None,
    joints: Sequence[int] | None = None,
    thresholds: Sequence[float] | None = None,
    path: str | Path | None = None,
):
    """One figure of a recording: per joint, a monitor's residual with the ground-truth
    external torque and the thresholds, and the detection timeline. Returns the matplotlib
    figure; saves it as PNG when `path` is given."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rec = _load(recording)
    mons = rec["monitors"]
    if not mons:
        raise ValueError("recording: no monitor channels to plot")
    name = monitor or next(iter(mons))
    if name not in mons:
        raise KeyError(f"monitor {name!r} is not in the recording (monitors: {', '.join(mons)})")
    m = mons[name]
    res = np.asarray(m["residual"])
    # A scalar monitor's residual (an energy observer's, a power [W]) is one panel, without
    # the per-joint ground truth.
    scalar = res.ndim == 1
    if scalar:
        res = res[:, None]
        joints = [0]
    n = res.shape[1]
    joints = list(range(n)) if joints is None else list(joints)
    names = ["residual [W]"] if scalar else (rec["joint_names"] or [f"joint {i + 1}" for i in range(n)])
    fig, axes = plt.subplots(len(joints) + 1, 1, figsize=(10, 1.8 * (len(joints) + 1)), sharex=True)
    axes = np.atleast_1d(axes)
    gt = rec["ground_truth"]
    for ax, j in zip(axes, joints):
        if len(gt["t"]) and not scalar:
            ax.plot(gt["t"], np.asarray(gt["tau_ext"])[:, j], "k", lw=1.2, label="tau_ext (truth)")
        ax.plot(m["t"], res[:, j], lw=0.8, label=f"mu ({name})")
        if thresholds is not None:
            ax.axhline(thresholds[j], color="r", lw=0.6)
            ax.axhline(-thresholds[j], color="r", lw=0.6, label="threshold")
        ax.set_ylabel(names[j] if j < len(names) else f"{j + 1}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    ax = axes[-1]
    for k, (mname, mm) in enumerate(mons.items()):
        ax.plot(mm["t"], k + 0.8 * np.asarray(mm["collision"], dtype=float), lw=1, label=mname)
    ax.set_ylabel("collision", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=6, loc="upper left", ncol=3)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
