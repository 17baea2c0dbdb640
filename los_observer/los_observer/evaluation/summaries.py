"""The typed results of an evaluation: frozen dataclasses of plain numbers (a number that was
not measured, NaN or infinite, is None), turned into JSON only where they are written
(``to_json``, at the command line or file edge).

Pure: no simulation, no plotting. Field names are the JSON keys, in the order written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Interval = tuple[float | None, float | None]
#: Field metadata: the field is left out of the JSON when it is None (the optional series).
OMIT_NONE = {"omit_none": True}


def to_json(value: Any) -> Any:
    """Results, numpy scalars and arrays to Python, NaN and inf to None, recursively."""
    if isinstance(value, JsonRecord):
        return value.to_json()
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def finite(value: float | None) -> float | None:
    """A measured number as a Python float; None for a missing, NaN or infinite one."""
    return None if value is None or not math.isfinite(value) else float(value)


def interval(pair: tuple[float, float]) -> Interval:
    return finite(pair[0]), finite(pair[1])


class JsonRecord:
    """A dataclass whose JSON is its fields in order (``OMIT_NONE`` fields left out when
    None)."""

    def to_json(self) -> dict[str, Any]:
        out = {}
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if value is None and f.metadata.get("omit_none"):
                continue
            out[f.name] = to_json(value)
        return out


# ------------------------------------------------------------------------------ estimation


@dataclass(frozen=True)
class EstimatorSummary(JsonRecord):
    """One estimator of one track (``EstimatorMetrics.summary``); the (K,) series only when
    asked for."""

    position_rmse: float | None
    velocity_rmse: float | None
    nees: float | None
    nees_position: float | None
    nees_in_interval: float | None
    pcrb_position: float | None
    pcrb_velocity: float | None
    rmse_to_pcrb: float | None
    velocity_rmse_to_pcrb: float | None
    samples: int
    samples_t: NDArray[np.int64] | None = field(default=None, metadata=OMIT_NONE)
    position_rmse_t: Array | None = field(default=None, metadata=OMIT_NONE)
    velocity_rmse_t: Array | None = field(default=None, metadata=OMIT_NONE)
    nees_t: Array | None = field(default=None, metadata=OMIT_NONE)
    nees_position_t: Array | None = field(default=None, metadata=OMIT_NONE)
    pcrb_position_t: Array | None = field(default=None, metadata=OMIT_NONE)


@dataclass(frozen=True)
class TrackSummary(JsonRecord):
    """Every estimator of one track by name (the local EKFs by sensor, "fused", "centralised"
    when it ran) and the ratios of their overall position (and velocity) RMSE."""

    estimators: dict[str, EstimatorSummary]
    pcrb_position: float | None
    best_local: str
    fused_to_centralised: float | None
    fused_to_best_local: float | None
    fused_to_centralised_velocity: float | None
    fused_to_best_local_velocity: float | None
    pcrb_position_t: Array | None = field(default=None, metadata=OMIT_NONE)
    pcrb_velocity_t: Array | None = field(default=None, metadata=OMIT_NONE)
    #: sensor -> fraction of its reports the health monitor had it out of the fusion
    left_out: dict[str, float | None] = field(default_factory=dict)


@dataclass(frozen=True)
class EstimationSummary(JsonRecord):
    """``EstimationMetrics.summary``: both tracks (``getattr(summary, track)``) and the NEES
    intervals (``nees_intervals``: name -> (low, high))."""

    runs: int
    steps: int
    skip_steps: int
    confidence: float
    nees_intervals: dict[str, Interval]
    target: TrackSummary
    robot: TrackSummary


# -------------------------------------------------------------------------------- guidance


@dataclass(frozen=True)
class GuidanceSummary(JsonRecord):
    """``guidance_summary``: capture rate and time (over captured runs; std with ddof = 1,
    None below two), miss distance, LOS deviation, the fraction of steps saturated."""

    runs: int
    captured: int
    capture_rate: float | None
    capture_time_mean: float | None
    capture_time_std: float | None
    capture_time_min: float | None
    capture_time_max: float | None
    miss_distance_mean: float | None
    miss_distance_max: float | None
    los_deviation_rms: float | None
    los_deviation_max: float | None
    saturated_fraction: float | None


@dataclass(frozen=True)
class SweepSummary(GuidanceSummary):
    """A sweep case (``RunRecords.summary``): its guidance summary and the mean over runs of
    each run's position RMSE."""

    target_fused_rmse_mean: float | None
    target_centralised_rmse_mean: float | None
    robot_fused_rmse_mean: float | None


# ------------------------------------------------------------------- los_evaluate's cases


@dataclass(frozen=True)
class EstimationCase(JsonRecord):
    """One estimation case of ``los_evaluate``: the summary, each track's bound ratio (sqrt
    PCRB of all sensors / the best single sensor's), the capture numbers of the same runs and
    the estimator in words. Its JSON is the summary's with ``bound_ratio`` in each track."""

    estimation: EstimationSummary
    bound_ratio: dict[str, float | None]  # by track
    capture: GuidanceSummary
    estimator: str
    lost_runs: int | None = None  # runs that lost the target track (``lost_track``)
    truth_capture_rate: float | None = None  # the law on the true states, the file's delay

    def to_json(self) -> dict[str, Any]:
        out = self.estimation.to_json()
        for track, ratio in self.bound_ratio.items():
            out[track]["bound_ratio"] = ratio
        out["capture"] = self.capture.to_json()
        out["estimator"] = self.estimator
        out["lost_runs"] = self.lost_runs
        out["truth_capture_rate"] = self.truth_capture_rate
        return out


@dataclass(frozen=True)
class GuidanceRow(JsonRecord):
    """One guidance case of ``los_evaluate``: its labels and its guidance summary (one flat
    JSON object)."""

    scenario: str
    fusion: str
    case: str
    n: int
    predictor: bool
    compensation: str
    jitter: float
    guidance: GuidanceSummary

    def to_json(self) -> dict[str, Any]:
        out = super().to_json()
        out.update(out.pop("guidance"))
        return out


@dataclass(frozen=True)
class Goals(JsonRecord):
    """Each goal of a goal row: True met, False not, None not measured."""

    fused_to_centralised: bool | None
    fused_to_best_local: bool | None
    nees: bool | None
    rmse_to_pcrb: bool | None
    left_out: bool | None = None
    nees_bounded: bool | None = None  # every NEES below 1.5 x its degrees of freedom
    no_lost_track: bool | None = None
    capture: bool | None = None  # >= 0.99 where the law on the true states captures >= 0.99


@dataclass(frozen=True)
class GoalRow(JsonRecord):
    """What the goals table shows of one estimation case (``report.goal_row``)."""

    scenario: str
    fusion: str
    fused_to_centralised: float | None
    fused_to_best_local: float | None
    best_local: str
    bound_ratio: float | None
    target_nees_fused: float | None
    target_nees_centralised: float | None
    nees_interval_4dof: Interval
    robot_nees_position_fused: float | None
    robot_nees_position_centralised: float | None
    nees_interval_2dof: Interval
    target_rmse_to_pcrb: float | None
    robot_rmse_to_pcrb: float | None
    capture_rate: float | None
    capture_time_mean: float | None
    left_out_max: float | None = None  # the most any healthy sensor was left out (target)
    left_out_sensor: str = ""  # ... which one
    lost_runs: int | None = None  # runs that lost the target track
    truth_capture_rate: float | None = None  # the law on the true states
    goals: Goals | None = None


@dataclass(frozen=True)
class LosRow(JsonRecord):
    """The LOS deviation with the predictor and without it at one delay n > 0
    (``report.los_rows``)."""

    scenario: str
    fusion: str
    n: int
    los_deviation_on: float | None
    los_deviation_off: float | None
    ratio: float | None
    to_no_delay: float | None
    never_worse: bool | None
    capture_on: float | None
    capture_off: float | None
    compensation: str
    los_deviation_other: float | None
    other_ratio: float | None
    capture_other: float | None
    los_deviation_truth: float | None
    truth_to_no_delay: float | None


@dataclass(frozen=True)
class GoalCount(JsonRecord):
    """How many scenarios of a family met one goal, of those where it was measured."""

    met: int
    measured: int
    fraction: float | None  # met / measured; None when it was measured in none


@dataclass(frozen=True)
class FamilySummary(JsonRecord):
    """The family table's last row (``report.family_summary``): per goal of the goals table,
    how many of the scenarios met it; ``captured``: every run of the estimation case captured.
    ``fusion`` is the ``--fusion`` rule of the table, None for each estimator's own."""

    fusion: str | None
    scenarios: list[str]
    fused_to_centralised: GoalCount
    fused_to_best_local: GoalCount
    nees: GoalCount
    rmse_to_pcrb: GoalCount
    left_out: GoalCount
    captured: GoalCount
    nees_bounded: GoalCount
    no_lost_track: GoalCount
    capture: GoalCount
