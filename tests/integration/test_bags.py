"""The recorder and the player as real processes: what is published ends up in a rosbag2 bag
that rosbags and the mcap reader open; SIGINT and SIGTERM finish it; after SIGKILL reindex
recovers the flushed part; record -> replay -> record keeps every message's bytes and order."""

import math
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import TwistStamped
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2
from support import find_executable, ros_env

from los_interfaces_py.bag import store
from los_interfaces_py.conversions import (
    Detection,
    command_from_twist,
    command_twist,
    detections_cloud,
    odometry,
)

REPO = Path(__file__).resolve().parents[2]
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def flushed_messages(bag: Path) -> int:
    """Complete messages in the bag's .mcap as it is on disk now (the recorder may be running)."""
    files = list(bag.glob("*.mcap"))
    count = 0
    if files:
        try:
            with open(files[0], "rb") as stream:
                for record in StreamReader(stream).records:
                    count += type(record).__name__ == "Message"
        except Exception:  # noqa: BLE001 (the file ends inside the chunk being written)
            pass
    return count


def wait_until(condition, timeout: float, what: str) -> None:
    """A deadline wait without a ROS node (for conditions on files)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def start_recorder(start_node, bag: Path, *params: str):
    return start_node(
        "recorder",
        [
            "-p",
            f"output:={bag}",
            "-p",
            "flush_period:=0.05",
            *sum((["-p", p] for p in params), []),
        ],
    )


def wait_matched(probe, publisher, what):
    probe.wait_for(
        lambda: publisher.get_subscription_count() >= 1, 20.0, f"the recorder on {what}"
    )


def test_recorder_writes_every_message_with_types_qos_and_hashes_and_picks_up_late_topics(
    tmp_path, start_node, probe
):
    bag = tmp_path / "bag"
    recorder = start_recorder(start_node, bag, "regex:=/test/.*")
    odom_pub = probe.node.create_publisher(Odometry, "/test/odom", 10)
    cloud_qos = QoSProfile(
        depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
    )
    cloud_pub = probe.node.create_publisher(PointCloud2, "/test/cloud", cloud_qos)
    wait_matched(probe, odom_pub, "/test/odom")
    wait_matched(probe, cloud_pub, "/test/cloud")
    for i in range(10):
        odom_pub.publish(odometry([float(i), 0, 1, 0], None, i * 10**8, "target"))
        cloud_pub.publish(detections_cloud(i * 10**8, [0.0, 0.0], [Detection(0, 10.0 + i, 0.5)]))
    # a topic that appears after the recorder started
    cmd_pub = probe.node.create_publisher(TwistStamped, "/test/cmd", 10)
    wait_matched(probe, cmd_pub, "/test/cmd")
    for i in range(7):
        cmd_pub.publish(command_twist(i * 10**8, heading=0.1 * i, speed=8.0))
    # best effort on loopback delivers all ten here; the condition waits for them on disk
    probe.wait_for(lambda: flushed_messages(bag) == 27, 20.0, "27 messages flushed to the bag")
    hashes = {
        t: str(probe.node.get_publishers_info_by_topic(t)[0].topic_type_hash)
        for t in ("/test/odom", "/test/cloud", "/test/cmd")
    }
    code, out, err = recorder.stop()
    assert code == 0, err

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (
        meta["version"] == 9
        and meta["storage_identifier"] == "mcap"
        and meta["message_count"] == 27
    )
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in topics.items()} == {
        "/test/odom": 10,
        "/test/cloud": 10,
        "/test/cmd": 7,
    }
    for name, entry in topics.items():
        assert entry["topic_metadata"]["type_description_hash"] == hashes[name]
        assert entry["topic_metadata"]["serialization_format"] == "cdr"
    assert (
        topics["/test/cloud"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"]
        == "best_effort"
    )
    assert (
        topics["/test/odom"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"]
        == "reliable"
    )

    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        decoded = {}
        for connection, _, raw in reader.messages():
            decoded.setdefault(connection.topic, []).append(
                reader.deserialize(raw, connection.msgtype)
            )
    assert [m.pose.pose.position.x for m in decoded["/test/odom"]] == [float(i) for i in range(10)]
    assert [m.header.stamp.nanosec for m in decoded["/test/cloud"]] == [
        i * 10**8 for i in range(10)
    ]
    # rosbags reads the command as any tool does: a world-frame velocity 8 m/s along the heading
    velocities = [
        (m.twist.linear.x, m.twist.linear.y, m.twist.angular.z) for m in decoded["/test/cmd"]
    ]
    assert velocities == [
        (8.0 * math.cos(0.1 * i), 8.0 * math.sin(0.1 * i), 0.0) for i in range(7)
    ]

    with open(bag / "bag.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.topic: c.message_encoding for c in summary.channels.values()} == {
            "/test/odom": "cdr",
            "/test/cloud": "cdr",
            "/test/cmd": "cdr",
        }
        assert sum(1 for _ in reader.iter_messages()) == 27


def test_sigterm_finishes_the_bag(tmp_path, start_node, probe):
    bag = tmp_path / "bag"
    recorder = start_recorder(start_node, bag, "topics:=['/test/odom']")
    pub = probe.node.create_publisher(Odometry, "/test/odom", 10)
    wait_matched(probe, pub, "/test/odom")
    for i in range(5):
        pub.publish(odometry([float(i), 0, 0, 0], None, i, "target"))
    probe.wait_for(lambda: flushed_messages(bag) == 5, 20.0, "5 messages flushed")
    recorder.proc.send_signal(signal.SIGTERM)
    code, _, err = recorder.stop()
    assert code == 0, err
    assert store.info(bag).message_count == 5


def run_los_bag(domain_id, *args, timeout=60):
    exe = find_executable("los_bag")
    assert exe, "los_bag is not installed"
    return subprocess.run(
        [exe, *args], env=ros_env(domain_id), capture_output=True, text=True, timeout=timeout
    )


def test_after_sigkill_reindex_recovers_what_was_flushed(tmp_path, start_node, probe, domain_id):
    bag = tmp_path / "bag"
    recorder = start_recorder(start_node, bag, "topics:=['/test/odom']")
    pub = probe.node.create_publisher(Odometry, "/test/odom", 10)
    wait_matched(probe, pub, "/test/odom")
    for i in range(30):
        pub.publish(odometry([float(i), 0, 0, 0], None, i, "target"))
    probe.wait_for(lambda: flushed_messages(bag) == 30, 20.0, "30 messages flushed")
    recorder.proc.kill()  # SIGKILL: no metadata.yaml, no MCAP summary
    recorder.proc.wait(timeout=10)
    assert not (bag / "metadata.yaml").exists()

    info = run_los_bag(domain_id, "info", str(bag))
    assert (
        info.returncode == 1
        and "reindex" in info.stderr
        and len(info.stderr.strip().splitlines()) == 1
    )

    recovered = run_los_bag(domain_id, "reindex", str(bag))
    assert recovered.returncode == 0, recovered.stderr
    assert "recovered 30 messages" in recovered.stdout
    assert (bag / "bag.mcap.damaged").exists()
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        xs = [
            reader.deserialize(raw, c.msgtype).pose.pose.position.x
            for c, _, raw in reader.messages()
        ]
    assert xs == [float(i) for i in range(30)]


def bag_messages_by_topic(bag: Path, topics) -> dict[str, list[bytes]]:
    table: dict[str, list[bytes]] = {t: [] for t in topics}
    for message in store.read_messages(bag, topics):
        table[message.topic].append(message.data)
    return table


@pytest.mark.serial  # the player paces the bag on wall time (pytest.ini)
def test_record_replay_record_keeps_bytes_and_order(tmp_path, start_node, domain_id):
    source = REPO / "bags" / "paper_6_4"
    source_info = store.info(source)
    topics = [
        t.name
        for t in source_info.topics
        if t.name not in ("/rosout", "/parameter_events") and t.count
    ]
    copy = tmp_path / "copy"
    recorder = start_recorder(start_node, copy, "regex:=" + "|".join(topics))
    played = run_los_bag(
        domain_id,
        "play",
        str(source),
        "--rate",
        "10",
        "--wait-for-subscribers",
        "--topics",
        *topics,
        timeout=120,
    )
    assert played.returncode == 0, played.stderr
    expected = sum(t.count for t in source_info.topics if t.name in topics)
    wait_until(lambda: flushed_messages(copy) >= expected, 30.0, f"{expected} messages flushed")
    code, _, err = recorder.stop()
    assert code == 0, err

    original = bag_messages_by_topic(source, topics)
    rerecorded = bag_messages_by_topic(copy, topics)
    for topic in topics:
        assert rerecorded[topic] == original[topic], topic
    assert {t.name: t.msgtype for t in store.info(copy).topics} == {
        t.name: t.msgtype for t in source_info.topics if t.name in topics
    }


def test_info_and_player_refuse_a_missing_or_corrupt_bag_in_one_line(tmp_path, domain_id):
    (tmp_path / "notabag").mkdir()
    for args in (
        ["info", str(tmp_path / "notabag")],
        ["play", str(tmp_path / "notabag")],
        ["info", str(tmp_path / "missing")],
    ):
        result = run_los_bag(domain_id, *args)
        lines = result.stderr.strip().splitlines()
        assert (
            result.returncode in (1, 2) and len(lines) == 1 and "Traceback" not in result.stderr
        ), result.stderr


@pytest.mark.serial  # the player paces the bag on wall time (pytest.ini)
def test_player_clock_remap_loop_and_recorded_qos(tmp_path, start_node, probe):
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / "small"
    best_effort = store.qos_from_mapping(
        {
            "history": "unknown",
            "depth": 0,
            "reliability": "best_effort",
            "durability": "volatile",
            "deadline": {"sec": 9223372036, "nsec": 854775807},
            "lifespan": {"sec": 9223372036, "nsec": 854775807},
            "liveliness": "automatic",
            "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
            "avoid_ros_namespace_conventions": False,
        }
    )
    writer = store.BagWriter(bag)
    writer.add_topic("/observer/cmd", "geometry_msgs/msg/TwistStamped", [best_effort])
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for i in range(
        10
    ):  # 10 commands 0.1 s apart from t = 5 s, and a recorded /clock that must be left out
        t = 5 * 10**9 + i * 10**8
        writer.write("/clock", t, serialize_message(Clock()))
        writer.write(
            "/observer/cmd", t, serialize_message(command_twist(t, heading=0.01 * i, speed=8.0))
        )
    writer.close()

    headings, clocks = [], []

    def heading_of(msg):
        return command_from_twist(msg, 8.0)[1]

    probe.node.create_subscription(
        TwistStamped,
        "/replayed/cmd",
        lambda m: headings.append(round(heading_of(m), 9)),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    probe.node.create_subscription(
        Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100
    )
    player = start_node(
        "player",
        [
            "-p",
            f"bag:={bag}",
            "-p",
            "rate:=4.0",
            "-p",
            "clock:=true",
            "-p",
            "loop:=true",
            "-p",
            "remap:=['/observer/cmd:=/replayed/cmd']",
            "-p",
            "wait_for_subscribers:=true",
        ],
    )
    probe.wait_for(lambda: len(headings) >= 25, 30.0, "two and a half passes of the looped bag")
    offered = probe.node.get_publishers_info_by_topic("/replayed/cmd")
    code, _, err = player.stop()
    assert code == 0, err
    assert (
        len(offered) == 1 and offered[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    )
    one_pass = [round(0.01 * i, 9) for i in range(10)]
    assert set(headings) <= set(one_pass)  # remapped bytes of the bag's commands
    restarts = sum(1 for a, b in zip(headings, headings[1:]) if b < a)
    assert restarts >= 2  # looped (best effort: a lost message is allowed)
    # /clock: the bag's time (5.0 to 5.9 s), never the recorded zero stamps
    assert clocks and min(clocks) >= 5 * 10**9 and max(clocks) <= 5 * 10**9 + 9 * 10**8
