"""python -m tests.extra_service"""

from liftnav.service_runtime import run_service
from tests.extra_service.service import EchoService, EchoSettings

if __name__ == "__main__":
    run_service("echo", EchoSettings, EchoService)
