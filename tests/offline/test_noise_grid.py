"""``python -m los_observer.benchmarks.noise_grid``: the file's process noise against a grid,
per scenario, with the ratio the goal reads."""

from los_observer.benchmarks import noise_grid


def test_the_grid_prints_one_row_per_scenario_with_the_ratio_to_the_best(capsys):
    noise_grid.main(["6.4", "--runs", "2", "--grid", "0.3", "3"])
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| 6.4 |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    own, *grid, verdict = cells[1:]
    ratio = float(own) / min(map(float, grid))
    assert verdict.split()[0] == f"{ratio:.2f}" and len(grid) == 2
    assert "2 runs per case" in out
