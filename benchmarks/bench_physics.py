"""Cost of the simulation core: per-step costs and ratios against baselines run in this process.

    python benchmarks/bench_physics.py            # about 3 minutes on 2 cores
    python benchmarks/bench_physics.py --quick    # about 1 minute, noisier
    python benchmarks/bench_physics.py --json out.json

Sections (CPU time of this process unless said; a shared machine stretches wall clocks):

1. compile: the numba kernels' first-run compile time (empty cache) and their load time (warm).
2. one boat, the demo scenario (current + wind + waves, sensors, LOS controller, 1 ms step):
   microseconds per physics step of the whole loop, beside the pybullet floor (bare
   ``stepSimulation`` of the same body plus the four per-body calls a pybullet-stepped boat
   needs), beside the same world stepped through pybullet (``integrator="pybullet"``), and
   beside PythonVehicleSimulator's Otter (6-DOF, no waves) when ``../shared/baselines`` is there.
3. fleets: per boat-step cost of 1, 10, 100 and 1000 boats (Lutra Props, full thrust, regular
   waves at the 20 Hz field rate, no sensors) in one world, beside ``integrator="pybullet"``.
4. services: ``wakefield run`` of the demo with every field in its own process against
   ``--inproc`` (whole commands, wall time, same machine, one after the other).
5. vector env: env-steps per second of ``make_vec(..., vectorization_mode="vector_entry_point")``
   for N = 1, 16, 64, 256 at the harness's control rate against ``gymnasium.vector.SyncVectorEnv``
   of N single environments.

Machines are noisy: compare the ratios printed in one run, not figures across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
BASELINES = ROOT.parent / "shared" / "baselines"

from wakefield.threads import limit_blas_threads  # noqa: E402

limit_blas_threads(1)

from wakefield.config.boat import load_boat  # noqa: E402
from wakefield.config.scenario import PhysicsConfig, StartPose, load_scenario  # noqa: E402
from wakefield.models.sensors import SensorsConfig  # noqa: E402
from wakefield.sim import Simulation, World  # noqa: E402

G = 9.81
OUT: dict = {}


def regular_waves(points: np.ndarray, t: float, a: float = 0.05, lam: float = 5.0) -> dict:
    k = 2 * math.pi / lam
    w = math.sqrt(G * k)
    ph = k * points[:, 0] - w * t
    slope = np.zeros((len(points), 2))
    slope[:, 0] = -a * k * np.sin(ph)
    return {"elevation": a * np.cos(ph), "elevation_rate": a * w * np.sin(ph), "slope": slope}


# -- 1. compile ----------------------------------------------------------------------------
def compile_times() -> dict:
    code = (
        "import time; t=time.perf_counter(); "
        "from wakefield.sim import World; from wakefield.config.scenario import PhysicsConfig, "
        "StartPose; from wakefield.config.boat import load_boat; "
        "w=World(PhysicsConfig()); w.add_boat('b', load_boat('boats/differential.yaml'), "
        "StartPose()); w.step(1); print(time.perf_counter()-t)"
    )
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for label in ("cold (empty cache)", "warm (cached)"):
            env = dict(os.environ, NUMBA_CACHE_DIR=d, PYTHONPATH=str(ROOT))
            r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                               capture_output=True, text=True, check=True)  # fmt: skip
            out[label] = float(r.stdout.strip().splitlines()[-1])
    return out


# -- 2. one boat, the demo ------------------------------------------------------------------
def demo_loop(duration: float, integrator: str = "compiled") -> float:
    """CPU us per physics step of the demo's in-process loop (after start-up)."""
    loaded = load_scenario(ROOT / "scenarios" / "demo.yaml").with_overrides(duration=duration)
    sim = Simulation.from_scenario(loaded)
    if integrator != "compiled":  # the same scenario stepped through pybullet
        sc = loaded.scenario
        sim.world.close()
        sim.world = World(sc.physics, sc.obstacles, seed=sc.seed, origin=sc.origin,
                          integrator=integrator)  # fmt: skip
        sim.boat_files.clear()
        sim.entries.clear()
        for b in sc.boats:
            sim._spawn(b)  # noqa: SLF001 - the benchmark rebuilds the world in place
    sim.step(sim.n_field)  # warm
    c0 = time.process_time()
    k0 = sim.k
    while sim.t < duration - 1e-9:
        sim.advance(sim.n_field, on_output=lambda t, s: None, on_events=lambda e: None)
        sim.pop_sensor_readings()
    cpu = time.process_time() - c0
    sim.close()
    return cpu / (sim.k - k0) * 1e6


def pybullet_floor(steps: int, n_boats: int = 1) -> float:
    """CPU us per step of bare pybullet for ``n_boats`` hull boxes: stepSimulation plus the
    four per-body calls (read pose and velocity, apply force and torque) of a boat pybullet
    integrates."""
    import pybullet as p

    c = p.connect(p.DIRECT)
    p.setGravity(0, 0, 0, physicsClientId=c)
    p.setPhysicsEngineParameter(fixedTimeStep=0.001, numSubSteps=0,
                                deterministicOverlappingPairs=1, physicsClientId=c)  # fmt: skip
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.53, 0.24, 0.075], physicsClientId=c)
    side = math.ceil(math.sqrt(n_boats))
    bodies = []
    for i in range(n_boats):
        pos = [5.0 * (i % side), 5.0 * (i // side), 0.0]
        b = p.createMultiBody(12.7, shape, -1, pos, [0, 0, 0, 1], useMaximalCoordinates=True,
                              physicsClientId=c)  # fmt: skip
        bodies.append(b)
    WF = p.WORLD_FRAME
    c0 = time.process_time()
    for _ in range(steps):
        for b in bodies:
            pos, _ = p.getBasePositionAndOrientation(b, physicsClientId=c)
            p.getBaseVelocity(b, physicsClientId=c)
            p.applyExternalForce(b, -1, (0.0, 0.0, 0.0), pos, WF, physicsClientId=c)
            p.applyExternalTorque(b, -1, (0.0, 0.0, 0.0), WF, physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
    cpu = time.process_time() - c0
    p.disconnect(c)
    return cpu / steps * 1e6


def otter_step(steps: int) -> float | None:
    """CPU us per 1 ms step of PythonVehicleSimulator's Otter (its main loop minus logging)."""
    if not (BASELINES / "PythonVehicleSimulator").exists():
        return None
    sys.path.insert(0, str(BASELINES / "PythonVehicleSimulator"))
    try:
        from python_vehicle_simulator.lib.gnc import attitudeEuler
        from python_vehicle_simulator.vehicles.otter import otter
    except ImportError:
        return None
    v = otter("headingAutopilot", 30.0, 0.3, -30.0, 200.0)
    eta, nu, u_actual = np.zeros(6), v.nu, v.u_actual
    dt = 0.001
    c0 = time.process_time()
    for _ in range(steps):
        u = v.headingAutopilot(eta, nu, dt)
        nu, u_actual = v.dynamics(eta, nu, u_actual, u, dt)
        eta = attitudeEuler(eta, nu, dt)
    return (time.process_time() - c0) / steps * 1e6


# -- 3. fleets -----------------------------------------------------------------------------
def fleet(n_boats: int, steps: int, integrator: str = "compiled") -> float:
    """CPU us per boat-step of ``n_boats`` Lutra Props under full thrust in regular waves."""
    boat = load_boat(ROOT / "boats" / "differential.yaml").model_copy(
        update={"sensors": SensorsConfig()}
    )
    cfg = PhysicsConfig(dt=0.001)
    every = cfg.steps_per(cfg.field_rate_hz)
    with World(cfg, integrator=integrator) as w:
        side = math.ceil(math.sqrt(n_boats))
        for i in range(n_boats):
            w.add_boat(f"b{i}", boat, StartPose(x=5.0 * (i % side), y=5.0 * (i // side)))
            w.set_command(f"b{i}", {"left": 1700, "right": 1700})
        w.step(1)
        c0, done = time.process_time(), 0
        while done < steps:
            pts = w.field_points()
            w.set_fields({"waves": regular_waves(pts["waves"], w.t)}, w.t)
            w.step(every)
            done += every
        cpu = time.process_time() - c0
    return cpu / done / n_boats * 1e6


# -- 4. services against in-process --------------------------------------------------------
def run_command(duration: float, inproc: bool) -> dict:
    with tempfile.TemporaryDirectory() as d:
        argv = [sys.executable, "-m", "wakefield", "run", str(ROOT / "scenarios" / "demo.yaml"),
                "--duration", str(duration), "--out", str(Path(d) / "run"), "--no-progress",
                "--no-plots"] + (["--inproc"] if inproc else [])  # fmt: skip
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter() - t0
        s = json.loads((Path(d) / "run" / "summary.json").read_text())
    # CPU of the command and of every process it started (all waited for: the services too)
    cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    return {"wall_s": wall, "loop_rtf": s["real_time_factor"], "command_rtf": duration / wall,
            "cpu_s": cpu}  # fmt: skip


# -- 5. vector env -------------------------------------------------------------------------
def vector_env(n: int, steps: int, sync: bool) -> float:
    import gymnasium as gym

    import wakefield.envs  # noqa: F401

    env_id = "Wakefield/Waypoints-Moderate-v0"
    if sync:
        env = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
    else:
        env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    act = np.tile(np.array([0.8, 0.1], np.float32), (n, 1))
    env.step(act)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(act)
    wall = time.perf_counter() - t0
    env.close()
    return n * steps / wall


def sensor_calls(n: int = 2000) -> dict[str, float]:
    """Wall us per ``measure`` call of the demo boat's own sensor models, at its state after 1 s
    (the laser without its ray casting: every ray misses)."""
    import timeit

    sim = Simulation.from_scenario(load_scenario(ROOT / "scenarios" / "demo.yaml"))
    sim.step(1000)
    s = next(iter(sim.states().values()))
    p, v, q, w = s.position, s.velocity_world, s.quaternion, s.nu[3:]
    misses = lambda a, b: np.ones(len(a))  # noqa: E731
    out = {}
    for kind, sensor in sim.world.sensor_models(sim.boat_ids[0]):
        call = {
            "gnss": lambda s=sensor: s.measure(1.0, p, v, q, w),
            "imu": lambda s=sensor: s.measure(1.0, np.zeros(3), q, w, np.zeros(3)),
            "laser": lambda s=sensor: s.measure(1.0, p, q, misses),
        }[kind]
        call()
        out[kind] = min(timeit.repeat(call, number=n // 4, repeat=4)) / (n // 4) * 1e6
    sim.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (noisier figures)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--skip", nargs="*", default=[], help="sections to skip: 1 2 3 4 5")
    args = ap.parse_args()
    q = 0.25 if args.quick else 1.0
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
    if "1" not in args.skip:
        ct = compile_times()
        OUT["compile_s"] = ct
        print("\n1. numba kernels, first step of a fresh process (import + build + step)")
        for k, v in ct.items():
            print(f"   {k:20s} {v:6.1f} s")
    if "2" not in args.skip:
        dur = 20.0 * q
        us = demo_loop(dur)
        us_pb = demo_loop(min(dur, 5.0), integrator="pybullet")
        floor = pybullet_floor(int(5000 * q))
        ot = otter_step(int(5000 * q))
        OUT["demo_us_per_step"] = us
        OUT["demo_pybullet_integrator_us_per_step"] = us_pb
        OUT["pybullet_floor_us_per_step"] = floor
        OUT["otter_us_per_step"] = ot
        print("\n2. one boat, demo scenario in-process (current, wind, waves, sensors, LOS)")
        print(f"   wakefield loop             {us:8.1f} us/step   real-time factor "
              f"{1e3 / us:6.1f}")  # fmt: skip
        print(f"   same, stepped by pybullet  {us_pb:8.1f} us/step   ratio {us_pb / us:5.1f}x")
        print(f"   pybullet floor (1 body)    {floor:8.1f} us/step   ratio {floor / us:5.2f}x")
        if ot is not None:
            print(f"   PythonVehicleSimulator Otter {ot:6.1f} us/step   ratio {ot / us:5.1f}x")
        else:
            print("   PythonVehicleSimulator: not found beside the checkout (skipped)")
        calls = sensor_calls(int(4000 * q))
        OUT["sensor_measure_us"] = calls
        print("   sensor models, us per measure call (best of 4): " + ", ".join(
            f"{k} {v:.0f}" for k, v in calls.items()))  # fmt: skip
    if "3" not in args.skip:
        print("\n3. fleets in one world (1 ms step, waves at 20 Hz, full thrust, no sensors)")
        print("   boats  us/boat-step  real-time factor  pybullet-stepped us/boat-step  ratio")
        OUT["fleet"] = {}
        for n, steps in ((1, 20000), (10, 4000), (100, 1000), (1000, 200)):
            s = max(100, int(steps * q))
            us = fleet(n, s)
            pb = fleet(n, max(100, s // 4), "pybullet") if n <= 100 else None
            OUT["fleet"][n] = {"us_per_boat_step": us, "pybullet_us_per_boat_step": pb}
            pbs = f"{pb:12.1f}                  {pb / us:5.1f}x" if pb else "     (not run)"
            print(f"   {n:5d}  {us:12.2f}  {1e3 / (us * n):16.2f}  {pbs}")
    if "4" not in args.skip:
        dur = 20.0 * q
        a = run_command(dur, inproc=True)
        b = run_command(dur, inproc=False)
        OUT["services"] = {"inproc": a, "services": b}
        print(f"\n4. wakefield run demo --duration {dur:g} (whole command, wall clock)")
        for name, r in (("--inproc", a), ("services", b)):
            print(f"   {name:9s} wall {r['wall_s']:6.2f} s  loop real-time factor "
                  f"{r['loop_rtf']:6.1f}  command {r['command_rtf']:5.1f}  CPU of all its "
                  f"processes {r['cpu_s']:6.2f} s")  # fmt: skip
        print(f"   services / in-process real-time factor (loop): "
              f"{b['loop_rtf'] / a['loop_rtf']:.2f}; CPU of the command "
              f"{b['cpu_s'] / a['cpu_s']:.1f}x")  # fmt: skip
    if "5" not in args.skip:
        print("\n5. vector env (Waypoints-Moderate, 20 Hz control, dt 0.01): env-steps/s")
        print("      N  one world (vector_entry_point)  SyncVectorEnv of N envs  ratio")
        OUT["vector"] = {}
        for n in (1, 16, 64, 256):
            steps = max(20, int((400 if n < 64 else 100) * q))
            v = vector_env(n, steps, sync=False)
            s = vector_env(n, max(10, steps // 4), sync=True)
            OUT["vector"][n] = {"vector": v, "sync": s}
            print(f"   {n:4d}  {v:30.0f}  {s:23.0f}  {v / s:5.1f}x")
    if args.json:
        Path(args.json).write_text(json.dumps(OUT, indent=2, default=str))


if __name__ == "__main__":
    main()
