"""``los_bag_report``: the result table and plots of a run, computed from its bag alone.

    los_bag_report runs/graph_6.4_<time>/bag                 # table; report.png in
                                                             # runs/graph_6.4_<time>/
    los_bag_report BAG --scenario 6.4 --out /tmp/r --json /tmp/r/result.json

A bag of a ``los_graph`` run (rosbag2, MCAP, CDR) carries the scenario it ran in its
``custom_data`` (``los_interfaces_py.run_info``); ``--scenario NAME_OR_PATH`` supplies one
for a bag without it, or overrides it. Messages are read with rosbags and deserialized with
rclpy, so the graph's own converters (``los_interfaces_py.conversions``) read them; every
table is keyed by header stamp (ns), so the order in which the recorder got the messages
does not matter. A message that cannot be read is counted as rejected, per topic.

The numbers are the launcher's (``los_observer.bringup.launcher``, ``graph_monitor_node``): the
capture monitor is fed the true target and robot positions of every stamp that has both,
in stamp order; the position RMSE runs over the samples up to the capture (all samples when
there was none). Sample time t = (stamp - time_origin) / 1e9, time_origin being the run
setting ``time_origin`` [s] in the bag's custom_data (0 when absent, as the launcher runs).

Plot: one PNG, ``<out>/report.png`` (``REPORT_PNG``): the trajectory map on the left (as
``los_offline_sim`` draws it) and, on the right, the target position error of each sensor's
local EKF and of the fused estimate, and the robot's LOS deviation, against t (the paper's
Figures 5-7), both over the samples up to the capture.

Exit status: 0 a report was made (captured or not), 2 invalid input (not a bag, unreadable,
no scenario), with one line ``los_bag_report: error: ...`` on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py import params as node_params
from los_interfaces_py import run_info, topics
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.conversions import (
    NS_PER_S,
    ConversionError,
    command_from_twist,
    seconds_to_ns,
    state_from_odometry,
)
from los_interfaces_py.measurement import X, Y
from los_observer.simulation.capture import CaptureMonitor, rmse_by_stamp
from los_observer.simulation.metrics import line_distance

if TYPE_CHECKING:  # the offline simulator is imported only to plot its results
    from los_observer.simulation.offline import SimulationResult

PROG = "los_bag_report"
REPORT_PNG = "report.png"
ODOMETRY_TYPE = topics.TARGET_TRUTH.type_name  # nav_msgs/msg/Odometry
COMMAND_TYPE = topics.COMMAND.type_name  # geometry_msgs/msg/TwistStamped
DIAGNOSTICS_TYPE = topics.DIAGNOSTICS.type_name  # diagnostic_msgs/msg/DiagnosticArray
MAX_REASONS = 5  # rejection reasons kept for the report (the counts are complete)


class BagReportError(ValueError):
    """The bag cannot be reported on: missing, not a bag, unreadable, or no scenario."""


def absolute(name: str) -> str:
    """A topic name of ``topics.py`` as it appears in a bag recorded at the root namespace."""
    return name if name.startswith("/") else "/" + name


TARGET_TRUTH = absolute(topics.TARGET_TRUTH.name)
ROBOT_TRUTH = absolute(topics.ROBOT_TRUTH.name)
FUSED_TARGET = absolute(topics.FUSED_TARGET.name)
FUSED_ROBOT = absolute(topics.FUSED_ROBOT.name)
PREDICTED_TARGET = absolute(topics.PREDICTED_TARGET.name)
OBSERVER_COMMAND = absolute(topics.COMMAND.name)
ROBOT_COMMAND = absolute(topics.ROBOT_COMMAND.name)
DIAGNOSTICS = absolute(topics.DIAGNOSTICS.name)


def local_topic(sensor_name: str) -> str:
    """``/observer/<sensor>/target``."""
    return absolute(topics.local_estimate_topic(sensor_name))


@dataclass
class BagData:
    """What a bag holds about one run, keyed by header stamp [ns]; states are [x, vx, y, vy]."""

    path: Path
    scenario: scenarios.Scenario
    scenario_source: str  # "bag" or "--scenario <name or path>"
    run: dict[str, Any]  # run settings from custom_data ({} when absent)
    time_origin_ns: int
    target_truth: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    robot_truth: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    target_fused: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    robot_fused: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    target_local: dict[str, dict[int, NDArray[np.float64]]] = field(default_factory=dict)
    target_predicted: dict[int, NDArray[np.float64]] = field(
        default_factory=dict
    )  # read, not in the summary
    commands: dict[str, int] = field(default_factory=dict)  # readable commands per command topic
    diagnostics: dict[str, dict[str, str]] = field(
        default_factory=dict
    )  # node -> latest key/values
    messages: dict[str, int] = field(default_factory=dict)  # every topic -> messages in the bag
    rejected: dict[str, int] = field(default_factory=dict)  # topic -> unreadable messages
    rejection_reasons: list[str] = field(default_factory=list)  # the first few, for the report
    duration_ns: int = 0  # bag recording time span

    @property
    def sensor_names(self) -> list[str]:
        return [s.name for s in self.scenario.sensors]

    def reject(self, topic: str, reason: str, count: int = 1) -> None:
        self.rejected[topic] = self.rejected.get(topic, 0) + count
        if len(self.rejection_reasons) < MAX_REASONS:
            self.rejection_reasons.append(f"{topic}: {reason}")


@dataclass
class RunSeries:
    """The run replayed from a BagData: capture and the per-sample arrays up to the capture."""

    capture: CaptureMonitor
    samples: int  # stamps with both true target and robot
    last_stamp_ns: int | None  # last sample before the capture (its segment's start), None: all
    capture_point: tuple[float, float] | None  # robot position at the capture instant
    t: NDArray[np.float64]  # (K,) [s], samples up to the capture
    target_true: NDArray[np.float64]  # (K, 4)
    robot_true: NDArray[np.float64]  # (K, 4)
    target_fused: NDArray[np.float64]  # (K, 4), NaN rows where the bag has none
    target_local: dict[str, NDArray[np.float64]]
    los_deviation: NDArray[np.float64]  # (K,) [m]


# --------------------------------------------------------------------------- reading
def load_scenario(scenario: scenarios.Scenario | str | Path) -> scenarios.Scenario:
    """A Scenario as given, or loaded from a bundled name or a YAML path (ScenarioError if
    invalid)."""
    return scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)


def resolve_bag_path(bag_path: str | Path) -> Path:
    """The bag folder: ``bag_path`` itself, or its folder when given its metadata.yaml or .mcap
    file; a bare .mcap file (no metadata.yaml, so no custom_data) is read as it is."""
    path = Path(bag_path)
    if not path.exists():
        raise BagReportError(f"{path}: no such file or directory")
    if path.is_file() and (path.parent / "metadata.yaml").is_file():
        return path.parent
    if not (path.is_dir() or path.suffix == ".mcap"):
        raise BagReportError(f"{path}: not a rosbag2 bag (a folder with metadata.yaml)")
    return path


def _message_types() -> dict[str, type]:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry

    return {ODOMETRY_TYPE: Odometry, COMMAND_TYPE: TwistStamped, DIAGNOSTICS_TYPE: DiagnosticArray}


def _time_origin_ns(run: Mapping[str, Any]) -> int:
    origin = run.get("time_origin", 0.0)
    if (
        isinstance(origin, bool)
        or not isinstance(origin, (int, float))
        or not math.isfinite(origin)
    ):
        return 0
    return seconds_to_ns(origin)


def read_bag(
    bag_path: str | Path, scenario: scenarios.Scenario | str | Path | None = None
) -> BagData:
    """Read a run's bag. ``scenario`` (a Scenario, bundled name or YAML path) overrides the one in
    the bag's custom_data. Raises BagReportError for a missing or unreadable bag or no scenario;
    unreadable messages are counted in ``rejected``, never raised."""
    from rclpy.serialization import deserialize_message
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError
    from rosbags.typesys import Stores, get_typestore

    path = resolve_bag_path(bag_path)
    bag_errors = (
        ReaderError,
        AnyReaderError,
        OSError,
        EOFError,
        struct.error,
        KeyError,
        ValueError,
    )
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            custom = _custom_data(reader)
            try:
                if scenario is not None:
                    chosen = load_scenario(scenario)
                    source = (
                        f"--scenario "
                        f"{chosen.name if isinstance(scenario, scenarios.Scenario) else scenario}"
                    )
                else:
                    chosen, source = (
                        run_info.scenario_from_custom_data(custom, f"bag {path}"),
                        "bag",
                    )
            except scenarios.ScenarioError as error:
                raise BagReportError(str(error)) from None
            run = run_info.run_from_custom_data(custom)
            data = BagData(
                path=path,
                scenario=chosen,
                scenario_source=source,
                run=run,
                time_origin_ns=_time_origin_ns(run),
                target_local={name: {} for name in (s.name for s in chosen.sensors)},
                duration_ns=max(0, int(reader.duration)),
            )
            _read_messages(reader, data, deserialize_message)
    except BagReportError:
        raise
    except bag_errors as error:
        raise BagReportError(f"{path}: cannot read the bag: {error}") from None
    return data


def _custom_data(reader) -> dict[str, str] | None:
    """The bag's metadata custom_data (rosbags 0.11 keeps it on the reader's storage)."""
    for sub in getattr(reader, "readers", ()):
        metadata = getattr(getattr(sub, "storage", None), "metadata", None) or getattr(
            sub, "metadata", None
        )
        custom = getattr(metadata, "custom", None)
        if custom:
            return dict(custom)
    return None


def _read_messages(reader, data: BagData, deserialize_message) -> None:
    """Fill ``data`` from the reader's connections (see read_bag)."""
    types = _message_types()
    states: dict[str, dict[int, NDArray[np.float64]]] = {
        TARGET_TRUTH: data.target_truth,
        ROBOT_TRUTH: data.robot_truth,
        FUSED_TARGET: data.target_fused,
        FUSED_ROBOT: data.robot_fused,
        PREDICTED_TARGET: data.target_predicted,
        **{local_topic(name): table for name, table in data.target_local.items()},
    }
    wanted = {
        **{topic: ODOMETRY_TYPE for topic in states},
        OBSERVER_COMMAND: COMMAND_TYPE,
        ROBOT_COMMAND: COMMAND_TYPE,
        DIAGNOSTICS: DIAGNOSTICS_TYPE,
    }
    for topic in (OBSERVER_COMMAND, ROBOT_COMMAND):
        data.commands[topic] = 0
    connections = []
    for connection in reader.connections:
        data.messages[connection.topic] = data.messages.get(connection.topic, 0) + int(
            connection.msgcount
        )
        if connection.topic not in wanted:
            continue  # detections, /clock, /rosout, ...: counted only
        if connection.msgtype != wanted[connection.topic]:
            data.reject(
                connection.topic,
                f"type {connection.msgtype}, expected {wanted[connection.topic]}",
                int(connection.msgcount),
            )
            continue
        connections.append(connection)
    if not connections:
        return  # (rosbags reads every connection when given none)
    diagnostics_stamp: dict[str, int] = {}
    for connection, _, rawdata in reader.messages(connections=connections):
        topic = connection.topic
        try:
            msg = deserialize_message(bytes(rawdata), types[connection.msgtype])
        except Exception as error:  # noqa: BLE001  (rclpy raises RMWError/RuntimeError, TypeError, ...)
            data.reject(topic, f"not deserializable: {' '.join(str(error).split())}")
            continue
        try:
            if topic in states:
                stamp, state, _ = state_from_odometry(msg)
                states[topic][stamp] = state
            elif topic in data.commands:
                command_from_twist(msg, data.scenario.robot.speed)  # v_R's sign: the heading
                data.commands[topic] += 1
            else:
                stamp = int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)
                for status in msg.status:
                    name = status.name.lstrip("/")
                    if stamp >= diagnostics_stamp.get(name, -1):
                        data.diagnostics[name] = {kv.key: kv.value for kv in status.values}
                        diagnostics_stamp[name] = stamp
        except ConversionError as error:
            data.reject(topic, str(error))


# --------------------------------------------------------------------------- evaluation
def replay(data: BagData) -> RunSeries:
    """Feed the capture monitor as the launcher does and collect the arrays up to the capture."""
    scenario = data.scenario
    capture = CaptureMonitor(scenario.observer, scenario.capture_radius)
    stamps = sorted(data.target_truth.keys() & data.robot_truth.keys())
    fed: list[int] = []
    for stamp in stamps:
        target, robot = data.target_truth[stamp], data.robot_truth[stamp]
        was_captured = capture.captured
        capture.add((stamp - data.time_origin_ns) / NS_PER_S, target[[X, Y]], robot[[X, Y]])
        if not was_captured:
            fed.append(stamp)
    last = None
    capture_point = None
    if capture.captured:
        # The samples before the one that ended the capture's segment, as the launcher's
        # monitor and the offline simulator's steps (t_0 ... t_k for a capture in (t_k, t_k+1]).
        last = fed[-2] if len(fed) >= 2 else fed[-1]
        if len(fed) >= 2:  # the capture is on the segment between the last two samples fed
            s0, s1 = fed[-2], fed[-1]
            fraction = ((capture.capture_time * NS_PER_S + data.time_origin_ns) - s0) / (s1 - s0)
            r0, r1 = data.robot_truth[s0][[X, Y]], data.robot_truth[s1][[X, Y]]
            point = r0 + fraction * (r1 - r0)
            capture_point = (float(point[0]), float(point[1]))
    window = [s for s in stamps if last is None or s <= last]
    nan4 = np.full(4, np.nan)

    def rows(table: Mapping[int, NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.array([table.get(s, nan4) for s in window]).reshape(len(window), 4)

    target_true, robot_true = rows(data.target_truth), rows(data.robot_truth)
    return RunSeries(
        capture=capture,
        samples=len(stamps),
        last_stamp_ns=last,
        capture_point=capture_point,
        t=np.array([(s - data.time_origin_ns) / NS_PER_S for s in window], dtype=float),
        target_true=target_true,
        robot_true=robot_true,
        target_fused=rows(data.target_fused),
        target_local={name: rows(table) for name, table in data.target_local.items()},
        los_deviation=np.array(
            [
                line_distance(scenario.observer, target_true[k, [X, Y]], robot_true[k, [X, Y]])
                for k in range(len(window))
            ],
            dtype=float,
        ),
    )


def _finite(value: float | None) -> float | None:
    """JSON-friendly: None for a missing, NaN or infinite number."""
    return None if value is None or not math.isfinite(value) else float(value)


def summarise_bag(data: BagData, series: RunSeries | None = None) -> dict[str, Any]:
    """The result of the run (JSON-serialisable; NaN and inf become None), the launcher's keys
    where they exist: captured, capture_time [s], miss_distance [m], los_deviation_rms/max [m],
    target_rmse (fused and each sensor's local estimate) [m], robot_rmse, samples, commands,
    bag_duration [s], link/robot/observer diagnostics, messages and rejected per topic."""
    series = series or replay(data)
    capture, last = series.capture, series.last_stamp_ns

    def up_to_capture(table: Mapping[int, Any]) -> dict[int, Any]:
        return dict(table) if last is None else {s: v for s, v in table.items() if s <= last}

    target_truth, robot_truth = up_to_capture(data.target_truth), up_to_capture(data.robot_truth)
    target_rmse = {"fused": rmse_by_stamp(data.target_fused, target_truth)}
    for name in data.sensor_names:
        target_rmse[name] = rmse_by_stamp(data.target_local.get(name, {}), target_truth)
    truth_stamps = sorted(data.target_truth)
    scenario = data.scenario
    return {
        "bag": str(data.path),
        "scenario": scenario.name,
        "scenario_source": data.scenario_source,
        "delay_steps": scenario.delay.steps,
        "predictor": scenario.delay.predictor,
        "rate_factor": data.run.get("rate_factor"),
        "captured": capture.captured,
        "capture_time": _finite(capture.capture_time),
        "miss_distance": _finite(capture.miss_distance),
        "los_deviation_rms": _finite(capture.los_deviation_rms),
        "los_deviation_max": _finite(capture.los_deviation_max),
        "target_rmse": {k: _finite(v) for k, v in target_rmse.items()},
        "robot_rmse": {"fused": _finite(rmse_by_stamp(data.robot_fused, robot_truth))},
        "samples": series.samples,
        "samples_to_capture": len(series.t),
        "sim_time_first": (truth_stamps[0] - data.time_origin_ns) / NS_PER_S
        if truth_stamps
        else None,
        "sim_time_last": (truth_stamps[-1] - data.time_origin_ns) / NS_PER_S
        if truth_stamps
        else None,
        "commands": dict(data.commands),
        "bag_duration": data.duration_ns / NS_PER_S,
        "link": data.diagnostics.get(node_params.LINK_NODE, {}),
        "robot": data.diagnostics.get(node_params.ROBOT_NODE, {}),
        "observer": data.diagnostics.get(node_params.OBSERVER_NODE, {}),
        "messages": dict(sorted(data.messages.items())),
        "rejected": dict(sorted(data.rejected.items())),
        "rejection_reasons": list(data.rejection_reasons),
    }


def format_report(result: Mapping[str, Any]) -> str:
    """The result table, in the style of ``los_graph``'s (launcher.format_result)."""

    def row(label: str, value: str) -> str:
        return f"  {label:<36}{value}"

    def metres(value: float | None) -> str:
        return "-" if value is None else f"{value:.3f} m"

    rate = result.get("rate_factor")
    header = f"bag {result['bag']} (scenario {result['scenario']}"
    header += "" if result["scenario_source"] == "bag" else f" from {result['scenario_source']}"
    header += (
        f", {result['bag_duration']:.1f} s recorded"
        + (f", rate x{rate:g}" if isinstance(rate, (int, float)) else "")
        + ")"
    )
    capture = f"yes, at t = {result['capture_time']:.2f} s" if result["captured"] else "no"
    deviation = (
        f"rms {metres(result['los_deviation_rms'])}, max {metres(result['los_deviation_max'])}"
        if result["los_deviation_rms"] is not None
        else "-"
    )
    span = (
        "-"
        if result["sim_time_first"] is None
        else f"t = {result['sim_time_first']:.2f} .. {result['sim_time_last']:.2f} s"
    )
    rejected = ", ".join(f"{k} {v}" for k, v in result["rejected"].items()) or "none"
    lines = [
        header,
        row(
            "command delay",
            f"n = {result['delay_steps']}, "
            + ("predictor on" if result["predictor"] else "no compensation")
            if result["delay_steps"]
            else "none",
        ),
        row("captured", capture),
        row("miss distance", metres(result["miss_distance"])),
        row("LOS deviation", deviation),
        row(
            "target position RMSE",
            ", ".join(f"{k} {metres(v)}" for k, v in result["target_rmse"].items()),
        ),
        row(
            "robot position RMSE",
            ", ".join(f"{k} {metres(v)}" for k, v in result["robot_rmse"].items()),
        ),
        row(
            "samples",
            f"{result['samples']} ({result['samples_to_capture']} up to the capture), {span}",
        ),
        row("commands", ", ".join(f"{k} {v}" for k, v in result["commands"].items())),
        row("rejected messages", rejected),
    ]
    for reason in result.get("rejection_reasons", []):
        lines.append(row("", reason))
    lines += diagnostics_rows(result, row)
    return "\n".join(lines)


def diagnostics_rows(result: Mapping[str, Any], row) -> list[str]:
    """The rows of the link's, robot's and observer's last diagnostics that both tables show
    (this one and ``los_graph``'s): delays and drops, command timing, fusion problems."""
    lines = []
    for key in sorted(result["link"]):
        if "delay" in key or "drop" in key:
            lines.append(row(f"link {key}", result["link"][key]))
    for key in sorted(result["robot"]):
        if any(
            word in key for word in ("late", "early", "age", "applied", "superseded", "timeouts")
        ):
            lines.append(row(f"robot {key}", result["robot"][key]))
    for key in (
        "fused_with_missing_sensor",
        "coasted_samples",
        "law_saturated",
        "rejected_detections",
        "time_resets",
    ):
        if key in result["observer"]:
            lines.append(row(f"observer {key}", result["observer"][key]))
    return lines


def report_from_bag(
    bag_path: str | Path, scenario: scenarios.Scenario | str | Path | None = None
) -> tuple[dict[str, Any], str]:
    """(result dict, formatted table) of a run's bag; raises BagReportError (see read_bag)."""
    result = summarise_bag(read_bag(bag_path, scenario))
    return result, format_report(result)


def plot_report(
    source: BagData | SimulationResult | str | Path,
    path: str | Path,
    scenario: scenarios.Scenario | str | Path | None = None,
) -> Path:
    """Write the report PNG (trajectory map | errors over time) of a BagData, a bag folder (read
    with ``scenario`` as in read_bag) or, given ``scenario``, an offline SimulationResult.
    Returns the path written."""
    from los_observer.simulation import (
        run_plot as plotting,
    )  # matplotlib only when a plot is wanted
    from los_observer.simulation.offline import SimulationResult

    if isinstance(source, SimulationResult):
        if scenario is None:
            raise TypeError("plot_report of a SimulationResult needs its scenario")
        return plotting.plot_trajectories(load_scenario(scenario), source, path)
    data = source if isinstance(source, BagData) else read_bag(source, scenario)
    series = replay(data)
    capture = None
    if series.capture.captured and series.capture_point is not None:
        capture = (*series.capture_point, float(series.capture.capture_time))
    return plotting.plot_run(
        data.scenario,
        path,
        series.t,
        series.target_true,
        series.robot_true,
        series.target_fused,
        series.target_local,
        series.los_deviation,
        capture,
    )


# --------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0].split(": ", 1)[-1]
    )
    parser.add_argument(
        "bag", type=Path, help="the run's bag folder (rosbag2, metadata.yaml + .mcap)"
    )
    parser.add_argument(
        "--scenario",
        default=None,
        help="bundled scenario name or YAML path (default: the one stored in the bag)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"folder for {REPORT_PNG} (default: the bag's parent folder, the run folder)",
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the result as JSON")
    return parser


def _error(message: object) -> int:
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Print the table of a bag, write its PNG (and JSON); 0 on success, 2 on invalid input."""
    args = build_parser().parse_args(argv)
    try:
        data = read_bag(args.bag, args.scenario)
        result = summarise_bag(data)
    except BagReportError as error:
        return _error(error)
    print(format_report(result))
    out = args.out if args.out is not None else data.path.resolve().parent
    try:
        png = plot_report(data, out / REPORT_PNG)
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(result, indent=2))
    except OSError as error:
        return _error(f"cannot write the report: {error}")
    print(f"  {'report plot':<36}{png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
