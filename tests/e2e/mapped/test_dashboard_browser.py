"""The dashboard in a real headless Chromium (Debian's chromium and chromium-driver, installed by
scripts/bootstrap.sh when run as root): the page loads against a running stack, lists the robot
and the services, a typed "go to the tv" draws a trajectory and shows the view at the goal, a click
on the map shows the photo view from there; the screenshot is kept in out/."""

from pathlib import Path

import pytest

from tests.browser import chromium_driver
from tests.e2e.mapped.conftest import ROBOT, VIEWER, wait_for_the_splat

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack
SCREENSHOT = Path("out/dashboard.png")


def shown_share(driver, image_id: str) -> float:
    """The share of an <img>'s pixels that show something (not the splat's black background), read
    back through a canvas in the page; 0 until the picture has loaded."""
    return driver.execute_script(
        """const image = document.getElementById(arguments[0]);
        if (!image.complete || !image.naturalWidth) return 0;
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


def test_dashboard_shows_the_fleet_and_draws_a_goal_typed_by_a_user(mapped):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec
    from selenium.webdriver.support.ui import WebDriverWait

    stack = mapped.stack
    driver = chromium_driver()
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
        box.send_keys("go to the tv")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
        wait.until(lambda d: int(d.find_element(By.ID, "map").get_attribute("data-trajectories")) >= 1)
        wait.until(ec.text_to_be_present_in_element((By.ID, "status"), "tv"))
        assert "ms" in driver.find_element(By.ID, "status").text
        assert "handed_over" in driver.find_element(By.ID, "goals").text
        # The goal card: the view from the goal toward the tv, from the robot's splat.
        wait_for_the_splat(stack)
        box.clear()
        box.send_keys("go to the tv")
        driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()  # again, the splat now whole
        wait.until(lambda d: int(d.find_element(By.ID, "goal-view").get_attribute("data-gaussians")) > 10_000)
        wait.until(lambda d: shown_share(d, "goal-view") > 0.8)
        assert "looking at tv" in driver.find_element(By.ID, "goal-view-note").text
        # A click on the map: the photo view from there.
        canvas = driver.find_element(By.ID, "map")
        ActionChains(driver).move_to_element(canvas).click().perform()  # the map's centre: inside the room
        wait.until(lambda d: int(d.find_element(By.ID, "view").get_attribute("data-gaussians")) > 10_000)
        assert "Gaussians" in driver.find_element(By.ID, "view-note").text
        wait.until(lambda d: shown_share(d, "view") > 0.8)
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        assert driver.save_screenshot(str(SCREENSHOT))
        assert SCREENSHOT.stat().st_size > 20_000
    finally:
        driver.quit()
    stack.check_alive()
