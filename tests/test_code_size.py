"""The house rule on size: no function over 60 lines and no class over 300 lines in the
packages (split by phase; one component per module). Counted from the ``def``/``class`` line
to the last line of its body, docstring and comments included."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("los_interfaces_py", "los_target_sim", "los_robot_sim", "los_observer")
MAX_FUNCTION_LINES = 60
MAX_CLASS_LINES = 300


def _sizes() -> list[tuple[str, str, int]]:
    out = []
    for package in PACKAGES:
        for path in sorted((ROOT / package / package).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    kind = "class" if isinstance(node, ast.ClassDef) else "function"
                    where = f"{path.relative_to(ROOT)}:{node.lineno} {node.name}"
                    out.append((kind, where, node.end_lineno - node.lineno + 1))  # type: ignore[operator]
    return out


def test_no_function_over_60_lines_and_no_class_over_300():
    sizes = _sizes()
    assert len(sizes) > 500  # the walk found the packages
    too_long = [
        f"{kind} {where}: {lines} lines"
        for kind, where, lines in sizes
        if lines > (MAX_CLASS_LINES if kind == "class" else MAX_FUNCTION_LINES)
    ]
    assert not too_long, "\n".join(too_long)
