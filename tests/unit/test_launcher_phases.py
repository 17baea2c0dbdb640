"""los_graph's phases one at a time, without ROS: the plan of a bundled scenario (nodes,
parameters, groups, faults), the options' errors (exit status 2, one line), the supervise and
connect loops on fake monitors and processes (the time is the fakes': no sleeps), and the
result, table and exit status from synthetic observations."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios
from los_observer.bringup import launcher, session
from los_observer.bringup.plan import NodeLaunch, plan_launch
from los_observer.bringup.processes import Graph
from los_observer.bringup.results import (
    EXIT_CAPTURED,
    EXIT_GRAPH_FAILED,
    EXIT_NOT_CAPTURED,
    LAUNCHER_PROCESS,
    GroupObservation,
    RunRecord,
    assemble_result,
    collect,
    cpu_usage,
    exit_status,
    format_result,
    is_nominal,
    summarise,
)

NOW = datetime(2024, 5, 6, 7, 8, 9, tzinfo=UTC)
LOCAL = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "61"}


@pytest.fixture(scope="module")
def scenario_6_4() -> scenarios.Scenario:
    return scenarios.load("6.4")


def make_plan(scenario, *options: str, environ=None, run_dir: Path | None = None):
    argv = ["6.4", *options] + (["--run-dir", str(run_dir)] if run_dir else [])
    args = launcher.build_parser().parse_args(argv)
    return plan_launch(args, scenario, now=NOW, environ=LOCAL if environ is None else environ)


# --------------------------------------------------------------------------- plan
def test_plan_modules_import_no_rclpy():
    code = (
        "import sys\n"
        "import los_observer.bringup.launcher, los_observer.bringup.plan\n"
        "import los_observer.bringup.results, los_observer.bringup.session\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'std_srvs')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_plan_of_one_group_lists_every_node_in_start_order(scenario_6_4, tmp_path):
    run_dir = tmp_path / "run"
    plan = make_plan(scenario_6_4, "--rate", "4", "--free-running", run_dir=run_dir)
    assert plan.labels == [
        "recorder",
        "robot_sim",
        "target_sim",
        "sensor_1",
        "sensor_2",
        "observer",
        "command_link",
        "sim_clock",
    ]
    assert [n.executable for n in plan.nodes] == [
        "recorder",
        "robot_sim",
        "target_sim",
        "range_sensor",
        "range_sensor",
        "observer",
        "command_link",
        "sim_clock",
    ]
    observer = plan.nodes[5]
    assert observer.arguments() == [
        "--ros-args",
        "-r",
        "__node:=observer",
        "--params-file",
        str(run_dir / "params.yaml"),
        "-p",
        "use_sim_time:=true",
    ]
    assert observer.log_name == "observer.log"
    assert plan.observer_labels == ["observer"] and not plan.grouped
    assert plan.time_limit == scenario_6_4.duration and plan.rate == 4.0
    assert not run_dir.exists()  # the plan writes nothing


def test_plan_holds_the_clock_until_every_subscription_and_ends_it_after_the_drain(scenario_6_4):
    plan = make_plan(
        scenario_6_4, "--rate", "4", "--jitter", "0.25", "--time-limit", "30", "--free-running"
    )
    link = plan.parameters["command_link"]
    assert plan.drain_seconds == pytest.approx(link["delay"] + 0.25 + 0.5 / 4.0)
    # One group: its 6 nodes and its monitor, the recorder's node and its raw subscription.
    assert plan.clock_subscribers == 6 + 1 + 1 and plan.clock_wait == 6 + 1 + 1 + 1
    clock = plan.nodes[-1]
    assert clock.label == "sim_clock"
    assert clock.arguments() == [
        "--ros-args",
        "-r",
        "__node:=sim_clock",
        "-p",
        "rate_factor:=4.0",
        "-p",
        "step:=0.125",
        "-p",
        "wait_for_subscribers:=9",
        "-p",
        "wait_for_start:=true",
        "-p",
        f"end_time:={30.0 + 5.0 + plan.drain_seconds}",
    ]


def test_plan_parameters_carry_the_link_options_and_the_silences(scenario_6_4):
    plan = make_plan(
        scenario_6_4,
        "--drop",
        "0.2",
        "--jitter",
        "0.5",
        "--link-seed",
        "3",
        "--silence",
        "sensor_2:5:10",
        "--silence",
        "sensor_2:20:25",
    )
    params = plan.parameters
    assert set(params) == {
        "target_sim",
        "sensor_1",
        "sensor_2",
        "observer",
        "command_link",
        "robot_sim",
        "recorder",
    }
    link = params["command_link"]
    assert (link["jitter"], link["drop_probability"], link["seed"]) == (0.5, 0.2, 3)
    assert params["sensor_2"]["silent_intervals"] == [5.0, 10.0, 20.0, 25.0]
    assert "silent_intervals" not in params["sensor_1"]
    assert plan.faults.silence == (("sensor_2", 5.0, 10.0), ("sensor_2", 20.0, 25.0))
    assert plan.faults.initial_record() == {
        "silence": [["sensor_2", 5.0, 10.0], ["sensor_2", 20.0, 25.0]]
    }
    assert plan.faults.kill_observer_at is None


def test_plan_applies_the_delay_overrides_to_the_scenario_and_its_bag_copy(scenario_6_4, tmp_path):
    plan = make_plan(scenario_6_4, "--delay-steps", "0", "--no-predictor", run_dir=tmp_path)
    assert (plan.scenario.delay.steps, plan.scenario.delay.predictor) == (0, False)
    assert scenario_6_4.delay.steps == 2  # the loaded scenario is not changed
    files = plan.files()
    copy = scenarios.from_mapping(yaml.safe_load(files[plan.scenario_file]))
    assert (copy.delay.steps, copy.delay.predictor) == (0, False)
    settings = json.loads(files[plan.run_file])
    assert settings["tool"] == "los_graph" and settings["run_dir"] == str(tmp_path)
    recorder = plan.parameters["recorder"]
    assert recorder["output"] == str(tmp_path / "bag")
    assert recorder["custom_data_files"] == [
        f"{run_info.SCENARIO_KEY}={(tmp_path / 'scenario.yaml').resolve()}",
        f"{run_info.RUN_KEY}={(tmp_path / 'run.json').resolve()}",
    ]


def test_plan_without_a_recorder_has_no_recorder_node_nor_its_files(scenario_6_4):
    plan = make_plan(scenario_6_4, "--no-record", "--free-running")
    assert "recorder" not in plan.labels and "recorder" not in plan.parameters
    assert plan.clock_subscribers == 7 and plan.clock_wait == 7
    assert list(plan.files()) == [plan.params_file]
    assert plan.run_dir == Path("runs") / "graph_6.4_20240506T070809Z"


def test_plan_of_two_groups_puts_each_in_its_namespace(scenario_6_4):
    plan = make_plan(scenario_6_4, "--groups", "2", "--kill-observer-at", "15", "--free-running")
    assert plan.grouped and plan.namespaces == ("/g1", "/g2")
    assert plan.labels[0] == "recorder" and plan.labels[-1] == "sim_clock"
    assert plan.labels[1:8] == [
        "g1/robot_sim",
        "g1/target_sim",
        "g1/sensor_1",
        "g1/sensor_2",
        "g1/observer",
        "g1/command_link",
        "g2/robot_sim",
    ]
    assert plan.observer_labels == ["g1/observer", "g2/observer"]
    g2_link = plan.nodes[-2]
    assert g2_link.label == "g2/command_link" and g2_link.log_name == "g2_command_link.log"
    args = g2_link.arguments()
    assert args[:5] == ["--ros-args", "-r", "__node:=command_link", "-r", "__ns:=/g2"]
    assert args[-2:] == ["-r", "/diagnostics:=/g2/diagnostics"]
    assert "/g1/observer" in plan.parameters and "/g2/sensor_2" in plan.parameters
    assert plan.clock_subscribers == 2 * 7 + 1 and plan.clock_wait == 2 * 7 + 2
    assert plan.faults.kill_observer_at == 15.0
    # No YAML aliases (rcl's parser refuses them): every group has its own copy.
    assert "&id" not in plan.files()[plan.params_file]


def test_a_lockstep_plan_makes_every_group_node_a_participant_of_the_clock(scenario_6_4):
    plan = make_plan(scenario_6_4, "--rate", "max", "--no-record", "--groups", "2")
    nodes = ["robot_sim", "target_sim", "sensor_1", "sensor_2", "observer", "command_link"]
    nodes.append("graph_monitor")  # the launcher's monitor of the group takes part too
    assert plan.lockstep and plan.rate_text == "max"
    assert plan.lockstep_nodes == tuple(f"/g{g}/{n}" for g in (1, 2) for n in nodes)
    for node in plan.nodes[:-1]:  # every node process (the monitors are in the launcher)
        assert node.arguments()[-2:] == ["-p", "lockstep:=true"], node.label
    values = dict(arg.split(":=", 1) for arg in plan.nodes[-1].arguments()[4::2])
    assert values["lockstep"] == "true" and values["max_rate"] == "true"
    assert values["step"] == "0.5" and values["rate_factor"] == "1.0"
    assert values["lockstep_nodes"] == "[" + ", ".join(f"'{n}'" for n in plan.lockstep_nodes) + "]"
    # Each participant's tick subscription on /clock is waited for too.
    assert plan.clock_wait == 2 * 7 + 14
    assert session.announcement(plan).startswith(
        "los_graph: scenario 6.4, 2 groups, 13 processes, lockstep, rate max,"
    )
    paced = make_plan(scenario_6_4, "--rate", "3")
    assert paced.nodes[-1].arguments()[4] == "rate_factor:=3.0" and paced.rate_text == "x3"
    assert "max_rate:=false" in paced.nodes[-1].arguments()


def test_plan_warns_when_localhost_discovery_cannot_join_every_participant(scenario_6_4):
    assert make_plan(scenario_6_4, "--groups", "4").warnings == ()  # 4 * 6 + 3 = 27
    crowded = make_plan(scenario_6_4, "--groups", "5", "--processes", "node")  # 5 * 6 + 3
    assert len(crowded.warnings) == 1 and "33 processes" in crowded.warnings[0]
    subnet = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert (
        make_plan(scenario_6_4, "--groups", "5", "--processes", "node", environ=subnet).warnings
        == ()
    )
    assert make_plan(scenario_6_4, "--groups", "29").warnings == ()  # 29 hosts + 3 = 32
    assert "33 processes" in make_plan(scenario_6_4, "--groups", "30").warnings[0]


def test_past_32_participants_each_group_runs_in_one_group_host(scenario_6_4, tmp_path):
    assert not make_plan(scenario_6_4, "--groups", "4").hosted  # auto: 27 participants
    assert not make_plan(scenario_6_4, "--groups", "5", "--no-record").hosted  # 32
    plan = make_plan(scenario_6_4, "--groups", "6", "--no-record", run_dir=tmp_path)
    assert plan.hosted and [n.label for n in plan.nodes] == [
        *(f"g{i}/group_host" for i in range(1, 7)),
        "sim_clock",
    ]
    host = plan.nodes[1]
    assert host.node_names == [
        f"/g2/{name}"
        for name in ["robot_sim", "target_sim", "sensor_1", "sensor_2", "observer", "command_link"]
    ]
    args = host.arguments()
    assert args[: args.index("--ros-args")] == [
        "robot_sim:robot_sim",
        "target_sim:target_sim",
        "range_sensor:sensor_1",
        "range_sensor:sensor_2",
        "observer:observer",
        "command_link:command_link",
    ]
    assert ["-r", "__ns:=/g2"] == args[args.index("--ros-args") + 1 :][:2]
    assert "__node:=" not in " ".join(args)  # each hosted node names itself
    assert plan.observer_labels == [f"g{i}/group_host" for i in range(1, 7)]
    assert plan.observer_nodes == [f"/g{i}/observer" for i in range(1, 7)]
    # The same nodes, parameters and lockstep participants as one process per node.
    per_node = make_plan(
        scenario_6_4, "--groups", "6", "--no-record", "--processes", "node", run_dir=tmp_path
    )
    assert per_node.parameters == plan.parameters
    assert per_node.lockstep_nodes == plan.lockstep_nodes
    assert sorted(n for launch in per_node.nodes for n in launch.node_names) == sorted(
        n for launch in plan.nodes for n in launch.node_names
    )
    assert make_plan(scenario_6_4, "--processes", "group").hosted  # also for one group


def test_killing_a_hosted_observer_is_an_option_error(scenario_6_4):
    args = launcher.build_parser().parse_args(["6.4", "--groups", "8", "--kill-observer-at", "5"])
    assert launcher.check_options(args, scenario_6_4).startswith(
        "--kill-observer-at: needs the observer in a process of its own (--processes node;"
    )
    args = launcher.build_parser().parse_args(["6.4", "--groups", "2", "--kill-observer-at", "5"])
    assert launcher.check_options(args, scenario_6_4) == ""


def test_plan_sets_the_childrens_environment(scenario_6_4):
    plan = make_plan(scenario_6_4, "--free-running", environ={"ROS_DOMAIN_ID": "61"})
    assert plan.env == {
        "ROS_DOMAIN_ID": "61",
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONUNBUFFERED": "1",
    }
    assert session.announcement(plan) == (
        "los_graph: scenario 6.4, 8 processes, rate x1, ROS_DOMAIN_ID=61, "
        f"run folder {plan.run_dir}"
    )


# --------------------------------------------------------------------------- options
BAD_OPTIONS = [
    (["--rate", "-1"], "--rate"),
    (["--rate", "nan"], "--rate"),
    (["--rate", "fast"], "--rate"),
    (["--groups", "0"], "--groups"),
    (["--groups", "33"], "--groups"),
    (["--drop", "1.5"], "--drop"),
    (["--jitter", "-0.1"], "--jitter"),
    (["--time-limit", "0"], "--time-limit"),
    (["--connect-timeout", "-5"], "--connect-timeout"),
    (["--delay-steps", "-1"], "--delay-steps"),
    (["--link-seed", "-2"], "--link-seed"),
    (["--kill-observer-at", "-1"], "--kill-observer-at"),
    (["--silence", "sensor_2:10:5"], "--silence"),
    (["--silence", "sensor_2:5"], "--silence"),
    (["--compression", "lzma"], "--compression"),
    (["--wait-for-node", "my-viewer"], "--wait-for-node"),
    (["--wait-for-node", "*"], "--wait-for-node"),
    (["--no-such-option"], "--no-such-option"),
]


@pytest.mark.parametrize("options, named", BAD_OPTIONS, ids=[o[0] + o[-1] for o, _ in BAD_OPTIONS])
def test_an_invalid_option_is_one_argparse_line_and_exit_2(options, named, capsys):
    with pytest.raises(SystemExit) as stop:
        launcher.build_parser().parse_args(["6.4", *options])
    assert stop.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("los_graph: error: "), lines
    assert named in lines[0]


def test_rate_max_is_lockstep_only(scenario_6_4):
    args = launcher.build_parser().parse_args(["6.4", "--rate", "max", "--free-running"])
    assert launcher.check_options(args, scenario_6_4) == (
        "--rate max: only in lockstep (leave out --free-running)"
    )
    args = launcher.build_parser().parse_args(["6.4", "--rate", "MAX"])
    assert args.rate == float("inf") and launcher.check_options(args, scenario_6_4) == ""


def test_the_option_types_accept_their_boundaries():
    args = launcher.build_parser().parse_args(
        [
            "6.4",
            "--drop",
            "1",
            "--jitter",
            "0",
            "--groups",
            "32",
            "--kill-observer-at",
            "0",
            "--delay-steps",
            "0",
            "--silence",
            "sensor_1:0:0.5",
        ]
    )
    assert (args.drop, args.jitter, args.groups, args.kill_observer_at) == (1.0, 0.0, 32, 0.0)
    assert args.delay_steps == 0 and args.silence == [("sensor_1", 0.0, 0.5)]


def test_silencing_a_sensor_the_scenario_has_not_is_an_option_error(scenario_6_4, capsys):
    args = launcher.build_parser().parse_args(["6.4", "--silence", "sensor_9:1:2"])
    assert "no sensor sensor_9 in scenario 6.4" in launcher.check_options(args, scenario_6_4)
    with pytest.raises(SystemExit) as stop:
        launcher.main(["6.4", "--silence", "sensor_9:1:2", "--silence", "sensor_1:1:2"])
    assert stop.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "los_graph: error: --silence: no sensor sensor_9 in scenario 6.4 "
        "(sensors: sensor_1, sensor_2)"
    ]


def test_a_bad_scenario_file_stays_a_scenario_error_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nsample_time: [0.5, 1.0\n")
    assert launcher.main([str(path), "--run-dir", str(tmp_path / "run")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"los_graph: error: scenario {path}: ")
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------- supervise, connect
class FakeClock:
    """Sim time (``now``) that advances by ``step`` per executor turn, which takes
    SPIN_SECONDS of steady time (``steady``)."""

    def __init__(self, step: float) -> None:
        self.now, self.step = 0.0, step
        self.steady = 0.0
        self.spins = 0

    def spin_once(self, timeout_sec: float) -> None:
        self.spins += 1
        self.now += self.step
        self.steady += session.SPIN_SECONDS


class FakeLockstep:
    """A monitor's LockstepParticipant: what was held and released, in order."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int | None]] = []

    def hold(self, t_ns: int) -> None:
        self.calls.append(("hold", t_ns))

    def release(self) -> None:
        self.calls.append(("release", None))


class FakeMonitor:
    """What the phases read of a GraphMonitorNode; sim time from a FakeClock."""

    def __init__(self, clock: FakeClock, group: str = "", capture_at: float = math.inf):
        self.clock, self.group, self.capture_at = clock, group, capture_at
        self.target_truth = {0: None}
        self.latest_distance = 12.5
        self.missing: list[str] = []  # what graph_ready answers
        self.nodes: list[str] = []  # the graph's nodes, fully qualified
        self.origin_ns = 0
        self.lockstep = FakeLockstep()

    @property
    def capture(self) -> SimpleNamespace:
        return SimpleNamespace(captured=self.clock.now >= self.capture_at)

    @property
    def sim_time(self) -> float:
        return self.clock.now

    def graph_ready(self, extra_clock_subscribers=0, clock_subscribers=None):
        return list(self.missing)

    def recorder_ready(self, recorder):
        return []

    def endpoints_matched(self, nodes):
        return []

    def get_node_names_and_namespaces(self):
        return [(name.rsplit("/", 1)[1], name.rsplit("/", 1)[0] or "/") for name in self.nodes]

    def count_subscribers(self, topic):
        return 3


class FakeGraph:
    def __init__(self, fail_after_spins: int | None = None, clock: FakeClock | None = None):
        self.killed: list[tuple[str, str]] = []
        self.fail_after, self.clock = fail_after_spins, clock

    def failed(self) -> list[str]:
        if self.fail_after is not None and self.clock.spins >= self.fail_after:
            return ["g1/observer exited with status 1"]
        return []

    def kill_and_restart(self, label: str, why: str) -> None:
        self.killed.append((label, why))

    def cpu_seconds(self):
        return {"observer": 1.0}


def fake_session(plan, clock, monitors, graph=None) -> session.Session:
    return session.Session(
        plan, graph or FakeGraph(), monitors, clock, wall_start=0.0, steady=lambda: clock.steady
    )


def test_supervise_kills_every_observer_once_at_the_time_and_stops_at_the_limit(
    scenario_6_4, capsys
):
    plan = make_plan(
        scenario_6_4, "--groups", "2", "--time-limit", "20", "--kill-observer-at", "15"
    )
    clock = FakeClock(step=0.25)
    graph = FakeGraph()
    record = RunRecord(faults=plan.faults.initial_record())
    monitors = [FakeMonitor(clock, "/g1"), FakeMonitor(clock, "/g2")]
    session.supervise(fake_session(plan, clock, monitors, graph), record)
    # each monitor held the lockstep clock at 15 s until the kill, then let it go
    for monitor in monitors:
        assert monitor.lockstep.calls == [("hold", 15_000_000_000), ("release", None)]
    assert graph.killed == [
        ("g1/observer", "--kill-observer-at 15"),
        ("g2/observer", "--kill-observer-at 15"),
    ]
    assert record.faults == {"observer_killed_at": 15.0}
    assert record.supervised and not record.failure
    assert clock.now == pytest.approx(20.0)  # the time limit ended it
    assert record.cpu_at_clock_start["observer"] == 1.0 and LAUNCHER_PROCESS in record.cpu_at_end
    out = capsys.readouterr().out
    assert "observer killed with SIGKILL and started again" in out
    assert "robot-target g1 12.50  g2 12.50 m" in out


def test_supervise_ends_at_the_capture_of_the_last_group(scenario_6_4):
    plan = make_plan(scenario_6_4, "--groups", "2", "--quiet")
    clock = FakeClock(step=0.5)
    monitors = [FakeMonitor(clock, "/g1", capture_at=10.0), FakeMonitor(clock, "/g2", 12.0)]
    record = RunRecord()
    session.supervise(fake_session(plan, clock, monitors), record)
    assert record.supervised and clock.now == pytest.approx(12.0)


def test_supervise_stops_on_a_failed_process(scenario_6_4):
    plan = make_plan(scenario_6_4, "--quiet")
    clock = FakeClock(step=0.25)
    record = RunRecord()
    graph = FakeGraph(fail_after_spins=3, clock=clock)
    session.supervise(fake_session(plan, clock, [FakeMonitor(clock)], graph), record)
    assert record.failure == "g1/observer exited with status 1" and not record.supervised
    assert clock.spins == 3 and record.cpu_at_end  # sampled at the end all the same


def test_supervise_gives_up_when_the_clock_does_not_start(scenario_6_4):
    plan = make_plan(scenario_6_4, "--quiet", "--connect-timeout", "1e-9")
    clock = FakeClock(step=0.0)  # sim time stays at 0
    record = RunRecord()
    session.supervise(fake_session(plan, clock, [FakeMonitor(clock)]), record)
    assert record.failure.startswith("sim_clock did not start within 1e-09 s")
    seen = f"matched {plan.clock_wait} /clock subscriptions (the launcher sees 3)"
    assert seen in record.failure
    assert not record.supervised and not record.cpu_at_clock_start


def test_connect_names_what_is_missing_when_the_graph_does_not_connect(scenario_6_4):
    plan = make_plan(scenario_6_4, "--connect-timeout", "1e-9")
    clock = FakeClock(step=0.1)
    monitor = FakeMonitor(clock)
    monitor.missing = ["/target/truth: 0/1 publishers"]
    failure = session.connect(fake_session(plan, clock, [monitor]))
    assert failure == "graph did not connect: /target/truth: 0/1 publishers"


def test_the_clock_start_waits_for_the_nodes_of_wait_for_node(scenario_6_4):
    plan = make_plan(scenario_6_4, "--wait-for-node", "viewer", "--wait-for-node", "/lab/logger")
    assert plan.wait_for_nodes == ("/viewer", "/lab/logger")
    clock = FakeClock(step=0.1)
    monitor = FakeMonitor(clock)
    fake = fake_session(plan, clock, [monitor])
    monitor.nodes = ["/observer", "/lab/viewer"]  # not the root's viewer
    assert session.not_ready(fake) == [
        "node /viewer (--wait-for-node) not in the graph",
        "node /lab/logger (--wait-for-node) not in the graph",
    ]
    monitor.nodes += ["/viewer", "/lab/logger"]
    assert session.not_ready(fake) == []
    monitor.missing = ["/target/truth: 0/1 publishers"]  # the graph's own paths come first
    assert session.not_ready(fake) == ["/target/truth: 0/1 publishers"]


def test_not_ready_reports_the_clock_line_of_many_groups_once(scenario_6_4):
    plan = make_plan(scenario_6_4, "--groups", "2", "--no-record")
    clock = FakeClock(step=0.1)
    monitors = [FakeMonitor(clock, "/g1"), FakeMonitor(clock, "/g2")]
    for m in monitors:
        m.missing = ["/clock: 3/14 subscribers", f"{m.group}/robot/cmd: 0/1 publishers"]
    assert session.not_ready(fake_session(plan, clock, monitors)) == [
        "/clock: 3/14 subscribers",
        "/g1/robot/cmd: 0/1 publishers",
        "/g2/robot/cmd: 0/1 publishers",
    ]


def test_progress_line_of_one_group():
    assert (
        session.progress_line(-0.1, [("", 158.694)])
        == "  sim t =    0.00 s   robot-target   158.69 m"
    )


# --------------------------------------------------------------------------- collect, finish
def observation(group="", captured=True, samples=80, **diagnostics) -> GroupObservation:
    return GroupObservation(
        group=group,
        captured=captured,
        capture_time=39.77 if captured else None,
        miss_distance=1.739 if captured else math.inf,
        los_deviation_rms=7.958,
        los_deviation_max=23.828,
        target_rmse={"fused": 0.42, "sensor_1": 0.454},
        samples=samples,
        diagnostics=diagnostics,
    )


def test_summarise_maps_each_nodes_diagnostics_and_an_infinite_miss_to_none(scenario_6_4):
    seen = observation(
        captured=False,
        command_link={"dropped": "4"},
        robot_sim={"commands_late": "0"},
        sensor_2={"silenced": "10"},
        sim_clock={"achieved_rate_factor": "3.98"},
    )
    result = summarise(scenario_6_4, seen, 19.1, "", 4.0)
    assert result["miss_distance"] is None and result["capture_time"] is None
    assert result["link"] == {"dropped": "4"} and result["robot"] == {"commands_late": "0"}
    assert result["observer"] == {} and result["clock"] == {"achieved_rate_factor": "3.98"}
    assert result["sensors"] == {"sensor_1": {}, "sensor_2": {"silenced": "10"}}
    assert result["failure"] is None and result["rate_factor"] == 4.0


def test_cpu_usage_shares_and_a_restarted_process():
    table = cpu_usage(
        {"observer": 11, "robot_sim": 12},
        {"observer": 5.0, "robot_sim": 1.0},
        {"observer": 0.5, "robot_sim": 3.0, "los_graph": 2.0},
        (100.0, 110.0),
    )
    assert table["run_wall_seconds"] == 10.0
    processes = table["processes"]
    assert processes["robot_sim"] == {
        "pid": 12,
        "cpu_seconds": 3.0,
        "run_cpu_seconds": 2.0,
        "run_cpu_share": 0.2,
    }
    assert processes["observer"]["run_cpu_seconds"] is None  # started again: CPU began anew
    assert processes["los_graph"]["run_cpu_seconds"] is None  # no sample at the clock start
    assert cpu_usage({}, {}, {"x": 1.0}, (math.nan, 5.0))["run_wall_seconds"] is None


def test_assemble_result_adds_the_faults_and_the_cpu_table(scenario_6_4):
    plan = make_plan(
        scenario_6_4, "--rate", "4", "--silence", "sensor_2:5:10", "--kill-observer-at", "15"
    )
    record = RunRecord(
        faults={**plan.faults.initial_record(), "observer_killed_at": 15.0},
        supervised=True,
        cpu_at_clock_start={"observer": 1.0},
        cpu_at_end={"observer": 3.0},
        clock_started_wall=10.0,
        ended_wall=20.0,
        wall_seconds=25.0,
        pids={"observer": 42},
        observations=[observation()],
    )
    result = assemble_result(plan, record)
    assert result["faults"] == {
        "silence": [["sensor_2", 5.0, 10.0]],
        "observer_killed_at": 15.0,
        "kill_observer_at": 15.0,
    }
    assert result["processes"]["observer"]["run_cpu_share"] == pytest.approx(0.2)
    assert result["wall_seconds"] == 25.0 and result["captured"]
    assert exit_status(result, record) == EXIT_CAPTURED
    table = format_result(result)
    assert "captured                            yes, at t = 39.77 s" in table
    assert (
        "faults injected                     sensor_2 silent 5-10 s; observer killed and "
        "restarted at t = 15.00 s"
    ) in table
    # No fault asked for: no "faults" entry (a silence alone gives kill_observer_at None).
    plain = RunRecord(supervised=True, observations=[observation()])
    assert "faults" not in assemble_result(make_plan(scenario_6_4), plain)
    silenced = make_plan(scenario_6_4, "--silence", "sensor_1:1:2")
    plain.faults = silenced.faults.initial_record()
    assert assemble_result(silenced, plain)["faults"] == {
        "silence": [["sensor_1", 1.0, 2.0]],
        "kill_observer_at": None,
    }


def test_the_result_of_two_groups_captures_only_when_both_did(scenario_6_4):
    plan = make_plan(scenario_6_4, "--groups", "2")
    record = RunRecord(
        supervised=True,
        wall_seconds=30.0,
        observations=[
            observation("/g1", samples=80, robot_sim={"commands_late": "2"}),
            observation("/g2", captured=False, samples=75),
        ],
    )
    result = assemble_result(plan, record)
    assert result["groups"] == 2 and set(result["group_results"]) == {"g1", "g2"}
    assert not result["captured"] and result["samples"] == 75
    assert result["group_results"]["g1"]["robot"] == {"commands_late": "2"}
    assert exit_status(result, record) == EXIT_NOT_CAPTURED
    rows = format_result(result).splitlines()
    assert len(rows) == 4 and rows[2].split()[:3] == ["g1", "39.77", "s"]
    assert rows[3].split()[:2] == ["g2", "no"]


NOMINAL_DIAGNOSTICS = {
    "command_link": {
        "configured_delay_ms": "500.000",
        "applied_delay_max_ms": "0.000",
        "applied_delay_count": "49",
        "drop_probability": "0",
        "dropped": "0",
    },
    "robot_sim": {
        "commands_applied": "49",
        "commands_early": "50",
        "commands_late": "0",
        "command_timeouts": "0",
        "max_command_age_ms": "12.500",
        "max_command_lateness_ms": "nan",
        "last_late_command_stamp": "none",
    },
    "observer": {"fused_with_missing_sensor": "0", "coasted_samples": "0", "time_resets": "0"},
    "sim_clock": {"achieved_rate_factor": "3.98", "slipped_steps": "0"},
}


@pytest.mark.parametrize(
    "label, value, nominal",
    [
        ("robot commands_late", "0", True),
        ("robot commands_late", "3", False),
        ("robot max_command_lateness_ms", "nan", True),
        ("robot max_command_lateness_ms", "125.000", False),
        ("robot last_late_command_stamp", "none", True),
        ("robot last_late_command_stamp", "9.000", False),
        ("link applied_delay_max_ms", "0.000", True),
        ("link applied_delay_max_ms", "750.000", True),  # activity, not a problem
        ("link configured_delay_ms", "500.000", True),
        ("link drop_probability", "0.2", False),  # a fault asked for
        ("robot commands_early", "50", True),
        ("robot commands_applied", "49", True),
        ("robot commands_applied", "0", False),  # nothing reached the robot
        ("observer coasted_samples", "18", False),
        ("observer noise_scale_target", "1.0", True),  # the file's process noise
        ("observer noise_scale_target", "37.5", False),
    ],
)
def test_a_diagnostic_is_nominal_when_it_says_nothing_went_wrong(label, value, nominal):
    assert is_nominal(label, value) is nominal


def test_the_table_prints_the_result_and_only_what_is_not_nominal(scenario_6_4):
    """The table after a clean run is the result alone; a problem count above zero, a clock
    that did not hold the rate, a sensor fault each add their row; --verbose prints every row
    (result.json keeps them all)."""
    plan = make_plan(scenario_6_4, "--rate", "4")
    clean = RunRecord(supervised=True, observations=[observation(**NOMINAL_DIAGNOSTICS)])
    result = assemble_result(plan, clean)
    rows = format_result(result).splitlines()
    assert [row.split("  ")[1].strip() for row in rows[1:]] == [
        "command delay",
        "captured",
        "miss distance",
        "LOS deviation",
        "target position RMSE",
    ]
    verbose = format_result(result, verbose=True)
    assert "  clock achieved rate                 x3.98" in verbose
    assert "  link applied_delay_max_ms           0.000" in verbose
    assert "  robot max_command_lateness_ms       nan" in verbose
    assert result["link"]["applied_delay_max_ms"] == "0.000"  # in result.json all the same
    diagnostics = {
        **NOMINAL_DIAGNOSTICS,
        "robot_sim": {**NOMINAL_DIAGNOSTICS["robot_sim"], "commands_late": "2"},
        "sim_clock": {"achieved_rate_factor": "2.10", "slipped_steps": "3"},
        "sensor_2": {"silenced": "10"},
    }
    troubled = RunRecord(supervised=True, observations=[observation(**diagnostics)])
    extra = format_result(assemble_result(plan, troubled)).splitlines()[6:]
    assert extra == [
        "  clock achieved rate                 x2.10, 3 /clock steps slipped (the machine was "
        "busy)",
        "  robot commands_late                 2",
        "  sensor_2 silenced                   10",
    ]
    slow = {**NOMINAL_DIAGNOSTICS, "sim_clock": {"achieved_rate_factor": "3.70"}}
    slow_run = RunRecord(supervised=True, observations=[observation(**slow)])
    assert "clock achieved rate" in format_result(assemble_result(plan, slow_run))


def test_los_graph_verbose_reaches_the_plan(scenario_6_4):
    assert make_plan(scenario_6_4, "--verbose").verbose
    assert not make_plan(scenario_6_4).verbose


def test_a_run_that_was_not_supervised_to_its_end_exits_3(scenario_6_4):
    record = RunRecord(failure="graph did not connect: x", observations=[observation()])
    result = assemble_result(make_plan(scenario_6_4), record)
    assert result["failure"] == "graph did not connect: x"
    assert exit_status(result, record) == EXIT_GRAPH_FAILED  # even with a capture recorded


def test_collect_writes_result_json_without_a_bag(scenario_6_4, tmp_path):
    plan = make_plan(scenario_6_4, "--no-record", run_dir=tmp_path)
    record = RunRecord(supervised=True, wall_seconds=3.0, observations=[observation()])
    result = collect(plan, record)
    assert "bag" not in result
    assert json.loads((tmp_path / "result.json").read_text()) == json.loads(json.dumps(result))


def test_a_missing_executable_fails_the_start_with_one_reason(scenario_6_4, tmp_path):
    plan = replace(
        make_plan(scenario_6_4, run_dir=tmp_path),
        nodes=(NodeLaunch("robot_sim", "no_such_los_executable"),),
    )
    graph = Graph(tmp_path, {})
    started = session.start_processes(fake_session(plan, FakeClock(0.0), [], graph))
    assert started == "executable no_such_los_executable not found (is the workspace installed?)"
    assert graph.processes == [] and not list(tmp_path.iterdir())


# --------------------------------------------------------------------------- --corrupt
def test_corrupt_sets_the_sensors_corruption_parameters_and_the_fault_record(scenario_6_4):
    plan = make_plan(
        scenario_6_4,
        "--corrupt",
        "sensor_2:5:25",
        "--corrupt",
        "sensor_2:30:31",
        "--corrupt",
        "sensor_1:2:3:stale",
    )
    params = plan.parameters
    assert params["sensor_2"]["corrupt_intervals"] == [5.0, 25.0, 30.0, 31.0]
    assert params["sensor_2"]["corruption"] == "random"  # the default kind
    sensor_1 = params["sensor_1"]
    assert (sensor_1["corrupt_intervals"], sensor_1["corruption"]) == ([2.0, 3.0], "stale")
    assert plan.faults.initial_record() == {
        "corrupt": [
            ["sensor_2", 5.0, 25.0, "random"],
            ["sensor_2", 30.0, 31.0, "random"],
            ["sensor_1", 2.0, 3.0, "stale"],
        ]
    }
    assert "corrupt_intervals" not in make_plan(scenario_6_4).parameters["sensor_2"]


@pytest.mark.parametrize(
    "spec, message",
    [
        ("sensor_2:5", "expected SENSOR:START:END[:KIND]"),
        ("sensor_2:5:4", "0 <= START < END"),
        ("sensor_2:5:6:jam", "KIND must be one of offset, random, stale"),
    ],
)
def test_a_bad_corrupt_option_is_one_argparse_line(spec, message, capsys):
    with pytest.raises(SystemExit) as stop:
        launcher.build_parser().parse_args(["6.4", "--corrupt", spec])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert stop.value.code == 2 and len(lines) == 1 and message in lines[0], lines


def test_corrupting_an_unknown_sensor_or_one_sensor_two_ways_is_an_option_error(scenario_6_4):
    unknown = launcher.build_parser().parse_args(["6.4", "--corrupt", "sensor_9:1:2"])
    assert launcher.check_options(unknown, scenario_6_4) == (
        "--corrupt: no sensor sensor_9 in scenario 6.4 (sensors: sensor_1, sensor_2)"
    )
    mixed = launcher.build_parser().parse_args(
        ["6.4", "--corrupt", "sensor_1:1:2:offset", "--corrupt", "sensor_1:3:4"]
    )
    assert launcher.check_options(mixed, scenario_6_4) == (
        "--corrupt: one kind per sensor, sensor_1 was given offset, random"
    )


def test_the_table_names_the_corruption_and_the_sensor_left_out(scenario_6_4):
    plan = make_plan(scenario_6_4, "--corrupt", "sensor_2:5:25:offset")
    reason = "left out (target: inconsistent: mean NIS 512.0 over 1 report > 18.42)"
    seen = observation(
        sensor_2={"corrupted": "40"},
        observer={
            "health_sensor_1": "ok",
            "health_exclusions_sensor_1": "0",
            "health_sensor_2": reason,
            "health_exclusions_sensor_2": "2",
            "health_recoveries_sensor_2": "1",
            "sensors_disagreeing": "target: sensor_1, sensor_2",
        },
    )
    record = RunRecord(faults=plan.faults.initial_record(), supervised=True, observations=[seen])
    table = format_result(assemble_result(plan, record))
    assert "  sensor_2 corrupted                  40" in table
    assert f"  observer health sensor_2            {reason}; left out 2x, taken back 1x" in table
    assert "health sensor_1" not in table
    assert "  observer sensors disagreeing        target: sensor_1, sensor_2" in table
    assert "faults injected                     sensor_2 corrupted (offset) 5-25 s" in table


def test_a_second_launcher_in_the_same_domain_is_refused_by_the_domain_lock(
    scenario_6_4, tmp_path, monkeypatch
):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plan = make_plan(scenario_6_4)  # ROS_DOMAIN_ID=61 (LOCAL)
    held = len(session._HELD)
    try:
        assert session.hold_domain(plan) == ""
        assert session.hold_domain(plan) == (
            "another los_graph runs in ROS_DOMAIN_ID=61 on this host (it holds "
            f"{tmp_path / 'los_graph_domain_61.lock'}); use another ROS_DOMAIN_ID"
        )
        other = make_plan(scenario_6_4, environ={**LOCAL, "ROS_DOMAIN_ID": "62"})
        assert session.hold_domain(other) == ""  # another domain is free
    finally:
        while len(session._HELD) > held:
            session._HELD.pop().close()


def test_nodes_of_these_names_in_the_graph_are_a_conflict(scenario_6_4):
    plan = make_plan(scenario_6_4, "--no-record")
    monitor = FakeMonitor(FakeClock(step=0.1))
    ours = {name: 0 for launch in plan.nodes for name in launch.node_names}
    monitor.nodes = ["/viewer"]
    assert session._conflict(monitor, plan, ours) == ""
    monitor.nodes = ["/viewer", "/observer", "/sensor_1"]
    assert session._conflict(monitor, plan, ours).startswith(
        "another graph runs in ROS_DOMAIN_ID=61: /observer, /sensor_1 already there"
    )
