"""The Kubernetes manifests (deploy/k8s/liftnav.yaml, written by `liftnav deploy k8s`): the
committed file is the generated one, every document is valid against Kubernetes' own schemas
(kubernetes-validate, strict: no unknown field), every registered service is deployed as the
registry says (GPU services on GPU nodes with a GPU limit, one per robot where per-robot), every
environment variable is a real setting whose value validates, and each pod mounts only its own
key from the certificates' Secret."""

import importlib

import kubernetes_validate
import pytest
import yaml

from liftnav.service_registry import BUILT_IN
from liftnav_tools.k8s import GPU_NODE_LABEL, ROUTER, manifests, manifests_yaml
from tests.unit.test_deployment_files import ROOT

ROBOTS = ["robot1", "robot2"]
KUBERNETES_VERSION = "1.30"


def settings_class(spec):
    module, _, name = spec.settings.partition(":")
    return getattr(importlib.import_module(module), name)


def deployments() -> dict[str, dict]:
    return {d["metadata"]["name"]: d for d in manifests(ROBOTS) if d["kind"] == "Deployment"}


def test_the_committed_manifests_are_the_generated_ones():
    assert (ROOT / "deploy/k8s/liftnav.yaml").read_text() == manifests_yaml(ROBOTS), (
        "regenerate: liftnav deploy k8s --robots robot1,robot2 --out deploy/k8s/liftnav.yaml"
    )


def test_every_document_is_valid_kubernetes():
    documents = list(yaml.safe_load_all((ROOT / "deploy/k8s/liftnav.yaml").read_text()))
    assert len(documents) > 10
    for document in documents:
        kubernetes_validate.validate(document, KUBERNETES_VERSION, strict=True)
    broken = manifests(ROBOTS)[1]
    broken["spec"]["template"]["spec"]["containers"][0]["gpus"] = 1  # not a field: the check can fail
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(broken, KUBERNETES_VERSION, strict=True)


def test_every_service_runs_where_the_registry_places_it_and_per_robot_where_it_says():
    by_name = deployments()
    assert by_name[ROUTER]["spec"]["template"]["spec"]["containers"][0]["image"].startswith("eclipse/zenoh:")
    for spec in BUILT_IN:
        names = [f"{spec.name}-{robot}" for robot in ROBOTS] if spec.per_robot else [spec.name]
        for name in names:
            pod = by_name[name]["spec"]["template"]["spec"]
            container = pod["containers"][0]
            assert container["image"] == f"liftnav/{spec.name}:latest"
            gpu = spec.placement == "GPU"
            assert (container["resources"].get("limits", {}).get("nvidia.com/gpu") == 1) is gpu, name
            assert (pod.get("nodeSelector") == GPU_NODE_LABEL) is gpu, name
            assert by_name[name]["spec"]["replicas"] == (0 if spec.on_demand else 1)
            assert container["livenessProbe"]["exec"]["command"][-1] == spec.name


def test_every_variable_is_a_real_setting_and_each_pod_mounts_only_its_own_key(monkeypatch):
    by_name = deployments()
    for spec in BUILT_IN:
        settings = settings_class(spec)
        for name in [f"{spec.name}-{r}" for r in ROBOTS] if spec.per_robot else [spec.name]:
            pod = by_name[name]["spec"]["template"]["spec"]
            env = {e["name"]: e["value"] for e in pod["containers"][0]["env"]}
            for variable, value in env.items():
                field = variable[len(spec.env_prefix) :].lower().split("__")[0]
                assert variable.startswith(spec.env_prefix) and field in settings.model_fields, variable
                monkeypatch.setenv(variable, value)
            parsed = settings()
            assert parsed.zenoh.connect == ["tls/zenohd:7447"] and parsed.zenoh.mode == "client"
            if spec.per_robot:
                assert parsed.robot_id == name.split("-")[-1]
            for variable in env:
                monkeypatch.delenv(variable)
            certs = next(v for v in pod["volumes"] if v["name"] == "certs")["secret"]["items"]
            assert sorted(i["key"] for i in certs) == sorted(["ca.pem", f"{spec.name}.pem", f"{spec.name}-key.pem"])
            if spec.state:
                claim = next(v for v in pod["volumes"] if v["name"] == "state")["persistentVolumeClaim"]["claimName"]
                assert claim == f"{name}-state"
