"""Every node executable started bare (``ros2 run <pkg> <exe>``: no parameters, wall time)
runs on its defaults and publishes; the player, which needs a bag, says so in one line.

The bare nodes run together in one ROS domain, so the bare range_sensor pairs the bare
target_sim's and robot_sim's truths (both on the grid k * 0.1 s of wall time) and publishes
detections. Each process runs in the test's own folder: the bare recorder writes its bag there.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from support import find_executable, ros_env

from los_interfaces_py import topics
from los_interfaces_py.bag import store

DEADLINE = 60.0  # [wall s] for every node's first publications (a loaded machine)
#: executable -> what it publishes bare: (topic, message type) or the name of its status on
#: /diagnostics; the recorder's output is its bag.
BARE = {
    "sim_clock": ("/clock", Clock),
    "target_sim": ("/" + topics.TARGET_TRUTH.name, Odometry),
    "robot_sim": ("/" + topics.ROBOT_TRUTH.name, Odometry),
    "range_sensor": ("/range_sensor/detections", PointCloud2),
    "observer": "observer",
    "command_link": "command_link",
    "recorder": None,
}


class Bare:
    """One executable started with no arguments at all, in ``cwd``, in its own session."""

    def __init__(self, exe: str, domain_id: int, cwd: Path):
        path = find_executable(exe)
        assert path, f"{exe} is not installed: run make install"
        self.exe = exe
        self.proc = subprocess.Popen(
            [path],
            cwd=cwd,
            env=ros_env(domain_id),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )

    def stop(self, timeout: float = 20.0) -> tuple[int, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            _, err = self.proc.communicate()
        return self.proc.returncode, err


@pytest.fixture
def bare(domain_id, tmp_path):
    started: list[Bare] = []

    def start(exe: str) -> Bare:
        started.append(Bare(exe, domain_id, tmp_path))
        return started[-1]

    yield start
    for process in reversed(started):
        process.stop()


# On wall time, its bag's content depends on discovery timing (the recorder matched and took
# the target's truths before it stopped): beside another graph's load the bag once held none.
@pytest.mark.serial
def test_every_node_started_bare_publishes_on_its_defaults(bare, probe, tmp_path):
    heard: dict[str, int] = {exe: 0 for exe in BARE}
    qos = QoSProfile(depth=10)
    for exe, what in BARE.items():
        if isinstance(what, tuple):
            topic, cls = what
            probe.node.create_subscription(
                cls, topic, lambda m, e=exe: heard.__setitem__(e, heard[e] + 1), qos
            )

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            for exe, what in BARE.items():
                if what == status.name:
                    heard[exe] += 1

    probe.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diagnostics, qos)
    processes = {exe: bare(exe) for exe in BARE}
    published = [exe for exe in BARE if BARE[exe] is not None]

    def all_heard() -> bool:
        exited = [exe for exe, p in processes.items() if p.proc.poll() is not None]
        assert not exited, f"exited at once: {[(e, processes[e].stop()) for e in exited]}"
        return all(heard[exe] >= 2 for exe in published)

    started = time.monotonic()
    probe.wait_for(all_heard, DEADLINE, f"every bare node to publish (heard so far: {heard})")
    print(f"\nbare nodes publishing after {time.monotonic() - started:.1f} s: {heard}")
    # The recorder subscribes to a topic once it has discovered it: wait until it reads the
    # target's truths (the probe, the range_sensor and the recorder), then for a few more.
    truth = "/" + topics.TARGET_TRUTH.name
    probe.wait_for(
        lambda: probe.node.count_subscribers(truth) >= 3,
        DEADLINE,
        "the recorder's subscription to the target's truths",
    )
    seen = heard["target_sim"]
    probe.wait_for(
        lambda: heard["target_sim"] >= seen + 3, DEADLINE, "truths after the recorder subscribed"
    )
    for exe, process in reversed(processes.items()):
        code, err = process.stop()
        assert code == 0 and "Traceback" not in err, (exe, err[-3000:])
        assert "not parameters of this node" not in err, (exe, err)
    (bag,) = [path for path in tmp_path.iterdir() if path.name.startswith("rosbag2_")]
    counts = {t.name: t.count for t in store.info(bag).topics}
    assert counts.get("/" + topics.TARGET_TRUTH.name, 0) > 0, counts


def test_the_player_started_bare_asks_for_its_bag_in_one_line(domain_id, tmp_path):
    player = Bare("player", domain_id, tmp_path)
    player.proc.wait(timeout=60)
    code, err = player.stop()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and lines == ["player: invalid parameter bag: must name a bag folder"], err
