"""Static checks of the deployment files: compose, Dockerfile, Zenoh configs, the lock file."""

from __future__ import annotations

import importlib.metadata as md
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml
import zenoh
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"
sys.path.insert(0, str(DEPLOY))
import compose_local  # noqa: E402

COMPOSE_SETS = [
    ["docker-compose.yml"],
    ["docker-compose.yml", "docker-compose.shards.yml"],
    ["docker-compose.yml", "docker-compose.secure.yml"],
    ["docker-compose.yml", "docker-compose.shards.yml", "docker-compose.secure.yml",
     "docker-compose.secure-shards.yml"],
    ["docker-compose.yml", "docker-compose.secure.yml", "docker-compose.tls.yml"],
]  # fmt: skip
WAKEFIELD_SERVICES = ("water", "wind", "waves", "physics", "mavlink", "rerun")


def model(files):
    return compose_local.load_compose([DEPLOY / f for f in files], env={})


# the base file, and all overrides merged on it (deploy/check.sh validates each combination)
@pytest.mark.parametrize("files", [COMPOSE_SETS[0], COMPOSE_SETS[3]], ids=["base", "all"])
def test_compose_files_validate_with_docker_compose(files):
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.skip("docker-compose not installed (deploy/check.sh installs it)")
    args = [a for f in files for a in ("-f", str(DEPLOY / f))]
    res = subprocess.run([exe, *args, "config", "-q"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_every_service_serves_its_name_and_checks_its_own_liveliness_token():
    services = model(COMPOSE_SETS[0])["services"]
    assert set(services) == {"router", *WAKEFIELD_SERVICES}
    for name in WAKEFIELD_SERVICES:
        svc = services[name]
        assert svc["command"][:2] == ["serve", name], name
        assert svc["healthcheck"]["test"][-1] == name  # Keys.alive(<service>)
        assert svc["restart"] in ("unless-stopped", "on-failure")
        assert svc["depends_on"]["router"]["condition"] == "service_healthy"
        env = svc["environment"]
        assert env["WAKEFIELD_ZENOH_CONNECT"] == "tcp/router:7447"
        # the config a service uses is a file of deploy/zenoh/ mounted where it looks for it
        cfg = compose_local.PathMap(svc["volumes"], DEPLOY, name)(env["WAKEFIELD_ZENOH_CONFIG"])
        assert Path(cfg).is_file() and json5_mode(Path(cfg)) == "client"
    shards = model(COMPOSE_SETS[1])["services"]
    assert shards["physics"]["healthcheck"]["test"][-1] == "physics-0"
    assert shards["physics-1"]["healthcheck"]["test"][-1] == "physics-1"
    assert "1/2" in shards["physics-1"]["command"] and "0/2" in shards["physics"]["command"]


def test_ground_station_and_viewer_ports_are_published():
    services = model(COMPOSE_SETS[0])["services"]
    assert "14550-14559:14550-14559/udp" in services["mavlink"]["ports"]
    assert {"9876:9876/tcp", "9090:9090/tcp"} <= set(services["rerun"]["ports"])
    assert services["router"]["ports"] == ["7447:7447/tcp"]


def json5_mode(path: Path) -> str:
    return zenoh.Config.from_file(str(path)).get_json("mode").strip('"')


def test_zenoh_configs_load_and_have_the_documented_modes():
    # the zenoh library rejects unknown keys and message names: loading is a real validation
    modes = {p.name: json5_mode(p) for p in (DEPLOY / "zenoh").glob("*.json5")}
    assert modes == {
        "peer.json5": "peer",
        "client.json5": "client",
        "router.json5": "router",
        "router-to-router.json5": "router",
        "acl.json5": "router",
        "acl-tls.json5": "router",
    }
    assert not (DEPLOY / "zenoh" / "secure").exists()  # no logins next to the configs


def test_router_image_speaks_the_same_zenoh_version_as_the_services():
    image = model(COMPOSE_SETS[0])["services"]["router"]["image"]
    assert image == f"eclipse/zenoh:{md.version('eclipse-zenoh')}"


ROLES = ("physics", "water", "wind", "waves", "mavlink", "rerun", "ros2", "operator", "viewer")


def test_every_acl_user_has_a_policy_and_commands_have_one_reader():
    import json

    ac = json.loads(
        zenoh.Config.from_file(str(DEPLOY / "zenoh/acl.json5")).get_json("access_control")
    )
    assert ac["enabled"] is True and ac["default_permission"] == "deny"
    users = {u for s in ac["subjects"] for u in s["usernames"]}
    assert users == {*ROLES, "shard-host"}
    # only these may publish actuator commands; only the physics subscribes to them
    by_rule: dict[str, set[str]] = {}
    for pol in ac["policies"]:
        for r in pol["rules"]:
            by_rule.setdefault(r, set()).update(pol["subjects"])
    assert by_rule["cmd-put"] == {"operator", "mavlink", "ros2"}
    assert by_rule["cmd-sub"] == by_rule["cmd-recv"] == {"physics", "shard-host"}
    assert by_rule["fields-query-physics"] == {"physics", "shard-host"}


def _stages(dockerfile: str) -> list[list[str]]:
    stages: list[list[str]] = []
    for line in re.sub(r"\\\n", " ", dockerfile).splitlines():
        line = line.strip()
        if line.upper().startswith("FROM "):
            stages.append([])
        if stages and line and not line.startswith("#"):
            stages[-1].append(line)
    return stages


def test_dockerfile_is_multi_stage_slim_and_unprivileged():
    text = (DEPLOY / "Dockerfile").read_text()
    stages = _stages(text)
    assert len(stages) == 2
    runtime = "\n".join(stages[-1])
    assert "build-essential" in "\n".join(stages[0]) and "build-essential" not in runtime
    assert "apt-get install" not in runtime and "pip install" not in runtime
    user = [ln for ln in stages[-1] if ln.startswith("USER ")][-1].split()[1]
    assert user.split(":")[0] not in ("0", "root")
    assert 'ENTRYPOINT ["wakefield"]' in runtime
    assert re.search(r"ARG PYTHON_IMAGE=python:3\.11\.\d+-slim-bookworm", text)
    # the paths compose_local maps are the ones the image really has
    copied = " ".join(ln for ln in stages[-1] if ln.startswith("COPY"))
    for path in compose_local.IMAGE_PATHS:
        is_dir = path.endswith(("zenoh", "scenarios", "boats", "sites"))
        parent = path if is_dir else str(Path(path).parent)
        assert parent in copied, path


def test_lock_pins_every_dependency_within_pyproject_ranges():
    pins = {}
    for line in (DEPLOY / "requirements.lock").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pins[canonicalize_name(name)] = version
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    for text in deps:
        req = Requirement(text)
        v = pins.get(canonicalize_name(req.name))
        assert v is not None and req.specifier.contains(v, prereleases=True), text


def test_interpolation_and_override_merge_follow_compose():
    env = {"A": "x", "EMPTY": ""}
    f = compose_local.interpolate
    assert f("${A}-${B:-d}-${EMPTY:-e}-${EMPTY-e}-$${A}", env) == "x-d-e--${A}"
    with pytest.raises(compose_local.ComposeError, match="B is required"):
        f("${B:?set it}", env, "services.x.command")
    base = {"environment": ["K=1", "L=2"], "volumes": ["a:/a"], "command": ["x"], "h": {"i": 1}}
    over = {"environment": {"L": "3"}, "volumes": ["b:/b"], "command": ["y"], "h": {"j": 2}}
    got = compose_local._merge(base, over)
    assert got == {"environment": {"K": "1", "L": "3"}, "volumes": ["a:/a", "b:/b"],
                   "command": ["y"], "h": {"i": 1, "j": 2}}  # fmt: skip


def test_a_bad_compose_file_names_the_file(tmp_path):
    p = tmp_path / "bad.yml"
    p.write_text(yaml.safe_dump({"version": "3", "servics": {}}))
    with pytest.raises(compose_local.ComposeError, match=str(p)):
        compose_local.load_compose([p], env={})


def test_secure_overrides_give_every_wakefield_service_a_login_of_its_own():
    for files in (COMPOSE_SETS[2], COMPOSE_SETS[3], COMPOSE_SETS[4]):
        m = model(files)
        services = m["services"]
        assert services["router"]["command"][:2] in (
            ["-c", "/etc/zenoh/acl.json5"], ["-c", "/etc/zenoh/acl-tls.json5"])  # fmt: skip
        for name, svc in services.items():
            if name == "router":
                continue
            env = svc["environment"]
            role = "physics" if name.startswith("physics") else name
            assert env["WAKEFIELD_ZENOH_USER"] == role, (files, name)
            assert env["WAKEFIELD_ZENOH_PASSWORD_FILE"] == f"/run/secrets/{role}_password"
            assert f"{role}_password" in svc["secrets"], (files, name)
