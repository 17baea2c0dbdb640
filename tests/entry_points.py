"""Many command lines of one installed console script in one process: ``run_cases(exe, cases)``.

A case that checks how a command line refuses bad input costs about a second as its own
process, nearly all of it the imports (numpy, scipy, the packages). This runs every case of one
executable in one child process instead: the child loads the script's entry point as the
console script does (``importlib.metadata``), and for each case sets ``sys.argv`` (the program
name argparse prints is the executable's), the working folder, and captures stdout and stderr,
then calls it; its exit status is the console script's (``sys.exit(main())``: the return value,
or SystemExit's code; an uncaught exception prints its traceback and gives 1).

For the rejections only (each case ends while the command line or the scenario is read): a case
that would start a node or a graph belongs in a process of its own.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from support import find_executable

TIMEOUT = 120.0  # [s] for all the cases of one executable together


@dataclass(frozen=True)
class Case:
    """One command line: its arguments and the folder it runs in."""

    args: list[str]
    cwd: Path


@dataclass(frozen=True)
class Outcome:
    """What the command line did: exit status, stdout, stderr."""

    status: int
    out: str
    err: str

    @property
    def lines(self) -> list[str]:
        """stderr's non-empty lines."""
        return [line for line in self.err.splitlines() if line.strip()]


def run_cases(exe: str, cases: list[Case], env: dict[str, str] | None = None) -> list[Outcome]:
    """Each case of console script ``exe`` in one child process, in order."""
    path = find_executable(exe)
    assert path, f"{exe} is not installed: run make install"
    request = [{"args": c.args, "cwd": str(c.cwd)} for c in cases]
    done = subprocess.run(
        [sys.executable, __file__, exe, path],
        input=json.dumps(request),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    return [Outcome(**row) for row in json.loads(done.stdout)]


def _exit_status(code: object) -> tuple[int, str]:
    """sys.exit's status for ``code``, and what it prints (a non-integer code is printed)."""
    if code is None:
        return 0, ""
    if isinstance(code, int):
        return code, ""
    return 1, f"{code}\n"


def _one(main, exe_path: str, case: dict) -> dict:
    out, err = io.StringIO(), io.StringIO()
    sys.argv = [exe_path, *case["args"]]
    os.chdir(case["cwd"])
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status, text = _exit_status(main())
        except SystemExit as stop:
            status, text = _exit_status(stop.code)
        except Exception:  # noqa: BLE001 -- what the console script would print
            status, text = 1, traceback.format_exc()
        sys.stderr.write(text)
    return {"status": status, "out": out.getvalue(), "err": err.getvalue()}


def _child(exe: str, exe_path: str) -> None:
    from importlib.metadata import entry_points

    (point,) = [p for p in entry_points(group="console_scripts") if p.name == exe]
    main = point.load()
    results = [_one(main, exe_path, case) for case in json.loads(sys.stdin.read())]
    sys.stdout.write(json.dumps(results))


if __name__ == "__main__":
    _child(sys.argv[1], sys.argv[2])
