"""What the reports share (pure, no role of its own): the machine line, the header of a
measured table, markdown tables, ``fmt`` of a number and the command line that produced a table.
The evaluation commands and the benchmarks both import it; it imports none of the roles."""

from __future__ import annotations

import math
import os
import platform
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_line() -> str:
    """One line: date (UTC), cores, CPU model, Python, numpy, load average at the start."""
    import numpy

    try:
        load = ", load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    except OSError:
        load = ""
    blas = "".join(
        f", {k}={os.environ[k]}"
        for k in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
        if k in os.environ
    )
    return (
        f"{datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}; "
        f"{os.cpu_count()} cores, {cpu_model()}, "
        f"Python {platform.python_version()}, numpy {numpy.__version__}{blas}{load}"
    )


def header(title: str, command: str) -> str:
    return f"### {title}\n\n`{command}` -- {machine_line()}\n"


def fmt(value: float | int | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def markdown_table(columns: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def command_line(prog: str, argv: Sequence[str] | None) -> str:
    args = list(sys.argv[1:] if argv is None else argv)
    return " ".join([f".venv/bin/{prog}", *args])
