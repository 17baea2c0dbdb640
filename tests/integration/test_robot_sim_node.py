"""robot_sim as a real process: truth on the sample grid, commands taking effect at their stamps
(wall time and simulated /clock driven step by step by the probe), diagnostics, bad commands
and parameter validation."""

from __future__ import annotations

import itertools
import math
import time

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from ros_support import Diagnostics
from rosgraph_msgs.msg import Clock
from support import assert_parameter_error

from los_interfaces_py.conversions import clock_message, command_twist, time_to_ns
from los_interfaces_py.ros_params import qos_profile
from los_interfaces_py.topics import CLOCK_QOS, DATA_QOS

TS = 0.1
TS_NS = 100_000_000
MS_NS = 1_000_000
NODE = "robot_sim"


class RobotEnds:
    """The probe's side of robot_sim: commands out, truth and diagnostics in."""

    def __init__(self, probe):
        qos = qos_profile(DATA_QOS)
        self.probe = probe
        self.truth: list[Odometry] = []
        self.cmd = probe.node.create_publisher(TwistStamped, "robot/cmd", qos)
        self.sub = probe.node.create_subscription(Odometry, "robot/truth", self.truth.append, qos)
        self.diagnostics = Diagnostics(probe, NODE)

    def wait_connected(self, more=lambda: True) -> None:
        self.probe.wait_for(
            lambda: (
                self.cmd.get_subscription_count() >= 1
                and self.sub.get_publisher_count() >= 1
                and more()
            ),
            15.0,
            "robot_sim to match the probe",
        )

    def stamps(self) -> list[int]:
        return [time_to_ns(m.header.stamp) for m in self.truth]

    def positions(self) -> list[tuple[float, float]]:
        return [(m.pose.pose.position.x, m.pose.pose.position.y) for m in self.truth]


def nan_command(stamp_ns: int) -> TwistStamped:
    msg = command_twist(stamp_ns, 0.0, 1.0)
    msg.twist.linear.y = math.nan
    return msg


def check_grid(stamps: list[int]) -> None:
    """Every stamp a multiple of T_s, consecutive, none missing or repeated."""
    assert all(s % TS_NS == 0 for s in stamps), [s % TS_NS for s in stamps]
    assert all(b - a == TS_NS for a, b in itertools.pairwise(stamps)), stamps


# --------------------------------------------------------------------------- wall time
@pytest.mark.serial  # on wall time (pytest.ini)
def test_wall_time_past_command_starts_motion_on_the_grid(start_node, probe):
    speed, heading, start = 2.0, 0.5, (1.0, -1.0)
    node = start_node(
        "robot_sim",
        [
            "-p",
            f"speed:={speed}",
            "-p",
            "start:=[1.0, -1.0]",
            "-p",
            f"sample_time:={TS}",
            "-p",
            "diagnostics_period:=0.2",
        ],
    )
    robot = RobotEnds(probe)
    robot.wait_connected()
    probe.wait_for(
        lambda: len(robot.truth) >= 3, 10.0, "3 truth messages while waiting for a command"
    )
    assert all(p == start for p in robot.positions())
    assert all(
        m.twist.twist.linear.x == 0.0 and m.twist.twist.linear.y == 0.0 for m in robot.truth
    )

    sent_ns = probe.node.get_clock().now().nanoseconds
    stamp_ns = sent_ns - 500 * MS_NS  # 0.5 s in the past: late
    robot.cmd.publish(command_twist(stamp_ns, heading, speed))
    probe.wait_for(
        lambda: sum(p != start for p in robot.positions()) >= 8,
        10.0,
        "8 truth messages of a moving robot",
    )

    stamps, positions = robot.stamps(), robot.positions()
    check_grid(stamps)
    first = next(i for i, p in enumerate(positions) if p != start)
    effect_ns = stamps[first - 1]  # the tick the command took effect at: x(k) still the start
    assert effect_ns >= sent_ns - TS_NS and effect_ns - sent_ns <= TS_NS + 100 * MS_NS
    step = (speed * TS * math.cos(heading), speed * TS * math.sin(heading))
    for j, i in enumerate(range(first, len(positions)), start=1):
        assert positions[i] == pytest.approx(
            (start[0] + j * step[0], start[1] + j * step[1]), abs=1e-9
        )
        twist = robot.truth[i].twist.twist.linear
        assert (twist.x, twist.y) == pytest.approx(
            (speed * math.cos(heading), speed * math.sin(heading)), abs=1e-12
        )
    assert robot.truth[-1].header.frame_id == "map" and robot.truth[-1].child_frame_id == "robot"

    # The diagnostics count one late command, its age = effect tick - stamp; a NaN command is
    # rejected.
    robot.cmd.publish(nan_command(sent_ns))
    probe.wait_for(
        lambda: robot.diagnostics.get("commands_rejected") == "1", 5.0, "the NaN command rejected"
    )
    v = robot.diagnostics.values
    print(
        f"\nrobot_sim wall time: command stamped 500 ms before sending took effect at tick "
        f"{effect_ns / 1e9:.1f} s, {(effect_ns - sent_ns) / 1e6:.1f} ms after sending; "
        f"diagnostics: {v}"
    )
    assert (
        v["commands_received"],
        v["commands_applied"],
        v["commands_late"],
        v["commands_early"],
    ) == ("2", "1", "1", "0")
    assert (
        v["last_command_age_ms"]
        == f"{(effect_ns - stamp_ns) / 1e6:.3f}"
        == v["max_command_age_ms"]
    )
    assert "non-finite" in v["last_rejection"]
    n = len(robot.truth)
    probe.wait_for(
        lambda: len(robot.truth) >= n + 3, 5.0, "truth to continue after the bad command"
    )
    check_grid(robot.stamps())
    code, _, err = node.stop()
    assert code == 0 and "Traceback" not in err, err  # Ctrl-C: a clean exit


# --------------------------------------------------------------------------- simulated time
class SimClock:
    """/clock from the probe, advanced step by step; waits for robot_sim to react."""

    def __init__(self, probe, robot: RobotEnds):
        self.probe, self.robot, self.now_ns = probe, robot, 0
        self.pub = probe.node.create_publisher(Clock, "/clock", qos_profile(CLOCK_QOS))

    def publish(self, now_ns: int) -> None:
        self.now_ns = now_ns
        self.pub.publish(clock_message(now_ns))

    def _until(self, condition, what: str, nudge) -> None:
        """Wait for condition, nudging (re-sending the clock: best effort on the robot's side)
        every 0.2 s."""
        deadline = time.monotonic() + 5.0
        while not condition():
            if time.monotonic() > deadline:
                pytest.fail(f"timed out waiting for {what} (clock at {self.now_ns} ns)")
            nudge()
            resend = time.monotonic() + 0.2
            self.probe.wait_for(
                lambda resend=resend: condition() or time.monotonic() > resend, 1.0, what
            )

    def tick(self, k: int) -> None:
        """Advance to t_k and wait until the truth stamped t_k has arrived."""
        self._until(
            lambda: bool(self.robot.stamps()) and self.robot.stamps()[-1] >= k * TS_NS,
            f"truth of tick {k}",
            lambda: self.publish(k * TS_NS),
        )

    def sync(self, key: str, value: str) -> None:
        """Barrier: advance the clock in 1 ms steps (crossing no tick) until the robot's
        diagnostics (published every 1 ms of ROS time) show ``key == value``, e.g. that it has
        received the commands just sent, so the next tick is sure to see them."""
        base, steps = self.now_ns, iter(range(1, 90))
        self.robot.diagnostics.values = {}
        self._until(
            lambda: self.robot.diagnostics.get(key) == value,
            f"robot_sim diagnostics {key} = {value}",
            lambda: self.publish(base + next(steps) * MS_NS),
        )


def expected_positions(
    start, speed, commands: dict[int, float], ticks: int
) -> list[tuple[float, float]]:
    """x(k) for k = 0..ticks of (27), the heading set at tick k by ``commands[k]``, still before
    the first."""
    x, y = start
    heading, out = None, []
    for k in range(ticks + 1):
        out.append((x, y))
        heading = commands.get(k, heading)
        if heading is not None:
            x, y = x + speed * math.cos(heading) * TS, y + speed * math.sin(heading) * TS
    return out


def test_sim_time_commands_take_effect_at_their_stamps(start_node, probe):
    """/clock from the probe; v_R < 0. A: early (stamp 0.5 s, sent at 0.1 s) waits for its stamp;
    B: early (stamp 1.0 s); C: late (stamp 1.25 s, arrives at 1.3 s), applied at 1.4 s with age
    150 ms; D: late and older than C, superseded; E: NaN, rejected."""
    speed, start = -2.0, (3.0, 4.0)
    start_node(
        "robot_sim",
        [
            "-p",
            "use_sim_time:=true",
            "-p",
            "time_origin:=0.0",
            "-p",
            f"speed:={speed}",
            "-p",
            "start:=[3.0, 4.0]",
            "-p",
            f"sample_time:={TS}",
            "-p",
            "diagnostics_period:=0.001",
        ],
    )
    robot = RobotEnds(probe)
    clock = SimClock(probe, robot)
    robot.wait_connected(lambda: clock.pub.get_subscription_count() >= 1)

    def send(stamp_s: float, heading: float) -> None:
        robot.cmd.publish(command_twist(round(stamp_s * 1e9), heading, speed))

    clock.tick(1)  # ticks 0 and 1 in one go: the timer processes every due tick
    send(0.5, 0.3)  # A
    clock.sync("commands_received", "1")
    for k in range(2, 7):
        clock.tick(k)
    send(1.0, 2.0)  # B
    clock.sync("commands_received", "2")
    for k in range(7, 14):
        clock.tick(k)
    send(1.25, -1.0)  # C
    send(1.2, 1.0)  # D
    robot.cmd.publish(nan_command(13 * TS_NS))  # E
    clock.sync("commands_received", "5")
    for k in range(14, 21):
        clock.tick(k)

    stamps = robot.stamps()
    assert stamps[0] == 0
    check_grid(stamps)
    expected = expected_positions(start, speed, {5: 0.3, 10: 2.0, 14: -1.0}, 20)
    got = robot.positions()
    print("\nrobot_sim sim time, x(k) for k = 0..20:")
    for k, (p, e) in enumerate(zip(got, expected)):
        print(
            f"  t = {k * TS:.1f} s  ({p[0]: .6f}, {p[1]: .6f})  "
            f"expected ({e[0]: .6f}, {e[1]: .6f})"
        )
    assert len(got) == 21
    for p, e in zip(got, expected):
        assert p == pytest.approx(e, abs=1e-9)
    assert got[5] == start and got[6] != start  # A waited until its stamp, then v_R T_s per tick
    assert math.dist(got[6], got[7]) == pytest.approx(abs(speed) * TS, abs=1e-12)

    clock.sync("ticks_published", "21")  # fresh diagnostics after tick 20
    v = robot.diagnostics.values
    print(f"  diagnostics: {v}")
    assert (
        v["commands_received"],
        v["commands_applied"],
        v["commands_early"],
        v["commands_late"],
        v["commands_superseded"],
        v["commands_rejected"],
    ) == ("5", "3", "2", "2", "1", "1")
    assert (v["last_command_age_ms"], v["max_command_age_ms"]) == ("150.000", "150.000")


# --------------------------------------------------------------------------- invalid parameters
@pytest.mark.parametrize(
    "arg, name",
    [
        ("speed:=0.0", "speed"),
        ("sample_time:=-0.1", "sample_time"),
        ("start:=[1.0]", "start"),
        ("max_turn_rate:=-1.0", "max_turn_rate"),
        ("command_timeout:=-2.0", "command_timeout"),
    ],
)
def test_invalid_parameter_exits_2_with_one_line_naming_it(start_node, arg, name):
    assert_parameter_error(start_node("robot_sim", ["-p", arg]), "robot_sim", name)
