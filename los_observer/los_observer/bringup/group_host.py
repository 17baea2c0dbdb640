"""``group_host``: one process, one DDS participant, for the nodes of one group.

    group_host robot_sim:robot_sim target_sim:target_sim range_sensor:sensor_1 \\
        observer:observer command_link:command_link \\
        --ros-args -r __ns:=/g1 --params-file params.yaml -p use_sim_time:=true

Each ``EXECUTABLE:NAME`` is a node of that executable (``NODES``: the group's node kinds)
named NAME, built in order and spun on one executor. They stay separate nodes, each with its
name, parameters (the parameter file's section of its fully qualified name), endpoints, allow-
lists and lockstep reports; only the process and its DDS participant are shared. The
``--ros-args`` apply to every node (namespace, remaps, parameter files); a node's name is its
own remap.

Why: with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Fast DDS finds at most 32 participants
on a host (``plan.LOCALHOST_PARTICIPANTS``), and a group of one process per node has six.
``los_graph --processes group`` (the default past that limit) starts one ``group_host`` per
group: 16 groups are 16 processes, not 96 (docs/design.md, "Groups that scale").

SIGUSR1 stops the observer nodes only (flushed and destroyed; the others run on): how
``los_graph`` ends a run, with no new command while the links release what they hold.

A bad ``EXECUTABLE:NAME`` or an invalid parameter of any node ends the process with one line
(naming the node) and exit status 2, as ``run_node`` does.
"""

from __future__ import annotations

import importlib
import re
import sys
from collections.abc import Callable
from typing import Any

from los_interfaces_py.ros_params import EXIT_INVALID_PARAMETER, ParameterError, run_nodes

PROG = "group_host"
#: executable -> "module:class" of its node (the node kinds of a group)
NODES = {
    "robot_sim": "los_robot_sim.robot_sim_node:RobotSimNode",
    "target_sim": "los_target_sim.target_sim_node:TargetSimNode",
    "range_sensor": "los_target_sim.range_sensor_node:RangeSensorNode",
    "observer": "los_observer.observer.node:ObserverNode",
    "command_link": "los_robot_sim.command_link_node:CommandLinkNode",
}
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class NodeSpecError(ValueError):
    """An ``EXECUTABLE:NAME`` that names no group node kind or no valid node name."""


def parse_spec(text: str) -> tuple[str, str]:
    """``EXECUTABLE:NAME`` as (executable, name)."""
    executable, _, name = text.partition(":")
    if executable not in NODES:
        raise NodeSpecError(
            f"{text!r}: expected EXECUTABLE:NAME with EXECUTABLE one of {', '.join(NODES)}"
        )
    if not _NAME.fullmatch(name):
        raise NodeSpecError(f"{text!r}: {name!r} is not a node name (letters, digits, _)")
    return executable, name


def node_factory(executable: str, name: str) -> Callable[[], Any]:
    """Builds the node ``name`` of ``executable``; its invalid parameters name it."""
    module, _, cls_name = NODES[executable].partition(":")

    def build() -> Any:
        cls = getattr(importlib.import_module(module), cls_name)
        try:
            return cls(cli_args=["--ros-args", "-r", f"__node:={name}"])
        except ParameterError as error:
            raise ParameterError(f"{error} (node {name})") from None

    return build


def split_arguments(argv: list[str]) -> tuple[list[str], list[str]]:
    """(the node specs, the ROS arguments from ``--ros-args`` on)."""
    if "--ros-args" in argv:
        at = argv.index("--ros-args")
        return argv[:at], argv[at:]
    return list(argv), []


def main(args: list[str] | None = None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    specs, ros_args = split_arguments(argv)
    try:
        nodes = [parse_spec(text) for text in specs]
        if not nodes:
            raise NodeSpecError("no EXECUTABLE:NAME given")
    except NodeSpecError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_INVALID_PARAMETER
    observers = {name for executable, name in nodes if executable == "observer"}
    return run_nodes(
        [node_factory(e, n) for e, n in nodes],
        [PROG, *ros_args],
        detachable=lambda node: node.get_name() in observers,
    )


if __name__ == "__main__":
    raise SystemExit(main())
