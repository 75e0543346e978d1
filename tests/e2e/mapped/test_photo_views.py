"""Photo views of the mapped stack's Gaussian splat through REST (conftest.py runs the splatter):
the robot's own view, a view from a point toward another, the splat as a .ply that Open3D reads
back whole, and bad input answered with a sentence: not a point, no direction, too far (a robot without a
splatter: tests/unit/test_gateway_routes.py)."""

import cv2
import numpy as np
import open3d as o3d
import pytest

from liftnav.images import decode_rgb
from liftnav_tools.datasets import open_dataset
from services.splatter.losses import psnr_db
from tests.e2e.mapped.conftest import ROBOT, VIEWER, wait_for_the_splat
from tests.e2e.mapped.test_rest_contract import call
from tests.stack_fixture import statuses

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack


@pytest.fixture
def splat(mapped):
    wait_for_the_splat(mapped.stack)
    return mapped.stack


def test_the_view_from_a_pose_of_the_stream_resembles_its_frame(splat, demo_dataset):
    frame = open_dataset(demo_dataset)[40]
    eye = frame.world_from_camera[:3, 3]
    ahead = eye + frame.world_from_camera[:3, 2]
    reply = call(splat, "GET", f"/v1/robots/{ROBOT}/view.png", VIEWER, params={
        "position": ",".join(map(str, eye)), "look_at": ",".join(map(str, ahead)), "width": 320, "height": 240,
    })  # fmt: skip
    assert reply.status_code == 200, reply.text
    assert reply.headers["content-type"] == "image/png" and int(reply.headers["x-gaussians"]) > 1000
    view = cv2.cvtColor(cv2.imdecode(np.frombuffer(reply.content, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    import torch

    def image(rgb):
        return torch.tensor(rgb, dtype=torch.float32) / 255

    # the demo's camera path has no roll: looking along the frame's own z is the frame's camera
    assert view.shape == (240, 320, 3)
    assert psnr_db(image(view), image(decode_rgb(frame.color))) > 18.0


def test_the_default_view_is_the_robots_camera_and_the_splat_comes_as_a_3dgs_ply(splat, tmp_path):
    reply = call(splat, "GET", f"/v1/robots/{ROBOT}/view.png", VIEWER, params={"width": 160, "height": 120})
    assert reply.status_code == 200, reply.text
    assert cv2.imdecode(np.frombuffer(reply.content, np.uint8), cv2.IMREAD_COLOR).shape == (120, 160, 3)
    ply = call(splat, "GET", f"/v1/robots/{ROBOT}/splat.ply", VIEWER)
    assert ply.status_code == 200 and ply.headers["content-disposition"].endswith('"splat-robot1.ply"')
    assert ply.content.startswith(b"ply\nformat binary_little_endian 1.0\n")
    path = tmp_path / "splat.ply"
    path.write_bytes(ply.content)
    cloud = o3d.t.io.read_point_cloud(str(path))
    count = statuses(splat.session)["splatter"]["gaussians"]
    assert len(cloud.point.positions) == count  # the refinement is off: the splat stands still
    for name in ("f_dc", "opacity", "scale", "rot"):
        assert name in cloud.point


@pytest.mark.parametrize(
    ("params", "sentence"),
    [
        ({"position": "1,2"}, "is not a point: give x,y,z in metres"),
        ({"position": "1,2,nan"}, "is not a point"),
        ({"position": "1,1,1", "look_at": "1,1,1"}, "the same point: the view has no direction"),
        ({"position": "1e9,0,0"}, "from the world's origin"),
    ],
)
def test_a_view_that_cannot_be_asked_is_a_422_with_a_sentence(splat, params, sentence):
    reply = call(splat, "GET", f"/v1/robots/{ROBOT}/view.png", VIEWER, params=params)
    assert reply.status_code == 422 and sentence in reply.json()["detail"], reply.text
