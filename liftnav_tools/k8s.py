"""Kubernetes manifests for a LiftNav fleet, written from the service registry (service_registry.py),
so that they cannot drift from the services: `liftnav deploy k8s --robots robot1,robot2`.

One zenohd router (its config and access-control list from bus_acl.router_config, in a
ConfigMap), reached over mutual TLS at `tls/zenohd:7447`; every service a Deployment that
connects to it as a client. A per-robot service (mapper, lifter, splatter, ROS 2 bridge) is one
Deployment per robot, its ROBOT_ID set; the others serve the whole fleet. GPU services (placement
"GPU" in the registry: mapper, detector, splatter) ask for one `nvidia.com/gpu` and run on nodes
labelled `nvidia.com/gpu.present=true` (the NVIDIA GPU operator's label), tolerating the GPU
taint; CPU services get CPU and memory requests. Secrets the operator creates (the README's
commands): `liftnav-zenoh-certs` (make-certs.sh's files; each pod mounts the CA, its own
certificate and its own key only) and `liftnav-gateway-tokens` (`liftnav token new`). A service's
state (map snapshots, the registry, goals, the splat) lives on its own PersistentVolumeClaim.
On-demand services (the splatter, the ROS 2 bridge) are written with replicas 0: scale them up.
Liveness is liftnav.healthcheck (the service's presence token on the bus), as in the Dockerfile.
"""

import json

import yaml

from liftnav.bus_acl import router_config
from liftnav.service_registry import ServiceSpec, services

ROUTER = "zenohd"
ROUTER_IMAGE = "eclipse/zenoh:1.10.2"  # docker-compose.yml's
ROUTER_PORT = 7447
CERTS_SECRET, TOKENS_SECRET = "liftnav-zenoh-certs", "liftnav-gateway-tokens"
GPU_NODE_LABEL = {"nvidia.com/gpu.present": "true"}
CPU_REQUESTS = {"cpu": "500m", "memory": "1Gi"}
GPU_REQUESTS = {"cpu": "1", "memory": "4Gi"}
# settings a deployment needs beyond the bus and the state paths (docker-compose.yml's)
EXTRA_ENV = {
    "mapper": {"MAPPER_DEVICE": "CUDA:0"},
    "gateway": {"GATEWAY_HOST": "0.0.0.0", "GATEWAY_TOKENS_FILE": "/run/secrets/gateway/tokens.json"},
}


def _labels(name: str, robot: str | None) -> dict:
    labels = {"app.kubernetes.io/name": name, "app.kubernetes.io/part-of": "liftnav"}
    return labels | ({"liftnav/robot": robot} if robot else {})


def _router() -> list[dict]:
    config = router_config(listen=f"tls/0.0.0.0:{ROUTER_PORT}", certs_dir="/etc/zenoh/certs")
    labels = _labels(ROUTER, None)
    certs = [{"key": k, "path": k} for k in ("ca.pem", "router.pem", "router-key.pem")]
    pod = {
        "containers": [
            {
                "name": ROUTER,
                "image": ROUTER_IMAGE,
                "args": ["--config", "/etc/zenoh/router.json5"],
                "ports": [{"name": "zenoh", "containerPort": ROUTER_PORT}],
                "volumeMounts": [
                    {"name": "config", "mountPath": "/etc/zenoh/router.json5", "subPath": "router.json5"},
                    {"name": "certs", "mountPath": "/etc/zenoh/certs", "readOnly": True},
                ],
                "resources": {"requests": {"cpu": "250m", "memory": "256Mi"}},
            }
        ],
        "volumes": [
            {"name": "config", "configMap": {"name": "liftnav-zenohd-config"}},
            {"name": "certs", "secret": {"secretName": CERTS_SECRET, "items": certs}},
        ],
    }
    return [
        {
            "apiVersion": "v1",
            "kind": "ConfigMap",
            "metadata": {"name": "liftnav-zenohd-config", "labels": labels},
            "data": {"router.json5": json.dumps(config, indent=2) + "\n"},
        },
        _deployment(ROUTER, labels, pod, replicas=1),
        {
            "apiVersion": "v1",
            "kind": "Service",
            "metadata": {"name": ROUTER, "labels": labels},
            "spec": {"selector": labels, "ports": [{"name": "zenoh", "port": ROUTER_PORT, "targetPort": ROUTER_PORT}]},
        },
    ]


def _deployment(name: str, labels: dict, pod: dict, *, replicas: int) -> dict:
    return {
        "apiVersion": "apps/v1",
        "kind": "Deployment",
        "metadata": {"name": name, "labels": labels},
        "spec": {
            "replicas": replicas,
            "selector": {"matchLabels": labels},
            "template": {"metadata": {"labels": labels}, "spec": pod},
        },
    }


def _service(spec: ServiceSpec, robot: str | None, image_prefix: str, storage: str) -> list[dict]:
    name = spec.name if robot is None else f"{spec.name}-{robot}"
    labels = _labels(spec.name, robot)
    p = spec.env_prefix
    env = {
        f"{p}ZENOH__MODE": "client",
        f"{p}ZENOH__CONNECT": f'["tls/{ROUTER}:{ROUTER_PORT}"]',
        f"{p}ZENOH__TLS_ROOT_CA_CERTIFICATE": "/certs/ca.pem",
        f"{p}ZENOH__TLS_CERTIFICATE": f"/certs/{spec.name}.pem",
        f"{p}ZENOH__TLS_PRIVATE_KEY": f"/certs/{spec.name}-key.pem",
    }
    if robot is not None:
        env[f"{p}ROBOT_ID"] = robot
    env |= {setting: f"/data/{path.format(robot=robot)}" for setting, path in spec.state.items()}
    env |= EXTRA_ENV.get(spec.name, {})
    certs = [{"key": k, "path": k} for k in ("ca.pem", f"{spec.name}.pem", f"{spec.name}-key.pem")]
    mounts = [{"name": "certs", "mountPath": "/certs", "readOnly": True}]
    volumes = [{"name": "certs", "secret": {"secretName": CERTS_SECRET, "items": certs}}]
    documents = []
    if spec.state:
        claim = f"{name}-state"
        mounts.append({"name": "state", "mountPath": "/data"})
        volumes.append({"name": "state", "persistentVolumeClaim": {"claimName": claim}})
        documents.append(
            {
                "apiVersion": "v1",
                "kind": "PersistentVolumeClaim",
                "metadata": {"name": claim, "labels": labels},
                "spec": {"accessModes": ["ReadWriteOnce"], "resources": {"requests": {"storage": storage}}},
            }
        )
    if spec.serves_http:
        mounts.append({"name": "tokens", "mountPath": "/run/secrets/gateway", "readOnly": True})
        volumes.append({"name": "tokens", "secret": {"secretName": TOKENS_SECRET}})
    gpu = spec.placement == "GPU"
    container = {
        "name": spec.name,
        "image": f"{image_prefix}{spec.name}:latest",
        "env": [{"name": k, "value": v} for k, v in env.items()],
        # more settings (SERVICE_* variables) from an optional ConfigMap per service
        "envFrom": [{"configMapRef": {"name": f"liftnav-{spec.name}-settings", "optional": True}}],
        "volumeMounts": mounts,
        "resources": {"requests": GPU_REQUESTS if gpu else CPU_REQUESTS}
        | ({"limits": {"nvidia.com/gpu": 1}} if gpu else {}),
        "livenessProbe": {
            "exec": {"command": ["python", "-m", "liftnav.healthcheck", spec.name]},
            "initialDelaySeconds": 30,
            "periodSeconds": 15,
            "timeoutSeconds": 5,
        },
        "securityContext": {"runAsNonRoot": True, "runAsUser": 10001, "allowPrivilegeEscalation": False},
    }
    pod = {"containers": [container], "volumes": volumes, "securityContext": {"fsGroup": 10001}}
    if gpu:
        pod["nodeSelector"] = GPU_NODE_LABEL
        pod["tolerations"] = [{"key": "nvidia.com/gpu", "operator": "Exists", "effect": "NoSchedule"}]
    if spec.serves_http:
        port = 8000
        container["ports"] = [{"name": "http", "containerPort": port}]
        container["readinessProbe"] = {"httpGet": {"path": "/healthz", "port": port}, "periodSeconds": 10}
        documents.append(
            {
                "apiVersion": "v1",
                "kind": "Service",
                "metadata": {"name": name, "labels": labels},
                "spec": {"selector": labels, "ports": [{"name": "http", "port": port, "targetPort": port}]},
            }
        )
    documents.insert(0, _deployment(name, labels, pod, replicas=0 if spec.on_demand else 1))
    return documents


def manifests(robots: list[str], *, image_prefix: str = "liftnav/", storage: str = "5Gi") -> list[dict]:
    """Every document, the router first: apply them with `kubectl apply -f`."""
    if not robots or len(set(robots)) != len(robots):
        raise ValueError(f"give one or more distinct robot names, not {robots}")
    documents = _router()
    for spec in services().values():
        for robot in robots if spec.per_robot else [None]:
            documents += _service(spec, robot, image_prefix, storage)
    return documents


def manifests_yaml(robots: list[str], **options) -> str:
    header = (
        "# LiftNav on Kubernetes, written by `liftnav deploy k8s` from liftnav/service_registry.py: "
        "regenerate, do not edit.\n"
    )
    return header + yaml.safe_dump_all(manifests(robots, **options), sort_keys=False, width=120)
