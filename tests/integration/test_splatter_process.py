"""The splatter as a process on the bus: it builds a splat from the demo world's frames, renders it
from a pose it was given a frame at (the render resembles that frame), saves the standard .ply,
reloads it at its next start, answers a malformed request with a sentence, and drops a frame
whose images do not decode (counted) without dying."""

import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.images import decode_rgb
from liftnav.messages import SplatRenderRequest, SplatView
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from services.splatter.losses import psnr_db
from services.splatter.ply import load_ply
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def ask(session, key: str, payload: bytes):
    for reply in session.get(key, payload=payload, timeout=20):
        return reply
    raise AssertionError(f"nothing answered {key}")


def test_the_splatter_builds_renders_saves_and_resumes_a_splat(tmp_path, demo_dataset):
    import torch

    dataset = open_dataset(demo_dataset, up_axis="z")
    # no refinement while idle, one thread: the test's steps are countable, and a parallel test run
    # keeps its other core; not niced: with no mapper beside it here, +10 only yields to the other
    # test worker's stack (its second keyframe took more than 30 s so)
    env = {"splatter": {"SPLATTER_DOWNSCALE": "4", "SPLATTER_ITERATIONS_PER_KEYFRAME": "20",
                        "SPLATTER_REFINE_WHILE_IDLE": "false", "SPLATTER_TORCH_THREADS": "1",
                        "SPLATTER_NICE": "0"}}  # fmt: skip
    state = tmp_path / "state"
    with running_stack(tmp_path / "first", ("splatter",), robot_id=ROBOT, service_env=env, state_dir=state) as stack:
        session = stack.session
        until(lambda: "splatter" in statuses(session), 20, "the splatter's status")
        empty = ask(session, keys.splat_render(ROBOT), SplatRenderRequest(
            robot_id=ROBOT, world_from_camera=dataset[0].world_from_camera.tolist(), intrinsics=dataset[0].intrinsics,
        ).encode())  # fmt: skip
        assert empty.err is not None and "the splat is empty" in empty.err.payload.to_string()
        for count, i in enumerate(range(0, 12, 4), start=1):  # the orbit's first second: 3 views 24 deg apart
            session.put(keys.rgbd(ROBOT), frame_message(dataset[i], ROBOT, time.time_ns()).encode())
            until(lambda n=count: statuses(session)["splatter"]["keyframes"] >= n, 30, f"frame {i} a keyframe")
        until(lambda: statuses(session)["splatter"]["iterations"] == 60, 90, "20 optimisation steps per keyframe")
        status = statuses(session)["splatter"]
        assert status["backend"] == "numba" and status["device"] == "cpu" and status["keyframes"] == 3
        request = SplatRenderRequest(robot_id=ROBOT, world_from_camera=dataset[4].world_from_camera.tolist(),
                                     intrinsics=dataset[4].intrinsics)  # fmt: skip
        reply = ask(session, keys.splat_render(ROBOT), request.encode())
        assert reply.ok is not None, reply.err.payload.to_string()
        view = SplatView.decode(reply.ok.payload.to_bytes())
        rendered = torch.tensor(decode_rgb(view.color_png), dtype=torch.float32) / 255
        truth = torch.tensor(decode_rgb(dataset[4].color), dtype=torch.float32) / 255
        assert rendered.shape == truth.shape == (240, 320, 3)
        assert psnr_db(rendered, truth) > 20.0  # a frame it was trained on, at full size
        bad = ask(session, keys.splat_render(ROBOT), b"not a request")
        assert bad.err is not None and "not a SplatRenderRequest" in bad.err.payload.to_string()
        # a well-formed message whose colour image does not decode, from a new pose: logged, counted, dropped
        broken = frame_message(dataset[60], ROBOT, time.time_ns()).model_copy(update={"color": b"not a jpeg"})
        session.put(keys.rgbd(ROBOT), broken.encode())
        until(lambda: statuses(session)["splatter"]["bus"]["dropped"].get(keys.rgbd(ROBOT)) == 1, 30, "the drop")
        assert statuses(session)["splatter"]["keyframes"] == 3  # and the splat went on
        saved = ask(session, keys.splat_snapshot(ROBOT), b"")
        assert saved.ok is not None, saved.err.payload.to_string()
        path = saved.ok.payload.to_string()
        assert len(load_ply(path)) == statuses(session)["splatter"]["gaussians"] == view.gaussians
    with running_stack(tmp_path / "second", ("splatter",), robot_id=ROBOT, service_env=env, state_dir=state) as stack:
        until(lambda: "splatter" in statuses(stack.session), 20, "the splatter's status after a restart")
        assert statuses(stack.session)["splatter"]["gaussians"] == view.gaussians  # resumed from the .ply
        again = ask(stack.session, keys.splat_render(ROBOT), request.encode())
        assert again.ok is not None
        again_rgb = torch.tensor(
            decode_rgb(SplatView.decode(again.ok.payload.to_bytes()).color_png), dtype=torch.float32
        )
        assert psnr_db(again_rgb / 255, rendered) > 40  # the same splat (the .ply is float32)
    assert np.isfinite(view.render_ms)


def test_on_a_cpu_keyframes_wait_for_a_pause_in_the_stream_and_none_is_dropped(tmp_path, demo_dataset):
    """SPLATTER_CPU_SHARE_WHILE_STREAMING=0 (the default): while frames arrive the splatter works
    only when its keyframe queue has one free slot left, so the mapper beside it keeps the cores
    and a keyframe arriving during a step still finds room; when the stream pauses, every waiting
    keyframe is taken in."""
    dataset = open_dataset(demo_dataset, up_axis="z")
    env = {"splatter": {"SPLATTER_DOWNSCALE": "4", "SPLATTER_ITERATIONS_PER_KEYFRAME": "1",
                        "SPLATTER_KEYFRAME_QUEUE": "8", "SPLATTER_REFINE_WHILE_IDLE": "false",
                        "SPLATTER_TORCH_THREADS": "1", "SPLATTER_NICE": "0"}}  # fmt: skip (not niced: as above)
    with running_stack(tmp_path, ("splatter",), robot_id=ROBOT, service_env=env) as stack:
        session = stack.session
        until(lambda: "splatter" in statuses(session), 20, "the splatter's status")
        session.put(keys.rgbd(ROBOT), frame_message(dataset[0], ROBOT, time.time_ns()).encode())
        until(lambda: statuses(session)["splatter"]["keyframes"] == 1, 30, "a first keyframe (torch warms up)")
        for i in range(4, 36, 4):  # 8 views 24 deg apart, every one a keyframe, at 10 Hz
            session.put(keys.rgbd(ROBOT), frame_message(dataset[i], ROBOT, time.time_ns()).encode())
            time.sleep(0.1)
        during = statuses(session)["splatter"]
        # 8 places: it takes keyframes in only at the burst's end (one place left), so however slowly
        # it steps beside the rest of the test run, none is dropped
        assert during["streaming"] and during["keyframes_waiting"] >= 6 and during["keyframes"] <= 3, during
        until(lambda: statuses(session)["splatter"]["iterations"] == 9, 30, "every keyframe, once the stream paused")
        after = statuses(session)["splatter"]
        assert after["keyframes"] == 9 and after["keyframes_waiting"] == 0 and after["keyframes_dropped"] == 0
