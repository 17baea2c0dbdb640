"""Playback timing, remapping and topic selection of the player (pure)."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from los_interfaces_py.bag.playback import (
    PlaybackClock,
    PlaybackError,
    output_topic,
    parse_remaps,
    select_topics,
)


def test_clock_scales_bag_time_by_the_rate():
    clock = PlaybackClock(bag_start_ns=10_000_000_000, wall_start=100.0, rate=2.0)
    assert clock.wall_time(10_000_000_000) == 100.0
    assert clock.wall_time(12_000_000_000) == pytest.approx(101.0)
    assert clock.bag_time(101.0) == 12_000_000_000
    assert clock.bag_time(99.0) == 10_000_000_000  # never before the start
    assert (
        clock.bag_time(105.0, not_after_ns=11_000_000_000) == 11_000_000_000
    )  # never past the next message


@given(start=st.integers(0, 10**15), offset=st.integers(0, 10**12), rate=st.floats(0.01, 100.0))
def test_bag_time_inverts_wall_time(start, offset, rate):
    clock = PlaybackClock(start, 5.0, rate)
    assert abs(clock.bag_time(clock.wall_time(start + offset)) - (start + offset)) <= max(
        2, offset * 1e-9
    )


def test_rate_must_be_positive():
    with pytest.raises(PlaybackError):
        PlaybackClock(0, 0.0, 0.0)


def test_remaps():
    remaps = parse_remaps(["/observer/cmd:=/replayed/cmd", "a:=b"])
    assert remaps == {"/observer/cmd": "/replayed/cmd", "/a": "/b"}
    assert output_topic("/observer/cmd", remaps) == "/replayed/cmd"
    assert output_topic("/other", remaps) == "/other"
    for bad in ("/a", ":=/b", "/a:=", "/a=/b"):
        with pytest.raises(PlaybackError, match="from:=to"):
            parse_remaps([bad])


def test_topic_selection():
    available = ["/clock", "/sensor_1/detections", "/sensor_2/detections", "/rosout"]
    assert select_topics(available) == available
    assert select_topics(available, clock_from_bag_time=True) == available[1:]
    assert select_topics(available, ["/clock"], clock_from_bag_time=True) == ["/clock"]
    assert select_topics(available, exclude_regex="^/rosout$") == available[:3]
    assert select_topics(available, ["sensor_1/detections"]) == ["/sensor_1/detections"]
    with pytest.raises(PlaybackError, match="not in the bag"):
        select_topics(available, ["/nope"])
    with pytest.raises(PlaybackError, match="exclude regex"):
        select_topics(available, exclude_regex="(")
