"""Fault tolerance of ``wakefield run``, probed as an unlucky user would: services killed and
stopped mid-run, a hostile local client, the hub killed, a full disk, concurrent runs, bad input.

The guarantees (docs/deploy.md, "Fault tolerance"): a field service that dies or hangs is
restarted and the physics asks again, so the trajectory is the one of an undisturbed run of the
same seed; when the physics or the hub is killed, ``summary.json`` is still written and the rows
are whole; a run never shares its folder; bad input is one line naming the file, key and value.

Every process a test starts is killed at its end, whatever happened (``Procs``); no fixed ports.
"""

from __future__ import annotations

import csv
import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.timeout(240)

SCENARIO = """\
name: rel
world: {world}
seed: 7
duration: {duration}
physics: {{dt: 0.001, field_rate_hz: 20, output_rate_hz: 10}}
fields:
  water: [{{type: uniform, velocity: [0.2, 0.1]}}]
  wind: [{{type: uniform, speed: 3.0, direction_from_deg: 270}}]
  waves: [{{type: regular, height: 0.2, period: 2.5, direction_deg: 30}}]
boats:
  - id: b1
    boat: {boats}/differential.yaml
    start: {{x: 0, y: 0, yaw_deg: 0}}
    controller: {{type: los, waypoints: [[10, 0], [10, 10]], speed: 1.0}}
"""


def write_scenario(d: Path, duration: float, world: str = "rel") -> Path:
    p = d / f"{world}.yaml"
    p.write_text(SCENARIO.format(world=world, duration=duration, boats=REPO / "boats"))
    return p


def read_traj(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    num = [i for i, h in enumerate(header) if h != "boat"]
    data = np.array([[float(r[i]) if r[i] else np.nan for i in num] for r in body])
    return [header[i] for i in num], data


def assert_whole_rows(path: Path) -> int:
    """Every line of the CSV is a complete row ending in a line break; returns the rows."""
    raw = path.read_bytes()
    assert raw.endswith(b"\r\n"), raw[-80:]
    lines = raw.decode().split("\r\n")[:-1]
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines), "a torn row"
    return len(lines) - 1


class Procs:
    """The processes of a test's runs: all of them are killed at the end, whatever happened
    (the hub, and every child it started or restarted, found by the test's own folder)."""

    def __init__(self, tag: Path) -> None:
        self.tag = str(tag)
        self.started: list[subprocess.Popen] = []

    def run(self, *args: str, cwd: Path = REPO, **kw) -> subprocess.Popen:
        p = subprocess.Popen(
            [sys.executable, "-m", "wakefield", *args], cwd=cwd, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, start_new_session=True, **kw,
        )  # fmt: skip
        self.started.append(p)
        return p

    def mine(self) -> list[psutil.Process]:
        out = []
        for pr in psutil.process_iter(["cmdline"]):
            try:
                if pr.pid != os.getpid() and any(self.tag in a for a in pr.info["cmdline"] or []):
                    out.append(pr)
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                pass
        return out

    def child(self, name: str) -> psutil.Process | None:
        for pr in self.mine():
            try:
                if f"serve {name}" in " ".join(pr.cmdline()):
                    return pr
            except psutil.NoSuchProcess:
                pass
        return None

    def close(self) -> None:
        for p in self.started:
            if p.poll() is None:
                p.kill()
            p.communicate()
        for pr in self.mine():
            try:
                pr.send_signal(signal.SIGCONT)
                pr.kill()
            except psutil.NoSuchProcess:
                pass
        psutil.wait_procs(self.mine(), timeout=10)


@pytest.fixture
def procs(tmp_path):
    ps = Procs(tmp_path)
    try:
        yield ps
    finally:
        ps.close()


def wait_for(cond, timeout: float, what: str, every: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(every)
    raise AssertionError(f"timed out waiting for {what}")


def events(out: Path) -> list[dict]:
    try:
        return [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines() if x]
    except (OSError, ValueError):
        return []


def run_login(child: psutil.Process) -> dict[str, str]:
    """The Zenoh settings a child of the run was given (this run's own login and hub)."""
    env = child.environ()
    return {k: v for k, v in env.items() if k.startswith("WAKEFIELD_ZENOH_")}


# -- a field service killed, another stopped, a hostile client: same trajectory ----------------
@pytest.fixture(scope="module")
def disturbed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("disturbed")
    ps = Procs(tmp)
    scen = write_scenario(tmp, duration=12.0)
    out, ref = tmp / "disturbed", tmp / "reference"
    obs: dict = {}
    try:
        p_ref = ps.run("run", str(scen), "--out", str(ref), "--inproc", "--no-progress",
                       "--no-plots")  # fmt: skip
        p = ps.run("run", str(scen), "--out", str(out), "--no-progress", "--no-plots",
                   "--realtime", "1", "--hang-timeout", "2")  # fmt: skip
        from wakefield.keys import Keys
        from wakefield.transport import open_session, zenoh_config

        keys = Keys("rel")
        physics = wait_for(lambda: ps.child("physics"), 90, "the physics")
        try:
            wait_for(lambda: (out / "trajectory.csv").exists(), 90, "the first rows")
        except AssertionError:
            logs = {f.name: f.read_text()[-1500:] for f in (out / "logs").glob("*.log")}
            raise AssertionError(f"no rows after 90 s: {logs}") from None
        login = run_login(physics)
        obs["login_vars"] = sorted(login)
        client_conf = out / "logs" / "zenoh-client.json5"  # how one joins one's own run
        if client_conf.exists():
            obs["client_conf_mode"] = client_conf.stat().st_mode & 0o777
            conf = zenoh_config(config_file=str(client_conf))
        else:  # a run without a login of its own
            conf = zenoh_config(connect=[login["WAKEFIELD_ZENOH_CONNECT"]])
        with open_session(conf) as s:
            clock = {"t": 0.0}
            s.declare_subscriber(
                keys.clock, lambda smp: clock.update(t=json.loads(smp.payload.to_bytes())["t"])
            )
            wait_for(lambda: clock["t"] >= 1.0, 30, "t = 1 s")
            water, waves = ps.child("water"), ps.child("waves")
            obs["old_pids"] = {"water": water.pid, "waves": waves.pid}
            water.send_signal(signal.SIGKILL)  # dead ...
            waves.send_signal(signal.SIGSTOP)  # ... and hung, at the same moment
            obs["t_fault"] = clock["t"]

            def recovered():
                kinds = {e["kind"] for e in events(out) if e.get("type") == "field_recovered"}
                return {"water", "waves"} <= kinds

            try:
                wait_for(recovered, 60, "the physics to get both fields back")
            except AssertionError:
                logs = {f.name: f.read_text()[-1500:] for f in (out / "logs").glob("*.log")}
                raise AssertionError(f"fields not back: {events(out)} {logs}") from None
            # a hostile client of the same host: floods the waves with the largest queries
            from wakefield.codec import encode_arrays

            big = encode_arrays({"points": np.zeros((65_536, 3))}, {"t": 0.0})
            huge = encode_arrays({"points": np.zeros((900_000, 3))}, {"t": 0.0})
            stop = threading.Event()
            answers: list[str] = []

            def flood():
                while not stop.is_set():
                    for payload in (big, huge):
                        for r in s.get(keys.field_sample("waves"), payload=payload, timeout=10):
                            answers.append("ok" if r.ok is not None else "err")

            floods = [threading.Thread(target=flood) for _ in range(3)]
            t0, w0 = clock["t"], time.monotonic()
            for th in floods:
                th.start()
            time.sleep(2.5)
            stop.set()
            for th in floods:
                th.join(30)
            obs["flood"] = (clock["t"] - t0, time.monotonic() - w0, answers)
        # a process without this run's login reaches nothing of it
        with open_session(zenoh_config(connect=[login["WAKEFIELD_ZENOH_CONNECT"]])) as s:
            obs["intruder"] = list(s.get(keys.control("status"), timeout=1.0))
        _, obs["stderr"] = p.communicate(timeout=120)
        obs["rc"] = p.returncode
        p_ref.communicate(timeout=120)
        assert p_ref.returncode == 0
        obs["left"] = ps.mine()
        obs["client_conf_left"] = client_conf.exists()
        yield out, ref, obs
    finally:
        ps.close()


def test_a_killed_and_a_hung_field_service_do_not_change_the_trajectory(disturbed):
    out, ref, obs = disturbed
    assert obs["rc"] == 0, obs["stderr"][-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok"
    reasons = {r["service"]: r["reason"] for r in s["restarts"]}
    assert "exited with code -9" in reasons["water"] and "hung" in reasons["waves"]
    assert s["process_history"]["water"][0] == obs["old_pids"]["water"]
    ev = events(out)
    for kind in ("water", "waves"):
        assert any(e["type"] == "field_unavailable" and e["kind"] == kind for e in ev), kind
    # the same computation as the undisturbed run: equal to the 6 decimals of trajectory.csv
    cols, a = read_traj(ref / "trajectory.csv")
    cols_b, b = read_traj(out / "trajectory.csv")
    assert cols == cols_b and a.shape == b.shape and a.shape[0] == 121
    np.testing.assert_allclose(b, a, rtol=0, atol=2e-6)
    assert obs["left"] == [], obs["left"]


def test_a_local_client_flooding_the_fields_does_not_stop_the_run(disturbed):
    out, ref, obs = disturbed
    dt_sim, dt_wall, answers = obs["flood"]
    # paced at real time, the physics went on at that pace while the flood ran
    assert dt_sim >= 0.6 * dt_wall, (dt_sim, dt_wall)
    assert "ok" in answers and "err" in answers  # the largest query answered, more refused


def test_only_this_runs_processes_can_reach_it(disturbed):
    out, ref, obs = disturbed
    assert {"WAKEFIELD_ZENOH_USER", "WAKEFIELD_ZENOH_PASSWORD"} <= set(obs["login_vars"])
    assert obs["intruder"] == []  # no login: no answer
    assert obs.get("client_conf_mode") == 0o600 and not obs["client_conf_left"]


# -- the physics hung, the hub killed ------------------------------------------------------------
def _start(procs: Procs, tmp: Path, *extra: str) -> tuple[subprocess.Popen, Path]:
    scen = write_scenario(tmp, duration=600.0, world="long")
    out = tmp / "out"
    p = procs.run("run", str(scen), "--out", str(out), "--no-progress", "--no-plots",
                  "--realtime", "1", *extra)  # fmt: skip
    wait_for(lambda: (out / "trajectory.csv").exists()
             and (out / "trajectory.csv").stat().st_size > 400, 90, "rows")  # fmt: skip
    return p, out


def test_a_hung_physics_ends_the_run_and_the_hub_writes_the_summary(procs, tmp_path):
    p, out = _start(procs, tmp_path, "--hang-timeout", "2")
    physics = procs.child("physics")
    physics.send_signal(signal.SIGSTOP)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 3
    last = err.strip().splitlines()[-1]
    assert "physics stopped answering" in last and len(last) < 400, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "hung" in s["error"] and s["summary_by"] == "hub"
    rows = assert_whole_rows(out / "trajectory.csv")
    assert rows > 0 and s["boats"]["b1"]["distance_m"] > 0
    wait_for(lambda: procs.mine() == [], 15, "every child to exit")


def test_a_killed_hub_leaves_complete_outputs(procs, tmp_path):
    p, out = _start(procs, tmp_path)
    kids = procs.mine()
    assert len(kids) >= 5  # the hub, three field services, the physics
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=30)
    wait_for(lambda: procs.mine() == [], 30, "the children to stop with the hub")
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "killed" and "died" in s["error"]
    assert assert_whole_rows(out / "trajectory.csv") > 0
    assert s["duration_s"] > 0


# -- a full disk ---------------------------------------------------------------------------------
def test_a_full_disk_is_one_line_and_leaves_whole_rows_and_a_summary(procs, tmp_path):
    scen = write_scenario(tmp_path, duration=4.0)
    out = tmp_path / "full"
    limit = 6000  # bytes a file may grow to: the rows pass it after about 2 s

    def small_disk():  # a file-size limit: what a nearly full disk does to the writes
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    p = procs.run("run", str(scen), "--out", str(out), "--inproc", "--no-progress",
                  "--no-plots", preexec_fn=small_disk)  # fmt: skip
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0
    lines = [ln for ln in err.splitlines() if ln.startswith("wakefield")]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "trajectory.csv" in lines[0] and "disk full" in lines[0]
    rows = assert_whole_rows(out / "trajectory.csv")
    assert 5 < rows < 41 and (out / "trajectory.csv").stat().st_size <= limit
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "disk full" in s["error"]


# -- output folders ------------------------------------------------------------------------------
def test_runs_never_share_a_folder(procs, tmp_path, capsys):
    scen = write_scenario(tmp_path, duration=0.5)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    args = ["run", str(scen), "--inproc", "--no-progress", "--no-plots"]
    both = [procs.run(*args, cwd=cwd) for _ in range(2)]  # the same second, default folders
    for p in both:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    dirs = sorted((cwd / "runs").iterdir())
    assert len(dirs) == 2
    for d in dirs:
        assert json.loads((d / "summary.json").read_text())["status"] == "ok"
    # an --out that holds a run is refused, unless --overwrite replaces that run
    from wakefield.cli import main

    old = signal.getsignal(signal.SIGTERM)
    try:
        out = dirs[0]
        assert main([*args, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "--overwrite" in err and len(err.strip().splitlines()) == 1
        before = (out / "config.json").stat().st_mtime_ns
        assert main([*args, "--out", str(out), "--overwrite"]) == 0
        assert (out / "config.json").stat().st_mtime_ns > before
        # never a folder that holds anything else, nor one that a running run writes into
        (out / "notes.txt").write_text("mine")
        assert main([*args, "--out", str(out), "--overwrite"]) == 2
        assert "notes.txt" in capsys.readouterr().err and (out / "notes.txt").exists()
        from wakefield.outputs import OutLock

        busy = cwd / "busy"
        busy.mkdir()
        lock = OutLock(busy)
        assert main([*args, "--out", str(busy)]) == 2
        assert "another run" in capsys.readouterr().err
        lock.release()
    finally:
        signal.signal(signal.SIGTERM, old)


# -- a field service's memory ------------------------------------------------------------------
def test_oversized_queries_leave_a_field_service_s_memory_as_it_was(procs, tmp_path):
    from wakefield.codec import encode_arrays
    from wakefield.keys import Keys
    from wakefield.run import free_port
    from wakefield.transport import open_session, zenoh_config

    scen = write_scenario(tmp_path, duration=4.0, world="mem")
    ep = f"tcp/127.0.0.1:{free_port()}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("WAKEFIELD_ZENOH")}
    p = procs.run("serve", "waves", str(scen), "--listen", ep, env=env)
    keys = Keys("mem")
    with open_session(zenoh_config(connect=[ep])) as s:

        def ask(n: int) -> str:
            q = encode_arrays({"points": np.zeros((n, 3))}, {"t": 1.0})
            for r in s.get(keys.field_sample("waves"), payload=q, timeout=60):
                return "ok" if r.ok is not None else "err"
            return "none"

        wait_for(lambda: ask(10) == "ok", 60, "the waves service")
        warm = [ask(n) for n in (900_000, 65_536) * 2]  # the transport's buffers find their size
        rss0 = psutil.Process(p.pid).memory_info().rss
        got = [ask(n) for n in (900_000, 65_536) * 4]
        rss1 = psutil.Process(p.pid).memory_info().rss
    assert warm + got == ["err", "ok"] * 6
    # four more 900 000-point queries (21.6 MB each) refused and four 5.2 MB replies sent: the
    # memory stays where it was, give or take the allocator's reuse (without the bounds it grew
    # by 30 MB a pair of queries, 120 MB over these four)
    assert rss1 - rss0 < 50e6, (rss0 / 1e6, rss1 / 1e6)


def test_a_physics_stopped_while_it_waits_for_its_fields_stops_at_once(procs, tmp_path):
    """Ctrl-C or SIGTERM while the physics waits for field services that never come: it
    leaves at once (it used to wait out its 20 s grace and be cut short)."""
    from wakefield.run import free_port

    scen = write_scenario(tmp_path, duration=4.0, world="nofields")
    ep = f"tcp/127.0.0.1:{free_port()}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("WAKEFIELD_ZENOH")}
    p = procs.run("serve", "physics", str(scen), "--listen", ep, "--wait-timeout", "120", env=env)
    port = int(ep.rsplit(":", 1)[1])

    def listening() -> bool:  # the session is open: the stop flag is set up, the wait begun
        try:
            conns = psutil.Process(p.pid).net_connections(kind="tcp")
        except psutil.NoSuchProcess:
            return False
        return any(c.status == psutil.CONN_LISTEN and c.laddr.port == port for c in conns)

    wait_for(listening, 60, "the physics' Zenoh session")
    time.sleep(0.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    code = p.wait(timeout=30)
    took = time.monotonic() - t0
    assert code == 0, p.stderr.read()[-2000:]
    assert took < 5.0, f"stopped after {took:.1f} s"


# -- bad input -----------------------------------------------------------------------------------
BAD = [
    ("start: {x: .nan}", "boats[0].start.x", "nan"),
    ("seed: -1", "seed", "-1"),
    ("duration: .inf", "duration", "inf"),
    ("physics: {dt: .nan}", "physics.dt", "nan"),
    ("obstacles: [{name: p, type: cylinder, radius: -1}]", "obstacles[0].radius", "-1"),
]


def test_bad_input_is_one_line_naming_the_file_key_and_value(tmp_path, capsys):
    from wakefield.cli import main

    old = signal.getsignal(signal.SIGTERM)
    boat = REPO / "boats" / "differential.yaml"
    try:
        for i, (snippet, key, value) in enumerate(BAD):
            f = tmp_path / f"bad{i}.yaml"
            start = snippet if snippet.startswith("start") else ""
            top = "" if start else snippet + "\n"
            f.write_text(f"name: bad\n{top}boats: [{{id: b1, boat: {boat}, {start}}}]\n")
            rc = main(["run", str(f), "--inproc", "--no-progress", "--no-plots",
                       "--out", str(tmp_path / f"o{i}")])  # fmt: skip
            err = capsys.readouterr().err.strip()
            assert rc == 2 and len(err.splitlines()) == 1, (snippet, err)
            assert str(f) in err and key in err and value in err, (snippet, err)
        good = tmp_path / "good.yaml"
        good.write_text(f"name: good\nduration: 1\nboats: [{{id: b1, boat: {boat}}}]\n")
        for flag, value in (("--duration", "nan"), ("--duration", "inf"), ("--seed", "-3")):
            rc = main(["run", str(good), "--inproc", flag, value, "--out", str(tmp_path / "x")])
            err = capsys.readouterr().err.strip()
            assert rc == 2 and flag in err and len(err.splitlines()) == 1, (flag, err)
        junk = tmp_path / "junk.yaml"
        junk.write_text("x" * 1_000_000)  # a 1 MB line: its error line was 1 MB long
        assert main(["run", str(junk), "--inproc"]) == 2
        err = capsys.readouterr().err
        assert len(err) < 400 and str(junk) in err
    finally:
        signal.signal(signal.SIGTERM, old)
