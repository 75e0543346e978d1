"""python -m services.gateway"""

from liftnav.service_runtime import run_service
from services.gateway.service import GatewayService
from services.gateway.settings import GatewaySettings

if __name__ == "__main__":
    run_service("gateway", GatewaySettings, GatewayService)
