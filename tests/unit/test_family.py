"""Scenario families (los_interfaces_py.family, ``los_scenario generate``): the same family, seed
and index give the same bytes, a shorter family is a prefix of a longer one, every file loads
and says nothing of the estimator, each family draws what its table says, the law on the true
states captures in every file of a small batch, and bad input is one line with exit status 2."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from entry_points import Case, run_cases

from los_interfaces_py import family, timebase
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.family import ranges
from los_observer.simulation.offline import simulate

ROOT = Path(__file__).resolve().parents[2]
LOADED = 12  # files per family loaded and checked
#: The capture check's batch: the first files of seed 57, quick to simulate (their targets
#: start 70 to 120 m out; about 6 s for the nine). The generator's rules were checked on 240
#: more files by hand (seeds 1 to 3, 40 files per motion family): every one captured, at most
#: at 0.71 of its duration.
CAPTURE_SEED, CAPTURE_COUNT = 57, 3


def raw(generated: family.GeneratedScenario) -> dict:
    return yaml.safe_load(generated.text)


def written(tmp_path: Path, generated: family.GeneratedScenario) -> Path:
    path = tmp_path / generated.file_name
    path.write_text(generated.text)
    return path


def headings(points: list[list[float]]) -> np.ndarray:
    legs = np.diff(np.asarray(points), axis=0)
    return np.arctan2(legs[:, 1], legs[:, 0])


def turns_deg(points: list[list[float]]) -> np.ndarray:
    """The heading change at each corner, in degrees, in [-180, 180)."""
    h = headings(points)
    return np.degrees((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)


# ------------------------------------------------------------------------------ determinism
@pytest.mark.parametrize("name", family.FAMILIES)
def test_the_same_family_seed_and_index_give_the_same_bytes(name):
    first = family.generate_family(name, 11, 4)
    again = family.generate_family(name, 11, 4)
    assert [g.text for g in first] == [g.text for g in again]
    assert len({g.text for g in first}) == 4  # and the files differ
    assert family.generate(name, 12, 0).text != first[0].text


@pytest.mark.parametrize("name", family.FAMILIES)
def test_a_file_depends_only_on_family_seed_and_index(name):
    """So --count 3 is a prefix of --count 6: file i is drawn from default_rng([seed, i])."""
    short, long = family.generate_family(name, 5, 3), family.generate_family(name, 5, 6)
    assert [g.text for g in short] == [g.text for g in long[:3]]
    assert family.generate(name, 5, 4).text == long[4].text


def test_file_i_of_mixed_is_file_i_of_the_family_it_chose():
    chosen = set()
    for index in range(12):
        mixed = family.generate("mixed", 3, index)
        own = family.generate(mixed.motion_family, 3, index)
        strip = {"name", "description"}
        assert {k: v for k, v in raw(mixed).items() if k not in strip} == {
            k: v for k, v in raw(own).items() if k not in strip
        }
        chosen.add(mixed.motion_family)
    assert chosen == set(family.MOTION_FAMILIES)


# ------------------------------------------------------------------------------ validity
@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    """LOADED files of each family under seed 0, written and loaded: family -> [(raw, loaded)]."""
    folder = tmp_path_factory.mktemp("families")
    out = {}
    for name in family.FAMILIES:
        files = family.generate_family(name, 0, LOADED)
        out[name] = [(raw(g), scenarios.load(written(folder, g))) for g in files]
    return out


@pytest.mark.parametrize("name", family.FAMILIES)
def test_every_file_loads_names_its_family_and_seed_and_says_nothing_of_the_estimator(
    name, loaded
):
    for index, (mapping, scenario) in enumerate(loaded[name]):
        assert "estimation" not in mapping and "estimation" not in mapping["target"]
        assert scenario.estimation == scenarios.EstimationSpec()  # the default estimator
        assert scenario.name == family.file_stem(name, 0, index) == f"{name}_0_{index}"
        assert f"family {name}" in scenario.description and "seed 0" in scenario.description
        assert scenario.guidance == scenarios.GuidanceSpec("fused", 0.5)


@pytest.mark.parametrize("name", family.FAMILIES)
def test_the_shared_draws_stay_in_their_ranges(name, loaded):
    for _, s in loaded[name]:
        r_target = math.dist(s.target.motion.start_position, s.observer)
        assert 30.0 - 0.02 <= r_target <= 300.0 + 0.02
        assert math.dist(s.robot.start, s.observer) < r_target
        assert 1.5 * s.target.motion.speed - 0.01 <= abs(s.robot.speed)
        assert abs(s.robot.speed) > s.target.motion.speed  # the loader's rule, Assumption 3.1
        assert 1 <= len(s.sensors) <= 5
        for sensor in s.sensors:  # every report lands on a sample
            assert timebase.period_steps(sensor.rate, s.sample_time) >= 1
        assert 0 <= s.delay.steps <= 10 and s.delay.steps * s.sample_time <= 0.5 + 1e-9
        assert s.delay.predictor
        latency = (s.delay.steps + ranges.LATENCY_SAMPLES) * s.sample_time
        assert s.capture_radius >= s.target.motion.speed * latency - 1e-9
        assert s.duration >= ranges.DURATION_SLACK


def test_sensors_are_unequal_radars_and_cameras_among_them(loaded):
    kinds = set()
    for name in family.MOTION_FAMILIES:
        for _, s in loaded[name]:
            names = [sensor.name.rsplit("_", 1)[0] for sensor in s.sensors]
            if len(names) >= 2:
                assert {"radar", "camera"} <= set(names)
            kinds |= set(names)
            for sensor, kind in zip(s.sensors, names):
                low_range = getattr(ranges.COMMON, f"{kind}_range")
                assert low_range.low * 0.99 <= sensor.sigma_range <= low_range.high * 1.01
            rates = [sensor.rate for sensor in s.sensors]
            if len(rates) <= 3:  # every sample time has three rates at least
                assert len(set(rates)) == len(rates)
    assert kinds == set(family.generator.KINDS)


def test_most_files_leave_the_process_noise_out_and_some_set_a_guess():
    noise = [
        raw(g)["target"].get("process_noise_std") for g in family.generate_family("mixed", 0, 40)
    ]
    given = [q for q in noise if q is not None]
    assert 0 < len(given) < len(noise) / 2
    assert all(0.0 < q < 20.0 for q in given)


def test_smooth_weaves_gently_or_turns_obtuse_corners(loaded):
    types = set()
    for mapping, _ in loaded["smooth"]:
        motion = mapping["target"]["motion"]
        types.add(motion["type"])
        if motion["type"] == "time_varying_heading":
            peak = motion["amplitude"] * motion["angular_frequency"] + abs(motion["heading_rate"])
            assert peak <= 0.5 * 0.15 + 0.02 + 1e-9
        else:
            assert np.all(np.abs(turns_deg(motion["points"])) <= 40.5)
            assert "max_accel" in motion and "speeds" in motion
    assert types == {"time_varying_heading", "waypoints"}


def test_sharp_turns_60_to_150_degrees_every_few_metres(loaded):
    for mapping, _ in loaded["sharp"]:
        motion = mapping["target"]["motion"]
        turns = np.abs(turns_deg(motion["points"]))
        assert np.all((turns >= 59.5) & (turns <= 150.5)), turns
        legs = np.linalg.norm(np.diff(np.asarray(motion["points"]), axis=0), axis=1)
        assert np.all((legs > 2.9) & (legs < 8.1))
        assert set(motion) == {"type", "points", "speed"}


def test_stops_change_speed_stop_and_limit_the_acceleration(loaded):
    stopped = 0
    for mapping, s in loaded["stops"]:
        motion = mapping["target"]["motion"]
        assert {"speeds", "stops", "max_accel"} <= set(motion)
        assert len(motion["speeds"]) == len(motion["stops"]) == len(motion["points"]) - 1
        stopped += sum(1 for t in motion["stops"] if t > 0)
        assert s.target.motion.speed == max(motion["speeds"])
    assert stopped > 0


def test_the_targets_path_keeps_clear_of_the_observer(loaded):
    for name in ("sharp", "stops"):
        for mapping, s in loaded[name]:
            points = np.asarray(mapping["target"]["motion"]["points"])
            r0 = math.dist(s.target.motion.start_position, s.observer)
            clearance = max(ranges.TARGET_CLEARANCE, ranges.TARGET_CLEARANCE_FRACTION * r0)
            nearest = family.motions.segment_distance(s.observer, points)
            assert nearest >= clearance - 0.05


def assert_truth_captures(path: Path) -> None:
    """The law on the true states (GuidanceSpec("truth", 0.5)) captures within the duration."""
    scenario = scenarios.load(path)
    truth = scenario.with_overrides(guidance=scenarios.GuidanceSpec("truth", 0.5))
    result = simulate(truth, with_centralised=False)
    assert result.captured, (
        f"{path.name}: the law on the true states missed by {result.miss_distance:.2f} m "
        f"(capture radius {scenario.capture_radius} m, duration {scenario.duration} s)"
    )


@pytest.mark.parametrize("name", family.MOTION_FAMILIES)
def test_the_law_on_the_true_states_captures(name, tmp_path):
    """``mixed``'s files are files of these (test_file_i_of_mixed_is_file_i_of_...)."""
    for generated in family.generate_family(name, CAPTURE_SEED, CAPTURE_COUNT):
        assert_truth_captures(written(tmp_path, generated))


def test_the_docs_hold_the_table_of_ranges():
    usage = (ROOT / "docs" / "usage.md").read_text()
    assert family.markdown_table() in usage, "regenerate it: family.markdown_table()"


def test_bad_family_seed_or_count_is_a_family_error():
    with pytest.raises(family.FamilyError, match="unknown family 'zigzag'"):
        family.generate("zigzag", 0, 0)
    with pytest.raises(family.FamilyError, match="seed"):
        family.generate("sharp", -1, 0)
    with pytest.raises(family.FamilyError, match="count"):
        family.generate_family("sharp", 0, 0)


# ------------------------------------------------------------------------------ the command
BAD_INPUT = [  # (id, args, what the one line names)
    ("unknown-family", ["generate", "zigzag"], "unknown family 'zigzag'"),
    ("count-zero", ["generate", "sharp", "--count", "0"], "argument --count: must be >= 1"),
    ("count-type", ["generate", "sharp", "--count", "two"], "argument --count"),
    ("seed-negative", ["generate", "sharp", "--seed", "-3"], "argument --seed: must be >= 0"),
    ("no-family", ["generate"], "required: FAMILY"),
    ("no-command", [], "required: COMMAND"),
    ("abbreviated", ["generate", "sharp", "--cou", "3"], "unrecognized arguments: --cou"),
]


@pytest.fixture(scope="module")
def commands(tmp_path_factory):
    """The command lines below, by id, in one process (``entry_points.run_cases``)."""
    cases = {}
    for case_id, args, _ in BAD_INPUT:
        folder = tmp_path_factory.mktemp(case_id)
        cases[case_id] = Case([*args, "--out", str(folder / "out")] if args else [], folder)
    folder = tmp_path_factory.mktemp("out-is-a-file")
    (folder / "taken").write_text("x")
    cases["out-file"] = Case(["generate", "sharp", "--out", str(folder / "taken")], folder)
    for key, count in (("a", 3), ("b", 3), ("long", 5)):
        folder = tmp_path_factory.mktemp(f"good-{key}")
        args = ["generate", "stops", "--count", str(count), "--seed", "9", "--out", "fam"]
        cases[key] = Case(args, folder)
    done = run_cases("los_scenario", list(cases.values()))
    return {key: (case.cwd, outcome) for (key, case), outcome in zip(cases.items(), done)}


@pytest.mark.parametrize(
    "case_id, names", [(r[0], r[2]) for r in BAD_INPUT], ids=[r[0] for r in BAD_INPUT]
)
def test_bad_input_exits_2_with_one_line(case_id, names, commands):
    folder, done = commands[case_id]
    assert done.status == 2 and len(done.lines) == 1, done.err
    assert done.lines[0].startswith("los_scenario: error: ") and names in done.lines[0]
    assert list(folder.iterdir()) == []


def test_an_out_that_is_a_file_exits_2(commands):
    folder, done = commands["out-file"]
    assert done.status == 2 and len(done.lines) == 1, done.err
    assert (
        done.lines[0] == f"los_scenario: error: --out: {folder / 'taken'} is a file, not a folder"
    )
    assert (folder / "taken").read_text() == "x"


def test_the_command_writes_the_same_bytes_and_a_prefix(commands):
    files = {}
    for key in ("a", "b", "long"):
        folder, done = commands[key]
        assert done.status == 0 and done.err == "", done.err
        paths = sorted((folder / "fam").iterdir())
        assert done.out.split() == [str(Path("fam") / p.name) for p in paths]
        files[key] = {p.name: p.read_bytes() for p in paths}
    assert list(files["a"]) == ["stops_9_0.yaml", "stops_9_1.yaml", "stops_9_2.yaml"]
    assert files["a"] == files["b"]
    assert {name: files["long"][name] for name in files["a"]} == files["a"]
    assert files["a"]["stops_9_1.yaml"] == family.generate("stops", 9, 1).text.encode()
