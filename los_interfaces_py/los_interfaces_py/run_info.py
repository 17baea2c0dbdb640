"""What a recorded run carries about itself, in the bag's ``custom_data`` (metadata.yaml).

A bag made by ``los_graph`` holds the scenario it ran (as YAML text, with the run's overrides
applied) and the run's settings (JSON), so that a report or a replay needs the bag alone.
Pure: no rclpy.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from los_interfaces_py import scenario as scenarios

SCENARIO_KEY = "los_scenario"  # YAML text of the scenario as run
RUN_KEY = "los_run"  # JSON: rate factor, link settings, run folder, ...
#: What a bag ran when its scenario does not name an estimation key: bags recorded before a key
#: existed (the keys came with the default estimator, and with the adaptive process noise) ran
#: the paper's estimator (the preset ``paper``: gate, health monitor and adaptive noise off);
#: each key the stored scenario leaves out takes that value. A bag recorded since names every
#: estimation key (``scenario_text``).
RECORDED_BEFORE_ESTIMATORS = dict(scenarios.PRESETS["paper"])


def scenario_text(
    name_or_path: str | Path, delay_steps: int | None = None, predictor: bool | None = None
) -> str:
    """The YAML text of a scenario file (bundled name or path) with the run's delay overrides,
    every estimation key (the file's or the default) so that the bag names its estimator, and
    a file it names (a trajectory's) by its absolute path, so that the text loads anywhere."""
    path = Path(name_or_path)
    if not path.is_file():
        path = scenarios.bundled_path(str(name_or_path))
    raw = yaml.safe_load(path.read_text())
    loaded = scenarios.load(path)
    estimation, motion = loaded.estimation, loaded.target.motion
    raw["estimation"] = {key: getattr(estimation, key) for key in estimation.__dataclass_fields__}
    for row in scenarios.MOTION_SETTINGS[motion.type]:
        if row.kind == "path":
            raw["target"]["motion"][row.name] = motion.params[row.name]
    provenance = raw.setdefault("provenance", {})
    for key, value in (("steps", delay_steps), ("predictor", predictor)):
        if value is not None and raw["delay"].get(key) != value:
            raw["delay"][key] = value
            provenance[f"delay.{key}"] = "chosen"
    text = yaml.safe_dump(raw, sort_keys=False)
    scenarios.from_mapping(yaml.safe_load(text), str(path))  # the text must load back
    return text


def scenario_from_custom_data(
    custom_data: Mapping[str, str] | None, source: str = "bag"
) -> scenarios.Scenario:
    """The scenario stored in a bag's custom_data. Raises ScenarioError if it is missing or
    invalid."""
    if not custom_data or SCENARIO_KEY not in custom_data:
        raise scenarios.ScenarioError(
            f"{source}: no scenario in its custom_data (key {SCENARIO_KEY}); "
            "give one with --scenario"
        )
    try:
        raw = yaml.safe_load(custom_data[SCENARIO_KEY])
    except yaml.YAMLError as error:
        raise scenarios.ScenarioError(
            f"{source}: custom_data {SCENARIO_KEY} is not valid YAML: {error}"
        ) from None
    estimation = raw.get("estimation") if isinstance(raw, dict) else None
    if isinstance(estimation, dict):
        raw["estimation"] = {**RECORDED_BEFORE_ESTIMATORS, **estimation}
    return scenarios.from_mapping(raw, f"{source} custom_data {SCENARIO_KEY}")


def run_from_custom_data(custom_data: Mapping[str, str] | None) -> dict[str, Any]:
    """The run settings stored in a bag's custom_data ({} when absent or unreadable)."""
    try:
        value = json.loads((custom_data or {}).get(RUN_KEY, "{}"))
    except json.JSONDecodeError:
        return {}
    return value if isinstance(value, dict) else {}
