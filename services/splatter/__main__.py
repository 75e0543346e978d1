"""python -m services.splatter"""

from liftnav.service_runtime import run_service
from services.splatter.service import Splatter
from services.splatter.settings import SplatterSettings

if __name__ == "__main__":
    run_service("splatter", SplatterSettings, Splatter)
