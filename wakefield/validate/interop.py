"""Interoperability checks: which external clients and autopilots the gateways are tested with.

Each check runs one test file of the suite as a child ``pytest`` and reports how many of its
tests passed; the title says what the other side is: a real third-party client (pymavlink,
MAVSDK's native binding, MAVProxy, zenoh-ros2-sdk, the Rerun SDK's reader) or a fake written
here (the PX4 and ArduPilot SITL sides).  No test runs QGroundControl, MAVROS, PX4 or ArduPilot
themselves.
The same tests run in the suite, so these checks are ``--full`` only.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

from wakefield.validate.core import REPO, Context, Result, Skip, check

SUITES = {
    "mavlink_pymavlink_gcs": (
        "tests/test_mavlink_gcs.py",
        "pymavlink ground station (real library) against the gateway; physics: a kinematic fake",
    ),
    "mavlink_run": (
        "tests/test_mavlink_run.py",
        "pymavlink ground station against `wakefield run --mavlink` (real physics service)",
    ),
    "mavlink_conformance": (
        "tests/test_mavlink_conformance.py",
        "MAVSDK 4.x (native binding) and MAVProxy 1.8 (real clients) fly one plan on the real "
        "physics",
    ),
    "mavlink_rover": (
        "tests/test_mavlink_rover.py",
        "ArduPilot Rover behaviour (loiter, hostile items, arming, parameters): pymavlink GCS",
    ),
    "mavlink_robust": (
        "tests/test_mavlink_robust.py",
        "malformed datagrams and MAVLink 2 signing, pymavlink",
    ),
    "autopilot_fakes": (
        "tests/test_mavlink_hil.py",
        "PX4 HIL and ArduPilot JSON SITL bridges: against fakes written here, not PX4 or ArduPilot",
    ),
    "ros2": (
        "tests/test_ros2_run.py",
        "ROS 2 over Zenoh: zenoh-ros2-sdk (an independent rmw_zenoh client), no ROS install",
    ),
    "rerun": (
        "tests/test_rerun_e2e.py",
        "Rerun: the .rrd read back with the Rerun SDK",
    ),
}


def _pytest(path: str) -> tuple[int, int, int, str]:
    if not (REPO / path).is_file():
        raise Skip(f"{path} is not in this checkout")
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", path],
        cwd=REPO, capture_output=True, text=True, env=dict(os.environ), check=False,
    )  # fmt: skip
    tail = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-500:]
    n = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|skipped|errors?)", tail)}
    bad = n.get("failed", 0) + n.get("error", 0) + n.get("errors", 0)
    if bad:  # keep the reasons in the run file
        tail += (
            "\n"
            + "\n".join(
                x for x in r.stdout.splitlines() if x.startswith(("E ", "FAILED", "ERROR"))
            )[:4000]
        )
    return n.get("passed", 0), bad, n.get("skipped", 0), tail


def _make(key: str, path: str, what: str):
    def func(ctx: Context) -> list[Result]:
        passed, failed, skipped, tail = _pytest(path)
        if passed + failed == 0:
            raise Skip(f"{path}: nothing ran ({tail})")
        return [
            Result(
                f"interop.{key}",
                what,
                passed / (passed + failed),
                "",
                tol=1.0,
                tol_kind="ge",
                fmt=".2f",
                full_only=True,
                ref_text="every test that ran passes",
                test=path,
                details={"passed": passed, "failed": failed, "skipped": skipped},
                note=f"{path}: {tail}",
            )
        ]

    func.__name__ = key
    func.__doc__ = what
    return func


for _key, (_path, _what) in SUITES.items():
    check("interop", cost=30.0, full_only=True, exclusive=True)(_make(_key, _path, _what))
