"""Issue 6, case 12: every console entry point of the workspace, given an invalid parameter, a
malformed params file, a malformed scenario file, an invalid option value or a missing bag,
exits non-zero with one line on stderr naming what is wrong, and never with a traceback.

Each node case starts the installed executable as its own process (its own session, so that
a hang is killed with everything it started) in the test's ROS domain with discovery on the
local host; the command-line cases of each CLI run in one process of their own
(``entry_points.run_cases``, the console script's entry point called once per case). No case
should get as far as starting a node's spin or a graph: each one is rejected while the command
line, the parameters or the scenario are read.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
from pathlib import Path

import pytest
from entry_points import Case, run_cases
from support import find_executable, ros_env

WORKSPACE = Path(__file__).resolve().parents[2]
VENV_BIN = WORKSPACE / ".venv" / "bin"
BUNDLED = WORKSPACE / "los_interfaces_py" / "los_interfaces_py" / "scenarios"
BAG = WORKSPACE / "bags" / "paper_6_4"  # a committed run of 6.4 (see bags/README.md)
TIMEOUT = 60.0
EXIT_INVALID_PARAMETER = (
    2  # los_interfaces_py.ros_params.EXIT_INVALID_PARAMETER (not imported: no rclpy here)
)

# Every console_scripts entry of los_*/setup.py; test_every_entry_point_is_swept keeps this honest.
NODES = [
    "range_sensor",
    "sim_clock",
    "target_sim",
    "observer",
    "robot_sim",
    "command_link",
    "recorder",
    "player",
]
SCENARIO_CLIS = [
    "los_offline_sim",
    "los_graph",
    "los_bag_report",
    "los_bench_observer",
    "los_bench_latency",
    "los_bench_rate",
    "los_bench_scale",
    "los_evaluate",
    "los_sweep",
]
OTHER_CLIS = ["los_bag", "los_scenario"]
HOSTS = ["group_host"]  # the nodes of one group in one process (test_group_host_*)

ROS_LOG_LINE = re.compile(r"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[\d+\.\d+\] \[")
# rcl's own log line, printed before rclpy.init raises (a malformed --params-file).
RCL_LOG_LINE = re.compile(r"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[\d+\.\d+\] \[rcl\]: ")


def run(exe: str, args: list[str], domain_id: int, cwd: Path) -> tuple[int, list[str], str]:
    """Run ``exe args`` to its end; returns (exit status, non-empty stderr lines, stderr).
    A process still running after TIMEOUT is killed with its whole session and fails the test."""
    path = find_executable(exe)
    assert path, f"{exe} is not installed: run make install"
    env = ros_env(domain_id)
    env["PATH"] = os.pathsep.join([str(VENV_BIN), env.get("PATH", "")])
    proc = subprocess.Popen(
        [path, *args],
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"{exe} {' '.join(args)} still running after {TIMEOUT} s")
    finally:
        try:  # nothing it started may outlive it
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return proc.returncode, [line for line in err.splitlines() if line.strip()], err


def assert_one_line(
    code: int, lines: list[str], err: str, exe: str, *names: str, status: int | None = None
) -> None:
    assert "Traceback" not in err, err
    assert code != 0, err
    if status is not None:
        assert code == status, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{exe}: "), err
    for name in names:
        assert name in lines[0], (name, err)


def test_every_entry_point_is_swept():
    scripts = set()
    for setup in WORKSPACE.glob("los_*/setup.py"):
        scripts |= set(re.findall(r"'(\w+) = [\w.]+:main'", setup.read_text()))
    assert scripts == set(NODES + SCENARIO_CLIS + OTHER_CLIS + HOSTS)


# --------------------------------------------------------------- nodes: one invalid parameter each
# (exe, -p override, parameter named): out of range, a wrong type, a value outside the choices.
INVALID_PARAMETERS = [
    ("range_sensor", "range_sensor.sigma_range:=-1.0", "range_sensor.sigma_range"),  # min 0
    ("sim_clock", "rate_factor:=fast", "rate_factor"),  # a string for a double
    ("target_sim", "motion_type:=zigzag", "motion_type"),  # not one of the motion types
    ("observer", "delay_steps:=-1", "delay_steps"),  # integer range [0, 1000]
    ("robot_sim", "command_timeout:=-2.0", "command_timeout"),  # min 0
    ("command_link", "drop_probability:=1.5", "drop_probability"),  # range [0, 1]
    ("recorder", "flush_period:=0.0", "flush_period"),  # min 0.01
    ("player", "rate:=-1.0", "rate"),  # min 1e-6 (bag:= a real bag, set below)
]


@pytest.mark.parametrize(
    "exe, override, name", INVALID_PARAMETERS, ids=[row[0] for row in INVALID_PARAMETERS]
)
def test_node_with_an_invalid_parameter_exits_2_naming_it(
    exe, override, name, domain_id, tmp_path
):
    args = ["--ros-args", "-p", override]
    if exe == "player":
        args += ["-p", f"bag:={BAG}"]
    code, lines, err = run(exe, args, domain_id, tmp_path)
    assert_one_line(
        code, lines, err, exe, f"invalid parameter {name}:", status=EXIT_INVALID_PARAMETER
    )
    assert not list(tmp_path.iterdir())  # the recorder created no bag


# --------------------------------------------------------------- group_host: its nodes' inputs
GROUP = ["robot_sim:robot_sim", "observer:observer", "command_link:command_link"]


@pytest.mark.parametrize(
    "specs, says",
    [
        ([], "no EXECUTABLE:NAME given"),
        (["player:player"], "'player:player': expected EXECUTABLE:NAME with EXECUTABLE one of"),
        (["observer:my-observer"], "'my-observer' is not a node name"),
    ],
)
def test_group_host_with_a_bad_node_spec_exits_2_in_one_line(specs, says, domain_id, tmp_path):
    code, lines, err = run("group_host", [*specs, "--ros-args"], domain_id, tmp_path)
    assert_one_line(code, lines, err, "group_host", says, status=EXIT_INVALID_PARAMETER)


def test_group_host_with_an_invalid_parameter_names_it_and_its_node(domain_id, tmp_path):
    """The nodes before command_link start (their INFO lines), then its invalid parameter
    (from its own section of the parameter file) ends the process in one line."""
    params = tmp_path / "params.yaml"
    params.write_text("/command_link:\n  ros__parameters:\n    drop_probability: 1.5\n")
    args = [*GROUP, "--ros-args", "--params-file", str(params)]
    code, lines, err = run("group_host", args, domain_id, tmp_path)
    ours = [line for line in lines if not ROS_LOG_LINE.match(line)]
    assert "WARN" not in err, err  # the others were given nothing of command_link's
    assert_one_line(
        code,
        ours,
        err,
        "group_host",
        "invalid parameter drop_probability:",
        "(node command_link)",
        status=EXIT_INVALID_PARAMETER,
    )


def test_group_host_with_a_malformed_params_file_exits_2_without_traceback(domain_id, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sample_time: [0.1, 0.2\n")
    args = [*GROUP, "--ros-args", "--params-file", str(params)]
    code, lines, err = run("group_host", args, domain_id, tmp_path)
    ours = [line for line in lines if not RCL_LOG_LINE.match(line)]
    assert_one_line(code, ours, err, "group_host", "invalid arguments:", str(params), status=2)


# ------------------------------------------------------------------ nodes: a malformed params file
# rcl parses --params-file inside rclpy.init(), before any of our code runs: it logs its own
# "[ERROR] [<time>] [rcl]: Failed to parse global arguments" line and rclpy raises RCLError.
# ros_params.init_rclpy (used by run_node and the player's main) turns that into one line
# "<exe>: invalid arguments: ... Couldn't parse params file: '--params-file <path>' ..." and
# exit status 2, so stderr holds rcl's log line plus ours. (A params file that is valid YAML but
# no mapping, e.g. a bare string, is accepted by rcl without a word and the node starts: that
# is rcl's behaviour and not swept here.)
@pytest.mark.parametrize("exe", NODES)
def test_node_with_a_malformed_params_file_exits_2_without_traceback(exe, domain_id, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    sample_time: [0.1, 0.2\n"
    )  # unclosed flow sequence
    code, lines, err = run(exe, ["--ros-args", "--params-file", str(params)], domain_id, tmp_path)
    ours = [line for line in lines if not RCL_LOG_LINE.match(line)]
    assert_one_line(
        code, ours, err, exe, "invalid arguments:", str(params), status=EXIT_INVALID_PARAMETER
    )
    assert len(lines) <= 2, err


def test_a_well_formed_params_file_with_an_invalid_value_names_the_parameter(domain_id, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sample_time: -0.5\n")
    code, lines, err = run(
        "observer", ["--ros-args", "--params-file", str(params)], domain_id, tmp_path
    )
    assert_one_line(
        code,
        lines,
        err,
        "observer",
        "invalid parameter sample_time:",
        status=EXIT_INVALID_PARAMETER,
    )


# ----------------------------------------------------------------- CLIs: a malformed scenario file
def _bundled_6_4_with(old: str, new: str | None) -> str:
    lines = (BUNDLED / "paper_6_4.yaml").read_text().splitlines()
    assert old in lines
    return (
        "\n".join(
            line for line in (new if line == old else line for line in lines) if line is not None
        )
        + "\n"
    )


# (id, file text, what the one line must name besides the file)
MALFORMED_SCENARIOS = [
    ("yaml-syntax", lambda: "name: bad\nsample_time: [0.5, 1.0\n", ["not valid YAML", "line "]),
    (
        "missing-key",
        lambda: _bundled_6_4_with("sample_time: 0.5", None),
        ["sample_time", "required key is missing"],
    ),
    (
        "negative-sample-time",
        lambda: _bundled_6_4_with("sample_time: 0.5", "sample_time: -0.5"),
        ["sample_time", "must be > 0"],
    ),
    (
        "wrong-type",
        lambda: _bundled_6_4_with("  speed: 8.0", "  speed: fast"),
        ["robot.speed", "expected a number"],
    ),
]


def scenario_args(exe: str, path: Path, out: Path) -> list[str]:
    if exe == "los_offline_sim":
        return [str(path), "--no-plot"]
    if exe == "los_graph":
        return [str(path), "--no-record", "--quiet", "--run-dir", str(out)]
    if exe == "los_bag_report":
        return [str(BAG), "--scenario", str(path), "--out", str(out)]
    if exe == "los_evaluate":
        return [str(path), "--out", str(out)]
    if exe == "los_sweep":
        return [str(path), "--serial", "--quiet"]
    return ["--scenario", str(path)]


@pytest.fixture(scope="module")
def rejected(tmp_path_factory, module_domain_id):
    """Every case of the two CLI sweeps below, by (exe, id): (its folder, its Outcome). Each
    executable's cases run in one process of their own (``entry_points.run_cases``: about a
    second of imports each instead of one per case); every case in a folder of its own."""
    cases: dict[str, list[tuple[str, Case]]] = {}
    for kind, text, _ in MALFORMED_SCENARIOS:
        for exe in SCENARIO_CLIS:
            folder = tmp_path_factory.mktemp(f"{exe}-{kind}")
            path = folder / f"{kind}.yaml"
            path.write_text(text())
            args = scenario_args(exe, path, folder / "out")
            cases.setdefault(exe, []).append((kind, Case(args, folder)))
    for case_id, exe, args, _ in INVALID_OPTIONS:
        cases.setdefault(exe, []).append((case_id, Case(args, tmp_path_factory.mktemp(case_id))))
    env = ros_env(module_domain_id)
    env["PATH"] = os.pathsep.join([str(VENV_BIN), env.get("PATH", "")])
    outcomes = {}
    for exe, named in cases.items():
        done = run_cases(exe, [case for _, case in named], env)
        outcomes.update({(exe, name): (case.cwd, o) for (name, case), o in zip(named, done)})
    return outcomes


@pytest.mark.parametrize(
    "kind, names",
    [(kind, names) for kind, _, names in MALFORMED_SCENARIOS],
    ids=[row[0] for row in MALFORMED_SCENARIOS],
)
@pytest.mark.parametrize("exe", SCENARIO_CLIS)
def test_cli_with_a_malformed_scenario_exits_2_naming_the_file_and_key(exe, kind, names, rejected):
    folder, done = rejected[(exe, kind)]
    path = folder / f"{kind}.yaml"
    assert_one_line(done.status, done.lines, done.err, exe, f"scenario {path}", *names, status=2)
    assert not (folder / "out").exists()  # nothing was started or written


# ------------------------------------------------------------------- CLIs: an invalid option value
# (id, exe, args, what the line names or None for argparse's usage + error, which is acceptable)
INVALID_OPTIONS = [
    (
        "los_offline_sim-delay-steps",
        "los_offline_sim",
        ["6.4", "--no-plot", "--delay-steps", "-1"],
        "--delay-steps",
    ),
    ("los_offline_sim-seed-type", "los_offline_sim", ["6.4", "--no-plot", "--seed", "x"], None),
    ("los_graph-rate", "los_graph", ["6.4", "--no-record", "--rate", "-1"], "--rate"),
    ("los_graph-groups", "los_graph", ["6.4", "--no-record", "--groups", "0"], "--groups"),
    ("los_graph-unknown-scenario", "los_graph", ["9.9", "--no-record"], "not a bundled scenario"),
    (
        "los_bag_report-unknown-scenario",
        "los_bag_report",
        [str(BAG), "--scenario", "9.9"],
        "'9.9'",
    ),
    ("los_evaluate-runs", "los_evaluate", ["--runs", "0"], "--runs"),
    ("los_evaluate-runs-type", "los_evaluate", ["--runs", "many"], None),
    ("los_evaluate-unknown-scenario", "los_evaluate", ["9.9"], "not a bundled scenario"),
    ("los_evaluate-fusion", "los_evaluate", ["6.4", "--fusion", "best"], "--fusion"),
    ("los_evaluate-estimator", "los_evaluate", ["6.4", "--estimator", "mine"], "--estimator"),
    ("los_evaluate-delays", "los_evaluate", ["6.4", "--delays", "-1"], "--delays"),
    ("los_bench_observer-steps", "los_bench_observer", ["--steps", "0"], "--steps"),
    ("los_bench_latency-rate", "los_bench_latency", ["--rate", "-1"], "--rate"),
    ("los_bench_latency-pings", "los_bench_latency", ["--executors", "--pings", "0"], "--pings"),
    ("los_bench_rate-repeats", "los_bench_rate", ["--repeats", "0"], "--repeats"),
    ("los_bench_rate-start", "los_bench_rate", ["--start", "-1"], "start"),
    ("los_bench_scale-groups", "los_bench_scale", ["--groups", "0"], "--groups"),
    ("los_bench_scale-rate-type", "los_bench_scale", ["--rate", "fast"], None),
    # los_bag play/record pass options to the player and recorder nodes as parameters.
    (
        "los_bag-play-rate",
        "los_bag",
        ["play", str(BAG), "--rate", "-1"],
        "invalid parameter rate:",
    ),
    (
        "los_bag-record-regex",
        "los_bag",
        ["record", "-e", "(", "-o", "bag"],
        "invalid parameter regex:",
    ),
    ("los_bag-record-compression", "los_bag", ["record", "--compression", "lzma"], None),
    ("los_scenario-family", "los_scenario", ["generate", "nope"], "unknown family 'nope'"),
    ("los_scenario-count", "los_scenario", ["generate", "smooth", "--count", "0"], "--count"),
]


@pytest.mark.parametrize(
    "case_id, exe, args, name", INVALID_OPTIONS, ids=[row[0] for row in INVALID_OPTIONS]
)
def test_cli_with_an_invalid_option_exits_non_zero(case_id, exe, args, name, rejected):
    folder, done = rejected[(exe, case_id)]
    if name is None:  # argparse: usage lines and "<prog>: error: argument ...", status 2
        assert done.status == 2 and "Traceback" not in done.err, done.err
        assert "error: argument" in done.lines[-1], done.err
    else:
        # los_bag play runs the player's main, which names itself "player"
        prog = "player" if args[0] == "play" else exe
        assert_one_line(done.status, done.lines, done.err, prog, name, status=2)
    assert not list(folder.iterdir())  # no bag, run folder or plot


# --------------------------------------------------------------------------- a missing bag
# More bag cases (corrupt, not a bag, los_bag info) are in test_bags.py and test_bag_report.py.
MISSING_BAG = [  # (exe, args, status, what the line says)
    ("los_bag", ["reindex", "{bag}"], 1, "no such folder"),  # los_bag's EXIT_BAG_ERROR
    ("los_bag_report", ["{bag}"], 2, "no such file or directory"),
    ("player", ["--ros-args", "-p", "bag:={bag}"], 2, "no such folder"),
]


@pytest.mark.parametrize(
    "exe, args, status, says", MISSING_BAG, ids=[row[0] for row in MISSING_BAG]
)
def test_a_missing_bag_is_refused_in_one_line(exe, args, status, says, domain_id, tmp_path):
    bag = tmp_path / "no_such_bag"
    code, lines, err = run(exe, [a.format(bag=bag) for a in args], domain_id, tmp_path)
    assert_one_line(code, lines, err, exe, f"{bag}: {says}", status=status)
