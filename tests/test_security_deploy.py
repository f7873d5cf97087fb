"""What the shipped deployment files give away, and what they check: no login with every right,
no password in the repository or the image, each container only its own secret, an image health
check, local runs that write nothing into the repository, and CI on the locked versions."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import yaml
import zenoh

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"
sys.path.insert(0, str(DEPLOY))
import compose_local  # noqa: E402
import healthcheck  # noqa: E402


def tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(["git", "ls-files", *patterns], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout.split()  # fmt: skip
    return [REPO / p for p in out if (REPO / p).is_file()]


def test_no_shipped_config_has_a_password_or_a_login_with_every_right():
    for f in tracked("deploy"):
        text = f.read_text(errors="replace")
        assert not re.search(r"password\s*:\s*\"", text), f  # no password value in any file
        assert "change-me" not in text, f
    ac = json.loads(
        zenoh.Config.from_file(str(DEPLOY / "zenoh/acl.json5")).get_json("access_control")
    )
    every = {r["id"] for r in ac["rules"]}
    for pol in ac["policies"]:
        assert set(pol["rules"]) != every, pol["id"]
        # nobody both drives the boats and reads their commands, or sends control and serves it
        assert not {"cmd-put", "cmd-sub"} <= set(pol["rules"]), pol["id"]
        assert not {"control-query", "control-serve"} <= set(pol["rules"]), pol["id"]
    # one role per service: each field service serves its own kind and nothing else
    serve = {p["id"]: {r for r in p["rules"] if r.endswith("-serve")} for p in ac["policies"]}
    assert serve["water"] == {"water-serve"} and serve["wind"] == {"wind-serve"}
    assert serve["waves"] == {"waves-serve"} and serve["viewer"] == set()
    tls = json.loads(
        zenoh.Config.from_file(str(DEPLOY / "zenoh/acl-tls.json5")).get_json("access_control")
    )
    assert tls == ac  # the TLS router applies the very same rules


def test_secrets_stay_out_of_the_image_and_each_container_gets_only_its_own():
    dockerfile = (DEPLOY / "Dockerfile").read_text()
    ignore = (DEPLOY / "Dockerfile.dockerignore").read_text().split()
    assert "deploy/secrets/" in ignore and "!deploy/secrets/" not in ignore
    assert "secrets" not in " ".join(ln for ln in dockerfile.splitlines() if ln.startswith("COPY"))
    assert "deploy/secrets/" in (REPO / ".gitignore").read_text().split()
    files = ["docker-compose.yml", "docker-compose.secure.yml", "docker-compose.tls.yml"]
    m = compose_local.load_compose([DEPLOY / f for f in files], env={})
    for name, svc in m["services"].items():
        mine = set(svc.get("secrets", []))
        if name == "router":
            assert mine == {"zenoh_logins", "zenoh_router_cert", "zenoh_router_key"}
        else:
            assert mine == {f"{name}_password", "zenoh_ca"}, (name, mine)
        # configuration mounts hold no secret
        for vol in svc.get("volumes", []):
            host = Path(str(vol).split(":")[0])
            host = host if host.is_absolute() else DEPLOY / host
            assert not host.resolve().is_relative_to((DEPLOY / "secrets").resolve()), vol


def test_the_image_checks_its_own_service():
    df = (DEPLOY / "Dockerfile").read_text().replace("\\\n", " ")
    hc = [ln for ln in df.splitlines() if ln.startswith("HEALTHCHECK")]
    assert len(hc) == 1 and "healthcheck.py" in hc[0] and "--auto" in hc[0]
    assert healthcheck.service_of(
        ["/sbin/docker-init", "--", "wakefield", "serve", "physics", "/w/s.yaml", "--shard", "1/2"]
    ) == ("physics-1", "/w/s.yaml")
    assert healthcheck.service_of(["wakefield", "serve", "waves", "/w/s.yaml"]) == (
        "waves",
        "/w/s.yaml",
    )
    assert healthcheck.service_of(["wakefield", "--help"]) is None


def test_compose_local_writes_nothing_into_the_repository(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))  # where its temporary folders go
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    env = compose_local.default_env("tcp/127.0.0.1:7447", {}, create=True)
    m = compose_local.load_compose([DEPLOY / "docker-compose.yml"], env)
    services = compose_local.plan(m, router_endpoint="tcp/127.0.0.1:7447", base_env=env)
    out = services["physics"].argv[services["physics"].argv.index("--out") + 1]
    for path in (Path(out), Path(env["WAKEFIELD_COMPOSE_LOGS"])):
        assert not path.resolve().is_relative_to(REPO), path
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    res = subprocess.run([sys.executable, str(DEPLOY / "compose_local.py"), "config"],
                         capture_output=True, text=True, cwd=cwd, timeout=60)  # fmt: skip
    assert res.returncode == 0 and str(REPO / "deploy" / "runs") not in res.stdout
    assert list(cwd.iterdir()) == []


def test_ci_installs_the_locked_versions_and_checks_them():
    readme = (REPO / "README.md").read_text()
    block = re.search(r"# install and run the tests\n(.+)\n", readme).group(1)
    ci = (REPO / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci == block  # the README's command, verbatim
    assert "-c deploy/requirements.lock" in ci
    check = (DEPLOY / "check.sh").read_text()
    assert "make_lock.py --check" in check
    import make_lock

    locked = make_lock.read_lock()
    assert make_lock.differences(dict(locked), locked) == []
    drift = {**locked, "numpy": "0.0.1"}
    assert make_lock.differences(drift, locked) == [
        f"numpy: lock {locked['numpy']}, installed 0.0.1"
    ]
    assert yaml.safe_load((DEPLOY / "docker-compose.yml").read_text())  # still plain YAML
