"""Gateway configuration: ports and system ids per boat, the per-boat file, flag errors."""

from __future__ import annotations

import textwrap

import pytest

from gateways.mavlink.service import build_configs, options_from_kwargs
from wakefield.config.scenario import load_scenario
from wakefield.errors import ConfigError


@pytest.fixture
def loaded(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(
        textwrap.dedent(
            """
            name: cfg
            boats:
              - {id: a, boat: b.yaml, controller: {type: orientation, throttle: 0.7}}
              - {id: b, boat: b.yaml, controller: {type: los, speed: 2.0, gains: {lookahead: 5}}}
              - {id: c, boat: b.yaml}
            """
        )
    )
    return load_scenario(p)


def test_sitl_port_convention_and_sysids(loaded):
    cfgs, ext = build_configs(loaded, options_from_kwargs())
    assert ext == {}
    assert [c.sysid for c in cfgs] == [1, 2, 3]
    assert [c.gcs_port for c in cfgs] == [14550, 14560, 14570]  # ArduPilot SITL: +10 per boat
    assert all(c.bind == "127.0.0.1" and c.local_port == 0 for c in cfgs)
    # The scenario's controller settings seed the autopilot; its gains override the defaults.
    assert cfgs[0].settings.law == "orientation" and cfgs[0].settings.throttle == 0.7
    assert cfgs[1].settings.speed == 2.0 and cfgs[1].settings.gains["lookahead"] == 5
    assert cfgs[2].settings.law == "los"
    cfgs, _ = build_configs(loaded, options_from_kwargs(port_step=0))
    assert [c.gcs_port for c in cfgs] == [14550] * 3  # QGC: all boats on one link
    cfgs, _ = build_configs(loaded, options_from_kwargs(local_port=15550))
    assert [c.local_port for c in cfgs] == [15550, 15560, 15570]
    with pytest.raises(ConfigError, match="one local UDP port per boat"):
        build_configs(loaded, options_from_kwargs(port_step=0, local_port=15550))


def test_per_boat_file_and_external_autopilots(loaded, tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("boats:\n  b: {sysid: 9, law: orientation}\n  c: {autopilot: px4}\n")
    cfgs, ext = build_configs(
        loaded, options_from_kwargs(mavlink_config=str(f), ardupilot=["a"], px4_port=4600)
    )
    assert [c.boat_id for c in cfgs] == ["b"] and cfgs[0].sysid == 9
    assert ext["a"][0] == "ardupilot" and ext["a"][2] == 9002
    assert ext["c"][0] == "px4" and ext["c"][2] == 4600


def test_config_errors_name_file_and_key(loaded, tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("boats:\n  b: {sysid: 9, spead: 1}\n")
    with pytest.raises(ConfigError) as e:
        build_configs(loaded, options_from_kwargs(mavlink_config=str(f)))
    assert e.value.file == str(f) and e.value.key == "boats.b.spead"
    f.write_text("boats:\n  zz: {sysid: 9}\n")
    with pytest.raises(ConfigError, match="boats.zz"):
        build_configs(loaded, options_from_kwargs(mavlink_config=str(f)))
    with pytest.raises(ConfigError, match="nosuch"):
        build_configs(loaded, options_from_kwargs(px4=["nosuch"]))
    f.write_text("boats:\n  b: {gains: {kp_hdg: 1}}\n")
    with pytest.raises(ConfigError, match="boats.b.gains"):
        build_configs(loaded, options_from_kwargs(mavlink_config=str(f)))
