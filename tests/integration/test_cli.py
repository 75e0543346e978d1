"""The `liftnav` command as a user runs it: world export, play into a running detector."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.messages import Detections
from tests.stack_fixture import Collector, running_stack, until

pytestmark = pytest.mark.integration


def liftnav(*args, timeout_s=120):
    return subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", *args], capture_output=True, text=True, timeout=timeout_s
    )


def test_world_export_writes_dataset_and_ground_truth(tmp_path):
    result = liftnav(
        "world", "export", "demo", str(tmp_path / "demo"), "--frames", "4", "--width", "64", "--height", "48"
    )
    assert result.returncode == 0, result.stderr
    objects = json.loads((tmp_path / "demo" / "objects.json").read_text())
    assert {o["label"] for o in objects} >= {"tv", "couch", "chair", "dining table", "potted plant"}
    assert len((tmp_path / "demo" / "traj.txt").read_text().splitlines()) == 4
    assert (tmp_path / "demo" / "mesh.ply").stat().st_size > 1000


def test_unknown_world_is_a_clear_error(tmp_path):
    result = liftnav("world", "export", "atlantis", str(tmp_path / "x"))
    assert (
        result.returncode == 1
        and "built-in worlds: " in result.stderr
        and "demo" in result.stderr
        and "procedural:SEED" in result.stderr
    )


def test_play_reads_the_intrinsics_and_depth_scale_it_is_given(tmp_path, demo_dataset):
    """--intrinsics and --depth-scale reach the reader; a file it cannot read is one sentence."""
    broken = tmp_path / "broken.json"
    broken.write_text('{"fx": 1}')
    result = liftnav("play", str(demo_dataset), "--intrinsics", str(broken), "--wait-for-subscriber-s", "0")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"{broken} holds no camera intrinsics LiftNav reads" in result.stderr
    assert liftnav("play", str(demo_dataset), "--depth-scale", "-3").returncode == 2  # argparse: not positive


def test_play_publishes_every_frame(tmp_path, demo_dataset):
    subset = tmp_path / "subset"
    assert liftnav("world", "export", "demo", str(subset), "--frames", "8").returncode == 0
    with running_stack(tmp_path, ("detector",)) as stack:
        collected = Collector()
        subscription = subscribe(stack.session, keys.detections("robot7"), Detections, collected, BusCounters())
        result = liftnav(
            "play",
            str(subset),
            "--robot",
            "robot7",
            "--rate-hz",
            "20",
            "--connect",
            stack.endpoint("control"),
            stack.endpoint("detector"),
        )
        assert result.returncode == 0, result.stderr
        received = collected.wait_for(8, timeout_s=10)
        subscription.undeclare()
    assert sorted(m.frame_id for m in received) == list(range(8))


def test_ctrl_c_stops_play_with_a_sentence_not_a_traceback(tmp_path, demo_dataset):
    import signal
    import time

    log = tmp_path / "play.err"
    with open(log, "w") as stderr:
        process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "liftnav_tools.cli",
                "play",
                str(demo_dataset),
                "--rate-hz",
                "5",
                "--loops",
                "10",
                "--wait-for-subscriber-s",
                "0",
            ],  # nothing subscribes here: start at once
            stdout=subprocess.DEVNULL,
            stderr=stderr,
        )
        try:
            deadline = time.monotonic() + 60
            while "playing to" not in log.read_text() and time.monotonic() < deadline:  # frames are flowing
                time.sleep(0.1)
            process.send_signal(signal.SIGINT)
            assert process.wait(timeout=30) == 130
        finally:
            if process.poll() is None:
                process.kill()
    text = log.read_text()
    assert "stopped by Ctrl-C after" in text and "Traceback" not in text, text[-2000:]


def test_a_robot_that_reconnects_leaves_no_shared_memory_behind(tmp_path, demo_dataset):
    """Zenoh keeps a departed sender's shared-memory segments mapped in every receiver
    (eclipse-zenoh/zenoh#2787): LiftNav's sessions send without shared memory, so five runs of
    `liftnav play` leave the detector with the open files it had after the first, and no segment.
    A departed session's links close a moment after it exits: each count is read once they have
    (at most the first's again), and a leak would never get there."""
    import os

    import psutil

    subset = tmp_path / "subset"
    assert liftnav("world", "export", "demo", str(subset), "--frames", "6").returncode == 0

    def held(pid: int) -> tuple[int, int]:
        process = psutil.Process(pid)
        segments = {m.path for m in process.memory_maps(grouped=True) if m.path.startswith("/dev/shm/")}
        return len(segments), process.num_fds()

    with running_stack(tmp_path, ("detector",)) as stack:
        pid = stack.processes["detector"].pid
        counts = []
        for run in range(5):
            result = liftnav("play", str(subset), "--rate-hz", "30", "--connect", stack.endpoint("control"))
            assert result.returncode == 0, result.stderr
            if run == 0:
                counts.append(held(pid))
            else:  # the links of the run that ended closed, or the count it leaves is the failure's
                try:
                    counts.append(until(lambda: (now := held(pid)) <= counts[0] and now, 10, "the links closed"))
                except AssertionError:
                    counts.append(held(pid))
        stack.check_alive()
    assert all(segments == 0 and files <= counts[0][1] for segments, files in counts[1:]), counts
    assert counts[0][0] == 0, counts  # a service that restarts leaves nothing in the others either
    assert os.path.isdir("/dev/shm")


def test_detect_checks_a_model_on_a_picture(tmp_path):
    """`liftnav detect` on a seg export made here (tests/unit/test_yolo_backend.py) and a PNG:
    the JSON is what the detector decodes, the overlay is drawn, bad input is one sentence."""
    import json

    import cv2

    from services.detector.yolo_backend import YoloDetector
    from tests.unit.test_yolo_backend import IMAGE, export

    model = export(tmp_path / "seg.onnx", seg=True)
    picture = tmp_path / "room.png"
    assert cv2.imwrite(str(picture), IMAGE)
    result = liftnav("detect", str(picture), "--model", str(model), "--labels", "tv,couch", "--json",
                     "--out", str(tmp_path / "overlay.png"))  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["classes"] == ["tv", "couch", "person"] and report["kept"] == ["tv", "couch"]
    expected = YoloDetector(model, prompt_labels=("tv", "couch")).detect(IMAGE)
    found = report["images"][0]["detections"]
    assert [(d["label"], d["score"]) for d in found] == [(e.label, round(e.score, 4)) for e in expected]
    assert [d["mask_px"] for d in found] == [int(e.mask.sum()) for e in expected]
    drawn = cv2.imread(str(tmp_path / "overlay.png"))
    assert drawn.shape == (240, 320, 3) and drawn.any()  # boxes and tinted masks on a black picture
    text = liftnav("detect", str(picture), "--model", str(model))
    assert text.returncode == 0 and "keeping every class" in text.stdout and "tv " in text.stdout
    for args, sentence in (
        ((str(tmp_path / "missing.png"), "--model", str(model)), "is not an image OpenCV can read"),
        ((str(picture), "--model", str(picture)), f"the yolo model {picture} cannot be loaded"),
        ((str(picture), "--model", str(model), "--labels", "bed"), "none of bed is a class of"),
    ):
        failed = liftnav("detect", *args)
        assert failed.returncode == 1 and sentence in failed.stderr and "Traceback" not in failed.stderr, failed.stderr


def test_bench_detector_times_both_runtimes_side_by_side(tmp_path):
    model = Path(__file__).parents[1] / "fixtures" / "yolo" / "yolov8n-seg-320.onnx"
    env_cache = {"LIFTNAV_CACHE": str(tmp_path / "cache")}
    result = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "bench", "detector", "--model", str(model), "--frames", "5",
         "--width", "160", "--height", "120", "--json"],
        capture_output=True, text=True, timeout=180, env={**os.environ, **env_cache},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout.splitlines()[-1])
    assert set(figures) == {"onnxruntime", "opencv-dnn"}
    assert figures["onnxruntime"]["engine"] == "onnxruntime-cpu" and figures["opencv-dnn"]["engine"] == "opencv-dnn"
    for row in figures.values():  # 5 frames, 3 of them warming up
        assert row["frames"] == 2 and row["ms_mean"] > 0 and row["input"].startswith("320x320")
    assert "opencv-dnn / onnxruntime" in result.stdout


def test_record_writes_what_play_streams_as_mcap(tmp_path):
    from mcap.reader import make_reader

    from liftnav_tools.stack import free_tcp_ports

    subset = tmp_path / "subset"
    assert liftnav("world", "export", "demo", str(subset), "--frames", "8").returncode == 0
    endpoint = f"tcp/127.0.0.1:{free_tcp_ports(1)[0]}"
    out = tmp_path / "session.mcap"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "liftnav_tools.cli", "record", "--robot", "robot7", "--out", str(out), "--seconds", "8",
         "--listen", endpoint],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:  # play waits for the recorder's subscription before its first frame
        played = liftnav("play", str(subset), "--robot", "robot7", "--rate-hz", "20", "--connect", endpoint)
        assert played.returncode == 0, played.stderr
        stdout, stderr = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0, stderr
    assert "8 frames" in stdout
    with open(out, "rb") as file:
        topics = [channel.topic for _, channel, _ in make_reader(file).iter_messages()]
    assert topics.count("/camera/image") == topics.count("/tf") == 8
