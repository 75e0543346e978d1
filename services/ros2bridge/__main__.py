"""python -m services.ros2bridge"""

from liftnav.service_runtime import run_service
from services.ros2bridge.service import Ros2Bridge
from services.ros2bridge.settings import Ros2BridgeSettings

if __name__ == "__main__":
    run_service("ros2bridge", Ros2BridgeSettings, Ros2Bridge)
