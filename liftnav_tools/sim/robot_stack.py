"""A simulated robot with the whole stack around it, in one call (the mission tests and `liftnav
bench mission`): the services as processes on the bus (LocalStack), the robot flying in a thread
of this process on the stack's own session, so its world can be edited and its ground-truth
monitor read directly. `liftnav up --sim-robot` runs the same robot for users."""

import contextlib
import threading
from pathlib import Path

from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
from liftnav_tools.sim.world import World
from liftnav_tools.stack import LocalStack


@contextlib.contextmanager
def sim_robot_stack(
    world: World,
    *,
    log_dir: Path,
    http_port: int,
    token: str,
    settings: SimRobotSettings | None = None,
    service_env: dict[str, dict[str, str]] | None = None,
):
    """Yields (the started stack, the flying SimRobot); stops both after the block. service_env:
    settings of the services' own (by service name), over the world's."""
    settings = settings or SimRobotSettings()
    env = world_service_env(world)
    for service, extra in (service_env or {}).items():
        env[service] = env.get(service, {}) | extra
    stack = LocalStack(
        robot_id=settings.robot_id, http_port=http_port, log_dir=Path(log_dir), service_env=env, token=token,
    )  # fmt: skip
    stop = threading.Event()
    stack.start()
    try:
        robot = SimRobot(world, settings)
        thread = threading.Thread(target=robot.run, args=(stack.session, stop), daemon=True, name="sim-robot")
        thread.start()
        try:
            yield stack, robot
        finally:
            stop.set()
            thread.join(timeout=5)
    finally:
        stack.stop()
        for name in stack.processes:  # pytest shows them when a test fails
            print(f"----- {name} log -----\n{stack.log_tail(name, lines=60)}")
