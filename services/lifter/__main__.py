"""python -m services.lifter"""

from liftnav.service_runtime import run_service
from services.lifter.service import LifterService
from services.lifter.settings import LifterSettings

if __name__ == "__main__":
    run_service("lifter", LifterSettings, LifterService)
