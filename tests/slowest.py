"""The slowest test phases of a ``make test`` run, as pytest's ``--durations`` prints them but
over both of its passes: ``python tests/slowest.py DURATIONS_FILE [N]`` (the file
tests/conftest.py writes when LOS_TEST_DURATIONS is set)."""

import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    path, count = Path(argv[0]), int(argv[1]) if len(argv) > 1 else 20
    if not path.is_file():
        print(f"slowest.py: no durations in {path}", file=sys.stderr)
        return 0
    rows = [line.split("\t") for line in path.read_text(encoding="utf-8").splitlines() if line]
    rows.sort(key=lambda row: -float(row[0]))
    total = sum(float(row[0]) for row in rows)
    print(f"{f' slowest {count} durations (all passes; {total:.0f} s in all phases) ':=^88}")
    for seconds, when, nodeid in rows[:count]:
        print(f"{float(seconds):.2f}s {when:<8} {nodeid}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
