"""Static checks of the compose deployment (no Docker engine runs here)."""

import json
from pathlib import Path

import pytest
import yaml

from services.detector.settings import DetectorSettings
from services.gateway.settings import GatewaySettings
from services.lifter.settings import LifterSettings
from services.mapper.settings import MapperSettings
from services.planner.settings import PlannerSettings

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = {
    "MAPPER_": MapperSettings,
    "DETECTOR_": DetectorSettings,
    "LIFTER_": LifterSettings,
    "PLANNER_": PlannerSettings,
    "GATEWAY_": GatewaySettings,
}


class ComposeLoader(yaml.SafeLoader):
    """Reads compose's own tags (!reset, !override) as plain values."""


ComposeLoader.add_multi_constructor("!", lambda loader, suffix, node: None)


def load(name: str) -> dict:
    return yaml.load((ROOT / name).read_text(), Loader=ComposeLoader)


def test_every_service_builds_from_its_own_dockerfile_and_runs_its_entry_point():
    services = load("docker-compose.yml")["services"]
    for name in ("mapper", "detector", "lifter", "planner", "gateway"):
        dockerfile = ROOT / services[name]["build"]["dockerfile"]
        assert dockerfile == ROOT / "services" / name / "Dockerfile"
        assert f'CMD ["python", "-m", "services.{name}"]' in dockerfile.read_text()
        assert (ROOT / "services" / name / "__main__.py").is_file()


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
    for name in ("mapper", "detector"):
        devices = services[name]["deploy"]["resources"]["reservations"]["devices"]
        assert devices[0]["capabilities"] == ["gpu"]
    for name in ("lifter", "planner", "gateway"):
        assert "deploy" not in services[name]
    override = load("docker-compose.cpu.yml")["services"]
    assert override["mapper"]["environment"]["MAPPER_DEVICE"] == "CPU:0"


def test_the_committed_router_config_is_the_generated_one():
    from liftnav.bus_acl import router_config

    committed = json.loads((ROOT / "deploy/zenoh/router.json5").read_text())
    assert committed == router_config(listen="tls/0.0.0.0:7447", certs_dir="/etc/zenoh/certs")


def test_the_secure_overlay_gives_each_service_its_own_certificate_and_key_only():
    from liftnav.bus_acl import BUS_USE

    overlay = load("docker-compose.secure.yml")["services"]
    assert "/etc/zenoh/router.json5" in " ".join(overlay["zenoh"]["command"])
    for name in ("mapper", "detector", "lifter", "planner", "gateway", "player"):
        assert name in BUS_USE  # its certificate's common name is an ACL subject
        keys_mounted = [v for v in overlay[name]["volumes"] if "-key.pem" in v]
        assert keys_mounted == [f"./deploy/zenoh/certs/{name}-key.pem:/certs/{name}-key.pem:ro"]
        settings = overlay[name].get("environment", {})
        for variable, value in settings.items():
            if variable.endswith("TLS_CERTIFICATE"):
                assert value == f"/certs/{name}.pem"
            if variable.endswith("ZENOH__CONNECT"):
                assert json.loads(value) == ["tls/zenoh:7447"]


def test_the_gateway_reads_its_tokens_from_a_secret_and_keeps_goals_on_a_volume():
    gateway = load("docker-compose.yml")["services"]["gateway"]
    assert gateway["environment"]["GATEWAY_TOKENS_FILE"] == "/run/secrets/gateway_tokens"
    assert gateway["secrets"] == ["gateway_tokens"]
    assert gateway["environment"]["GATEWAY_GOALS_PATH"].startswith("/data/")
