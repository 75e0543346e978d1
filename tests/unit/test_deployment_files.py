"""Static checks of the compose deployment (no Docker engine runs here), derived from the
service registry (liftnav/service_registry.py): every built-in service is deployed as it says."""

import importlib
import json
from pathlib import Path

import pytest
import yaml

from liftnav.service_registry import BUILT_IN, bus_uses

ROOT = Path(__file__).resolve().parents[2]


def settings_class(spec):
    module, _, name = spec.settings.partition(":")
    return getattr(importlib.import_module(module), name)


SETTINGS = {spec.env_prefix: settings_class(spec) for spec in BUILT_IN}


class ComposeLoader(yaml.SafeLoader):
    """Reads compose's own tags (!reset, !override) as plain values."""


ComposeLoader.add_multi_constructor("!", lambda loader, suffix, node: None)


def load(name: str) -> dict:
    return yaml.load((ROOT / name).read_text(), Loader=ComposeLoader)


def test_every_registered_spec_names_its_real_settings_prefix_and_entry_module():
    for spec in BUILT_IN:
        assert settings_class(spec).model_config["env_prefix"] == spec.env_prefix, spec.name
        assert importlib.util.find_spec(spec.module) is not None and spec.module == f"services.{spec.name}"
        for setting in spec.state:
            assert setting.startswith(spec.env_prefix)
            assert setting[len(spec.env_prefix) :].lower() in settings_class(spec).model_fields, setting
        if spec.serves_http:
            assert {"port", "tokens"} <= set(settings_class(spec).model_fields), spec.name


def test_every_service_builds_from_the_one_dockerfile_with_its_name_and_runs_its_entry_point():
    services = load("docker-compose.yml")["services"]
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    assert "ENV LIFTNAV_SERVICE=$SERVICE" in dockerfile
    assert 'CMD exec python -m "services.$LIFTNAV_SERVICE"' in dockerfile
    assert 'liftnav.healthcheck "$LIFTNAV_SERVICE"' in dockerfile
    for spec in BUILT_IN:
        build = services[spec.name]["build"]
        assert (build["dockerfile"], build["args"]) == ("docker/Dockerfile", {"SERVICE": spec.name})
        assert (ROOT / "services" / spec.name / "__main__.py").is_file()
    assert not list(ROOT.glob("services/*/Dockerfile"))


@pytest.mark.parametrize("name", ["docker-compose.yml", "docker-compose.cpu.yml", "docker-compose.secure.yml"])
def test_every_environment_variable_is_a_real_setting(name, monkeypatch):
    for service in load(name)["services"].values():
        for variable, value in (service.get("environment") or {}).items():
            prefix = next(p for p in SETTINGS if variable.startswith(p))
            field = variable[len(prefix) :].lower().split("__")[0]
            assert field in SETTINGS[prefix].model_fields, f"{variable} is no setting of {SETTINGS[prefix].__name__}"
            monkeypatch.setenv(variable, str(value))
    for settings in SETTINGS.values():
        settings()  # the values parse and validate


def test_gpu_services_reserve_a_gpu_and_the_cpu_override_drops_it():
    services = load("docker-compose.yml")["services"]
    for spec in BUILT_IN:
        if spec.placement == "GPU":
            devices = services[spec.name]["deploy"]["resources"]["reservations"]["devices"]
            assert devices[0]["capabilities"] == ["gpu"]
        else:
            assert "deploy" not in services[spec.name]
    override = load("docker-compose.cpu.yml")["services"]
    assert override["mapper"]["environment"]["MAPPER_DEVICE"] == "CPU:0"


def test_the_committed_router_config_is_the_generated_one():
    from liftnav.bus_acl import router_config

    committed = json.loads((ROOT / "deploy/zenoh/router.json5").read_text())
    assert committed == router_config(listen="tls/0.0.0.0:7447", certs_dir="/etc/zenoh/certs")


def test_the_secure_overlay_gives_each_service_its_own_certificate_and_key_only():
    overlay = load("docker-compose.secure.yml")["services"]
    assert "/etc/zenoh/router.json5" in " ".join(overlay["zenoh"]["command"])
    for name in bus_uses():  # each one's certificate's common name is an ACL subject
        keys_mounted = [v for v in overlay[name]["volumes"] if "-key.pem" in v]
        assert keys_mounted == [f"./deploy/zenoh/certs/{name}-key.pem:/certs/{name}-key.pem:ro"]
        settings = overlay[name].get("environment", {})
        for variable, value in settings.items():
            if variable.endswith("TLS_CERTIFICATE"):
                assert value == f"/certs/{name}.pem"
            if variable.endswith("ZENOH__CONNECT"):
                assert json.loads(value) == ["tls/zenoh:7447"]


def test_the_gateway_reads_its_tokens_from_a_secret_and_the_navigator_keeps_goals_on_a_volume():
    services = load("docker-compose.yml")["services"]
    gateway, navigator = services["gateway"], services["navigator"]
    assert gateway["environment"]["GATEWAY_TOKENS_FILE"] == "/run/secrets/gateway_tokens"
    assert gateway["secrets"] == ["gateway_tokens"]
    assert navigator["environment"]["NAVIGATOR_GOALS_PATH"].startswith("/data/")
    assert any(volume.endswith(":/data") for volume in navigator["volumes"])


def test_the_readme_services_table_lists_every_registered_service_where_it_runs():
    rows = {
        cells[1].strip("` ").removeprefix("services/"): cells[-2].strip()
        for line in (ROOT / "README.md").read_text().splitlines()
        if line.startswith("| `services/") and len(cells := line.split("|")) >= 5
    }
    assert set(rows) == {spec.name for spec in BUILT_IN}
    for spec in BUILT_IN:
        assert spec.placement in rows[spec.name], f"the README says {spec.name} runs on {rows[spec.name]!r}"
