"""Small helpers shared by the test files."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path


def find_executable(name: str) -> str | None:
    """An executable from this interpreter's environment (the venv's bin/), else from PATH."""
    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    return shutil.which(name, path=search)


def ros_env(domain_id: int) -> dict[str, str]:
    """The environment of one test graph: its own ROS_DOMAIN_ID, discovery on the local host."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


#: For a free-running graph run that the machine stalled (not timing-exact): the capture still
#: comes, within this much of the offline one [s] (measured: a 0.3 s wall stall of the observer
#: at x5 moved 6.4's capture by 6.7 s). Lockstep runs are exact: no tolerance.
STALLED_CAPTURE_TOLERANCE = 10.0


def timing_exact(run: dict) -> bool:
    """Whether a graph run's (or group's) diagnostics say every command acted at its stamp's
    tick and every sample was fused with every sensor: then it must equal the offline run."""
    return (
        run["robot"]["commands_late"] == "0"
        and run["observer"]["fused_with_missing_sensor"] == "0"
    )


def stall_description(run: dict) -> str:
    """One line on why a run was not timing-exact, from its robot's and observer's diagnostics."""
    robot = run["robot"]
    return (
        f"not timing-exact: {robot['commands_late']} commands late "
        f"(max {robot.get('max_command_lateness_ms')} "
        f"ms after their stamp, last stamped {robot.get('last_late_command_stamp')} s), "
        f"{run['observer']['fused_with_missing_sensor']} samples fused with a missing sensor"
    )


def assert_parameter_error(node, exe: str, name: str, within: float = 10.0) -> None:
    """A node process (tests/integration NodeProcess) exits by itself with status 2 and one
    stderr line naming parameter ``name``."""
    node.proc.wait(timeout=within)  # TimeoutExpired fails the test
    code, out, err = node.stop()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith(f"{exe}: invalid parameter {name}:"), err


#: Example 6.4 with four sensors, the target farther out and the default estimator (its health
#: monitor on): the scenario of the corrupted-sensor checks.
REDUNDANT_SCENARIO = Path(__file__).resolve().parent / "data" / "redundant_sensors.yaml"


def fuse_one(states, blocks, rule: str = "scalar"):
    """One run's estimates (N, n) and blocks (N, N, n, n) fused by the core's
    ``fusion.fuse_batch``: its result for that run (``FusedBatch`` without the runs axis)."""
    import numpy as np

    from los_observer.observer.core.fusion import FusedBatch, fuse_batch

    fused = fuse_batch(np.asarray(states)[None], np.asarray(blocks)[None], rule)
    return FusedBatch(fused.state[0], fused.covariance[0], fused.weights[0], fused.failed[0])


def track_one(tracker, t: float, measurements):
    """One run's tracker step from {sensor index: [range, bearing]} (as ``Observer.step_one``
    takes it): ``FusionTracker.step`` and the step's one-run view; None before a start."""
    from los_observer.observer.core.tracker import measurement_arrays

    step = tracker.step(t, *measurement_arrays(measurements, tracker.n_sensors))
    return None if step is None else step.run(0)
