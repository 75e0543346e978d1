"""python -m services.detector"""

from liftnav.service_runtime import run_service
from services.detector.service import DetectorService
from services.detector.settings import DetectorSettings

if __name__ == "__main__":
    run_service("detector", DetectorSettings, DetectorService)
