"""Watch `collisense serve` from Python with the iceoryx2 package (pip install iceoryx2):
sleep until the detection event fires, then print the collision the service reported.

    collisense serve --config assets/service/lwr4_demo.toml &
    collisense robot --scenario demo &
    python examples/python/watch_detections.py --seconds 5

The ctypes structures below are docs/collisense_service.h: same fields, same order, and the
type names of the Rust structs, so iceoryx2 maps the shared memory directly.
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import time

import iceoryx2 as iox2

MAX_DOF = 16
LINK_NAME_LEN = 48
EVENT_COLLISION = 1


class MonitorOutput(ctypes.Structure):
    """collisense_monitor_t (344 bytes)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("collision_stamp_ns", ctypes.c_uint64),
        ("gap", ctypes.c_uint64),
        ("received", ctypes.c_uint64),
        ("refused", ctypes.c_uint64),
        ("missed", ctypes.c_uint64),
        ("status", ctypes.c_uint32),
        ("dof", ctypes.c_uint32),
        ("collision_joints", ctypes.c_uint32),
        ("contact_joints", ctypes.c_uint32),
        ("collision", ctypes.c_uint8),
        ("new_collision", ctypes.c_uint8),
        ("contact", ctypes.c_uint8),
        ("consistent", ctypes.c_uint8),
        ("has_wrench", ctypes.c_uint8),
        ("has_point", ctypes.c_uint8),
        ("scalar", ctypes.c_uint8),
        ("_reserved0", ctypes.c_uint8),
        ("contact_body", ctypes.c_int32),
        ("_reserved1", ctypes.c_uint32),
        ("residual", ctypes.c_double * MAX_DOF),
        ("force", ctypes.c_double * 3),
        ("moment", ctypes.c_double * 3),
        ("point", ctypes.c_double * 3),
        ("contact_link", ctypes.c_char * LINK_NAME_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        return "collisense::MonitorOutput"


assert ctypes.sizeof(MonitorOutput) == 344


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--service", default="collisense", help="service name prefix")
    ap.add_argument("--seconds", type=float, default=10.0, help="how long to watch")
    args = ap.parse_args()

    iox2.set_log_level(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    # The service's own settings, so that whoever comes first creates it the same way.
    monitor = (
        node.service_builder(iox2.ServiceName.new(f"{args.service}/monitor"))
        .publish_subscribe(MonitorOutput)
        .subscriber_max_buffer_size(1024)
        .max_subscribers(8)
        .enable_safe_overflow(True)
        .open_or_create()
    )
    detection = node.service_builder(iox2.ServiceName.new(f"{args.service}/detection")).event().open_or_create()
    subscriber = monitor.subscriber_builder().create()
    listener = detection.listener_builder().create()
    print(f"watching {args.service}/monitor for {args.seconds:g} s", flush=True)

    latest = None
    # The answer that detected (new_collision = 1): the event fires after it was sent, and
    # later answers may be read in the same pass.
    detecting = None
    answers = 0
    detections = 0
    # For 50 ms after the detection, the deepest link the isolation (58) names: a short impact
    # flags the joints near the base first, and the residual decays once the contact is over,
    # so a single later sample can miss the deepest flagged joint.
    follow_up = None
    deepest = None
    end = time.monotonic() + args.seconds
    try:
        while time.monotonic() < end:
            events = listener.timed_wait(iox2.Duration.from_millis(50))
            # Keep the newest answer (copied out of shared memory, releasing the sample).
            while (sample := subscriber.receive()) is not None:
                latest = MonitorOutput.from_buffer_copy(sample.payload().contents)
                answers += 1
                del sample
                if latest.new_collision:
                    detecting = latest
                if follow_up is not None:
                    if latest.contact_body >= 0 and (deepest is None or latest.contact_body > deepest.contact_body):
                        deepest = latest
                    if latest.seq >= follow_up:
                        if deepest is None:
                            print("  within 50 ms: no link isolated", flush=True)
                        else:
                            link = deepest.contact_link.decode() or "-"
                            force = [round(f, 1) for f in deepest.force]
                            print(f"  within 50 ms: deepest link {link} (seq {deepest.seq}), force {force} N", flush=True)
                        follow_up = None
            if any(e.id.as_value == EVENT_COLLISION for e in events) and detecting is not None:
                d, detecting = detecting, None
                detections += 1
                joints = [i + 1 for i in range(d.dof) if d.collision_joints >> i & 1]
                link = d.contact_link.decode() or "-"
                # Energy observers give one scalar residual (a power, [W]).
                mu, unit = (d.residual[:1], "W") if d.scalar else (d.residual[: d.dof], "N m")
                print(
                    f"collision: seq {d.seq}, joints {joints}, link {link}, "
                    f"mu = [{', '.join(f'{x:.2f}' for x in mu)}] {unit}",
                    flush=True,
                )
                follow_up = d.seq + 50
                deepest = d if d.contact_body >= 0 else None
    except KeyboardInterrupt:
        pass
    if follow_up is not None:
        # The stream ended within 50 ms of the detection.
        link = deepest.contact_link.decode() if deepest is not None else ""
        print(f"  until the end: deepest link {link or '-'}", flush=True)
    print(f"{answers} answers, {detections} detections", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
