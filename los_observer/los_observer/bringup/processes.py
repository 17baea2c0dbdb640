"""The node processes of one ``los_graph`` run: started in plan order, each logging to its own
file in the run folder, stopped in reverse order with SIGINT (SIGKILL only for a hung one)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from shutil import which
from typing import IO

from los_interfaces_py import shm_cleanup
from los_observer.bringup.plan import NodeLaunch


class LaunchError(RuntimeError):
    """A node process could not be started (its executable is missing, say)."""


def process_cpu_seconds(pid: int) -> float | None:
    """User + system CPU time [s] of a live process (/proc/<pid>/stat utime + stime); None
    if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # fields[0] is field 3 (state); utime is field 14, stime 15.
    fields = text[text.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def find_executable(name: str) -> str:
    """A console script from this interpreter's environment, else from PATH."""
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = which(name)
    if not found:
        raise LaunchError(f"executable {name} not found (is the workspace installed?)")
    return found


class Graph:
    """The node processes of one run, by label (``observer``, ``g2/observer``)."""

    def __init__(self, run_dir: Path, env: dict[str, str]) -> None:
        self.run_dir, self.env = run_dir, env
        self.processes: list[tuple[str, subprocess.Popen, IO[str]]] = []
        self.commands: dict[str, list[str]] = {}
        self.stopped: set[str] = set()

    def start(self, launch: NodeLaunch) -> None:
        """Start one node process, its output into <run>/<label>.log."""
        command = [find_executable(launch.executable), *launch.arguments()]
        log = open(self.run_dir / launch.log_name, "w")  # noqa: SIM115 (closed in stop())
        try:
            proc = self._spawn(command, log)
        except OSError:
            log.close()
            raise
        self.commands[launch.label] = command
        self.processes.append((launch.label, proc, log))

    def _spawn(self, command: list[str], log: IO[str]) -> subprocess.Popen:
        return subprocess.Popen(
            command, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )

    def kill_and_restart(self, label: str, why: str) -> None:
        """SIGKILL one process (no clean-up runs in it) and start the same command again,
        logging to the same file; the Fast DDS shared-memory files it leaves in /dev/shm are
        removed."""
        i = next(i for i, (name, _, _) in enumerate(self.processes) if name == label)
        _, proc, log = self.processes[i]
        proc.kill()
        proc.wait()
        stale = shm_cleanup.remove_stale_segments()  # what the killed process could not remove
        log.write(
            f"\n--- los_graph: {label} killed with SIGKILL ({why}; {len(stale)} stale "
            "shared-memory segments removed); started again ---\n"
        )
        log.flush()
        self.processes[i] = (label, self._spawn(self.commands[label], log), log)

    def cpu_seconds(self) -> dict[str, float | None]:
        """CPU time [s] used so far by each process (None for one that has exited)."""
        return {name: process_cpu_seconds(proc.pid) for name, proc, _ in self.processes}

    def pids(self) -> dict[str, int]:
        return {name: proc.pid for name, proc, _ in self.processes}

    def labels(self) -> list[str]:
        return [name for name, _, _ in self.processes]

    def failed(self) -> list[str]:
        """The processes that exited, but for those stopped on purpose (stop_nodes), each with
        its last error line when its log ends with one (``<executable>: ...``)."""
        return [
            f"{name} exited with status {proc.returncode}" + self.last_error(name)
            for name, proc, _ in self.processes
            if proc.poll() is not None and name not in self.stopped
        ]

    def last_error(self, label: str) -> str:
        """ ": <line>" when the process's log ends with a one-line error of its own (e.g. the
        lockstep clock's line naming the node that left), else ""."""
        executable = Path(self.commands[label][0]).name
        log = next((f for name, _, f in self.processes if name == label), None)
        try:
            if log is not None:
                log.flush()
            lines = (self.run_dir / f"{label.replace('/', '_')}.log").read_text().splitlines()
        except OSError:
            return ""
        mine = [line for line in lines if line.startswith(f"{executable}: ")]
        return f": {mine[-1][len(executable) + 2 :]}" if mine else ""

    def running(self, labels: list[str]) -> bool:
        """True while any of the labelled processes is still alive."""
        return any(proc.poll() is None for name, proc, _ in self.processes if name in labels)

    def stop_nodes(self, labels: list[str]) -> None:
        """Send SIGINT to some processes now (``stop`` waits for them); the rest run on."""
        for name, proc, _ in self.processes:
            if name in labels:
                self.stopped.add(name)
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)

    def detach_observers(self, labels: list[str]) -> None:
        """Send SIGUSR1 to some group hosts now: each stops its observer node, the rest of
        the group runs on (``group_host``)."""
        for name, proc, _ in self.processes:
            if name in labels and proc.poll() is None:
                proc.send_signal(signal.SIGUSR1)

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT to every process, newest first; wait for them all within ``timeout``."""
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
