"""python -m services.navigator"""

from liftnav.service_runtime import run_service
from services.navigator.service import NavigatorService
from services.navigator.settings import NavigatorSettings

if __name__ == "__main__":
    run_service("navigator", NavigatorSettings, NavigatorService)
