"""The allow-list core (``los_interfaces_py.allow_list``) and the topic table's publisher of
each topic: names resolved in the subscriber's namespace, invalid entries refused, a GID's
verdict from the graph (held while the graph cannot name it, foreign after the timeout)."""

from __future__ import annotations

import pytest

from los_interfaces_py import topics
from los_interfaces_py.allow_list import (
    AllowListError,
    PublisherGate,
    Verdict,
    gid_text,
    qualified_names,
)

A, B, C = bytes(range(16)), bytes(range(1, 17)), bytes(range(2, 18))


def test_names_are_resolved_in_the_subscribers_namespace():
    assert qualified_names(["sensor_1", "/g2/player"], "/g1") == {"/g1/sensor_1", "/g2/player"}
    assert qualified_names(["observer"], "/") == {"/observer"}
    assert qualified_names(["*"], "/g1") is None  # any publisher


@pytest.mark.parametrize(
    "entries, why",
    [
        ([], "empty"),
        (["*", "observer"], "stands alone"),
        (["sensor-1"], "not a node name"),
        (["/a//b"], "not a node name"),
        (["1abc"], "not a node name"),
        (["~/x"], "not a node name"),
        ([""], "not a node name"),
    ],
)
def test_an_invalid_allow_list_is_refused_with_the_reason(entries, why):
    with pytest.raises(AllowListError, match=why):
        qualified_names(entries, "/")


def test_a_gid_is_accepted_or_foreign_by_its_node_and_keeps_its_verdict():
    gate = PublisherGate("/sensor_1/detections", frozenset({"/sensor_1"}))
    gate.learn([(A, "/sensor_1"), (B, "/intruder")])
    assert gate.verdict(A, 0.0) is Verdict.ACCEPT
    assert gate.verdict(B, 0.0) is Verdict.FOREIGN
    gate.learn([(B, "/sensor_1")])  # a GID names one endpoint for life: no change of mind
    assert gate.verdict(B, 1.0) is Verdict.FOREIGN
    assert gate.drop(B) and not gate.drop(B)  # named the first time only
    assert gate.summary() == "/intruder (2)"


def test_an_unknown_gid_is_held_until_the_graph_names_it_however_long_that_takes():
    gate = PublisherGate("/robot/cmd", frozenset({"/command_link"}))
    gate.learn([(A, "/_NODE_NAME_UNKNOWN_")])  # the graph knows the endpoint, not its node
    assert gate.verdict(A, 10.0) is Verdict.UNKNOWN
    assert gate.verdict(A, 100.0) is Verdict.UNKNOWN  # no timeout: a slow graph loses nothing
    assert gate.unknown_for(A, 100.0) == 90.0
    gate.learn([(A, "/command_link")])
    assert gate.verdict(A, 101.0) is Verdict.ACCEPT and gate.unknown_for(A, 101.0) == 0.0
    assert gate.verdict(C, 10.0) is Verdict.UNKNOWN  # a participant that is no ROS node
    gate.drop(C)
    assert gate.summary() == f"unresolved publisher {gid_text(C)} (1)"


def test_any_publisher_is_accepted_with_the_wildcard_even_one_the_graph_cannot_name():
    gate = PublisherGate("/t", None)
    assert gate.verdict(A, 0.0) is Verdict.ACCEPT and gate.describe_allowed() == "*"


@pytest.mark.parametrize(
    "topic, node",
    [
        ("/sensor_1/detections", "/sensor_1"),
        ("/g1/sensor_2/detections", "/g1/sensor_2"),
        ("/observer/target", "/observer"),
        ("/g2/observer/sensor_2/target", "/g2/observer"),
        ("/observer/cmd", "/observer"),
        ("/robot/cmd", "/command_link"),
        ("/target/truth", "/target_sim"),
        ("/g1/robot/truth", "/g1/robot_sim"),
        ("/clock", None),
        ("/diagnostics", None),
        ("/something/else", None),
    ],
)
def test_the_topic_table_names_each_topics_publisher_node(topic, node):
    assert topics.expected_publisher(topic) == node
