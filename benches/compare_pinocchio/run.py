"""collisense beside Pinocchio, in one session: builds the C++ benchmark against the Pinocchio
in the `pin` wheel, writes one set of random states per robot, times Pinocchio and the
collisense criterion benches on those same states (alternating, twice each, keeping the
lower median of each side), checks that both libraries give the same numbers, times the
Python side (per call, and MomentumObserver.run), and prints the table of medians and ratios.
With --write-readme it also puts the table in benches/README.md.

    .venv/bin/python benches/compare_pinocchio/run.py [--quick] [--write-readme]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

import build as pinbench  # noqa: E402

ROBOTS = ["panda", "lwr4", "ur5"]
OUT = ROOT / "target" / "compare_pinocchio"
CRITERION = ROOT / "target" / "criterion"

# (collisense criterion id, Pinocchio key, target ratio or None)
ALGORITHMS = [
    ("fk", "fk", None),
    ("rnea", "rnea", 0.6),
    ("gravity", "gravity", 0.6),
    ("crba", "crba", 0.6),
    ("coriolis_matrix", "coriolis_matrix", None),
    ("aba", "aba", 0.6),
    ("jacobian", "jacobian", 0.6),
]


def log(msg: str) -> None:
    print(f"[compare] {msg}", flush=True)


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def criterion_median(group: str, name: str) -> float:
    p = CRITERION / group / name / "new" / "estimates.json"
    if not p.exists():
        p = CRITERION / f"{group}_{name}" / "new" / "estimates.json"
    return json.loads(p.read_text())["median"]["point_estimate"]


def run_ours(states_dir: Path, quick: bool) -> dict:
    """The collisense criterion benches on the written states; returns {id: median ns}."""
    env = dict(os.environ, COLLISENSE_BENCH_STATES=str(states_dir))
    times = ["--warm-up-time", "1", "--measurement-time", "2" if quick else "4"]
    filt_dyn = "^(panda|lwr4|ur5)/|observer_terms_chain"
    filt_mon = "panda_monitor/|panda_pipeline/|panda_monitor_capacity64"
    for bench, filt in [("dynamics", filt_dyn), ("monitors", filt_mon)]:
        cmd = ["cargo", "bench", "-q", "--locked", "-p", "collisense-benches", "--bench", bench, "--", filt, "--noplot", *times]
        log(" ".join(cmd))
        r = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"cargo bench failed:\n{r.stderr[-4000:]}")
    out = {}
    for robot in ROBOTS:
        for alg, _, _ in ALGORITHMS + [("observer_terms", None, None), ("momentum", None, None)]:
            out[f"{robot}/{alg}"] = criterion_median(robot, alg)
    for n in (7, 14, 28, 56, 112):
        out[f"chain/{n}"] = criterion_median("observer_terms_chain", str(n))
    for m in [
        "momentum_observer",
        "velocity_observer",
        "total_momentum_observer",
        "energy_observer",
        "energy_observer_total",
        "direct_estimation",
        "inverse_dynamics",
        "absolute_torque",
        "torque_change",
        "motor_friction_observer",
        "torque_tube",
    ]:
        out[f"monitor/{m}"] = criterion_median("panda_monitor", m)
    for p in ("free", "collision"):
        out[f"pipeline/{p}"] = criterion_median("panda_pipeline", p)
    out["capacity64/momentum_observer"] = criterion_median("panda_monitor_capacity64", "momentum_observer")
    return out


def run_pinocchio(exe: Path, states_dir: Path, reps: int) -> dict:
    res = {}
    for robot in ROBOTS:
        urdf = ROOT / "assets" / "robots" / f"{robot}.urdf"
        r = pinbench.run_bench(exe, urdf, states_dir / f"{robot}.states.bin", OUT / f"{robot}.pinocchio.json", reps=reps)
        res[robot] = r
    return res


def cross_check(states_dir: Path, pin_runs: dict) -> dict:
    """The same numbers from both libraries on state 0 of every robot (relative to the scale)."""
    import collisense as cs

    worst = {}
    for robot in ROBOTS:
        urdf = ROOT / "assets" / "robots" / f"{robot}.urdf"
        m = cs.Model.from_urdf(urdf)
        s = pinbench.read_states(states_dir / f"{robot}.states.bin")
        q, qd, qdd = s[0]
        chk = pin_runs[robot]["check"]
        n = m.dof
        last = m.link_names[n]
        M = m.mass_matrix(q)
        C = m.coriolis_matrix(q, qd)
        ours = {
            "rnea": m.rnea(q, qd, qdd),
            "gravity": m.gravity(q),
            "M": M,
            "C": C,
            "aba": m.aba(q, qd, qdd),
            "p": m.momentum(q, qd),
            "beta": m.beta(q, qd),
            "J": m.jacobian(q, last),
            "fk_last": m.forward_kinematics(q)[last][:3, 3],
        }
        errs = {}
        for k, v in ours.items():
            ref = np.asarray(chk[k], dtype=float).reshape(np.shape(v))
            errs[k] = float(np.max(np.abs(v - ref)) / max(1.0, float(np.max(np.abs(ref)))))
        worst[robot] = errs
        bad = {k: e for k, e in errs.items() if not e <= 1e-9}
        if bad:
            raise AssertionError(f"{robot}: collisense and Pinocchio disagree: {bad}")
    return worst


def python_side(quick: bool) -> dict:
    """Per-call cost of the Python Model methods beside Pinocchio's Python calls, and the
    throughput of MomentumObserver.run beside a Python loop of the Pinocchio composite."""
    import collisense as cs
    import pinocchio as pin

    urdf = str(ROOT / "assets" / "robots" / "panda.urdf")
    m = cs.Model.from_urdf(urdf)
    pm = pin.buildModelFromUrdf(urdf)
    pd = pm.createData()
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, 7) * 0.5
    qd = rng.uniform(-1, 1, 7)
    qdd = rng.uniform(-1, 1, 7)
    link = m.link_names[7]
    jid = pm.njoints - 1
    n = 2000 if quick else 20000

    def per_call(f) -> float:
        return min(timeit.repeat(f, number=n, repeat=5)) / n * 1e9

    def pin_jac():
        pin.computeJointJacobians(pm, pd, q)
        return pin.getJointJacobian(pm, pd, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def pin_composite():
        M = pin.crba(pm, pd, q)
        C = pin.computeCoriolisMatrix(pm, pd, q, qd)
        g = pin.computeGeneralizedGravity(pm, pd, q)
        return M @ qd, g - C.T @ qd

    calls = {
        "rnea": (lambda: m.rnea(q, qd, qdd), lambda: pin.rnea(pm, pd, q, qd, qdd)),
        "gravity": (lambda: m.gravity(q), lambda: pin.computeGeneralizedGravity(pm, pd, q)),
        "mass_matrix": (lambda: m.mass_matrix(q), lambda: pin.crba(pm, pd, q)),
        "coriolis_matrix": (lambda: m.coriolis_matrix(q, qd), lambda: pin.computeCoriolisMatrix(pm, pd, q, qd)),
        "aba": (lambda: m.aba(q, qd, qdd), lambda: pin.aba(pm, pd, q, qd, qdd)),
        "jacobian": (lambda: m.jacobian(q, link), pin_jac),
        "beta / composite": (lambda: m.beta(q, qd), pin_composite),
    }
    out = {"per_call_ns": {}}
    for k, (a, b) in calls.items():
        out["per_call_ns"][k] = {"collisense": per_call(a), "pinocchio": per_call(b)}
    # MomentumObserver.run on (T, 7): the whole stream in one call.
    T = 50_000 if quick else 200_000
    t = np.arange(T) * 1e-3
    w = 2 * np.pi * 0.5
    Q = 0.3 * np.sin(w * t[:, None] + np.arange(7)) + np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    QD = 0.3 * w * np.cos(w * t[:, None] + np.arange(7))
    TAU = np.array([m.gravity(x) for x in Q[:1000]])
    TAU = np.tile(TAU, (T // 1000 + 1, 1))[:T]
    mo = cs.MomentumObserver(m, 50.0, 1e-3, torque="joint")
    best = 0.0
    for _ in range(5):
        mo.reset()
        t0 = time.perf_counter()
        mo.run(Q, QD, TAU, t=t)
        best = max(best, T / (time.perf_counter() - t0))
    rows = 2000
    t0 = time.perf_counter()
    for k in range(rows):
        M = pin.crba(pm, pd, Q[k])
        C = pin.computeCoriolisMatrix(pm, pd, Q[k], QD[k])
        g = pin.computeGeneralizedGravity(pm, pd, Q[k])
        _ = (M @ QD[k], g - C.T @ QD[k])
    pin_rate = rows / (time.perf_counter() - t0)
    out["momentum_observer_run_steps_per_s"] = best
    out["pinocchio_composite_loop_steps_per_s"] = pin_rate
    return out


def step_cost() -> dict:
    exe = ROOT / "target" / "release" / "examples" / "step_cost"
    r = subprocess.run([str(exe), "200000", "panda"], capture_output=True, text=True, check=True)
    out = json.loads(r.stdout)
    counts = {}
    inst = ROOT / "target" / "release" / "examples" / "instructions"
    if subprocess.run(["which", "valgrind"], capture_output=True).returncode == 0:
        for data in ("smooth", "random", "collision"):
            c = []
            for it in (100, 1100):
                v = subprocess.run(
                    ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(inst), "momentum_observer", str(it), "panda", data],
                    capture_output=True,
                    text=True,
                )
                c.append(int(re.search(r"Collected : (\d+)", v.stderr).group(1)))
            counts[data] = (c[1] - c[0]) / 1000
    out["instructions_per_step"] = counts
    return out


def ratio_row(name, ours, pin, target):
    r = ours / pin
    met = "" if target is None else ("yes" if r <= target else "no")
    t = "" if target is None else f"<= {target}"
    return f"| {name} | {ours:.0f} | {pin:.0f} | {r:.2f} | {t} | {met} |"


def report(ours: dict, pin: dict, errs: dict, py: dict | None, cost: dict, quick: bool) -> str:
    lines = []
    cmd = "`.venv/bin/python benches/compare_pinocchio/run.py" + (" --quick" if quick else "") + "`"
    lines.append(f"Measured {datetime.date.today().isoformat()} on {cpu_name()} ({os.cpu_count()} cores), Pinocchio {pin['panda']['pinocchio_version']} (the `pin` wheel's own library), by {cmd}. Medians in ns per call; ratio = collisense / Pinocchio; each side is the lower median of two alternating runs on the same random states.")
    lines.append("")
    for robot in ROBOTS:
        pm = pin[robot]["median_ns"]
        lines.append(f"**{robot}** ({pin[robot]['nv']} joints)")
        lines.append("")
        lines.append("| algorithm | collisense [ns] | Pinocchio [ns] | ratio | target | met |")
        lines.append("|---|---|---|---|---|---|")
        for alg, key, target in ALGORITHMS:
            lines.append(ratio_row(alg, ours[f"{robot}/{alg}"], pm[key], target))
        # The same crba compiled from Pinocchio's headers with this build's flags (what a C++
        # user who includes them gets): about 15 % faster than the wheel's library build.
        if "crba_inline" in pm:
            lines.append(ratio_row("crba vs crba_inline (Pinocchio's headers, our flags)", ours[f"{robot}/crba"], pm["crba_inline"], 0.6))
        step = ours[f"{robot}/observer_terms"]
        lines.append(ratio_row("fused pass p, C^T qd, g (vs Pinocchio rnea)", step, pm["rnea"], None))
        if robot == "panda":
            mo = ours["monitor/momentum_observer"]
            lines.append(ratio_row("momentum observer step (vs Pinocchio rnea)", mo, pm["rnea"], 0.4))
            comp = pm["momentum_composite"]
            sp = comp / mo
            lines.append(f"| momentum observer step vs the Pinocchio composite (crba + computeCoriolisMatrix + gravity, p = M qd, beta = g - C^T qd) | {mo:.0f} | {comp:.0f} | {mo / comp:.2f} ({sp:.1f}x faster) | >= 8x faster | {'yes' if sp >= 8 else 'no'} |")
        lines.append("")
    lines.append("Every collisense monitor's `step()` on the Panda (1 kHz stream of valid samples):")
    lines.append("")
    lines.append("| monitor | median [ns] |")
    lines.append("|---|---|")
    for k, v in ours.items():
        if k.startswith("monitor/"):
            lines.append(f"| {k[8:]} | {v:.0f} |")
    lines.append(f"| pipeline: momentum observer + detection + isolation + identification, free motion | {ours['pipeline/free']:.0f} |")
    lines.append(f"| pipeline, during a latched collision (isolation and the wrench every step) | {ours['pipeline/collision']:.0f} |")
    lines.append(f"| momentum observer at capacity 64 (the Python bindings' model) | {ours['capacity64/momentum_observer']:.0f} |")
    lines.append("")
    c7 = ours["chain/7"]
    lines.append("The fused pass on random chains (linear growth; target: 112 joints at most 20x 7 joints):")
    lines.append("")
    lines.append("| joints | median [ns] | / 7 joints |")
    lines.append("|---|---|---|")
    for n in (7, 14, 28, 56, 112):
        v = ours[f"chain/{n}"]
        lines.append(f"| {n} | {v:.0f} | {v / c7:.1f} |")
    lines.append("")
    ipc = cost.get("instructions_per_step", {})
    lines.append(
        f"One momentum observer step timed alone over 200 000 steps (Panda): min {cost['min_ns']:.0f} ns, p50 {cost['p50_ns']:.0f}, p99 {cost['p99_ns']:.0f}, p99.9 {cost['p999_ns']:.0f}, max {cost['max_ns']:.0f} ns (the clock itself: {cost['clock_p50_ns']:.0f} ns; the max is the OS taking the core)."
        + (f" Instructions per step (callgrind) on smooth, random and colliding data: {', '.join(f'{v:.0f}' for v in ipc.values())}." if ipc else "")
    )
    lines.append("")
    worst = max((e, r, k) for r, d in errs.items() for k, e in d.items())
    lines.append(f"Same numbers: on state 0 of each robot, rnea, g, M, C, aba, p, beta, the last joint's Jacobian and pose agree to {worst[0]:.1e} relative (worst: {worst[1]} {worst[2]}).")
    lines.append("")
    if py:
        lines.append("Python (Panda), per call [ns]:")
        lines.append("")
        lines.append("| call | collisense | Pinocchio | ratio |")
        lines.append("|---|---|---|---|")
        for k, v in py["per_call_ns"].items():
            lines.append(f"| {k} | {v['collisense']:.0f} | {v['pinocchio']:.0f} | {v['collisense'] / v['pinocchio']:.2f} |")
        lines.append("")
        r = py["momentum_observer_run_steps_per_s"]
        lines.append(
            f"`MomentumObserver.run` on (T, 7) arrays: {r / 1e6:.2f} million steps/s (target 3); a Python loop over the Pinocchio composite: {py['pinocchio_composite_loop_steps_per_s'] / 1e3:.0f} thousand steps/s."
        )
    return "\n".join(lines)


def write_readme(text: str) -> None:
    p = ROOT / "benches" / "README.md"
    body = p.read_text() if p.exists() else ""
    begin, end = "<!-- results:begin -->", "<!-- results:end -->"
    block = f"{begin}\n{text}\n{end}"
    if begin in body and end in body:
        body = re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: block, body, flags=re.S)
    else:
        body = body.rstrip() + "\n\n" + block + "\n"
    p.write_text(body)
    log(f"wrote {p}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (for a smoke test)")
    ap.add_argument("--no-python", action="store_true", help="skip the Python per-call timings")
    ap.add_argument("--write-readme", action="store_true", help="put the table in benches/README.md")
    a = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    states_dir = OUT / "states"
    states_dir.mkdir(exist_ok=True)
    log("building the Pinocchio benchmark (cached after the first time)")
    exe = pinbench.build()
    log("building the collisense benches")
    subprocess.run(["cargo", "build", "-q", "--release", "--locked", "-p", "collisense-benches", "--examples"], cwd=ROOT, check=True)
    subprocess.run(["cargo", "bench", "-q", "--locked", "-p", "collisense-benches", "--no-run"], cwd=ROOT, check=True, stderr=subprocess.DEVNULL)
    for k, robot in enumerate(ROBOTS):
        urdf = ROOT / "assets" / "robots" / f"{robot}.urdf"
        pinbench.write_states(states_dir / f"{robot}.states.bin", pinbench.random_states(urdf, 64, seed=k))
    reps = 20 if a.quick else 100
    pins, ourss = [], []
    for round_ in (1, 2):
        log(f"round {round_}/2: Pinocchio")
        pins.append(run_pinocchio(exe, states_dir, reps))
        log(f"round {round_}/2: collisense")
        ourss.append(run_ours(states_dir, a.quick))
    ours = {k: min(o[k] for o in ourss) for k in ourss[0]}
    pin = pins[0]
    for robot in ROBOTS:
        for key in pin[robot]["median_ns"]:
            pin[robot]["median_ns"][key] = min(p[robot]["median_ns"][key] for p in pins)
    log("checking that both give the same numbers")
    errs = cross_check(states_dir, pin)
    py = None
    if not a.no_python:
        log("Python side")
        py = python_side(a.quick)
    log("single-step cost")
    cost = step_cost()
    text = report(ours, pin, errs, py, cost, a.quick)
    print()
    print(text)
    (OUT / "results.json").write_text(json.dumps({"ours": ours, "pinocchio": {r: pin[r]["median_ns"] for r in ROBOTS}, "python": py, "step_cost": cost, "agreement": errs}, indent=1))
    if a.write_readme:
        write_readme(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
