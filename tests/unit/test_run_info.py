"""What a bag says about its run (los_interfaces_py/run_info.py): the scenario as run names its
estimator, and a bag recorded before the estimator could be chosen replays with the one it ran
(the paper's, gate off), not with today's defaults."""

from pathlib import Path

import yaml

from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios

REPO = Path(__file__).resolve().parents[2]


def ran_estimator(est):
    """What decides the estimator a paper scenario runs (the rest of its estimation section
    tunes only the default estimator, ``with_default_estimator``)."""
    return (
        est.fusion,
        est.target_model,
        est.robot_model,
        est.innovation_gate,
        est.health_window,
        est.delay_compensation,
        est.noise_window,
        est.converted_within,
        est.initial_velocity_std,
        est.min_sigma_range,
        est.min_sigma_bearing,
    )


def test_the_scenario_text_names_every_estimation_key():
    text = run_info.scenario_text(REPO / "tests" / "data" / "redundant_sensors.yaml")
    raw = yaml.safe_load(text)
    assert set(raw["estimation"]) == set(scenarios.EstimationSpec.__dataclass_fields__)
    loaded = run_info.scenario_from_custom_data({run_info.SCENARIO_KEY: text})
    assert (
        loaded.estimation == scenarios.load(REPO / "tests/data/redundant_sensors.yaml").estimation
    )
    assert loaded.estimation.health_window == scenarios.HEALTH_WINDOW


def test_a_bag_recorded_before_the_estimator_could_be_chosen_keeps_the_paper_estimator():
    """The committed bags' scenarios (estimation with three keys) ran scalar fusion, NCV models
    and no gate; loaded with today's defaults they would replay another estimator."""
    raw = yaml.safe_load(scenarios.bundled_path("6.4").read_text())
    raw["estimation"] = {
        "initial_velocity_std": 10.0,
        "min_sigma_range": 0.01,
        "min_sigma_bearing": 0.0001,
    }
    raw["provenance"] = {}
    stored = run_info.scenario_from_custom_data({run_info.SCENARIO_KEY: yaml.safe_dump(raw)})
    paper = scenarios.load("6.4").estimation
    assert ran_estimator(stored.estimation) == ran_estimator(paper)
    chosen = (paper.fusion, paper.target_model, paper.innovation_gate, paper.health_window)
    assert chosen == ("scalar", "ncv", 0.0, 0)


def test_the_committed_bags_replay_with_their_recorded_estimator():
    from los_interfaces_py.bag import store

    for bag in sorted((REPO / "bags").glob("paper_*")):
        scenario = run_info.scenario_from_custom_data(store.info(bag).custom_data, str(bag))
        assert ran_estimator(scenario.estimation) == ran_estimator(
            scenarios.load(scenario.name).estimation
        ), bag.name
