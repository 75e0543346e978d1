"""python -m services.planner"""

from liftnav.service_runtime import run_service
from services.planner.service import PlannerService
from services.planner.settings import PlannerSettings

if __name__ == "__main__":
    run_service("planner", PlannerSettings, PlannerService)
