"""The ``los_evaluate`` console entry point, run as a user runs it: scenarios by name and by
file, several fusion rules side by side, the estimator choice, the paper report, and bad input
(one line on stderr, exit status 2, nothing written). Few runs and short delay sweeps keep each
case to seconds; the numbers themselves are checked in test_consistency and docs/evaluation.md.
"""

import json
import re
import subprocess
from pathlib import Path

import pytest
import yaml
from entry_points import Case, run_cases
from support import find_executable

from los_interfaces_py import family
from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import cli, report
from los_observer.reporting import fmt

EXE = find_executable("los_evaluate")
FAST = ["--runs", "2", "--delays", "0", "1"]


@pytest.fixture(autouse=True)
def _installed():
    assert EXE, "los_evaluate is not on PATH: install the packages (make install)"


def run(*args, cwd):
    return subprocess.run(
        [EXE, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def table(markdown: str, title: str) -> list[list[str]]:
    """The body rows of the first markdown table after the heading that contains ``title``."""
    lines = markdown[markdown.index(title) :].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return [
        [cell.strip() for cell in line.strip("|").split("|")] for line in lines[start + 2 : end]
    ]


def own_file(tmp_path: Path) -> Path:
    """6.4 as a user's file of another name (estimation: the file's, the paper's) and a
    duration of 40 s instead of 300 s: it captures at about 24 s, and the runs that do not
    capture (the delay without the predictor) end at 40 s."""
    raw = yaml.safe_load(scenarios.bundled_path("6.4").read_text())
    raw["name"], raw["duration"] = "my_6_4", 40.0
    path = tmp_path / "my.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.fixture(scope="module")
def two_scenarios_two_rules(tmp_path_factory):
    """6.4 by name and a user's file, matrix and scalar fusion, the default estimator."""
    tmp = tmp_path_factory.mktemp("evaluate")
    out = tmp / "out"
    done = run(
        "6.4",
        own_file(tmp),
        *FAST,
        "--fusion",
        "matrix",
        "scalar",
        "--estimator",
        "default",
        "--out",
        out,
        "--no-plots",
        cwd=tmp,
    )
    assert done.returncode == 0, done.stderr
    return (out / "evaluation.md").read_text(), json.loads((out / "evaluation.json").read_text())


def test_scenarios_by_name_and_file_are_reported_per_rule(two_scenarios_two_rules):
    markdown, data = two_scenarios_two_rules
    assert data["estimator"] == "default" and data["fusion"] == ["matrix", "scalar"]
    assert set(data["estimation"]) == {"6.4", "my_6_4"}
    for name in ("6.4", "my_6_4"):
        assert set(data["estimation"][name]) == {"matrix", "scalar"}
        for rule in ("matrix", "scalar"):
            assert f"### Estimation, {name}, {rule} fusion" in markdown
            assert f"### Guidance, {name}, {rule} fusion" in markdown
            label = data["estimation"][name][rule]["estimator"]
            assert label.startswith(f"{rule} fusion, imm target, commanded robot, gate 18.42")
    rows = table(markdown, "### Goals")
    assert [(r[0], r[1]) for r in rows] == [
        ("6.4", "matrix"),
        ("6.4", "scalar"),
        ("my_6_4", "matrix"),
        ("my_6_4", "scalar"),
    ]


def test_the_goals_table_shows_what_the_json_holds(two_scenarios_two_rules):
    markdown, data = two_scenarios_two_rules
    rows = table(markdown, "### Goals")
    assert len(rows) == len(data["goals"]) == 4
    for row, goal in zip(rows, data["goals"]):
        case = data["estimation"][goal["scenario"]][goal["fusion"]]["target"]
        assert goal["fused_to_centralised"] == case["fused_to_centralised"]
        assert row[2].split()[0] == fmt(goal["fused_to_centralised"], 3)
        assert row[3].split()[0] == fmt(goal["fused_to_best_local"], 3)
        assert (
            row[5] == f"{fmt(goal['target_nees_fused'], 2)} / "
            f"{fmt(goal['target_nees_centralised'], 2)}"
        )
        assert row[6] == " / ".join(fmt(v, 2) for v in goal["nees_interval_4dof"])
        ok = goal["goals"]["fused_to_centralised"]
        assert row[2].endswith("yes" if ok else "**no**")


def test_the_los_table_has_each_delay_with_and_without_the_predictor(two_scenarios_two_rules):
    markdown, data = two_scenarios_two_rules
    rows = table(markdown, "### LOS deviation")
    assert [(r[0], r[1], r[2]) for r in rows] == [
        (s, rule, "1") for s in ("6.4", "my_6_4") for rule in ("matrix", "scalar")
    ]
    for row, los in zip(rows, data["los_deviation"]):
        assert row[3] == fmt(los["los_deviation_on"], 3)
        assert row[4] == fmt(los["los_deviation_off"], 3)
        assert row[7] == fmt(los["to_no_delay"], 3)
        n0 = next(
            g
            for g in data["guidance"]
            if g["case"] == "delay"
            and g["n"] == 0
            and (g["scenario"], g["fusion"]) == (los["scenario"], los["fusion"])
        )
        expected = los["los_deviation_on"] / n0["los_deviation_rms"]
        assert los["to_no_delay"] == pytest.approx(expected)
    delays = {(g["n"], g["predictor"]) for g in data["guidance"] if g["case"] == "delay"}
    assert delays == {(0, True), (1, True), (1, False)}


def test_the_los_table_sets_the_other_compensation_and_the_law_on_true_states_beside(
    two_scenarios_two_rules,
):
    """Beside each delay: the other compensation (the default estimator's is adaptive, so the
    other is full) over no compensation, and the law on the true states, the delay's floor."""
    markdown, data = two_scenarios_two_rules
    rows = table(markdown, "### LOS deviation")
    for row, los in zip(rows, data["los_deviation"]):
        assert los["compensation"] == scenarios.DEFAULT_COMPENSATION == "adaptive"
        key = (los["scenario"], los["fusion"])
        cases = {
            (g["case"], g["n"]): g for g in data["guidance"] if (g["scenario"], g["fusion"]) == key
        }
        other = cases[(report.OTHER_CASE, 1)]
        assert other["compensation"] == "full" and other["predictor"]
        assert los["other_ratio"] == pytest.approx(
            other["los_deviation_rms"] / los["los_deviation_off"]
        )
        truth = cases[(report.TRUTH_CASE, 1)]
        assert los["truth_to_no_delay"] == pytest.approx(
            truth["los_deviation_rms"] / cases[(report.TRUTH_CASE, 0)]["los_deviation_rms"]
        )
        assert row[10] == fmt(los["other_ratio"], 3)
        assert row[12] == fmt(los["los_deviation_truth"], 3)
        assert row[13] == fmt(los["truth_to_no_delay"], 3)
        # the law on the true states leaves only the delay: far below the noisy runs' deviation
        assert los["los_deviation_truth"] < los["los_deviation_on"]


def test_each_table_has_the_command_and_the_machine_above_it(two_scenarios_two_rules):
    markdown, _ = two_scenarios_two_rules
    headings = re.findall(r"^### .*$", markdown, flags=re.M)
    # goals, LOS; estimation and guidance per case; with two scenarios a family table per rule
    assert len(headings) == 2 + 2 * 2 * 2 + 2
    for heading in headings:
        after = markdown[markdown.index(heading) :].split("\n")[2]
        assert after.startswith("`.venv/bin/los_evaluate 6.4 ") and " UTC; " in after


ESTIMATOR_LABELS = [
    ("file", "scalar fusion, ncv target, ncv robot, no gate, no health monitor, full"),
    ("paper", "scalar fusion, ncv target, ncv robot, no gate, no health monitor, full"),
    ("default", "matrix fusion, imm target, commanded robot, gate 18.42, health window 20"),
]
HARD_CASE_RULES = [("file", "matrix"), ("paper", "scalar")]
FAMILY = ("mixed", 4, 2)  # two generated files (los_scenario generate), quick to simulate
ONE_DELAY = ["--runs", "2", "--delays", "0"]


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """Short evaluations, by id: (the case's folder, its Outcome), all in one process
    (``entry_points.run_cases``): each estimator on 6.4, hard_long_delay as filed and with the
    paper's estimator, the plots beside a markdown file elsewhere, and a markdown file with
    hand-written text around the marks."""
    cases = {}
    estimators = [("6.4", e, f"6.4-{e}") for e, _ in ESTIMATOR_LABELS] + [
        ("hard_long_delay", e, f"hard-{e}") for e, _ in HARD_CASE_RULES
    ]
    for name, estimator, key in estimators:
        folder = tmp_path_factory.mktemp(key)
        args = [name, *ONE_DELAY, "--estimator", estimator, "--out", str(folder / "out")]
        cases[key] = Case([*args, "--no-plots"], folder)
    folder = tmp_path_factory.mktemp("plots")
    cases["plots"] = Case(
        [
            "6.4",
            *ONE_DELAY,
            "--out",
            str(folder / "out"),
            "--markdown",
            str(folder / "docs" / "report.md"),
        ],
        folder,
    )
    folder = tmp_path_factory.mktemp("marks")
    (folder / "doc.md").write_text(
        f"# Hand-written\n\nkept\n\n{cli.BEGIN_MARK}\nold tables\n{cli.END_MARK}\n\nkept too\n"
    )
    cases["marks"] = Case(
        [
            "6.4",
            *ONE_DELAY,
            "--out",
            str(folder / "out"),
            "--markdown",
            str(folder / "doc.md"),
            "--no-plots",
        ],
        folder,
    )
    folder = tmp_path_factory.mktemp("family")
    for generated in family.generate_family(*FAMILY):
        (folder / "fam" / generated.file_name).parent.mkdir(exist_ok=True)
        (folder / "fam" / generated.file_name).write_text(generated.text)
    cases["family"] = Case(["fam", *ONE_DELAY, "--out", "out", "--no-plots"], folder)
    done = run_cases("los_evaluate", list(cases.values()))
    return {key: (case.cwd, outcome) for (key, case), outcome in zip(cases.items(), done)}


@pytest.mark.parametrize("estimator, label", ESTIMATOR_LABELS)
def test_the_estimator_option_chooses_the_estimator(estimator, label, small_runs):
    folder, done = small_runs[f"6.4-{estimator}"]
    assert done.status == 0, done.err
    data = json.loads((folder / "out" / "evaluation.json").read_text())
    ((rule, case),) = data["estimation"]["6.4"].items()
    assert case["estimator"].startswith(label) and label.startswith(rule)


@pytest.mark.parametrize("estimator, rule", HARD_CASE_RULES)
def test_a_hard_case_as_filed_gets_the_default_estimator_and_paper_gets_the_papers(
    estimator, rule, small_runs
):
    folder, done = small_runs[f"hard-{estimator}"]
    assert done.status == 0, done.err
    data = json.loads((folder / "out" / "evaluation.json").read_text())
    assert list(data["estimation"]["hard_long_delay"]) == [rule]


def test_plots_are_linked_from_the_markdown_wherever_it_is_written(small_runs):
    folder, done = small_runs["plots"]
    assert done.status == 0, done.err
    out, markdown = folder / "out", folder / "docs" / "report.md"
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", markdown.read_text())
    assert len(links) == 3  # RMSE, NEES, delay sweep
    for link in links:
        png = (markdown.parent / link).read_bytes()
        assert link.startswith("../out/") and png.startswith(b"\x89PNG") and len(png) > 10_000
    assert not (out / "evaluation.md").exists()


def test_the_generated_text_replaces_only_what_stands_between_the_marks(small_runs):
    folder, done = small_runs["marks"]
    assert done.status == 0, done.err
    text = (folder / "doc.md").read_text()
    assert text.startswith("# Hand-written\n\nkept\n\n") and text.endswith("\nkept too\n")
    assert "old tables" not in text and "### Goals" in text
    assert cli.splice("no marks", "new") == "new"


def test_a_folder_of_generated_files_ends_with_the_family_table(small_runs):
    """A folder: every *.yaml in it, sorted; with more than one scenario, last, the family
    table: each scenario's goals row and the fraction of the scenarios meeting each goal."""
    folder, done = small_runs["family"]
    assert done.status == 0, done.err
    markdown = (folder / "out" / "evaluation.md").read_text()
    data = json.loads((folder / "out" / "evaluation.json").read_text())
    names = [family.file_stem(*FAMILY[:2], i) for i in range(FAMILY[2])]
    assert list(data["estimation"]) == names
    headings = re.findall(r"^### .*$", markdown, flags=re.M)
    assert headings[-1] == "### Family table (2 scenarios, 2 runs per case)"
    rows = table(markdown, "### Family table")
    goals = table(markdown, "### Goals")
    assert rows[:-1] == goals and [r[0] for r in goals] == names
    last = rows[-1]
    assert last[0] == "**fraction meeting the goal** (2 scenarios)" and last[1] == "matrix"
    (summary,) = data["family"]
    assert summary["scenarios"] == names and summary["fusion"] is None
    for name, goal in (
        ("fused / centralised (<= 1.10)", "fused_to_centralised"),
        ("fused / best local", "fused_to_best_local"),
        ("NEES inside", "nees"),
        ("NEES < 1.5 dof", "nees_bounded"),
        ("capture (law on true states)", "capture"),
        ("lost target tracks (runs)", "no_lost_track"),
    ):
        count = summary[goal]
        met = [g["goals"][goal] for g in data["goals"]]
        assert count["met"] == met.count(True) and count["measured"] == 2 - met.count(None)
        cell = last[report.GOAL_COLUMNS.index(name)]
        measured = count["measured"]
        assert cell == (
            f"{fmt(count['fraction'], 2)} ({count['met']} of {measured})"
            if measured
            else "- (0 of 0)"
        )
    # the JSON keeps the scenarios whose every run of the estimation case captured
    captured = sum(1 for g in data["goals"] if g["capture_rate"] == 1.0)
    assert summary["captured"] == {"met": captured, "measured": 2, "fraction": captured / 2}
    # capture's goal applies where the law on the true states captures (its rate in the JSON)
    for g in data["goals"]:
        truth = g["truth_capture_rate"]
        assert g["goals"]["capture"] == (None if truth < 0.99 else g["capture_rate"] >= 0.99)
    assert last[4] == ""  # not a goal


def test_a_single_scenario_has_no_family_table(small_runs):
    folder, done = small_runs["6.4-file"]
    assert done.status == 0, done.err
    data = json.loads((folder / "out" / "evaluation.json").read_text())
    assert "family" not in data
    assert "### Family table" not in (folder / "out" / "evaluation.md").read_text()


def test_without_scenarios_the_paper_report(tmp_path):
    done = run(
        "--runs",
        "2",
        "--speed-runs",
        "2",
        "--delays",
        "0",
        "--out",
        tmp_path / "out",
        "--no-plots",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    markdown = (tmp_path / "out" / "evaluation.md").read_text()
    for title in (
        "### Speed",
        "### Estimation, 6.3a, scalar fusion",
        "### Estimation, 6.3a-equal, scalar fusion",
        "### Guidance, 6.4, scalar fusion",
        "### Guidance, 6.3a, scalar fusion",
    ):
        assert title in markdown
    assert "### Goals" not in markdown
    data = json.loads((tmp_path / "out" / "evaluation.json").read_text())
    assert data["speed"]["runs"] == 2
    assert set(data["estimation"]) == {"6.3a", "6.3a-equal"}


def test_the_speed_comparison_runs_the_chunked_tasks_on_a_local_cluster(tmp_path):
    """--speed-only: the batched runs in one process, the same runs in chunks on a
    LocalCluster of --speed-workers processes, the per-run core looped, one run each way."""
    out = tmp_path / "out"
    done = run(
        "--speed-only",
        "--speed-runs",
        "3",
        "--speed-workers",
        "2",
        "--out",
        out,
        "--no-plots",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    speed = json.loads((out / "evaluation.json").read_text())["speed"]
    assert speed["runs"] == 3 and speed["workers"] == 2 and speed["chunk"] == 2
    for key in ("batched_s", "parallel_s", "cluster_start_s", "per_run_s"):
        assert speed[key] > 0, key
    assert speed["parallel_speed_up"] == pytest.approx(speed["looped_s"] / speed["parallel_s"])
    markdown = (out / "evaluation.md").read_text()
    assert "### Speed" in markdown and "LocalCluster of 2 worker processes" in markdown
    assert "### Estimation" not in markdown


BAD_INPUT = [  # (id, args, what the one line names)
    ("unknown-name", ["9.9"], "not a file and not a bundled scenario"),
    ("unknown-option", ["6.4", "--no-such-option"], "unrecognized arguments"),
    ("fusion", ["6.4", "--fusion", "matrix", "best"], "argument --fusion: invalid choice"),
    ("estimator", ["6.4", "--estimator", "mine"], "argument --estimator: invalid choice"),
    ("delays-negative", ["6.4", "--delays", "-1"], "--delays"),
    ("delays-type", ["6.4", "--delays", "two"], "argument --delays"),
    ("runs", ["6.4", "--runs", "1"], "--runs"),
    ("runs-type", ["6.4", "--runs", "many"], "argument --runs"),
    ("speed-workers", ["--speed-workers", "0"], "--speed-workers"),
    ("speed-only-scenario", ["6.4", "--speed-only"], "--speed-only"),
]
WRONG_KIND = [("--out", "file"), ("--markdown", "folder")]


@pytest.fixture(scope="module")
def rejected(tmp_path_factory):
    """The refused command lines below, by id: (the case's folder, its Outcome); all in one
    process (``entry_points.run_cases``), each case in a folder of its own."""
    cases = {}
    for case_id, args, _ in BAD_INPUT:
        folder = tmp_path_factory.mktemp(case_id)
        cases[case_id] = Case([*args, "--out", str(folder / "out")], folder)
    folder = tmp_path_factory.mktemp("bad-file")
    bad = folder / "bad.yaml"
    bad.write_text(
        scenarios.bundled_path("6.4").read_text().replace("sample_time: 0.5", "sample_time: -0.5")
    )
    cases["bad-file"] = Case(["6.4", str(bad), "--out", str(folder / "out")], folder)
    folder = tmp_path_factory.mktemp("empty-folder")
    (folder / "empty").mkdir()
    cases["empty-folder"] = Case(["empty", "--out", str(folder / "out")], folder)
    for option, make in WRONG_KIND:
        folder = tmp_path_factory.mktemp(option.strip("-"))
        path = folder / "taken"
        path.mkdir() if make == "folder" else path.write_text("x")
        extra = ["--out", str(folder / "out")] if option == "--markdown" else []
        cases[option] = Case(["6.4", option, str(path), *extra], folder)
    done = run_cases("los_evaluate", list(cases.values()))
    return {key: (case.cwd, outcome) for (key, case), outcome in zip(cases.items(), done)}


@pytest.mark.parametrize(
    "case_id, names", [(r[0], r[2]) for r in BAD_INPUT], ids=[r[0] for r in BAD_INPUT]
)
def test_bad_input_exits_2_with_one_line(case_id, names, rejected):
    folder, done = rejected[case_id]
    assert done.status == 2 and len(done.lines) == 1, done.err
    line = done.lines[0]
    assert line.startswith("los_evaluate: error: ") and names in line, line
    assert list(folder.iterdir()) == []


def test_a_bad_scenario_file_exits_2_naming_the_file_and_key(rejected):
    folder, done = rejected["bad-file"]
    assert done.status == 2 and len(done.lines) == 1, done.err
    assert f"scenario {folder / 'bad.yaml'}" in done.lines[0] and "sample_time" in done.lines[0]
    assert not (folder / "out").exists()


def test_a_folder_without_a_scenario_file_exits_2(rejected):
    folder, done = rejected["empty-folder"]
    assert done.status == 2 and len(done.lines) == 1, done.err
    assert done.lines[0] == "los_evaluate: error: empty: a folder without a *.yaml scenario file"
    assert sorted(p.name for p in folder.iterdir()) == ["empty"]


@pytest.mark.parametrize("option, make", WRONG_KIND)
def test_an_output_path_of_the_wrong_kind_exits_2(option, make, rejected):
    folder, done = rejected[option]
    assert done.status == 2 and len(done.lines) == 1 and option in done.lines[0], done.err
    assert sorted(p.name for p in folder.iterdir()) == ["taken"]
