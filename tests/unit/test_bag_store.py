"""The bag store: what it writes is a rosbag2 Jazzy MCAP bag that rosbags and the mcap library
read back message for message; flushed chunks survive a cut file; reindex recovers them."""

import shutil

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from los_interfaces_py.bag import store

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
QOS = store.qos_from_mapping(
    {
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "transient_local",
        "deadline": {"sec": 9223372036, "nsec": 854775807},
        "lifespan": {"sec": 9223372036, "nsec": 854775807},
        "liveliness": "automatic",
        "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
        "avoid_ros_namespace_conventions": False,
    }
)


def clock_bytes(ns: int) -> bytes:
    Clock, Time = (
        TYPESTORE.types["rosgraph_msgs/msg/Clock"],
        TYPESTORE.types["builtin_interfaces/msg/Time"],
    )
    return TYPESTORE.serialize_cdr(
        Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)), "rosgraph_msgs/msg/Clock"
    )


def twist_bytes(x: float) -> bytes:
    t = TYPESTORE.types
    msg = t["geometry_msgs/msg/TwistStamped"](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="map"
        ),
        twist=t["geometry_msgs/msg/Twist"](
            linear=t["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=0.0),
            angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.5),
        ),
    )
    return TYPESTORE.serialize_cdr(msg, "geometry_msgs/msg/TwistStamped")


def write_bag(path, n=20, flush_every=0, compression="none", custom=None):
    writer = store.BagWriter(path, compression=compression, custom_data=custom)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [QOS])
    writer.add_topic("/cmd", "geometry_msgs/msg/TwistStamped", [QOS, QOS])
    written = []
    for i in range(n):
        t = 1_000_000 * i
        for topic, data in (("/clock", clock_bytes(t)), ("/cmd", twist_bytes(float(i)))):
            writer.write(topic, t, data)
            written.append((topic, t, data))
        if flush_every and i % flush_every == flush_every - 1:
            writer.flush(now_ns=t + 1)
    return writer, written


def test_round_trip_through_rosbags_and_mcap_readers(tmp_path):
    writer, written = write_bag(
        tmp_path / "b", custom={"los_scenario": "name: x"}, compression="zstd"
    )
    writer.close()
    assert [
        (m.topic, m.timestamp_ns, m.data) for m in store.read_messages(tmp_path / "b")
    ] == written

    with AnyReader([tmp_path / "b"], default_typestore=TYPESTORE) as reader:
        decoded = [
            (c.topic, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()
        ]
    assert [topic for topic, _ in decoded] == [topic for topic, _, _ in written]
    assert [m.twist.linear.x for topic, m in decoded if topic == "/cmd"] == [
        float(i) for i in range(20)
    ]

    with open(tmp_path / "b" / "b.mcap", "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert sum(1 for _ in reader.iter_messages()) == len(written)


def test_metadata_has_the_fields_rosbag2_jazzy_reads(tmp_path):
    writer, written = write_bag(tmp_path / "b", custom={"k": "v"})
    writer.close()
    info = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"
    ]
    for key in (
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    ):
        assert key in info, key
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(written) and info["custom_data"] == {"k": "v"}
    topic = info["topics_with_message_count"][1]
    assert topic["message_count"] == 20
    meta = topic["topic_metadata"]
    assert meta["name"] == "/cmd" and meta["type"] == "geometry_msgs/msg/TwistStamped"
    assert meta["serialization_format"] == "cdr"
    assert meta["type_description_hash"] == TYPESTORE.hash_rihs01("geometry_msgs/msg/TwistStamped")
    assert len(meta["offered_qos_profiles"]) == 2
    assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert meta["offered_qos_profiles"][0]["durability"] == "transient_local"


def test_info_reports_duration_counts_and_custom_data(tmp_path):
    writer, _ = write_bag(tmp_path / "b", custom={"k": "v"})
    writer.close()
    info = store.info(tmp_path / "b")
    assert info.start_ns == 0 and info.end_ns == 19_000_000 and info.duration_ns == 19_000_000
    assert info.message_count == 40 and {t.name: t.count for t in info.topics} == {
        "/clock": 20,
        "/cmd": 20,
    }
    assert info.custom_data == {"k": "v"}
    text = store.format_info(info)
    assert "Duration:          0.019000000s" in text and "Count: 20" in text and "/cmd" in text


def test_equal_timestamps_keep_their_order_across_a_flush(tmp_path):
    writer = store.BagWriter(tmp_path / "b")
    writer.add_topic("/cmd", "geometry_msgs/msg/TwistStamped")
    writer.write("/cmd", 5, twist_bytes(1.0))
    writer.flush(now_ns=5)  # the clock has not passed 5: more messages at 5 may come
    writer.write("/cmd", 5, twist_bytes(2.0))
    writer.write("/cmd", 6, twist_bytes(3.0))  # the pending flush happens before this one
    writer.close()
    with open(tmp_path / "b" / "b.mcap", "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert [(c.message_start_time, c.message_end_time) for c in chunks] == [(5, 5), (6, 6)]
    assert [m.data for m in store.read_messages(tmp_path / "b")] == [
        twist_bytes(x) for x in (1.0, 2.0, 3.0)
    ]


def complete_messages(path) -> int:
    count = 0
    try:
        with open(path, "rb") as stream:
            for record in StreamReader(stream).records:
                count += type(record).__name__ == "Message"
    except Exception:  # noqa: BLE001 (a cut file ends in a broken record)
        pass
    return count


def test_flush_puts_the_chunk_on_disk_before_close(tmp_path):
    writer, _ = write_bag(tmp_path / "b", n=10, flush_every=5)
    assert complete_messages(tmp_path / "b" / "b.mcap") == 20
    writer.close()


@settings(max_examples=15, deadline=None)
@given(cut=st.floats(min_value=0.05, max_value=0.999))
def test_reindex_recovers_every_complete_chunk_of_a_cut_file(tmp_path_factory, cut):
    folder = tmp_path_factory.mktemp("cut")
    writer, written = write_bag(folder / "full", n=40, flush_every=4)
    writer.close()
    data = (folder / "full" / "full.mcap").read_bytes()
    (folder / "killed").mkdir()
    (folder / "killed" / "killed.mcap").write_bytes(data[: int(len(data) * cut)])
    expected = complete_messages(folder / "killed" / "killed.mcap")

    with pytest.raises(store.BagError, match="reindex"):
        store.info(folder / "killed")
    if expected == 0:
        return
    report = store.reindex(folder / "killed")
    assert report.messages == expected
    assert report.damaged_file.name == "killed.mcap.damaged"
    recovered = [(m.topic, m.timestamp_ns, m.data) for m in store.read_messages(folder / "killed")]
    assert recovered == written[:expected]
    info = store.info(folder / "killed")
    assert info.message_count == expected
    assert {t.name: t.offered_qos for t in info.topics}["/cmd"] == (QOS, QOS)
    assert {t.name: t.type_hash for t in info.topics}["/cmd"] == TYPESTORE.hash_rihs01(
        "geometry_msgs/msg/TwistStamped"
    )


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_reindex_keeps_the_chunk_compression(tmp_path, compression):
    writer, written = write_bag(tmp_path / "full", n=40, flush_every=4, compression=compression)
    writer.close()
    data = (tmp_path / "full" / "full.mcap").read_bytes()
    (tmp_path / "killed").mkdir()
    (tmp_path / "killed" / "killed.mcap").write_bytes(data[: len(data) // 2])
    report = store.reindex(tmp_path / "killed")
    assert report.messages > 0
    assert store.info(tmp_path / "killed").compression.startswith(compression)


def test_reindex_and_info_give_clear_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(store.BagError, match="no .mcap file"):
        store.reindex(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(store.BagError, match="nothing recoverable"):
        store.reindex(tmp_path / "junk")
    with pytest.raises(store.BagError, match="no such folder"):
        store.info(tmp_path / "missing")
    writer, _ = write_bag(tmp_path / "b")
    writer.close()
    (tmp_path / "b" / "metadata.yaml").write_text("rosbag2_bagfile_information: [")
    with pytest.raises(store.BagError, match="cannot be read"):
        store.info(tmp_path / "b")
    shutil.rmtree(tmp_path / "b")
    writer, _ = write_bag(tmp_path / "b")
    writer.close()
    (tmp_path / "b" / "b.mcap").write_bytes((tmp_path / "b" / "b.mcap").read_bytes()[:200])
    with pytest.raises(store.BagError):
        list(store.read_messages(tmp_path / "b"))


def test_writer_refuses_an_existing_folder_unknown_topics_and_bad_compression(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(store.BagError, match="cannot create"):
        store.BagWriter(tmp_path / "b")
    with pytest.raises(store.BagError, match="compression"):
        store.BagWriter(tmp_path / "c", compression="lz5")
    writer = store.BagWriter(tmp_path / "d")
    with pytest.raises(store.BagError, match="not added"):
        writer.write("/nope", 0, b"")
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    with pytest.raises(store.BagError, match="already"):
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    writer.close()


def test_definitions_of_standard_custom_and_unknown_types(tmp_path):
    definitions = store.MessageDefinitions([tmp_path])
    text, rihs01 = definitions.definition("nav_msgs/msg/Odometry")
    assert (
        rihs01 == TYPESTORE.hash_rihs01("nav_msgs/msg/Odometry")
        and "MSG: geometry_msgs/Pose" in text
    )

    share = tmp_path / "share" / "my_pkg" / "msg"
    share.mkdir(parents=True)
    (share / "Track.msg").write_text(
        "std_msgs/Header header\nmy_pkg/Point2 position\nfloat64 quality\n"
    )
    (share / "Point2.msg").write_text("float64 x\nfloat64 y\n")
    text, rihs01 = definitions.definition("my_pkg/msg/Track")
    assert rihs01.startswith("RIHS01_") and "MSG: my_pkg/Point2" in text

    with pytest.raises(store.BagError, match="no definition"):
        definitions.definition("other_pkg/msg/Missing")
    with pytest.raises(store.BagError, match="not a pkg/msg/Type"):
        definitions.definition("std_srvs/srv/Trigger")
