"""``los_scenario``: scenario files that nobody tuned.

    los_scenario generate sharp --count 30 --seed 7 --out runs/families/sharp
    los_evaluate runs/families/sharp --runs 100 --delays 0 2   # then: the family table

``generate FAMILY`` writes files 0 .. COUNT - 1 of a scenario family (``smooth``, ``sharp``,
``stops``, ``mixed``; ``los_interfaces_py.family``) as ``OUT/<family>_<seed>_<i>.yaml``, each
a valid scenario file with no estimation section, and prints each path. The same family, seed
and count give the same bytes; file i depends only on the family, the seed and i, so
``--count 10`` writes the first ten files of ``--count 30``. A file of the same name in OUT is
replaced.

Exit status: 0 written, 2 invalid input (one line on stderr: an unknown family, a count below
1, a negative seed, an OUT that is a file or cannot be written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

from los_interfaces_py import family

PROG = "los_scenario"
EXIT_OK, EXIT_INVALID = 0, 2
DEFAULT_OUT = Path("runs") / "scenarios"


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        """argparse's own errors on one line (no usage block), ``los_scenario: error: ...``,
        exit status 2 (the subcommand's too)."""
        self.exit(EXIT_INVALID, f"{PROG}: error: {message}\n")


def _whole(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {text!r}")
    return value


def count(text: str) -> int:
    """--count: a whole number >= 1."""
    return _whole(text, 1)


def seed(text: str) -> int:
    """--seed: a whole number >= 0 (numpy's SeedSequence takes no negative)."""
    return _whole(text, 0)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    generate = sub.add_parser(
        "generate",
        allow_abbrev=False,
        help="write the files of a scenario family",
        description="Write files 0 .. COUNT - 1 of a scenario family (docs/usage.md).",
    )
    generate.add_argument("family", metavar="FAMILY", help=f"one of {', '.join(family.FAMILIES)}")
    generate.add_argument("--count", type=count, default=10, help="how many files (default 10)")
    generate.add_argument(
        "--seed", type=seed, default=0, help="the family's seed, a whole number >= 0 (default 0)"
    )
    generate.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help=f"the folder to write into, made if missing (default {DEFAULT_OUT})",
    )
    return parser


def write_family(name: str, seed: int, count: int, out: Path) -> list[Path]:
    """Generate and write the files; FamilyError for a bad family, seed or count, OSError
    (or FamilyError for an OUT that is a file) when they cannot be written."""
    if out.exists() and not out.is_dir():
        raise family.FamilyError(f"--out: {out} is a file, not a folder")
    files = family.generate_family(name, seed, count)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for generated in files:
        path = out / generated.file_name
        path.write_text(generated.text)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        paths = write_family(args.family, args.seed, args.count, args.out)
    except (family.FamilyError, OSError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_INVALID
    for path in paths:
        print(path)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
