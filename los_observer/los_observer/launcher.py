"""``los_graph``: start the whole ROS 2 graph of one scenario, each node its own process.

    los_graph 6.2a --rate 5              # five times faster than real time
    los_graph 6.4 --no-predictor         # the same delay without compensation
    los_graph 6.4 --jitter 0.25 --drop 0.2
    los_graph 6.4 --no-record            # no bag

Like ``ros2 launch``, it starts the recorder, target_sim, one range_sensor per sensor,
observer, command_link and robot_sim as separate processes with a generated parameter file,
waits until every data path is connected (and the recorder subscribed to every topic), then
starts sim_clock. It shows progress (sim time, robot-target distance), stops every process
with SIGINT when the robot captures the target or the time limit passes, and prints the
result. The run folder gets the bag (``bag/``, every topic, on sim time, with the scenario in
its custom_data), result.json, the report from the bag (``report.json``, ``report.png``),
logs and parameters. Exit status: 0 captured, 1 not captured, 3 a node failed or the graph
never connected, 2 invalid arguments.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from los_interfaces_py import params as node_params
from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios

EXIT_CAPTURED, EXIT_NOT_CAPTURED, EXIT_INVALID, EXIT_GRAPH_FAILED = 0, 1, 2, 3
RECORDER_NODE = "recorder"
BAG_FOLDER = "bag"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="los_graph", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", default=scenarios.DEFAULT_SCENARIO)
    parser.add_argument("--rate", type=float, default=1.0, help="sim-time rate factor (1 = real time)")
    parser.add_argument("--time-limit", type=float, default=None, help="sim seconds (default: scenario duration)")
    parser.add_argument("--delay-steps", type=int, default=None, help="override the command delay n [samples]")
    parser.add_argument("--no-predictor", action="store_true", help="no delay compensation")
    parser.add_argument("--jitter", type=float, default=0.0, help="command-link jitter [s], uniform +-")
    parser.add_argument("--drop", type=float, default=0.0, help="command-link drop probability")
    parser.add_argument("--link-seed", type=int, default=0)
    parser.add_argument("--run-dir", type=Path, default=None, help="default runs/graph_<scenario>_<utc time>")
    parser.add_argument("--connect-timeout", type=float, default=60.0, help="wall seconds to connect the graph")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag of the run")
    parser.add_argument("--compression", choices=("zstd", "none"), default="zstd", help="bag chunk compression")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


class Graph:
    """The node processes of one run: started in order, stopped in reverse with SIGINT."""

    def __init__(self, run_dir: Path, env: dict[str, str]) -> None:
        self.run_dir, self.env = run_dir, env
        self.processes: list[tuple[str, subprocess.Popen, object]] = []

    def start(self, name: str, executable: str, ros_args: list[str]) -> None:
        log = open(self.run_dir / f"{name}.log", "w")  # noqa: SIM115 (closed in stop())
        exe = _executable(executable)
        proc = subprocess.Popen([exe, "--ros-args", "-r", f"__node:={name}", *ros_args], env=self.env,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.processes.append((name, proc, log))

    def failed(self) -> list[str]:
        return [f"{name} exited with status {proc.returncode}" for name, proc, _ in self.processes
                if proc.poll() is not None]

    def stop(self, timeout: float = 10.0) -> None:
        for _, proc, _ in reversed(self.processes):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for _, proc, log in reversed(self.processes):
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()  # a hung node; SIGKILL may leave /dev/shm/fastrtps_* behind
                proc.wait()
            log.close()


def _executable(name: str) -> str:
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    from shutil import which
    found = which(name)
    if not found:
        raise FileNotFoundError(f"executable {name} not found (is the workspace installed?)")
    return found


def _apply_overrides(scenario: scenarios.Scenario, args: argparse.Namespace) -> scenarios.Scenario:
    delay = scenario.delay
    if args.delay_steps is not None:
        delay = replace(delay, steps=args.delay_steps)
    if args.no_predictor:
        delay = replace(delay, predictor=False)
    return replace(scenario, delay=delay)


def run(args: argparse.Namespace) -> int:
    scenario = _apply_overrides(scenarios.load(args.scenario), args)
    time_limit = args.time_limit or scenario.duration
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    run_dir = args.run_dir or Path("runs") / f"graph_{scenario.name}_{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)

    params = node_params.node_parameters(scenario, time_origin=0.0)
    params[node_params.LINK_NODE].update(jitter=args.jitter, drop_probability=args.drop, seed=args.link_seed)
    record = not args.no_record
    if record:
        params[RECORDER_NODE] = recorder_parameters(run_dir, args, scenario)
    params_file = run_dir / "params.yaml"
    params_file.write_text(node_params.parameters_yaml(params))

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE",)})
    common = ["--params-file", str(params_file), "-p", "use_sim_time:=true"]
    graph = Graph(run_dir, env)

    import rclpy  # after the environment is set
    from los_observer.graph_monitor_node import GraphMonitorNode

    rclpy.init()
    monitor = GraphMonitorNode(scenario)
    status = EXIT_GRAPH_FAILED
    failure = ""
    wall_start = time.monotonic()
    try:
        if record:
            graph.start(RECORDER_NODE, "recorder", common)
        graph.start(node_params.ROBOT_NODE, "robot_sim", common)
        graph.start(node_params.TARGET_NODE, "target_sim", common)
        for sensor in scenario.sensors:
            graph.start(sensor.name, "range_sensor", common)
        graph.start(node_params.OBSERVER_NODE, "observer", common)
        graph.start(node_params.LINK_NODE, "command_link", common)

        deadline = time.monotonic() + args.connect_timeout
        # The recorder's own /clock subscription (use_sim_time) counts in graph_ready's tally.
        extra_clock = 1 if record else 0

        def not_ready() -> list[str]:
            missing = monitor.graph_ready(extra_clock)
            return missing or (monitor.recorder_ready(RECORDER_NODE) if record else [])

        missing = not_ready()
        while missing and not graph.failed():
            if time.monotonic() > deadline:
                failure = "graph did not connect: " + "; ".join(missing)
                break
            rclpy.spin_once(monitor, timeout_sec=0.1)
            missing = not_ready()
        if graph.failed():
            failure = "; ".join(graph.failed())
        if not failure:
            settle = time.monotonic() + 0.5  # let each writer match its readers after discovery
            while time.monotonic() < settle:
                rclpy.spin_once(monitor, timeout_sec=0.05)
            # Four /clock ticks per sample: every node's sample timer (T_s / 4) sees each grid point.
            graph.start(node_params.CLOCK_NODE, "sim_clock",
                        ["-p", f"rate_factor:={args.rate}", "-p", f"step:={scenario.sample_time / 4.0}",
                         # + the recorder's raw /clock subscription, made once sim_clock appears
                         "-p", f"wait_for_subscribers:={len(scenario.sensors) + 5 + 2 * extra_clock}",
                         "-p", f"end_time:={time_limit + 5.0}"])
            print(f"los_graph: scenario {scenario.name}, {len(graph.processes)} processes, rate x{args.rate:g}, "
                  f"ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}, run folder {run_dir}", flush=True)
            last_report = 0.0
            while not monitor.capture.captured and monitor.sim_time < time_limit:
                if graph.failed():
                    failure = "; ".join(graph.failed())
                    break
                rclpy.spin_once(monitor, timeout_sec=0.05)
                if not args.quiet and time.monotonic() - last_report > 2.0 and monitor.target_truth:
                    last_report = time.monotonic()
                    print(f"  sim t = {max(monitor.sim_time, 0.0):7.2f} s   robot-target "
                          f"{monitor.latest_distance:8.2f} m", flush=True)
            if not failure:
                status = EXIT_CAPTURED if monitor.capture.captured else EXIT_NOT_CAPTURED
                # The nodes report once per second of sim time: wait for a report after the end.
                end, deadline = monitor.sim_time, time.monotonic() + 10.0
                reporting = [node_params.LINK_NODE, node_params.ROBOT_NODE, node_params.OBSERVER_NODE]
                while not monitor.diagnostics_newer_than(reporting, end) and time.monotonic() < deadline:
                    rclpy.spin_once(monitor, timeout_sec=0.05)
    except KeyboardInterrupt:
        failure = "interrupted"
    finally:
        graph.stop()
        result = summarise(scenario, monitor, time.monotonic() - wall_start, failure, args)
        monitor.destroy_node()
        rclpy.try_shutdown()
    if record:
        result["bag"] = write_bag_report(run_dir, scenario)
    (run_dir / "result.json").write_text(json.dumps(result, indent=2))
    print(format_result(result))
    if failure:
        print(f"los_graph: error: {failure} (logs in {run_dir})", file=sys.stderr)
    return status


def recorder_parameters(run_dir: Path, args: argparse.Namespace, scenario: scenarios.Scenario) -> dict:
    """The recorder's parameters: every topic into run_dir/bag, with the scenario and the run's
    settings in the bag's custom_data (so that a report or a replay needs the bag alone)."""
    scenario_file = run_dir / "scenario.yaml"
    scenario_file.write_text(run_info.scenario_text(args.scenario, delay_steps=scenario.delay.steps,
                                                    predictor=scenario.delay.predictor))
    run_file = run_dir / "run.json"
    run_file.write_text(json.dumps({"tool": "los_graph", "scenario": scenario.name, "rate_factor": args.rate,
                                    "time_limit": args.time_limit, "jitter": args.jitter, "drop": args.drop,
                                    "link_seed": args.link_seed, "time_origin": 0.0, "run_dir": str(run_dir)}))
    return {"output": str(run_dir / BAG_FOLDER), "compression": args.compression,
            "custom_data_files": [f"{run_info.SCENARIO_KEY}={scenario_file.resolve()}",
                                  f"{run_info.RUN_KEY}={run_file.resolve()}"]}


def write_bag_report(run_dir: Path, scenario: scenarios.Scenario) -> dict:
    """The report from the recorded bag alone: report.json and report.png in the run folder."""
    from los_interfaces_py.bag import store
    from los_observer import bag_report

    bag = run_dir / BAG_FOLDER
    try:
        data = bag_report.read_bag(bag)
        (run_dir / "report.json").write_text(json.dumps(bag_report.summarise_bag(data), indent=2))
        bag_report.plot_report(data, run_dir / bag_report.REPORT_PNG)
        return {"path": str(bag), "messages": store.info(bag).message_count, "report": "report.json",
                "plot": bag_report.REPORT_PNG}
    except (store.BagError, bag_report.BagReportError, scenarios.ScenarioError, OSError, ValueError) as error:
        print(f"los_graph: warning: no report from the bag: {error}", file=sys.stderr)
        return {"path": str(bag), "error": str(error)}


def summarise(scenario, monitor, wall_seconds: float, failure: str, args) -> dict:
    capture = monitor.capture
    link = monitor.diagnostics.get(node_params.LINK_NODE, {})
    robot = monitor.diagnostics.get(node_params.ROBOT_NODE, {})
    observer = monitor.diagnostics.get(node_params.OBSERVER_NODE, {})
    return {
        "scenario": scenario.name, "delay_steps": scenario.delay.steps, "predictor": scenario.delay.predictor,
        "rate_factor": args.rate, "captured": capture.captured, "capture_time": capture.capture_time,
        "miss_distance": capture.miss_distance if math.isfinite(capture.miss_distance) else None,
        "los_deviation_rms": capture.los_deviation_rms, "los_deviation_max": capture.los_deviation_max,
        "target_rmse": monitor.rmse(), "samples": len(monitor.target_truth), "wall_seconds": wall_seconds,
        "link": link, "robot": robot, "observer": observer, "failure": failure or None,
    }


def format_result(result: dict) -> str:
    def row(label: str, value: str) -> str:
        return f"  {label:<36}{value}"

    capture = f"yes, at t = {result['capture_time']:.2f} s" if result["captured"] else "no"
    miss = result["miss_distance"]
    lines = [f"scenario {result['scenario']} (ROS 2 graph, rate x{result['rate_factor']:g}, "
             f"{result['wall_seconds']:.1f} s wall)",
             row("command delay", f"n = {result['delay_steps']}, "
                 + ("predictor on" if result["predictor"] else "no compensation") if result["delay_steps"] else "none"),
             row("captured", capture),
             row("miss distance", "-" if miss is None else f"{miss:.3f} m"),
             row("LOS deviation", f"rms {result['los_deviation_rms']:.3f} m, max {result['los_deviation_max']:.3f} m"),
             row("target position RMSE", ", ".join(f"{k} {v:.3f} m" for k, v in result["target_rmse"].items()))]
    for key in sorted(result["link"]):
        if "delay" in key or "drop" in key:
            lines.append(row(f"link {key}", result["link"][key]))
    for key in sorted(result["robot"]):
        if any(word in key for word in ("late", "early", "age", "applied")):
            lines.append(row(f"robot {key}", result["robot"][key]))
    for key in ("fused_with_missing_sensor", "law_saturated", "rejected_detections"):
        if key in result["observer"]:
            lines.append(row(f"observer {key}", result["observer"][key]))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise scenarios.ScenarioError("--rate: must be > 0")
        if not 0.0 <= args.drop <= 1.0 or args.jitter < 0:
            raise scenarios.ScenarioError("--drop must be in [0, 1] and --jitter >= 0")
        scenarios.load(args.scenario)
    except scenarios.ScenarioError as error:
        print(f"los_graph: error: {error}", file=sys.stderr)
        return EXIT_INVALID
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
