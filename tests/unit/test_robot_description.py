"""One robot description (liftnav/robot_description.py): ROBOT_* for every robot, ROBOT_FLEET for
one whose body differs; the mapper, planner and simulated robot read it; a sentence where two
services disagree."""

import pytest

from liftnav.robot_description import RobotDescription, RobotFleet, disagreement
from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
from liftnav_tools.sim.worlds import build_world
from services.mapper.settings import MapperSettings
from services.planner.settings import PlannerSettings


def test_defaults_and_the_clearing_radius_follow_the_radius():
    robot = RobotDescription()
    assert (robot.radius_m, robot.body_clearing_radius_m, robot.v_max_mps, robot.a_max_mps2) == (0.1, 0.15, 1.0, 1.0)
    assert RobotDescription(radius_m=0.3).body_clearing_radius_m == pytest.approx(0.45)
    assert RobotDescription(radius_m=0.3, body_clearing_radius_m=0.0).body_clearing_radius_m == 0.0
    with pytest.raises(ValueError):
        RobotDescription(radius_m=0.0)


def test_every_service_reads_robot_env_and_fleet_overrides(monkeypatch):
    monkeypatch.setenv("ROBOT_RADIUS_M", "0.2")
    monkeypatch.setenv("ROBOT_V_MAX_MPS", "0.5")
    monkeypatch.setenv("ROBOT_FLEET", '{"drone2": {"radius_m": 0.3, "a_max_mps2": 2.0}}')
    planner, mapper = PlannerSettings().robot, MapperSettings(robot_id="drone2").robot_description()
    assert planner.description_for("robot1") == RobotDescription(radius_m=0.2, v_max_mps=0.5)
    drone2 = planner.description_for("drone2")
    assert (drone2.radius_m, drone2.body_clearing_radius_m) == (0.3, 0.45)
    assert (drone2.v_max_mps, drone2.a_max_mps2) == (0.5, 2.0)
    assert mapper == drone2
    robot = SimRobot(build_world("demo"), SimRobotSettings(robot=RobotFleet().description_for("robot1")))
    assert robot.body.limits.v_max_mps == 0.5 and robot.monitor.radius_m == 0.2


@pytest.mark.parametrize(
    ("fleet", "says"),
    [("not json", "ROBOT_FLEET is not JSON"), ('["robot2"]', "must map robot ids to fields"),
     ('{"robot2": {"radius_m": -1}}', "radius_m")],
)  # fmt: skip
def test_a_bad_fleet_fails_at_start_with_a_sentence(monkeypatch, fleet, says):
    monkeypatch.setenv("ROBOT_FLEET", fleet)
    with pytest.raises(ValueError, match=says):
        RobotFleet()


def test_two_services_that_disagree_are_named_field_by_field():
    planner, mapper = RobotDescription().model_dump(), RobotDescription(radius_m=0.2).model_dump()
    assert disagreement("robot1", {"planner": planner, "mapper": planner}) is None
    said = disagreement("robot1", {"planner": planner, "mapper": mapper})
    assert said.startswith("the services describe robot robot1 differently (body_clearing_radius_m: mapper 0.3, "
                           "planner 0.15; radius_m: mapper 0.2, planner 0.1)")  # fmt: skip
