"""The Python iceoryx2 example watches `collisense serve` beside `collisense robot`: it gets
every answer, wakes on the detection event, and reports the hit link."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from test_recording import _cli

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "python" / "watch_detections.py"

iox2 = pytest.importorskip("iceoryx2", reason="pip install iceoryx2 (scripts/test does)")


def test_example_sees_the_detection_and_the_link():
    service = f"cs_pytest_{os.getpid()}"
    exe = str(_cli())
    serve = subprocess.Popen(
        [exe, "--quiet", "serve", "--config", str(ROOT / "assets/service/lwr4_demo.toml"), "--service", service],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert serve.stdout.readline().startswith("ready")
        watcher = subprocess.Popen(
            [sys.executable, str(EXAMPLE), "--service", service, "--seconds", "6"],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert watcher.stdout.readline().startswith("watching")
        robot = subprocess.run(
            [exe, "--quiet", "--json", "robot", "--scenario", "demo", "--service", service],
            timeout=60,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert robot.returncode == 0
        contact_seq = json.loads(robot.stdout.strip().splitlines()[-1])["first_contact_seq"]
        out, _ = watcher.communicate(timeout=30)
        assert watcher.returncode == 0, out
    finally:
        serve.terminate()
        serve.wait(timeout=10)
    assert serve.returncode == 0
    lines = out.strip().splitlines()
    collisions = [l for l in lines if l.startswith("collision:")]
    assert len(collisions) == 1, out
    assert "joints [" in collisions[0]
    # the detecting answer: within 30 ms of the first contact, not a later one
    seq = int(collisions[0].split("seq ")[1].split(",")[0])
    assert contact_seq <= seq <= contact_seq + 30, (seq, contact_seq)
    follow = [l for l in lines if "within 50 ms" in l]
    assert follow and "lwr_link_4" in follow[0], out
    answers = int(lines[-1].split()[0])
    assert answers == 2601, out
