"""MCAP recordings from Python: read_mcap / write_mcap round trips, replay of monitors over
recordings made by the CLI (bit-identical to what the CLI's monitors produced), files read
by an independent MCAP reader (the `mcap` package), ROS 2 JointState files from another
writer, and plot_recording."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import collisense as cs

ROOT = Path(__file__).resolve().parents[2]
LWR4 = ROOT / "assets" / "robots" / "lwr4.urdf"
PANDA = ROOT / "assets" / "robots" / "panda.urdf"


def _cli() -> Path:
    """The collisense binary: the one `cargo test --release` built, else built here."""
    for profile in ("release", "debug"):
        exe = ROOT / "target" / profile / "collisense"
        if exe.exists():
            return exe
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("the collisense CLI is not built and cargo is not on PATH")
    subprocess.run([cargo, "build", "--release", "--locked", "-p", "collisense-cli"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "collisense"


@pytest.fixture(scope="module")
def ideal_demo(tmp_path_factory) -> Path:
    """The demo scenario with every sensor effect off, recorded by the CLI (with ROS 2
    channels): the monitors then use the nominal model, exactly what Python rebuilds."""
    d = tmp_path_factory.mktemp("rec")
    text = (ROOT / "assets" / "scenarios" / "demo.toml").read_text()
    assert "all = true" in text
    text = text.replace("all = true", "all = false").replace("../robots/lwr4.urdf", str(LWR4))
    scen = d / "demo_ideal.toml"
    scen.write_text(text)
    out = d / "demo_ideal.mcap"
    subprocess.run([str(_cli()), "--quiet", "simulate", "--scenario", str(scen), "--out", str(out), "--ros2"], check=True)
    return out


# --- read_mcap on a CLI recording -------------------------------------------------------------


def test_read_mcap_streams(ideal_demo):
    r = cs.read_mcap(ideal_demo)
    js = r["joint_state"]
    T = len(js["t"])
    assert T == 2601  # 2.6 s at 1 kHz, both ends
    np.testing.assert_allclose(np.diff(js["t"]), 1e-3, atol=1e-12)
    for k in ("q", "qd", "theta", "theta_dot", "tau_m", "tau_j"):
        assert js[k].shape == (T, 7), k
        assert np.isfinite(js[k]).all(), k
    assert r["joint_names"] == [f"lwr_joint_{i}" for i in range(1, 8)]
    assert not r["truncated"]
    assert set(r["monitors"]) == {
        "momentum_observer",
        "velocity_observer",
        "total_momentum_observer",
        "energy_observer",
        "energy_observer_total",
        "direct_estimation",
        "inverse_dynamics",
        "absolute_torque",
        "torque_change",
    }
    gt = r["ground_truth"]
    assert gt["tau_ext"].shape == (T, 7)
    # the head is hit by link 4: some ground-truth contact names it
    links = {c[0] for cs_ in gt["contacts"] for c in cs_}
    assert "lwr_link_4" in links


def test_demo_recording_events_and_detection(tmp_path):
    """`collisense demo` (calibrated thresholds): every monitor's collision is in the file,
    as an event and as the latched flag, a few ms after the first contact."""
    subprocess.run([str(_cli()), "--quiet", "demo", "--out", str(tmp_path)], check=True)
    r = cs.read_mcap(tmp_path / "demo.mcap")
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    gt = r["ground_truth"]
    first = next(t for t, c in zip(gt["t"], gt["contacts"]) if c)
    assert 1.25 < first < 1.35
    detected = {e["monitor"]: e["t"] for e in r["events"] if e["kind"] == "collision"}
    assert set(detected) == set(r["monitors"])
    for name, mon in r["monitors"].items():
        assert first <= detected[name] < first + 0.03, name
        k = int(np.argmax(mon["collision"]))
        assert mon["collision"][k] and not mon["collision"][:k].any(), name
        assert mon["collision_time"] is not None
    # the momentum observer isolates the link the head hit: the majority over the 50 ms
    # after detection (what the demo's table reports)
    mo = r["monitors"]["momentum_observer"]
    td = detected["momentum_observer"]
    links = [l for t, l in zip(mo["t"], mo["contact_link"]) if td <= t < td + 0.05 and l]
    assert links and max(set(links), key=links.count) == "lwr_link_4"


def test_replay_momentum_observer_matches_the_cli_bit_for_bit(ideal_demo):
    r = cs.read_mcap(ideal_demo)
    m = cs.Model.from_urdf(LWR4)
    mu = cs.replay(r, cs.MomentumObserver(m, 20.0, 1e-3, torque="joint"))
    np.testing.assert_array_equal(mu, r["monitors"]["momentum_observer"]["residual"])
    # the same from the path
    mu2 = cs.replay(ideal_demo, cs.MomentumObserver(m, 20.0, 1e-3, torque="joint"))
    np.testing.assert_array_equal(mu, mu2)


def test_replay_residual_tracks_ground_truth(ideal_demo):
    """With ideal sensors, the momentum residual is a first-order filtered tau_ext (Eq. 25):
    filtering the truth the same way must match it closely."""
    r = cs.read_mcap(ideal_demo)
    m = cs.Model.from_urdf(LWR4)
    mu = cs.replay(r, cs.MomentumObserver(m, 20.0, 1e-3, torque="joint"))
    tau = r["ground_truth"]["tau_ext"]
    assert np.abs(tau).max() > 5.0
    filt = np.zeros_like(tau)
    a = np.exp(-20.0 * 1e-3)
    for k in range(1, len(tau)):
        filt[k] = a * filt[k - 1] + (1 - a) * tau[k]
    err = np.abs(mu - filt).max() / np.abs(tau).max()
    assert err < 0.05, err


def test_replay_every_joint_state_monitor(ideal_demo):
    m = cs.Model.from_urdf(LWR4)
    r = cs.read_mcap(ideal_demo)
    T = len(r["joint_state"]["t"])
    cases = [
        (cs.VelocityObserver(m, 20.0, 1e-3, torque="joint"), "velocity_observer"),
        (cs.DirectEstimation(m, 1e-3, cutoff_hz=30.0, torque="joint"), "direct_estimation"),
    ]
    for mon, name in cases:
        out = cs.replay(r, mon)
        assert out.shape == (T, 7)
        assert np.isfinite(out).all()
        np.testing.assert_allclose(out, r["monitors"][name]["residual"], rtol=0, atol=1e-12, err_msg=name)


def test_replay_takes_the_models_joints_by_name(ideal_demo):
    """A recording that lists the joints in another order, with a gripper joint among them (as
    a ROS driver may), replays as the model's own order does when given the model's joint
    names; a recording that lacks one of them is an error naming it."""
    r = cs.read_mcap(ideal_demo)
    m = cs.Model.from_urdf(LWR4)
    names = m.joint_names
    assert r["joint_names"] == names
    order = list(range(6, 2, -1)) + [None] + list(range(2, -1, -1))
    shuffled = dict(r)
    shuffled["joint_names"] = [names[i] if i is not None else "gripper_finger_joint" for i in order]
    shuffled["joint_state"] = {
        k: (v if k == "t" else np.stack([v[:, i] if i is not None else np.full(len(v), 0.04) for i in order], axis=1))
        for k, v in r["joint_state"].items()
    }
    mu = cs.replay(r, cs.MomentumObserver(m, 20.0, 1e-3, torque="joint"))
    again = cs.replay(shuffled, cs.MomentumObserver(m, 20.0, 1e-3, torque="joint"), joints=names)
    np.testing.assert_array_equal(mu, again)
    picked = cs.select_joints(shuffled, names)
    for k, v in r["joint_state"].items():
        np.testing.assert_array_equal(picked[k], v, err_msg=k)
    lacking = dict(r)
    lacking["joint_names"] = names[:-1]
    lacking["joint_state"] = {k: (v if k == "t" else v[:, :-1]) for k, v in r["joint_state"].items()}
    with pytest.raises(ValueError, match=f"no joint \\['{names[-1]}'\\]"):
        cs.replay(lacking, cs.MomentumObserver(m, 20.0, 1e-3), joints=names)


def test_replay_rejects_bad_arguments(ideal_demo):
    r = cs.read_mcap(ideal_demo)
    m = cs.Model.from_urdf(LWR4)
    with pytest.raises(ValueError, match="torque"):
        cs.replay(r, cs.MomentumObserver(m, 20.0, 1e-3), torque="tau_x")
    with pytest.raises(TypeError, match="cannot be replayed"):
        cs.replay(r, object())
    # a measured qdd is not in recordings: said so, not "qdd: required"
    with pytest.raises(TypeError, match="measured qdd cannot be replayed"):
        cs.replay(r, cs.DirectEstimation(m, 1e-3, torque="joint"))
    empty = dict(r)
    empty["joint_state"] = {k: v[:0] for k, v in r["joint_state"].items()}
    with pytest.raises(ValueError, match="no joint states"):
        cs.replay(empty, cs.MomentumObserver(m, 20.0, 1e-3))


def test_read_mcap_errors(tmp_path, ideal_demo):
    with pytest.raises(cs.CollisenseError, match="nope.mcap"):
        cs.read_mcap(tmp_path / "nope.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(cs.CollisenseError, match="junk.mcap"):
        cs.read_mcap(junk)
    # a file cut mid-way (a crash while recording): what was flushed is read, flagged truncated
    data = ideal_demo.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    r = cs.read_mcap(cut)
    assert r["truncated"]
    assert 0 < len(r["joint_state"]["t"]) < 2601


# --- the independent reader ------------------------------------------------------------------


def test_pypi_mcap_reader_finds_every_channel_and_schema(ideal_demo):
    from mcap.reader import make_reader

    with open(ideal_demo, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        channels = summary.channels
        schemas = summary.schemas
        topics = {c.topic for c in channels.values()}
        assert {"/joint_state", "/ground_truth", "/events", "/joint_states"} <= topics
        assert {f"/monitor/{n}" for n in cs.read_mcap(ideal_demo)["monitors"]} <= topics
        for c in channels.values():
            assert c.schema_id in schemas, c.topic
            s = schemas[c.schema_id]
            if c.message_encoding == "json":
                assert s.encoding == "jsonschema"
                json.loads(s.data)  # a real JSON schema
            else:
                assert c.message_encoding == "cdr"
                assert s.encoding == "ros2msg"
        counts: dict[str, int] = {}
        first_js = None
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.message_encoding == "json":
                msg = json.loads(message.data)
                if channel.topic == "/joint_state" and first_js is None:
                    first_js = msg
        assert counts["/joint_state"] == 2601
        assert counts["/joint_states"] == 2601
        assert len(first_js["q"]) == 7


# --- write_mcap ------------------------------------------------------------------------------


def _synthetic(n=7, T=500, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 1e-3 + 0.25
    q = np.cumsum(rng.normal(0, 1e-3, (T, n)), axis=0)
    qd = rng.normal(0, 0.1, (T, n))
    tau = rng.normal(0, 3.0, (T, n))
    return t, q, qd, tau


@pytest.mark.parametrize("ros2,joint_states", [(False, "json"), (True, "json"), (False, "cdr")])
def test_write_read_round_trip_is_exact(tmp_path, ros2, joint_states):
    t, q, qd, tau = _synthetic()
    names = [f"j{i}" for i in range(7)]
    mu = np.random.default_rng(1).normal(size=(len(t), 7))
    e = np.random.default_rng(2).normal(size=len(t))
    p = tmp_path / "w.mcap"
    cs.write_mcap(
        p,
        names,
        t,
        q,
        qd,
        tau_j=tau,
        residuals={"mine": mu, "scalar": e},
        ros2=ros2,
        joint_states=joint_states,
    )
    r = cs.read_mcap(p)
    js = r["joint_state"]
    assert r["joint_names"] == names
    np.testing.assert_array_equal(js["t"], t)
    np.testing.assert_array_equal(js["q"], q)
    np.testing.assert_array_equal(js["qd"], qd)
    np.testing.assert_array_equal(js["tau_j"], tau)
    np.testing.assert_array_equal(js["tau_m"], tau)  # the one torque given stands for both
    np.testing.assert_array_equal(js["theta"], q)  # rigid: motor = link side
    np.testing.assert_array_equal(r["monitors"]["mine"]["residual"], mu)
    # a scalar residual comes back (T,), as it went in and as EnergyObserver.run gives it
    assert r["monitors"]["scalar"]["residual"].shape == e.shape == (len(t),)
    np.testing.assert_array_equal(r["monitors"]["scalar"]["residual"], e)
    # monitor messages carry the header stamp (integer nanoseconds); joint states the exact t
    np.testing.assert_allclose(r["monitors"]["mine"]["t"], t, rtol=0, atol=1e-9)


def test_write_mcap_records_no_torque_rather_than_zeros(tmp_path):
    """Without qd there is nothing to write (it used to panic); without any torque none is
    recorded (it used to be zeros, which replay as a collision): read back as NaN, and the
    command line refuses to replay it, naming what is missing."""
    t, q, qd, tau = _synthetic()
    names = [f"j{i}" for i in range(7)]
    with pytest.raises(ValueError, match="qd: required"):
        cs.write_mcap(tmp_path / "x.mcap", names, t, q, None)
    p = tmp_path / "no_torque.mcap"
    cs.write_mcap(p, names, t, q, qd)
    js = cs.read_mcap(p)["joint_state"]
    assert js["tau_m"].shape == js["tau_j"].shape == q.shape
    assert np.isnan(js["tau_m"]).all() and np.isnan(js["tau_j"]).all()
    np.testing.assert_array_equal(js["theta"], q)


def test_replay_of_written_file_equals_direct_run(tmp_path):
    m = cs.Model.from_urdf(PANDA)
    t, q, qd, tau = _synthetic(n=m.dof)
    p = tmp_path / "panda.mcap"
    cs.write_mcap(p, m.joint_names, t, q, qd, tau_j=tau)
    direct = cs.MomentumObserver(m, 50.0, 1e-3).run(q, qd, tau, t=t)
    replayed = cs.replay(p, cs.MomentumObserver(m, 50.0, 1e-3))
    np.testing.assert_array_equal(direct, replayed)


def test_cdr_joint_states_are_found_by_the_pypi_reader_and_replay_alike(tmp_path):
    from mcap.reader import make_reader

    m = cs.Model.from_urdf(PANDA)
    t, q, qd, tau = _synthetic(n=m.dof)
    for enc in ["json", "cdr"]:
        cs.write_mcap(tmp_path / f"{enc}.mcap", m.joint_names, t, q, qd, tau_j=tau, joint_states=enc)
    with open(tmp_path / "cdr.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    (ch,) = [c for c in summary.channels.values() if c.topic == "/joint_state"]
    schema = summary.schemas[ch.schema_id]
    assert (ch.message_encoding, schema.encoding, schema.name) == (
        "cdr",
        "ros2msg",
        "collisense_msgs/msg/JointState",
    )
    assert b"float64[] tau_j" in schema.data
    assert summary.statistics.channel_message_counts[ch.id] == len(t)
    a = cs.replay(tmp_path / "json.mcap", cs.MomentumObserver(m, 50.0, 1e-3))
    b = cs.replay(tmp_path / "cdr.mcap", cs.MomentumObserver(m, 50.0, 1e-3))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="joint_states"):
        cs.write_mcap(tmp_path / "x.mcap", m.joint_names, t, q, qd, joint_states="xml")


def test_write_mcap_rejects_bad_input(tmp_path):
    t, q, qd, tau = _synthetic(n=3, T=10)
    names = ["a", "b", "c"]
    p = tmp_path / "bad.mcap"
    with pytest.raises(ValueError, match="increase"):
        cs.write_mcap(p, names, t[::-1].copy(), q, qd)
    with pytest.raises(ValueError, match="qd"):
        cs.write_mcap(p, names, t, q, qd[:5])
    with pytest.raises(ValueError, match="q"):
        cs.write_mcap(p, ["a", "b"], t, q, qd)
    with pytest.raises(ValueError, match="joint_names"):
        cs.write_mcap(p, [], t, q, qd)
    with pytest.raises(ValueError, match="residuals"):
        cs.write_mcap(p, names, t, q, qd, residuals={"r": np.zeros((4, 3))})


def test_write_mcap_refuses_what_a_recording_cannot_hold(tmp_path):
    """Times the unsigned stamps cannot hold, numbers JSON cannot hold and residuals of the
    wrong shape are refused by name; before, inf was written as 0 s, negative times as 0 s on
    the monitor channels only, and a scalar residual raised an IndexError."""
    t, q, qd, tau = _synthetic(n=3, T=4)
    names = ["a", "b", "c"]
    p = tmp_path / "bad.mcap"
    for bad, row in [(np.inf, 3), (np.nan, 0), (-2.0, 0), (2.0**33, 3)]:
        tt = t.copy()
        tt[row] = bad
        if row == 0 and bad == -2.0:
            tt = tt - 3.0  # increasing, but negative
        with pytest.raises(ValueError, match=rf"t: row {row} is"):
            cs.write_mcap(p, names, tt, q, qd)
    cs.write_mcap(p, names[:1], np.array([0.0]), q[:1, :1], qd[:1, :1])  # one row at 0 s is fine
    qn = q.copy()
    qn[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"q: row 2 column 1 is not finite"):
        cs.write_mcap(p, names, t, qn, qd)
    with pytest.raises(ValueError, match=r"tau_j: row 2 column 1 is not finite"):
        cs.write_mcap(p, names, t, q, qd, tau_j=qn)
    for value in [1.0, [1.0, 2.0], np.zeros((4, 0)), np.zeros((4, 2, 1)), np.full(4, np.inf)]:
        with pytest.raises(ValueError, match=r"residuals\[r\]"):
            cs.write_mcap(p, names, t, q, qd, residuals={"r": value})


def test_read_mcap_of_an_empty_recording_keeps_the_joint_count(tmp_path):
    p = tmp_path / "empty.mcap"
    cs.write_mcap(p, ["a", "b", "c"], np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    js = cs.read_mcap(p)["joint_state"]
    assert js["t"].shape == (0,)
    for key in ["q", "qd", "theta", "theta_dot", "tau_m", "tau_j"]:
        assert js[key].shape == (0, 3), key


# --- a ROS 2 JointState file from another writer -------------------------------------------------


def _cdr_string(s: str) -> bytes:
    b = s.encode() + b"\0"
    return struct.pack("<I", len(b)) + b


def _align(buf: bytearray, k: int) -> None:
    # CDR alignment counts from after the 4-byte encapsulation header
    while (len(buf) - 4) % k:
        buf.append(0)


def _joint_state_cdr(t: float, names, pos, vel, eff) -> bytes:
    """sensor_msgs/msg/JointState in little-endian CDR, packed by hand (no collisense code)."""
    buf = bytearray(b"\x00\x01\x00\x00")
    sec = int(np.floor(t))
    nsec = int(round((t - sec) * 1e9))
    buf += struct.pack("<iI", sec, nsec)
    buf += _cdr_string("base_link")
    _align(buf, 4)
    buf += struct.pack("<I", len(names))
    for n in names:
        _align(buf, 4)
        buf += _cdr_string(n)
    for arr in (pos, vel, eff):
        _align(buf, 4)
        buf += struct.pack("<I", len(arr))
        if len(arr):
            _align(buf, 8)
            buf += struct.pack(f"<{len(arr)}d", *arr)
    return bytes(buf)


JOINT_STATE_MSGDEF = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def _ros_bag(path, names, t, q, qd, tau, topics=(("/joint_states", 0.0),), reversed_from=None, renamed=None):
    """A ROS 2 bag of sensor_msgs/JointState written by the PyPI mcap writer: one channel per
    (topic, offset added to q), a message per sample on each; from row `reversed_from` on,
    the joints are listed (names and values) in reverse order; `renamed = (row, names)`
    names them otherwise from that row on."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("sensor_msgs/msg/JointState", "ros2msg", JOINT_STATE_MSGDEF.encode())
        channels = [(w.register_channel(topic, "cdr", sid), off) for topic, off in topics]
        for k in range(len(t)):
            ns = int(round(t[k] * 1e9))
            flip = slice(None, None, -1) if reversed_from is not None and k >= reversed_from else slice(None)
            for cid, off in channels:
                listed = renamed[1] if renamed is not None and k >= renamed[0] else list(names)
                data = _joint_state_cdr(t[k], listed[flip], (q[k] + off)[flip], qd[k][flip], tau[k][flip])
                w.add_message(cid, log_time=ns, publish_time=ns, data=data)
        w.finish()


def test_ros2_joint_state_file_from_another_writer_replays(tmp_path):
    m = cs.Model.from_urdf(PANDA)
    T = 400
    t0 = 1700000000.0  # wall-clock stamps, as a real robot would write
    t, q, qd, tau = _synthetic(n=m.dof, T=T)
    t = t0 + np.arange(T) * 1e-3
    p = tmp_path / "ros2.mcap"
    _ros_bag(p, m.joint_names, t, q, qd, tau)
    r = cs.read_mcap(p)
    js = r["joint_state"]
    assert r["joint_names"] == m.joint_names
    assert len(js["t"]) == T
    np.testing.assert_allclose(js["t"], t, rtol=0, atol=2e-9)  # nanosecond stamps
    np.testing.assert_array_equal(js["q"], q)
    np.testing.assert_array_equal(js["qd"], qd)
    np.testing.assert_array_equal(js["tau_j"], tau)
    mu = cs.replay(r, cs.MomentumObserver(m, 30.0, 1e-3))
    direct = cs.MomentumObserver(m, 30.0, 1e-3).run(q, qd, tau, t=js["t"])
    np.testing.assert_array_equal(mu, direct)
    # and the CLI replays the same file
    out = tmp_path / "replayed.mcap"
    mons = tmp_path / "monitors.toml"
    mons.write_text('[[monitor]]\nname = "mo"\nmethod = "momentum_observer"\ntorque = "joint"\ngain = 30.0\n')
    res = subprocess.run(
        [str(_cli()), "--quiet", "--json", "replay", str(p), "--monitors", str(mons), "--robot", str(PANDA), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert out.exists()
    rr = cs.read_mcap(out)
    assert len(rr["joint_state"]["t"]) == T
    np.testing.assert_allclose(rr["monitors"]["mo"]["residual"], direct, rtol=0, atol=1e-9)


# --- plotting -------------------------------------------------------------------------------


def test_plot_recording_writes_a_png(tmp_path, ideal_demo):
    png = tmp_path / "rec.png"
    fig = cs.plot_recording(ideal_demo, monitor="momentum_observer", joints=[1, 3], thresholds=[1.0] * 7, path=png)
    assert png.exists() and png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(fig.axes) == 3  # two joints + the timeline
    with pytest.raises(KeyError, match="not in the recording"):
        cs.plot_recording(ideal_demo, monitor="no_such")
    # an energy observer's scalar residual (T,): one panel, and it replays to the same array
    r = cs.read_mcap(ideal_demo)
    eo = [k for k in r["monitors"] if k.startswith("energy_observer")][0]
    assert r["monitors"][eo]["residual"].ndim == 1
    fig = cs.plot_recording(r, monitor=eo, thresholds=[0.5], path=tmp_path / "energy.png")
    assert len(fig.axes) == 2


def test_two_joint_state_channels_are_an_error_not_one_interleaved_series(tmp_path):
    """A bag with the robot's /joint_states and a controller's /desired/joint_states used to
    read as one series alternating between the two (and replayed with half its samples
    refused); the reader takes one series and refuses a second channel by name."""
    m = cs.Model.from_urdf(PANDA)
    T = 50
    t, q, qd, tau = _synthetic(n=m.dof, T=T)
    p = tmp_path / "two.mcap"
    _ros_bag(p, m.joint_names, t, q, qd, tau, topics=[("/joint_states", 0.0), ("/desired/joint_states", 0.5)])
    with pytest.raises(cs.CollisenseError, match="second joint-state channel beside /joint_states"):
        cs.read_mcap(p)


def test_ros2_joint_states_are_matched_by_name_in_every_message(tmp_path):
    """A bag whose messages list the joints in another order part way (as a driver restart
    may) reads every row in the first message's order; its values used to land on the wrong
    joints. A message naming other joints is an error."""
    m = cs.Model.from_urdf(PANDA)
    t, q, qd, tau = _synthetic(n=m.dof, T=60)
    p = tmp_path / "reordered.mcap"
    _ros_bag(p, m.joint_names, t, q, qd, tau, reversed_from=30)
    js = cs.read_mcap(p)["joint_state"]
    np.testing.assert_array_equal(js["q"], q)
    np.testing.assert_array_equal(js["qd"], qd)
    np.testing.assert_array_equal(js["tau_j"], tau)
    other = list(m.joint_names)
    other[2] = "gripper"
    p2 = tmp_path / "renamed.mcap"
    _ros_bag(p2, m.joint_names, t, q, qd, tau, renamed=(30, other))
    with pytest.raises(cs.CollisenseError, match="gripper.*not those of the first message"):
        cs.read_mcap(p2)


def test_select_joints_refuses_what_it_cannot_map(ideal_demo):
    """A joint listed twice, or an array whose width is not the joint count, is an error
    naming it; an array with no columns stays empty."""
    r = cs.read_mcap(ideal_demo)
    names = r["joint_names"]
    twice = dict(r)
    twice["joint_names"] = names[:-1] + [names[0]]
    with pytest.raises(ValueError, match=f"joint '{names[0]}' appears twice"):
        cs.select_joints(twice, names[::-1])
    narrow = dict(r)
    narrow["joint_state"] = dict(r["joint_state"])
    narrow["joint_state"]["qd"] = r["joint_state"]["qd"][:, :5]
    with pytest.raises(ValueError, match="qd has 5 columns for 7 joints"):
        cs.select_joints(narrow, names[::-1])
    empty = dict(r)
    empty["joint_state"] = dict(r["joint_state"])
    T = len(r["joint_state"]["t"])
    empty["joint_state"]["tau_m"] = np.zeros((T, 0))
    picked = cs.select_joints(empty, names[::-1])
    assert picked["tau_m"].shape == (T, 0)
    np.testing.assert_array_equal(picked["q"], r["joint_state"]["q"][:, ::-1])
