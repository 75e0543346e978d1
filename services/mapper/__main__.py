"""python -m services.mapper"""

from liftnav.service_runtime import run_service
from services.mapper.service import MapperService
from services.mapper.settings import MapperSettings

if __name__ == "__main__":
    run_service("mapper", MapperSettings, MapperService)
