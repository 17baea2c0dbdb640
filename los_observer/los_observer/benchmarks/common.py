"""What every benchmark shares of the graph: its environment, the executables, and running
``los_graph`` as a subprocess with a result.json to read (the tables and the machine header
are in ``los_observer.reporting``)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path


def ros_environment(domain_id: int | None) -> dict[str, str]:
    """The environment of a benchmark's graph: discovery on this host, the given domain."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update(
        {k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID") if k in env}
    )
    return env


def executable(name: str) -> str:
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"executable {name} not found (is the workspace installed?)")
    return found


@dataclass
class GraphRun:
    returncode: int
    result: dict | None
    stdout: str
    stderr: str
    run_dir: Path


def run_graph(
    args: Sequence[str],
    env: dict[str, str],
    run_dir: Path | None = None,
    timeout: float = 600.0,
    popen_hook=None,
) -> GraphRun:
    """Run ``los_graph ARGS --run-dir DIR --quiet`` and read its result.json.

    ``popen_hook(process)`` is called once the launcher has started and again (with None) when
    it has ended, e.g. to spin a probe node meanwhile; it must return when the process ends."""
    run_dir = Path(run_dir or tempfile.mkdtemp(prefix="los_bench_"))
    run_dir.mkdir(parents=True, exist_ok=True)
    cmd = [executable("los_graph"), *args, "--run-dir", str(run_dir), "--quiet"]
    with (
        open(run_dir / "los_graph.stdout", "w+") as out,
        open(run_dir / "los_graph.stderr", "w+") as err,
    ):
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=err)
        try:
            if popen_hook is not None:
                popen_hook(proc)
            proc.wait(timeout=timeout)
        except BaseException:
            proc.terminate()
            proc.wait(timeout=30)
            raise
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    result_file = run_dir / "result.json"
    result = json.loads(result_file.read_text()) if result_file.is_file() else None
    return GraphRun(proc.returncode, result, stdout, stderr, run_dir)
