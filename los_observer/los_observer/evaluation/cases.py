"""What the Monte Carlo commands (``los_evaluate``, ``los_sweep``) share (pure): the
scenarios named on the command line (and the files of a folder named), the estimator choice,
the runs of one case, and their one-line input errors."""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import BatchResult, simulate_batch

HISTORY_SECONDS = 60.0  # history kept per run (the runs go on to the scenario's duration)
SKIP_SECONDS = 2.0  # the one-point start transient left out of the overall numbers
ESTIMATORS = ("file", "paper", "default")


class EvaluationInputError(ValueError):
    """An option of a Monte Carlo command is invalid; the message names it."""


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        """argparse's own errors on one line (no usage block), exit status 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def _natural(path: Path) -> list[str | int]:
    """A sort key in which runs of digits count by value (``x_2`` before ``x_10``)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def scenario_files(names: Sequence[str]) -> list[str]:
    """The names with each folder among them replaced by its ``*.yaml`` files, sorted by name
    (numbers by value: ``sharp_0_2`` before ``sharp_0_10``); EvaluationInputError for a
    folder without one."""
    out: list[str] = []
    for name in names:
        folder = Path(name)
        if not folder.is_dir():
            out.append(name)
            continue
        files = sorted((p for p in folder.glob("*.yaml") if p.is_file()), key=_natural)
        if not files:
            raise EvaluationInputError(f"{name}: a folder without a *.yaml scenario file")
        out += [str(p) for p in files]
    return out


def load_scenarios(names: Sequence[str]) -> list[scenarios.Scenario]:
    """The scenarios named (bundled names or YAML files; ``ScenarioError`` naming the file and
    key), a name given twice made unique as NAME#1, NAME#2 (by position)."""
    loaded = [scenarios.load(name) for name in names]
    seen = [s.name for s in loaded]
    return [
        s if seen.count(s.name) == 1 else dataclasses.replace(s, name=f"{s.name}#{i + 1}")
        for i, s in enumerate(loaded)
    ]


def with_estimator(scenario: scenarios.Scenario, estimator: str) -> scenarios.Scenario:
    """The scenario with the estimator ``--estimator`` names (``file``: its own)."""
    if estimator in ("paper", "default"):  # the presets (scenario.PRESETS)
        return scenario.with_estimation(preset=estimator)
    return scenario


def history_steps(scenario: scenarios.Scenario) -> int:
    """The steps of history kept per run (``HISTORY_SECONDS``)."""
    return int(math.ceil(HISTORY_SECONDS / scenario.sample_time))


def skip_steps(scenario: scenarios.Scenario) -> int:
    """The start steps left out of the overall numbers (``SKIP_SECONDS``)."""
    return int(round(SKIP_SECONDS / scenario.sample_time))


def run(
    scenario: scenarios.Scenario, runs: int, first_seed: int = 0, **kwargs: Any
) -> BatchResult:
    """``runs`` Monte Carlo runs of ``scenario`` on seeds first_seed .. first_seed + runs - 1."""
    return simulate_batch(
        scenario,
        list(range(first_seed, first_seed + runs)),
        history_steps=history_steps(scenario),
        **kwargs,
    )
