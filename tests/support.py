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


def assert_parameter_error(node, exe: str, name: str, within: float = 10.0) -> None:
    """A node process (tests/integration NodeProcess) exits by itself with status 2 and one
    stderr line naming parameter ``name``."""
    node.proc.wait(timeout=within)  # TimeoutExpired fails the test
    code, out, err = node.stop()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith(f"{exe}: invalid parameter {name}:"), err
