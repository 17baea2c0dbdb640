"""Monte Carlo sweeps (``los_observer.evaluation.sweep``, ``los_sweep``): the same numbers run
for run, bit for bit, on a dask LocalCluster of two worker processes as in this process, and
whatever the chunks of seeds; the command's table and its bad input. 6.4 (T_s = 0.5 s, capture
near 24 s) and few runs keep each case to seconds."""

import json
import subprocess
import sys

import numpy as np
import pytest
from entry_points import Case, run_cases
from support import find_executable

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import sweep
from los_observer.evaluation.cases import history_steps, skip_steps
from los_observer.simulation.batch import simulate_batch

RUNS = 7
EXE = find_executable("los_sweep")
RECORDED = ("seeds", "captured", *sweep.PER_RUN_FIELDS, "saturated", "active")


@pytest.fixture(scope="module")
def cases():
    """6.4 with the paper's estimator (as filed) and the default one, each at n = 0 and 3
    with the predictor: the IMM, the commanded robot model and the predictor all run."""
    return sweep.grid([scenarios.load("6.4")], ("file", "default"), (None,), (0, 3))


@pytest.fixture(scope="module")
def serial(cases):
    return sweep.sweep(cases, RUNS, first_seed=5, chunk=2)


def assert_same_runs(a: sweep.RunRecords, b: sweep.RunRecords) -> None:
    for name in RECORDED:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_dask_sweep_equals_the_serial_sweep_run_for_run(cases, serial):
    done = []
    with sweep.cluster_client(workers=2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        on_cluster = sweep.sweep(
            cases, RUNS, first_seed=5, chunk=2, client=client, progress=lambda *a: done.append(a)
        )
    assert [d[0] for d in done] == list(range(1, len(done) + 1)) == list(range(1, 4 * 4 + 1))
    for a, b in zip(serial, on_cluster, strict=True):
        assert_same_runs(a, b)
        assert a.summary() == b.summary()
    assert list(serial[0].seeds) == list(range(5, 5 + RUNS))


@pytest.mark.parametrize("chunk", [3, RUNS])
def test_the_chunks_do_not_change_any_run(cases, serial, chunk):
    """Against chunks of 2: chunks of 3 (the last of one seed, which runs with its twin) and
    one chunk of every seed."""
    chunked = sweep.sweep(cases, RUNS, first_seed=5, chunk=chunk)
    for a, b in zip(serial, chunked, strict=True):
        assert_same_runs(a, b)


def test_a_chunk_gives_each_run_what_the_whole_batch_gives_it(cases, serial):
    """The records are those of one paired batch of every seed; the summary is the batch's."""
    case = cases[2]  # the default estimator at n = 0
    whole = simulate_batch(
        case.scenario,
        list(range(5, 5 + RUNS)),
        delay_steps=case.delay_steps,
        history_steps=history_steps(case.scenario),
        paired=True,
    )
    assert_same_runs(sweep.RunRecords.of(whole, skip_steps(case.scenario)), serial[2])
    np.testing.assert_array_equal(whole.capture_time, serial[2].capture_time)
    assert serial[2].summary().capture_rate == 1.0


def test_by_default_a_case_is_spread_over_the_workers_in_chunks_of_at_most_500():
    assert [sweep.auto_chunk(r, w) for r, w in ((1000, 2), (7, 2), (5000, 2), (1, 4))] == [
        500,
        4,
        500,
        1,
    ]
    tasks = sweep.plan(sweep.grid([scenarios.load("6.4")], delays=(0, 1)), 7, 10, 4)
    assert [(t.case, t.seeds) for t in tasks] == [
        (0, (10, 11, 12, 13)),
        (0, (14, 15, 16)),
        (1, (10, 11, 12, 13)),
        (1, (14, 15, 16)),
    ]


def test_the_sweep_modules_import_neither_rclpy_nor_dask():
    code = (
        "import sys\n"
        "import los_observer.evaluation.sweep, los_observer.evaluation.sweep_cli\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'dask', "
        "'distributed')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


# ---------------------------------------------------------------------------- los_sweep


def run(*args, cwd):
    assert EXE, "los_sweep is not on PATH: install the packages (make install)"
    return subprocess.run(
        [EXE, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_los_sweep_prints_a_table_per_case_and_writes_every_run(tmp_path):
    out = tmp_path / "sweep.json"
    args = ["6.4", "--runs", "3", "--chunk", "2", "--delays", "0", "2", "--serial"]
    done = run(*args, "--json", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "### Monte Carlo sweep: 6.4"
    assert lines[2].startswith(f"`.venv/bin/los_sweep {' '.join(args)} --json {out}` -- ")
    assert "cores" in lines[2] and "UTC" in lines[2]
    rows = [line for line in lines if line.startswith("| 6.4 |")]
    assert [row.split("|")[4].strip() for row in rows] == ["0", "2"]
    progress = done.stderr.strip().splitlines()
    assert len(progress) == 4 and progress[-1].startswith("los_sweep: chunk 4/4 done")
    data = json.loads(out.read_text())
    assert [c["per_run"]["seeds"] for c in data["cases"]] == [[0, 1, 2]] * 2
    assert data["cases"][0]["capture_rate"] == 1.0


BAD_INPUT = [  # (id, args, what the one line names)
    ("unknown-name", ["9.9"], "not a file and not a bundled scenario"),
    ("runs", ["6.4", "--runs", "0"], "--runs"),
    ("chunk", ["6.4", "--chunk", "0"], "--chunk"),
    ("workers", ["6.4", "--workers", "0"], "--workers"),
    ("delays", ["6.4", "--delays", "-1"], "--delays"),
    ("estimator", ["6.4", "--estimator", "mine"], "argument --estimator: invalid choice"),
    ("serial-and-scheduler", ["6.4", "--serial", "--scheduler", "tcp://127.0.0.1:1"], "--serial"),
    ("address", ["6.4", "--scheduler", "nonsense"], "--scheduler nonsense"),
    ("no-scenario", [], "SCENARIO"),
]


@pytest.fixture(scope="module")
def rejected(tmp_path_factory):
    """Each BAD_INPUT case by id: (its folder, its Outcome), all in one process
    (``entry_points.run_cases``)."""
    cases = {row[0]: Case(row[1], tmp_path_factory.mktemp(row[0])) for row in BAD_INPUT}
    done = run_cases("los_sweep", list(cases.values()))
    return {key: (case.cwd, outcome) for (key, case), outcome in zip(cases.items(), done)}


@pytest.mark.parametrize(
    "case_id, names", [(row[0], row[2]) for row in BAD_INPUT], ids=[row[0] for row in BAD_INPUT]
)
def test_bad_input_exits_2_with_one_line(case_id, names, rejected):
    folder, done = rejected[case_id]
    assert done.status == 2 and len(done.lines) == 1, done.err
    assert done.lines[0].startswith("los_sweep: error: ") and names in done.lines[0], done.err
    assert done.out == "" and list(folder.iterdir()) == []
