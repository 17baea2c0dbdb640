"""The collect and finish phases of ``los_graph`` where they are pure: the result of a run
(result.json) from what the monitors observed, the CPU table, the faults, the bag's entry, the
printed table and the exit status. Nothing here touches ROS; ``session`` gathers the inputs.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from los_interfaces_py import params as node_params
from los_interfaces_py import scenario as scenarios
from los_observer.bringup.plan import LaunchPlan
from los_observer.evaluation.bag_report import diagnostics_rows

EXIT_CAPTURED, EXIT_NOT_CAPTURED, EXIT_INVALID, EXIT_GRAPH_FAILED = 0, 1, 2, 3
LAUNCHER_PROCESS = "los_graph"  # the launcher itself (the monitors) in result["processes"]


@dataclass(frozen=True)
class GroupObservation:
    """What one group's monitor saw by the end of a run (the capture, the estimates' RMSE,
    the nodes' last diagnostics by node name)."""

    group: str  # "" (the root namespace) or /g<i>
    captured: bool
    capture_time: float | None
    miss_distance: float  # inf when the robot never came near
    los_deviation_rms: float
    los_deviation_max: float
    target_rmse: dict[str, float]
    samples: int
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)

    @classmethod
    def from_monitor(cls, monitor: Any, diagnostics: dict | None = None) -> GroupObservation:
        """From a GraphMonitorNode; ``diagnostics`` (kept at the end) instead of its latest."""
        capture = monitor.capture
        return cls(
            group=monitor.group,
            captured=capture.captured,
            capture_time=capture.capture_time,
            miss_distance=capture.miss_distance,
            los_deviation_rms=capture.los_deviation_rms,
            los_deviation_max=capture.los_deviation_max,
            target_rmse=monitor.rmse(),
            samples=len(monitor.target_truth),
            diagnostics=monitor.diagnostics if diagnostics is None else diagnostics,
        )


@dataclass
class RunRecord:
    """What happens during a run, filled in by the phases after the plan (explicit state
    passed from phase to phase instead of locals shared by closures)."""

    faults: dict = field(default_factory=dict)  # result["faults"] (see FaultPlan)
    failure: str = ""  # why the run failed; "" while it has not
    supervised: bool = False  # the supervise phase ran to its end
    cpu_at_clock_start: dict[str, float | None] = field(default_factory=dict)
    cpu_at_end: dict[str, float | None] = field(default_factory=dict)
    clock_started_wall: float = math.nan  # time.monotonic() of the clock's start
    ended_wall: float = math.nan  # time.monotonic() of the run's end
    wall_seconds: float = math.nan  # the whole run, to the processes' stop
    pids: dict[str, int] = field(default_factory=dict)
    final_diagnostics: list[dict] | None = None  # per group, before the drain
    observations: list[GroupObservation] = field(default_factory=list)


def rate_value(rate: float) -> float | str:
    """result["rate_factor"]: the number, or "max" (lockstep as fast as the graph can)."""
    return "max" if math.isinf(rate) else rate


def rate_text(value: float | str) -> str:
    """x5 or max."""
    return "max" if value == "max" else f"x{float(value):g}"


def summarise(
    scenario: scenarios.Scenario,
    seen: GroupObservation,
    wall_seconds: float,
    failure: str,
    rate: float,
) -> dict:
    """The result of one group: capture, RMSE and its nodes' last diagnostics."""
    diagnostics = seen.diagnostics
    return {
        "scenario": scenario.name,
        "delay_steps": scenario.delay.steps,
        "predictor": scenario.delay.predictor,
        "rate_factor": rate_value(rate),
        "captured": seen.captured,
        "capture_time": seen.capture_time,
        "miss_distance": seen.miss_distance if math.isfinite(seen.miss_distance) else None,
        "los_deviation_rms": seen.los_deviation_rms,
        "los_deviation_max": seen.los_deviation_max,
        "target_rmse": seen.target_rmse,
        "samples": seen.samples,
        "wall_seconds": wall_seconds,
        "link": diagnostics.get(node_params.LINK_NODE, {}),
        "robot": diagnostics.get(node_params.ROBOT_NODE, {}),
        "observer": diagnostics.get(node_params.OBSERVER_NODE, {}),
        # The clock's own diagnostics are on the root /diagnostics: a group's monitor has none.
        "clock": diagnostics.get(node_params.CLOCK_NODE, {}),
        "sensors": {s.name: diagnostics.get(s.name, {}) for s in scenario.sensors},
        "failure": failure or None,
    }


def summarise_groups(
    scenario: scenarios.Scenario,
    seen: list[GroupObservation],
    wall_seconds: float,
    failure: str,
    rate: float,
) -> dict:
    """The result of a multi-group run: the run's settings and one ``summarise`` per group."""
    groups = {
        g.group.strip("/"): summarise(scenario, g, wall_seconds, failure, rate) for g in seen
    }
    return {
        "scenario": scenario.name,
        "delay_steps": scenario.delay.steps,
        "predictor": scenario.delay.predictor,
        "rate_factor": rate_value(rate),
        "groups": len(seen),
        "captured": all(g["captured"] for g in groups.values()),
        "samples": min(g["samples"] for g in groups.values()),
        "wall_seconds": wall_seconds,
        "failure": failure or None,
        "group_results": groups,
    }


def cpu_usage(
    pids: dict[str, int],
    at_start: dict[str, float | None],
    at_end: dict[str, float | None],
    run_wall: tuple[float, float],
) -> dict:
    """Per process: pid, CPU seconds in all (up to the end of the run) and while the clock ran
    (from the first advance of /clock the launcher saw to the end), and that share of one
    core. ``run_wall`` is (clock start, run end) in time.monotonic()."""
    run_seconds = run_wall[1] - run_wall[0] if at_start else math.nan
    processes = {}
    for name, total in at_end.items():
        start = at_start.get(name)
        during = total - start if total is not None and start is not None else None
        if during is not None and during < 0:
            during = None  # a process started again (--kill-observer-at): its CPU began anew
        share = during / run_seconds if during is not None and run_seconds > 0 else None
        processes[name] = {
            "pid": pids.get(name, os.getpid()),
            "cpu_seconds": total,
            "run_cpu_seconds": during,
            "run_cpu_share": share,
        }
    return {
        "run_wall_seconds": run_seconds if math.isfinite(run_seconds) else None,
        "processes": processes,
    }


def assemble_result(plan: LaunchPlan, record: RunRecord) -> dict:
    """result.json but for the bag: the summary (one group or all), the CPU table and, when
    a fault was asked for, the faults injected."""
    if plan.grouped:
        result = summarise_groups(
            plan.scenario, record.observations, record.wall_seconds, record.failure, plan.rate
        )
    else:
        result = summarise(
            plan.scenario, record.observations[0], record.wall_seconds, record.failure, plan.rate
        )
    result.update(
        cpu_usage(
            record.pids,
            record.cpu_at_clock_start,
            record.cpu_at_end,
            (record.clock_started_wall, record.ended_wall),
        )
    )
    result["lockstep"] = plan.lockstep
    kill_at = plan.faults.kill_observer_at
    if record.faults or kill_at is not None:
        result["faults"] = {**record.faults, "kill_observer_at": kill_at}
    return result


def exit_status(result: dict, record: RunRecord) -> int:
    """0 when every group captured, 1 when not; 3 when the run ended before its supervision
    did (a node failed, the graph never connected, the clock never started, an interrupt)."""
    if not record.supervised:
        return EXIT_GRAPH_FAILED
    return EXIT_CAPTURED if result["captured"] else EXIT_NOT_CAPTURED


def bag_summary(bag: Path) -> dict:
    """The recorded bag of a multi-group run: its path, message count and topics (no report)."""
    from los_interfaces_py.bag import store

    try:
        info = store.info(bag)
        return {
            "path": str(bag),
            "messages": info.message_count,
            "topics": {t.name: t.count for t in info.topics},
            "report": None,
        }
    except (store.BagError, OSError, ValueError) as error:
        print(f"los_graph: warning: cannot read the bag: {error}", file=sys.stderr)
        return {"path": str(bag), "error": str(error)}


def write_bag_report(run_dir: Path, bag: Path) -> dict:
    """The report from the recorded bag alone: report.json and report.png in the run folder."""
    from los_interfaces_py.bag import store
    from los_observer.evaluation import bag_report

    try:
        data = bag_report.read_bag(bag)
        summary = bag_report.summarise_bag(data)
        (run_dir / "report.json").write_text(json.dumps(summary, indent=2))
        bag_report.plot_report(data, run_dir / bag_report.REPORT_PNG)
        return {
            "path": str(bag),
            "messages": store.info(bag).message_count,
            "report": "report.json",
            "plot": bag_report.REPORT_PNG,
        }
    except (
        store.BagError,
        bag_report.BagReportError,
        scenarios.ScenarioError,
        OSError,
        ValueError,
    ) as error:
        print(f"los_graph: warning: no report from the bag: {error}", file=sys.stderr)
        return {"path": str(bag), "error": str(error)}


def bag_entry(plan: LaunchPlan) -> dict:
    """result["bag"]: the report from the bag (one group), or the bag's summary (groups)."""
    if plan.grouped:
        return bag_summary(plan.bag_dir)
    return write_bag_report(plan.run_dir, plan.bag_dir)


def collect(plan: LaunchPlan, record: RunRecord) -> dict:
    """The collect phase after the processes stopped: the result, with the bag's entry when
    the run was recorded (the recorder has closed the bag by now), written to result.json."""
    result = assemble_result(plan, record)
    if plan.record:
        result["bag"] = bag_entry(plan)
    plan.result_file.write_text(json.dumps(result, indent=2))
    return result


def format_groups_result(result: dict) -> str:
    """The table of a multi-group run: one row per group."""
    header = (
        f"scenario {result['scenario']} (ROS 2 graph, {result['groups']} groups, "
        f"{clock_mode(result)}rate {rate_text(result['rate_factor'])}, "
        f"{result['wall_seconds']:.1f} s wall)"
    )
    columns = (
        "  group  captured at  miss [m]  LOS rms/max [m]  fused RMSE [m]  late  early  "
        "max age [ms]  missing sensor"
    )
    return "\n".join(
        [header, columns, *(group_row(name, g) for name, g in result["group_results"].items())]
    )


def group_row(name: str, g: dict) -> str:
    """One group's row of the multi-group table."""
    robot, observer = g["robot"], g["observer"]
    capture = f"{g['capture_time']:9.2f} s" if g["captured"] else "       no  "
    miss = "-" if g["miss_distance"] is None else f"{g['miss_distance']:.3f}"
    los = f"{g['los_deviation_rms']:6.3f}/{g['los_deviation_max']:<7.3f}"
    return (
        f"  {name:<5}  {capture}  {miss:>8}  {los}  "
        f"{g['target_rmse'].get('fused', math.nan):14.3f}  "
        f"{robot.get('commands_late', '-'):>4}  {robot.get('commands_early', '-'):>5}  "
        f"{robot.get('max_command_age_ms', '-'):>12}  "
        f"{observer.get('fused_with_missing_sensor', '-'):>14}"
    )


def _row(label: str, value: str) -> str:
    return f"  {label:<36}{value}"


#: Rows of the diagnostics (bag_report.diagnostics_rows) that describe a run's normal
#: working, its settings, activity and timing, not a problem: printed with --verbose only.
ACTIVITY_ROWS = (
    "link applied_delay_",
    "link configured_delay_ms",
    "robot commands_early",
    "robot last_command_age_ms",
    "robot max_command_age_ms",
)
#: The values of a diagnostic that say nothing happened.
NOMINAL_VALUES = ("", "-", "none", "false", "ok")


def is_nominal(label: str, value: str) -> bool:
    """Whether a diagnostic row says nothing went wrong: an activity row (ACTIVITY_ROWS), a
    problem count of 0, a NaN or empty value; ``robot commands_applied`` is nominal above 0, a
    track's ``noise_scale_*`` at 1."""
    if label.startswith(ACTIVITY_ROWS):
        return True
    text = str(value).strip().lower()
    if text in NOMINAL_VALUES:
        return True
    try:
        number = float(text)
    except ValueError:
        return False
    if label == "robot commands_applied":
        return number > 0
    if "noise_scale_" in label:  # the file's process noise as it is
        return number == 1.0
    return number == 0.0 or math.isnan(number)


def clock_is_nominal(result: dict) -> bool:
    """The clock held the rate asked (at least 95 % of it) and slipped no /clock step; a run at
    --rate max always shows its achieved rate."""
    clock = result.get("clock") or {}
    if "achieved_rate_factor" not in clock:
        return True
    rate = result.get("rate_factor")
    if int(clock.get("slipped_steps", "0")) or rate == "max":
        return False
    return float(clock["achieved_rate_factor"]) >= MIN_ACHIEVED_FRACTION * float(rate)


#: The clock held its rate when it ran at no less than this fraction of it.
MIN_ACHIEVED_FRACTION = 0.95


def diagnostic_lines(result: dict, verbose: bool) -> list[str]:
    """The rows of the clock's and the nodes' last diagnostics (bag_report.diagnostics_rows):
    all of them with ``verbose``, else only those that are not nominal (``is_nominal``)."""
    lines = (
        clock_rows(result.get("clock") or {}) if verbose or not clock_is_nominal(result) else []
    )
    pairs = diagnostics_rows(result, lambda label, value: (label, value))
    lines += [
        _row(label, value) for label, value in pairs if verbose or not is_nominal(label, value)
    ]
    return lines


def format_result(result: dict, verbose: bool = False) -> str:
    """The table printed at the end of a run (one group; several: format_groups_result): the
    result, then the diagnostics that are not nominal (every one with ``verbose``), the sensors
    silenced or corrupted, the observer's sensor health and the faults injected."""
    if "group_results" in result:
        return format_groups_result(result)
    miss = result["miss_distance"]
    if result["delay_steps"]:
        delay = f"n = {result['delay_steps']}, " + (
            "predictor on" if result["predictor"] else "no compensation"
        )
    else:
        delay = "none"
    lines = [
        f"scenario {result['scenario']} (ROS 2 graph, {clock_mode(result)}"
        f"rate {rate_text(result['rate_factor'])}, "
        f"{result['wall_seconds']:.1f} s wall)",
        _row("command delay", delay),
        _row(
            "captured",
            f"yes, at t = {result['capture_time']:.2f} s" if result["captured"] else "no",
        ),
        _row("miss distance", "-" if miss is None else f"{miss:.3f} m"),
        _row(
            "LOS deviation",
            f"rms {result['los_deviation_rms']:.3f} m, max {result['los_deviation_max']:.3f} m",
        ),
        _row(
            "target position RMSE",
            ", ".join(f"{k} {v:.3f} m" for k, v in result["target_rmse"].items()),
        ),
    ]
    lines += diagnostic_lines(result, verbose)
    for name, values in result.get("sensors", {}).items():
        for key in ("silenced", "corrupted"):
            if values.get(key, "0") != "0":
                lines.append(_row(f"{name} {key}", values[key]))
    lines += health_rows(result.get("observer", {}))
    lines += fault_rows(result.get("faults"))
    return "\n".join(lines)


def clock_mode(result: dict) -> str:
    """ "lockstep, " when the run's clock was lockstep (its diagnostics say so), else ""."""
    clocks = [result.get("clock") or {}] + [
        g.get("clock") or {} for g in result.get("group_results", {}).values()
    ]
    return "lockstep, " if any(c.get("mode") == "lockstep" for c in clocks) else ""


def clock_rows(clock: dict) -> list[str]:
    """The clock's achieved rate and the /clock steps it slipped, from its diagnostics."""
    if "achieved_rate_factor" not in clock:
        return []
    slipped = int(clock.get("slipped_steps", "0"))
    note = (
        f", {slipped} /clock step{'s' if slipped > 1 else ''} slipped (the machine was busy)"
        if slipped
        else ""
    )
    return [_row("clock achieved rate", f"x{float(clock['achieved_rate_factor']):.2f}" + note)]


def health_rows(observer: dict) -> list[str]:
    """The observer's sensor health (``health_<sensor>``, ``health_exclusions_<sensor>``): a row
    per sensor that was ever left out, with its state and how often it was left out, and the
    sensors that disagree at the end (``sensors_disagreeing``)."""
    lines = []
    for key in sorted(observer):
        if key.startswith("health_exclusions_") and observer[key] != "0":
            name = key[len("health_exclusions_") :]
            state = observer.get(f"health_{name}", "?")
            back = observer.get(f"health_recoveries_{name}", "0")
            lines.append(
                _row(
                    f"observer health {name}",
                    f"{state}; left out {observer[key]}x, taken back {back}x",
                )
            )
    if observer.get("sensors_disagreeing"):
        lines.append(_row("observer sensors disagreeing", observer["sensors_disagreeing"]))
    return lines


def fault_rows(faults: dict | None) -> list[str]:
    """The faults injected (result["faults"]), on one row."""
    if not faults:
        return []
    injected = [
        f"{sensor} silent {start:g}-{end:g} s" for sensor, start, end in faults.get("silence", [])
    ]
    injected += [
        f"{sensor} corrupted ({kind}) {start:g}-{end:g} s"
        for sensor, start, end, kind in faults.get("corrupt", [])
    ]
    if faults.get("observer_killed_at") is not None:
        injected.append(
            f"observer killed and restarted at t = {faults['observer_killed_at']:.2f} s"
        )
    return [_row("faults injected", "; ".join(injected) or "none")]


def failure_line(failure: str, run_dir: Path) -> str:
    """The one error line of a failed run."""
    return f"los_graph: error: {failure} (logs in {run_dir})"
