"""The dashboard in a real headless Chromium (Debian's chromium and chromium-driver, installed by
scripts/bootstrap.sh when run as root): the page loads against a running stack, lists the robot,
its objects and the services, shows the robot's camera live, a map with a scale bar, axes, a
legend and the robot's trail that zooms and pans, a typed "go to the tv" is planning while the
planner is held up, then draws a trajectory and shows the view at the goal, is executing and
arrived as the robot (the test) flies it and says so, the goals list gives each goal's details
and a cancel button, an object's "go" sends the robot there, a goal into a wall is failed with
its sentence, a class not seen yet is explored for, the events list says so, a click on the map
shows the photo view from there; nothing is cut off from 1280 px wide down to 1024 px. A
screenshot per state in out/."""

import signal
import threading
import time
from pathlib import Path

import pytest

from liftnav_tools.datasets import open_dataset
from tests.browser import chromium_driver
from tests.e2e.mapped.conftest import ROBOT, VIEWER, wait_for_the_splat
from tests.stack_fixture import until

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack
SCREENSHOTS = Path("out")
WIDTHS_PX = (1280, 1024)  # a laptop's, down to a tablet's


def shown_share(driver, image_id: str) -> float:
    """The share of an <img>'s pixels that show something (not the splat's black background), read
    back through a canvas in the page; 0 until a picture has loaded. It reads the picture shown, not
    `complete`: the camera asks for its next frame all the time, and while one loads `complete` is
    false though the last frame is still on screen."""
    return driver.execute_script(
        """const image = document.getElementById(arguments[0]);
        if (!image.naturalWidth) return 0;
        const canvas = document.createElement("canvas");
        canvas.width = image.naturalWidth; canvas.height = image.naturalHeight;
        const context = canvas.getContext("2d");
        context.drawImage(image, 0, 0);
        const pixels = context.getImageData(0, 0, canvas.width, canvas.height).data;
        let shown = 0;
        for (let i = 0; i < pixels.length; i += 4) shown += pixels[i] + pixels[i + 1] + pixels[i + 2] > 30;
        return shown / (pixels.length / 4);""",
        image_id,
    )


def click(driver, selector: str) -> None:
    """Clicks the element, found again if the page redrew it between finding and clicking (the goals
    and objects lists are redrawn on every goal record and registry the page gets)."""
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, 10, ignored_exceptions=(StaleElementReferenceException,)).until(
        lambda d: d.find_element(By.CSS_SELECTOR, selector).click() is None
    )


def screenshot(driver, name: str) -> None:
    path = SCREENSHOTS / f"dashboard-{name}.png"
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    assert driver.save_screenshot(str(path)) and path.stat().st_size > 20_000, path


def cut_off(driver) -> list[str]:
    """The page's parts whose content is wider than their box (clipped or scrolled sideways)."""
    return driver.execute_script(
        """const parts = [document.documentElement,
                       ...document.querySelectorAll("aside, main, section, table, #map-box")];
        return parts.filter((e) => e.scrollWidth > e.clientWidth + 1).map((e) => e.id || e.tagName);"""
    )


def stand_at(stack, frame) -> int:
    """The robot's camera frame and pose, as a robot streams them, stamped now; the stamp."""
    from liftnav import keys
    from liftnav.messages import RobotPose
    from liftnav_tools.play import frame_message

    stamp_ns = time.time_ns()
    stack.session.put(keys.rgbd(ROBOT), frame_message(frame, ROBOT, stamp_ns).encode())
    pose = RobotPose(robot_id=ROBOT, stamp_ns=stamp_ns, world_from_base=frame.world_from_camera.tolist())
    stack.session.put(keys.pose(ROBOT), pose.encode())
    return stamp_ns


def stream_frames(stack, dataset, stop) -> None:
    """The robot's camera and pose, as a robot streams them: the last 20 frames of the stream it
    mapped, at their poses, round and round; each round ends on the last one, where the robot
    stood before (the folder's other tests plan from there), and once stopped the round ends."""
    i = 0
    while not (i % 20 == 0 and stop.is_set()):
        stand_at(stack, dataset[len(dataset) - 20 + i % 20])
        i += 1
        time.sleep(0.25)


def fly(stack, goal: dict, rotation, shares: tuple[float, float], *, rate_hz: float = 10.0) -> None:
    """What a robot that flies its goal's trajectory publishes (this test is that robot here): its
    pose along the trajectory and goal/progress `executing`, over these shares of the trajectory's
    length (from, to); at its end (1.0) it reports `arrived`, at rest."""
    import numpy as np

    from liftnav import keys
    from liftnav.messages import GoalProgress, RobotPose

    points = np.asarray(goal["trajectory"]["points"])
    times_s = np.asarray(goal["trajectory"]["times_s"])
    along_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    for share in np.linspace(*shares, 8):
        at_m = share * along_m[-1]
        position = np.array([np.interp(at_m, along_m, points[:, k]) for k in range(3)])
        stamp_ns, world_from_base = time.time_ns(), np.eye(4)
        world_from_base[:3, :3], world_from_base[:3, 3] = rotation, position
        pose = RobotPose(robot_id=ROBOT, stamp_ns=stamp_ns, world_from_base=world_from_base.tolist())
        stack.session.put(keys.pose(ROBOT), pose.encode())
        arrived = share >= 1.0
        progress = GoalProgress(
            robot_id=ROBOT, goal_id=goal["goal_id"], stamp_ns=stamp_ns, state="arrived" if arrived else "executing",
            distance_remaining_m=along_m[-1] - at_m, eta_s=times_s[-1] - np.interp(at_m, along_m, times_s),
            position_world_m=position.tolist(),
        )  # fmt: skip
        stack.session.put(keys.goal_progress(ROBOT), progress.encode())
        time.sleep(1.0 / rate_hz)


def test_dashboard_shows_the_fleet_and_draws_a_goal_typed_by_a_user(mapped, demo_dataset):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec
    from selenium.webdriver.support.ui import WebDriverWait

    stack = mapped.stack
    driver = chromium_driver()
    stop_streaming = threading.Event()
    dataset = open_dataset(demo_dataset)
    streamer = threading.Thread(target=stream_frames, args=(stack, dataset, stop_streaming))
    streamer.start()
    try:
        driver.get(f"{stack.base_url}/")  # no token: the page says how to open it
        wait = WebDriverWait(driver, 30)
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "?token="))
        # The read-only link: the fleet, its map and services, and a goal refused with a sentence.
        driver.get(f"{stack.base_url}/?token={VIEWER}")
        wait = WebDriverWait(driver, 30)
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-map-version")) > 0)
        wait.until(ec.text_to_be_present_in_element((By.ID, "map-note"), "slice at"))  # the robot's height
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#services tbody tr")) >= 5)
        # The map's key, the robot's camera live, the objects listed.
        canvas = driver.find_element(By.ID, "map")
        assert canvas.get_attribute("data-legend").startswith("unknown,free,occupied,object,robot")
        assert float(canvas.get_attribute("data-scale-bar-m")) > 0
        first = wait.until(lambda d: d.find_element(By.ID, "camera").get_attribute("data-frame-id"))
        wait.until(lambda d: d.find_element(By.ID, "camera").get_attribute("data-frame-id") not in ("", first))  # live
        wait.until(lambda d: shown_share(d, "camera") > 0.8)
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#objects li[data-object-id]")) >= 3)
        wait.until(lambda d: int(canvas.get_attribute("data-trail")) >= 2)  # the robot's poses since the page opened
        screenshot(driver, "idle")
        stop_streaming.set()  # the robot stands still from here: the navigator would see it fly the goals below
        streamer.join()
        # A height outside the map: a sentence, never a blank map.
        height = driver.find_element(By.ID, "slice-height")
        height.send_keys("50")
        height.send_keys("\t")  # the change event
        wait.until(ec.text_to_be_present_in_element((By.ID, "map-note"), "is outside the map, which spans"))
        height.clear()
        height.send_keys("\t")
        wait.until(ec.text_to_be_present_in_element((By.ID, "map-note"), "slice at"))
        driver.find_element(By.ID, "goal-query").send_keys("go to the tv")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "read-only"))
        assert "token" not in driver.current_url  # out of the address bar and the history
        # The operator's link plans.
        driver.get(f"{stack.base_url}/?token={stack.token}")
        wait.until(ec.presence_of_element_located((By.CSS_SELECTOR, f'.robot[data-robot-id="{ROBOT}"]')))
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-map-version")) > 0)
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#services tbody tr")) >= 5)
        box = driver.find_element(By.ID, "goal-query")
        # Planning: the planner held up (stopped, as a busy machine holds it), the goal waits for its plan.
        planner = stack.processes["planner"]
        planner.send_signal(signal.SIGSTOP)
        try:
            box.send_keys("go to the tv")
            driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
            wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "planning")
            wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, '#goals li[data-status="planning"]'))
            screenshot(driver, "planning")
        finally:
            planner.send_signal(signal.SIGCONT)
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-trajectories")) >= 1)
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "tv"))
        assert "ms" in driver.find_element(By.ID, "status").text
        assert "handed_over" in driver.find_element(By.ID, "goals").text
        screenshot(driver, "handed-over")
        # Executing, then arrived: the robot (this test) flies the trajectory and reports its progress.
        goals = stack.client().get(f"/v1/robots/{ROBOT}/goals").json()
        goal = next(g for g in goals if g["status"] == "handed_over")
        last = dataset[len(dataset) - 1]  # where the robot stood
        fly(stack, goal, last.world_from_camera[:3, :3], (0.0, 0.5))
        wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "executing")
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "m and"))  # distance and time left
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-flown") or 0) >= 3)
        screenshot(driver, "executing")
        fly(stack, goal, last.world_from_camera[:3, :3], (0.5, 1.0))
        wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "arrived")
        wait.until(ec.text_to_be_present_in_element((By.ID, "events"), "tv arrived"))
        screenshot(driver, "arrived")
        # The goals list: the goal's details.
        arrived = f'#goals li[data-goal-id="{goal["goal_id"]}"]'
        click(driver, f"{arrived} summary")
        wait.until(lambda d: "trajectory" in d.find_element(By.CSS_SELECTOR, arrived).text)
        details = driver.find_element(By.CSS_SELECTOR, arrived).text
        assert " m, " in details and "planner" in details and "created" in details, details
        # The robot back where it stood (the folder's other tests plan from there), and cancel.
        stamp_ns = stand_at(stack, last)
        through = lambda: stack.client().get(f"/v1/robots/{ROBOT}").json()["map_frames_through_stamp_ns"] or 0  # noqa: E731
        until(lambda: through() >= stamp_ns, 30, "the map fused from where the robot stands again")
        box.clear()
        box.send_keys("go to the tv")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
        handed_over = '#goals li[data-status="handed_over"]'
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, f"{handed_over} button.cancel"))
        click(driver, f"{handed_over} summary")
        click(driver, f"{handed_over} button.cancel")
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, '#goals li[data-status="canceled"]'))
        wait.until(ec.text_to_be_present_in_element((By.ID, "events"), "canceled"))
        # A goal at the tv's centre: failed, with its sentence, on the page and in the events.
        tv = next(o for o in stack.client().get(f"/v1/robots/{ROBOT}/objects").json() if o["label"] == "tv")
        box.clear()
        box.send_keys(", ".join(f"{v:.2f}" for v in tv["centroid"]))
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
        wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "failed")
        assert driver.find_element(By.ID, "status").text.startswith("failed: ")  # its reason, then its sentence
        wait.until(ec.text_to_be_present_in_element((By.ID, "events"), "failed"))
        screenshot(driver, "failed")
        # A class not seen yet: explored for.
        box.clear()
        box.send_keys("go to the toilet")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
        wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "exploring")
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-frontiers") or 0) > 0)
        screenshot(driver, "exploring")
        # The objects list: searched, and "go" sends the robot to the one chosen.
        search = driver.find_element(By.ID, "object-search")
        search.send_keys("couch")
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#objects li[data-object-id]"))
        listed = driver.find_elements(By.CSS_SELECTOR, "#objects li[data-object-id]")
        assert all("couch" in item.text for item in listed)
        click(driver, "#objects li[data-object-id] button.go")
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "couch"))
        wait.until(lambda d: d.find_element(By.ID, "status").get_attribute("data-goal-status") == "handed_over")
        search.clear()
        # The goal card: the view from the goal toward the tv, from the robot's splat.
        wait_for_the_splat(stack)
        box.clear()
        box.send_keys("go to the tv")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()  # again, the splat now whole
        wait.until(ec.text_to_be_present_in_element((By.ID, "goal-view-note"), "looking at tv:"))  # not the couch's
        assert int(driver.find_element(By.ID, "goal-view").get_attribute("data-gaussians")) > 10_000
        wait.until(lambda d: shown_share(d, "goal-view") > 0.8)
        # A click on the map: the photo view from there.
        canvas = driver.find_element(By.ID, "map")
        ActionChains(driver).move_to_element(canvas).click().perform()  # the map's centre: inside the room
        wait.until(lambda d: int(d.find_element(By.ID, "view").get_attribute("data-gaussians")) > 10_000)
        assert "Gaussians" in driver.find_element(By.ID, "view-note").text
        wait.until(lambda d: shown_share(d, "view") > 0.8)
        # The map zooms and pans; its scale bar follows.
        bar_m = float(canvas.get_attribute("data-scale-bar-m"))
        driver.find_element(By.ID, "zoom-in").click()
        driver.find_element(By.ID, "zoom-in").click()
        assert float(canvas.get_attribute("data-scale-bar-m")) < bar_m
        ActionChains(driver).click_and_hold(canvas).move_by_offset(-80, 40).release().perform()  # a pan, no view
        driver.find_element(By.ID, "zoom-fit").click()
        assert float(canvas.get_attribute("data-scale-bar-m")) == bar_m
        for width_px in WIDTHS_PX:  # nothing cut off
            driver.set_window_size(width_px, 900)
            until(lambda: not cut_off(driver), 10, f"nothing cut off at {width_px} px (cut off: {cut_off(driver)})")
            screenshot(driver, f"idle-{width_px}px")
    finally:
        stop_streaming.set()
        streamer.join()
        driver.quit()
    stack.check_alive()
