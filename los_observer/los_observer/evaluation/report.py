"""The markdown of ``los_evaluate``, built from the JSON summaries it also writes, so that every
number a table shows is in ``evaluation.json`` under the same case.

Pure: typed summaries in (``evaluation.summaries``), markdown text out (no numpy arrays, no
simulation). The summaries are ``EstimationCase`` (an ``EstimationMetrics.summary()`` with
the capture numbers of the same runs), ``GuidanceRow`` (``evaluate_guidance`` with the case's
labels), ``GoalRow`` (``goal_row``), ``LosRow`` (``los_rows``) and ``FamilySummary``
(``family_summary``: the family table's last row).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from los_observer.evaluation.summaries import (
    EstimationCase,
    EstimatorSummary,
    FamilySummary,
    GoalCount,
    GoalRow,
    Goals,
    GuidanceRow,
    Interval,
    LosRow,
    TrackSummary,
)
from los_observer.reporting import fmt, markdown_table

#: The goals of issue 11 that a Monte Carlo evaluation measures.
FUSED_TO_CENTRALISED_GOAL = 1.10  # fused / centralised position RMSE, at most
FUSED_TO_BEST_LOCAL_GOAL = 0.85  # fused / best local, at most, where no single sensor dominates
RMSE_TO_PCRB_GOAL = 1.2  # fused RMSE / sqrt(PCRB), at most
#: A healthy sensor left out of the fusion for at most this fraction of its reports (issue 20;
#: the evaluation's sensors are all healthy: every exclusion is a false one).
LEFT_OUT_GOAL = 0.005
#: Every average NEES below this times its degrees of freedom, in every scenario (issue 20).
NEES_BOUND_FACTOR = 1.5
#: Capture at least this rate wherever the law on the true states captures at least it.
CAPTURE_GOAL = 0.99
#: One sensor dominates a track when even the bound of all sensors together is above this
#: fraction of the best single sensor's own bound: then no fusion can gain 15 %.
DOMINANCE_BOUND_RATIO = 0.85
ESTIMATOR_COLUMNS = [
    "track",
    "estimator",
    "pos RMSE [m]",
    "vel RMSE [m/s]",
    "sqrt PCRB pos [m]",
    "RMSE / sqrt PCRB",
    "avg NEES (4 dof)",
    "avg NEES pos (2 dof)",
]


def _estimator(track: TrackSummary, name: str) -> EstimatorSummary | None:
    """The summary of the estimator ``name`` of a track; None where it did not run."""
    return track.estimators.get(name)


OTHER_CASE = "delay, the other compensation"  # the predictor with full <-> adaptive swapped
TRUTH_CASE = "delay, law on the true states"  # the floor of the delay: no estimation error


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b is not None and b > 0 else None


def _inside(value: float | None, interval: Interval | None) -> bool | None:
    if value is None or not interval or interval[0] is None or interval[1] is None:
        return None
    return interval[0] <= value <= interval[1]


def _at_most(value: float | None, limit: float) -> bool | None:
    return None if value is None else value <= limit


def mark(ok: bool | None) -> str:
    """yes / no / - (not measured) for a goal."""
    return "-" if ok is None else ("yes" if ok else "**no**")


# ------------------------------------------------------------------------------ estimation


def bound_ratio(track: TrackSummary, local_names: Sequence[str]) -> float | None:
    """sqrt PCRB of all sensors / the lowest single-sensor sqrt PCRB of one track summary."""
    own = [e.pcrb_position for e in map(track.estimators.get, local_names) if e is not None]
    own = [b for b in own if b is not None]
    return _ratio(track.pcrb_position, min(own)) if own else None


def estimation_table(case: EstimationCase) -> str:
    """Per track and estimator of one estimation case: RMSE, bound, NEES; then the ratios."""
    summary, rows = case.estimation, []
    for track in ("target", "robot"):
        for name, e in getattr(summary, track).estimators.items():
            rows.append(
                [
                    track,
                    name,
                    fmt(e.position_rmse),
                    fmt(e.velocity_rmse),
                    fmt(e.pcrb_position),
                    fmt(e.rmse_to_pcrb, 2),
                    fmt(e.nees, 2),
                    fmt(e.nees_position, 2),
                ]
            )
    ratios = "; ".join(
        f"{t}: fused / centralised {fmt(s.fused_to_centralised, 3)}, fused / best local "
        f"({s.best_local}) {fmt(s.fused_to_best_local, 3)}, bound all sensors / "
        f"best sensor {fmt(case.bound_ratio[t], 3)}"
        for t, s in (("target", summary.target), ("robot", summary.robot))
    )
    low4, high4 = summary.nees_intervals["per_step_all_runs_4dof"]
    low2, high2 = summary.nees_intervals["per_step_all_runs_2dof"]
    return (
        f"{markdown_table(ESTIMATOR_COLUMNS, rows)}\n\nRatios (position RMSE): {ratios}. "
        f"95 % interval of the average NEES over {summary.runs} runs: 4 dof "
        f"[{fmt(low4, 2)}, {fmt(high4, 2)}], 2 dof [{fmt(low2, 2)}, {fmt(high2, 2)}]. "
        f"Capture: {fmt(case.capture.capture_rate, 3)} of the runs, at "
        f"{fmt(case.capture.capture_time_mean, 2)} s on average."
    )


# ----------------------------------------------------------------------------------- goals


def goal_row(scenario: str, fusion: str, case: EstimationCase) -> GoalRow:
    """What the goals table shows of one estimation case, and whether each goal is met."""
    target, robot = case.estimation.target, case.estimation.robot
    intervals = case.estimation.nees_intervals

    def value(track: TrackSummary, name: str, pick) -> float | None:
        estimator = _estimator(track, name)
        return None if estimator is None else pick(estimator)

    row = GoalRow(
        scenario=scenario,
        fusion=fusion,
        fused_to_centralised=target.fused_to_centralised,
        fused_to_best_local=target.fused_to_best_local,
        best_local=target.best_local,
        bound_ratio=case.bound_ratio["target"],
        target_nees_fused=value(target, "fused", lambda e: e.nees),
        target_nees_centralised=value(target, "centralised", lambda e: e.nees),
        nees_interval_4dof=intervals["per_step_all_runs_4dof"],
        robot_nees_position_fused=value(robot, "fused", lambda e: e.nees_position),
        robot_nees_position_centralised=value(robot, "centralised", lambda e: e.nees_position),
        nees_interval_2dof=intervals["per_step_all_runs_2dof"],
        target_rmse_to_pcrb=value(target, "fused", lambda e: e.rmse_to_pcrb),
        robot_rmse_to_pcrb=value(robot, "fused", lambda e: e.rmse_to_pcrb),
        capture_rate=case.capture.capture_rate,
        capture_time_mean=case.capture.capture_time_mean,
        lost_runs=case.lost_runs,
        truth_capture_rate=case.truth_capture_rate,
        **_most_left_out(target),
    )
    return replace(row, goals=goals_met(row))


def _most_left_out(track: TrackSummary) -> dict[str, Any]:
    """The sensor the health monitor left out of ``track`` most often, and how often."""
    known = {name: v for name, v in track.left_out.items() if v is not None}
    if not known:
        return {"left_out_max": None, "left_out_sensor": ""}
    name = max(known, key=lambda n: known[n])
    return {"left_out_max": known[name], "left_out_sensor": name}


def goals_met(row: GoalRow) -> Goals:
    """Each goal of one goal row: True met, False not, None not measured."""
    dominated = row.bound_ratio is not None and row.bound_ratio > DOMINANCE_BOUND_RATIO
    best_local_goal = 1.0 if dominated else FUSED_TO_BEST_LOCAL_GOAL
    best_local = row.fused_to_best_local
    nees = [
        _inside(row.target_nees_fused, row.nees_interval_4dof),
        _inside(row.target_nees_centralised, row.nees_interval_4dof),
        _inside(row.robot_nees_position_fused, row.nees_interval_2dof),
        _inside(row.robot_nees_position_centralised, row.nees_interval_2dof),
    ]
    bounded = [
        _at_most(row.target_nees_fused, 4 * NEES_BOUND_FACTOR),
        _at_most(row.target_nees_centralised, 4 * NEES_BOUND_FACTOR),
        _at_most(row.robot_nees_position_fused, 2 * NEES_BOUND_FACTOR),
        _at_most(row.robot_nees_position_centralised, 2 * NEES_BOUND_FACTOR),
    ]
    return Goals(
        fused_to_centralised=_at_most(row.fused_to_centralised, FUSED_TO_CENTRALISED_GOAL),
        fused_to_best_local=(
            None if best_local is None else best_local < 1.0 and best_local <= best_local_goal
        ),
        nees=None if None in nees else all(nees),
        rmse_to_pcrb=_at_most(row.target_rmse_to_pcrb, RMSE_TO_PCRB_GOAL),
        left_out=_at_most(row.left_out_max, LEFT_OUT_GOAL),
        nees_bounded=None if None in bounded else all(bounded),
        no_lost_track=None if row.lost_runs is None else row.lost_runs == 0,
        capture=_capture_goal(row),
    )


def _capture_goal(row: GoalRow) -> bool | None:
    """Capture >= CAPTURE_GOAL where the law on the true states captures so (else None)."""
    truth, rate = row.truth_capture_rate, row.capture_rate
    if truth is None or rate is None or truth < CAPTURE_GOAL:
        return None
    return rate >= CAPTURE_GOAL


def _pair(a: float | None, b: float | None, digits: int = 2) -> str:
    return f"{fmt(a, digits)} / {fmt(b, digits)}"


GOAL_COLUMNS = [
    "scenario",
    "fusion",
    "fused / centralised (<= 1.10)",
    "fused / best local",
    "bound all / best sensor",
    "target NEES fused / centr. (4 dof)",
    "interval 4 dof",
    "robot pos NEES fused / centr. (2 dof)",
    "interval 2 dof",
    "NEES inside",
    "NEES < 1.5 dof",
    "target RMSE / sqrt PCRB (<= 1.2)",
    "robot RMSE / sqrt PCRB",
    "capture (law on true states)",
    "healthy sensor left out (<= 0.5 %)",
    "lost target tracks (runs)",
]


def goal_cells(r: GoalRow) -> list[str]:
    """One goals-table row: the goal measures and whether each is met (GOAL_COLUMNS)."""
    goals = r.goals
    return [
        r.scenario,
        r.fusion,
        f"{fmt(r.fused_to_centralised, 3)} {mark(goals.fused_to_centralised)}",
        f"{fmt(r.fused_to_best_local, 3)} ({r.best_local}) {mark(goals.fused_to_best_local)}",
        fmt(r.bound_ratio, 3),
        _pair(r.target_nees_fused, r.target_nees_centralised),
        _pair(*r.nees_interval_4dof),
        _pair(r.robot_nees_position_fused, r.robot_nees_position_centralised),
        _pair(*r.nees_interval_2dof),
        mark(goals.nees),
        mark(goals.nees_bounded),
        f"{fmt(r.target_rmse_to_pcrb, 2)} {mark(goals.rmse_to_pcrb)}",
        fmt(r.robot_rmse_to_pcrb, 2),
        f"{fmt(r.capture_rate, 3)} at {fmt(r.capture_time_mean, 2)} s "
        f"({fmt(r.truth_capture_rate, 2)}) {mark(goals.capture)}",
        _left_out_cell(r),
        "-" if r.lost_runs is None else f"{r.lost_runs} {mark(goals.no_lost_track)}",
    ]


def goals_table(rows: Sequence[GoalRow]) -> str:
    """One line per scenario and fusion rule: the goal measures and whether each is met."""
    return markdown_table(GOAL_COLUMNS, [goal_cells(r) for r in rows])


def _left_out_cell(r: GoalRow) -> str:
    """The most a healthy sensor was left out, in percent of its reports, and which."""
    if r.left_out_max is None:
        return "-"
    who = f" ({r.left_out_sensor})" if r.left_out_max > 0 else ""
    return f"{100 * r.left_out_max:.2f} %{who} {mark(r.goals.left_out if r.goals else None)}"


# ---------------------------------------------------------------------------------- family


def goal_count(met: Sequence[bool | None]) -> GoalCount:
    """How many of ``met`` are True, of those measured (not None)."""
    measured = [m for m in met if m is not None]
    hits = sum(1 for m in measured if m)
    return GoalCount(hits, len(measured), hits / len(measured) if measured else None)


def family_summary(rows: Sequence[GoalRow], fusion: str | None) -> FamilySummary:
    """The fraction of the scenarios (one goal row each) that meet each goal."""
    goals = [r.goals if r.goals is not None else goals_met(r) for r in rows]

    def count(name: str) -> GoalCount:
        return goal_count([getattr(g, name) for g in goals])

    return FamilySummary(
        fusion=fusion,
        scenarios=[r.scenario for r in rows],
        fused_to_centralised=count("fused_to_centralised"),
        fused_to_best_local=count("fused_to_best_local"),
        nees=count("nees"),
        rmse_to_pcrb=count("rmse_to_pcrb"),
        left_out=count("left_out"),
        captured=goal_count(
            [None if r.capture_rate is None else r.capture_rate == 1.0 for r in rows]
        ),
        nees_bounded=count("nees_bounded"),
        no_lost_track=count("no_lost_track"),
        capture=count("capture"),
    )


def _count_cell(count: GoalCount) -> str:
    return f"{fmt(count.fraction, 2)} ({count.met} of {count.measured})"


def family_table(rows: Sequence[GoalRow], summary: FamilySummary) -> str:
    """The goals table of a family of scenarios (GOAL_COLUMNS, one row each) and a last row:
    the fraction of the scenarios meeting each goal (capture: of those where the law on the
    true states captures at least CAPTURE_GOAL; lost tracks: with none)."""
    rules = {r.fusion for r in rows}
    last = [""] * len(GOAL_COLUMNS)
    last[0] = f"**fraction meeting the goal** ({len(rows)} scenarios)"
    last[1] = rules.pop() if len(rules) == 1 else "-"
    for column, count in (
        ("fused / centralised (<= 1.10)", summary.fused_to_centralised),
        ("fused / best local", summary.fused_to_best_local),
        ("NEES inside", summary.nees),
        ("NEES < 1.5 dof", summary.nees_bounded),
        ("target RMSE / sqrt PCRB (<= 1.2)", summary.rmse_to_pcrb),
        ("capture (law on true states)", summary.capture),
        ("healthy sensor left out (<= 0.5 %)", summary.left_out),
        ("lost target tracks (runs)", summary.no_lost_track),
    ):
        last[GOAL_COLUMNS.index(column)] = _count_cell(count)
    return markdown_table(GOAL_COLUMNS, [*(goal_cells(r) for r in rows), last])


# -------------------------------------------------------------------------------- guidance


def guidance_table(rows: Sequence[GuidanceRow]) -> str:
    """Every guidance case: capture, miss distance, LOS deviation."""
    body = []
    for r in rows:
        capture_time = (
            f"{fmt(r.guidance.capture_time_mean, 2)} +- {fmt(r.guidance.capture_time_std, 2)}"
            if r.guidance.capture_time_mean is not None
            else "-"
        )
        body.append(
            [
                r.scenario,
                r.fusion,
                r.case,
                r.n,
                ("on, " + str(r.compensation)) if r.predictor else "off",
                fmt(r.jitter, 2),
                r.guidance.runs,
                fmt(r.guidance.capture_rate, 3),
                capture_time,
                fmt(r.guidance.miss_distance_mean, 3),
                fmt(r.guidance.los_deviation_rms, 3),
                fmt(r.guidance.los_deviation_max, 3),
            ]
        )
    return markdown_table(
        [
            "scenario",
            "fusion",
            "case",
            "n",
            "predictor",
            "jitter [s]",
            "runs",
            "capture rate",
            "capture time [s]",
            "miss [m] (mean)",
            "LOS dev rms [m]",
            "LOS dev max [m]",
        ],
        body,
    )


def delay_sweep(rows: Sequence[GuidanceRow], scenario: str, fusion: str) -> list[GuidanceRow]:
    """The delay cases (no jitter) of one scenario and rule."""
    return [r for r in rows if r.scenario == scenario and r.fusion == fusion and r.case == "delay"]


def los_rows(rows: Sequence[GuidanceRow]) -> list[LosRow]:
    """Per scenario, rule and n > 0: LOS deviation and capture with the predictor and without,
    and the predictor's LOS deviation over that of n = 0 (when n = 0 was run)."""
    out = []
    keys = dict.fromkeys((r.scenario, r.fusion) for r in rows if r.case == "delay")
    for scenario, fusion in keys:
        sweep = delay_sweep(rows, scenario, fusion)
        on = {r.n: r for r in sweep if r.predictor}
        off = {r.n: r for r in sweep if not r.predictor}
        no_delay = on[0].guidance.los_deviation_rms if 0 in on else None
        other = _by_n(rows, scenario, fusion, OTHER_CASE)
        truth = _by_n(rows, scenario, fusion, TRUTH_CASE)
        truth_no_delay = truth[0].guidance.los_deviation_rms if 0 in truth else None
        for n in sorted(set(on) & set(off)):
            dev_on, dev_off = on[n].guidance.los_deviation_rms, off[n].guidance.los_deviation_rms
            dev_other = other[n].guidance.los_deviation_rms if n in other else None
            dev_truth = truth[n].guidance.los_deviation_rms if n in truth else None
            out.append(
                LosRow(
                    scenario=scenario,
                    fusion=fusion,
                    n=n,
                    los_deviation_on=dev_on,
                    los_deviation_off=dev_off,
                    ratio=_ratio(dev_on, dev_off),
                    to_no_delay=_ratio(dev_on, no_delay),
                    never_worse=(
                        dev_on <= dev_off if dev_on is not None and dev_off is not None else None
                    ),
                    capture_on=on[n].guidance.capture_rate,
                    capture_off=off[n].guidance.capture_rate,
                    compensation=on[n].compensation,
                    los_deviation_other=dev_other,
                    other_ratio=_ratio(dev_other, dev_off),
                    capture_other=other[n].guidance.capture_rate if n in other else None,
                    los_deviation_truth=dev_truth,
                    truth_to_no_delay=_ratio(dev_truth, truth_no_delay),
                )
            )
    return out


def _by_n(
    rows: Sequence[GuidanceRow], scenario: str, fusion: str, case: str
) -> dict[int, GuidanceRow]:
    return {
        r.n: r for r in rows if r.scenario == scenario and r.fusion == fusion and r.case == case
    }


def los_table(rows: Sequence[LosRow]) -> str:
    body = [
        [
            r.scenario,
            r.fusion,
            r.n,
            fmt(r.los_deviation_on, 3),
            fmt(r.los_deviation_off, 3),
            fmt(r.ratio, 3),
            mark(r.never_worse),
            fmt(r.to_no_delay, 3),
            fmt(r.capture_on, 3),
            fmt(r.capture_off, 3),
            fmt(r.other_ratio, 3),
            fmt(r.capture_other, 3),
            fmt(r.los_deviation_truth, 3),
            fmt(r.truth_to_no_delay, 3),
        ]
        for r in rows
    ]
    return markdown_table(
        [
            "scenario",
            "fusion",
            "n",
            "LOS dev rms, predictor [m]",
            "LOS dev rms, none [m]",
            "predictor / none",
            "predictor no worse",
            "predictor: n / n = 0",
            "capture, predictor",
            "capture, none",
            "other compensation / none",
            "capture, other compensation",
            "law on true states [m]",
            "true states: n / n = 0",
        ],
        body,
    )


def predictor_verdict(sweep: Sequence[GuidanceRow], label: str, stop: int | None) -> str:
    """One sentence on where the predictor stops helping (``plots.predictor_stops_helping``)."""
    if not any(r.n > 0 for r in sweep):
        return f"{label}: no delay n > 0 was run."
    if stop is None:
        return f"{label}: the predictor lowers the LOS deviation at every n > 0 tried."
    return (
        f"{label}: the predictor stops helping at n = {stop} (its LOS deviation is no lower "
        f"than without it)."
    )
