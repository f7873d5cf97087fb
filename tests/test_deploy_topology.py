"""The compose topology, run as local processes, gives the same run as ``wakefield run``.

``deploy/compose_local.py`` reads ``deploy/docker-compose.yml`` (and the shards override), starts
a Zenoh router (``deploy/zenoh_router.py`` with the compose file's router config) and each
service's ``command`` with the environment compose would give it: client mode, the router's
endpoint in ``WAKEFIELD_ZENOH_CONNECT``, container paths mapped to the mounted host folders, in
``depends_on`` order with each ``service_healthy`` dependency passing its own liveliness health
check first.  The physics runs the scenario to its end (``--out``) and exits.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"
sys.path.insert(0, str(DEPLOY))
import compose_local  # noqa: E402

pytestmark = pytest.mark.timeout(240)

# Two boats in a spatially varying sea (oblique regular waves), so a boat that got another
# boat's field values, or another time, would drift off the reference.
SCENARIO = """\
name: tiny-deploy
world: deploytest
seed: 11
duration: {duration}
physics: {{dt: 0.001, field_rate_hz: 20, output_rate_hz: 10}}
fields:
  water: [{{type: uniform, velocity: [0.2, 0.1]}}]
  wind: [{{type: uniform, speed: 3.0, direction_from_deg: 270}}]
  waves: [{{type: regular, height: 0.2, period: 2.5, direction_deg: 30}}]
boats:
  - id: b1
    boat: ../boats/differential.yaml
    start: {{x: 0, y: 0, yaw_deg: 0}}
    controller: {{type: los, waypoints: [[10, 0], [10, 10]], speed: 1.0}}
  - id: b2
    boat: ../boats/differential.yaml
    start: {{x: 7, y: -3, yaw_deg: 90}}
    controller: {{type: constant, actuators: {{left: 1650, right: 1600}}}}
"""
DURATION = 2.0


def read_traj(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """Numeric columns, the boat of each row, and the numbers (NaN for empty cells)."""
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    b = header.index("boat")
    num = [i for i, h in enumerate(header) if h != "boat"]
    data = np.array([[float(r[i]) if r[i] else np.nan for i in num] for r in body])
    return [header[i] for i in num], [r[b] for r in body], data


def rows_of(traj, boat: str) -> np.ndarray:
    cols, boats, data = traj
    return data[[i for i, x in enumerate(boats) if x == boat]]


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> Path:
    """A scenario folder laid out as in the container: scenarios/ next to boats/."""
    root = tmp_path_factory.mktemp("deploy")
    (root / "scenarios").mkdir()
    (root / "scenarios" / "tiny.yaml").write_text(SCENARIO.format(duration=DURATION))
    (root / "boats").symlink_to(REPO / "boats", target_is_directory=True)
    (root / "runs").mkdir()
    return root


@pytest.fixture(scope="module")
def embedded(world) -> Path:
    """The reference: ``wakefield run`` (peers on loopback, no router)."""
    out = world / "embedded"
    res = subprocess.run(
        [sys.executable, "-m", "wakefield", "run", str(world / "scenarios" / "tiny.yaml"),
         "--out", str(out), "--no-progress", "--no-plots"],
        capture_output=True, text=True, timeout=180, cwd=REPO,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    return out


def compose_env(world: Path, endpoint: str, run: str) -> dict[str, str]:
    """The variables a user would set for ``docker compose up``, on a clean environment."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("WAKEFIELD_")}
    env.update(
        WAKEFIELD_ROUTER=endpoint,
        WAKEFIELD_SCENARIOS_DIR=str(world / "scenarios"),
        WAKEFIELD_BOATS_DIR=str(world / "boats"),
        WAKEFIELD_RUNS_DIR=str(world / "runs"),
        WAKEFIELD_SCENARIO="/wakefield/scenarios/tiny.yaml",
        WAKEFIELD_RUN_NAME=run,
    )
    return env


def run_topology(world: Path, files: list[str], run: str, physics: list[str]):
    """Start the physics services of the compose files (and what they depend on) to the end."""
    endpoint = f"tcp/127.0.0.1:{compose_local.free_port()}"
    env = compose_env(world, endpoint, run)
    model = compose_local.load_compose([DEPLOY / f for f in files], env)
    services = compose_local.plan(model, base_dir=DEPLOY, router_endpoint=endpoint, base_env=env)
    with compose_local.LocalStack(services, world / f"logs-{run}") as stack:
        started = stack.up(physics, timeout=90)
        procs = [p for name in physics for p in started[name]]
        deadline = time.monotonic() + 150
        while any(p.popen.poll() is None for p in procs):
            if time.monotonic() > deadline:
                tails = "\n".join(f"--- {p.name} ({p.popen.poll()}):\n{p.tail()}" for p in procs)
                raise AssertionError(f"physics did not finish:\n{tails}")
            for p in stack.procs:
                assert p in procs or p.popen.poll() is None, f"{p.name} died:\n{p.tail()}"
            time.sleep(0.1)
        for p in procs:
            assert p.popen.returncode == 0, f"{p.name} exited {p.popen.returncode}:\n{p.tail()}"
        names = [p.name for p in stack.procs]
        health = {
            name: subprocess.run(services[name].healthcheck, env=services[name].env).returncode
            for name in ("waves", "mavlink")
        }
    return services, names, health


def test_compose_topology_matches_the_embedded_run(world, embedded):
    services, names, health = run_topology(world, ["docker-compose.yml"], "single", ["physics"])
    # what was started, in depends_on order: the router, the field services, then the physics
    assert names == ["router", "water", "wind", "waves", "physics"]
    assert services["water"].env["WAKEFIELD_ZENOH_CONFIG"] == str(DEPLOY / "zenoh/client.json5")
    assert health == {"waves": 0, "mavlink": 1}  # the health check sees tokens, and their absence
    ref = read_traj(embedded / "trajectory.csv")
    got = read_traj(world / "runs" / "single" / "trajectory.csv")
    assert got[0] == ref[0] and got[1] == ref[1]
    assert len(ref[1]) >= 2 * (10 * DURATION)  # two boats at 10 Hz (+ the final rows)
    # same code, same field values (binary float64 on the wire), same query times: the same
    # computation, equal to the 6 decimals trajectory.csv keeps
    np.testing.assert_allclose(got[2], ref[2], rtol=0, atol=2e-6)
    s = json.loads((world / "runs" / "single" / "summary.json").read_text())
    assert s["status"] == "ok" and s["mode"] == "services"


def test_two_physics_shards_share_fields_and_clock(world, embedded):
    files = ["docker-compose.yml", "docker-compose.shards.yml"]
    services, names, _ = run_topology(world, files, "shards", ["physics", "physics-1"])
    # two replicas of the (stateless) wave service; shard 1 listens before the master starts
    assert names == ["router", "water", "wind", "waves-1", "waves-2", "physics-1", "physics"]
    ref = read_traj(embedded / "trajectory.csv")
    out = world / "runs" / "shards"
    shard = [read_traj(out / f"shard-{i}" / "trajectory.csv") for i in (0, 1)]
    assert set(shard[0][1]) == {"b1"} and set(shard[1][1]) == {"b2"}  # index % 2 == shard
    t = ref[0].index("t")
    # one clock: both shards wrote their rows at the same simulation times as the reference
    np.testing.assert_array_equal(rows_of(shard[0], "b1")[:, t], rows_of(shard[1], "b2")[:, t])
    # same fields: each boat moves as in the reference run.  A shard's engine holds only its own
    # boats, so its arrays (and their summation order) differ: round-off (1e-15 relative) that
    # shows at most in the CSV's last digit, 1e-6 (positions, rates) or 1e-8 relative (thruster
    # PWM, ~1500 us).  Another boat's field values or another time would be off by the wave
    # motion itself (heave rates of 0.1 m/s), many orders above.
    np.testing.assert_allclose(rows_of(shard[0], "b1"), rows_of(ref, "b1"), rtol=1e-8, atol=2e-6)
    np.testing.assert_allclose(rows_of(shard[1], "b2"), rows_of(ref, "b2"), rtol=1e-8, atol=2e-6)
    # and the boats are in different water: their wave-driven heave differs
    z = ref[0].index("z")
    assert np.max(np.abs(rows_of(ref, "b1")[:, z] - rows_of(ref, "b2")[:, z])) > 1e-3
    sums = [json.loads((out / f"shard-{i}" / "summary.json").read_text()) for i in (0, 1)]
    assert [s["status"] for s in sums] == ["ok", "ok"]
    assert sums[0]["field_info"] == sums[1]["field_info"]
