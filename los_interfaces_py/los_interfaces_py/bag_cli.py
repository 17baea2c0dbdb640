"""``los_bag``: record, play, inspect and recover rosbag2 MCAP bags, like ``ros2 bag``.

    los_bag record -o my_bag                       # every topic, until Ctrl-C
    los_bag record -o my_bag /clock /target/truth --use-sim-time
    los_bag play my_bag --rate 2 --clock --loop
    los_bag info my_bag
    los_bag reindex my_bag                         # after the recorder was killed

record and play run the recorder and player nodes in this process (``ros2 run
los_interfaces_py recorder|player`` runs the same nodes with ROS parameters). Errors end with
one line on stderr: exit 2 for bad arguments, 1 for a bag that cannot be read or recovered.
"""

from __future__ import annotations

import argparse
import sys

from los_interfaces_py.bag import store

EXIT_OK, EXIT_BAG_ERROR, EXIT_USAGE = 0, 1, 2


def add_record_parser(sub) -> None:
    """los_bag record: topics into a new bag."""
    rec = sub.add_parser("record", allow_abbrev=False, help="record topics into a new bag")
    rec.add_argument("topics", nargs="*", help="topics to record (default: all)")
    rec.add_argument(
        "-a", "--all", action="store_true", help="record every topic (the default without topics)"
    )
    rec.add_argument("-o", "--output", default="", help="bag folder to create")
    rec.add_argument("-e", "--regex", default="", help="also record topics matching this regex")
    rec.add_argument(
        "-x", "--exclude-regex", default="", help="never record topics matching this regex"
    )
    rec.add_argument("--include-hidden-topics", action="store_true")
    rec.add_argument(
        "--compression",
        choices=store.COMPRESSIONS,
        default="none",
        help="zstd: compress each MCAP chunk",
    )
    rec.add_argument("--use-sim-time", action="store_true", help="stamp messages with /clock time")
    rec.add_argument("--custom-data", nargs="*", default=[], metavar="KEY=VALUE")


def add_play_parser(sub) -> None:
    """los_bag play: a bag into the graph."""
    play = sub.add_parser("play", allow_abbrev=False, help="replay a bag into the graph")
    play.add_argument("bag")
    play.add_argument("-r", "--rate", type=float, default=1.0)
    play.add_argument(
        "--topics", nargs="*", default=[], help="bag topics to replay (default: all)"
    )
    play.add_argument("-x", "--exclude-regex", default="")
    play.add_argument("-m", "--remap", nargs="*", default=[], metavar="FROM:=TO")
    play.add_argument("-l", "--loop", action="store_true")
    play.add_argument(
        "--clock",
        nargs="?",
        type=float,
        const=40.0,
        default=None,
        metavar="HZ",
        help="publish the bag time on /clock at HZ (default 40)",
    )
    play.add_argument("--start-offset", type=float, default=0.0, help="seconds into the bag")
    play.add_argument(
        "-d", "--delay", type=float, default=0.0, help="wall seconds to wait before playing"
    )
    play.add_argument(
        "--wait-for-subscribers",
        action="store_true",
        help="wait until every replayed topic has a subscriber",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog="los_bag", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)

    add_record_parser(sub)
    add_play_parser(sub)

    info = sub.add_parser(
        "info", allow_abbrev=False, help="duration, start, end, topics and counts of a bag"
    )
    info.add_argument("bag")

    reindex = sub.add_parser(
        "reindex", allow_abbrev=False, help="recover a bag whose recorder was killed"
    )
    reindex.add_argument("bag")
    return parser


def _record(args: argparse.Namespace) -> int:
    from rclpy.parameter import Parameter

    from los_interfaces_py.recorder_node import RecorderNode
    from los_interfaces_py.ros_params import run_node

    overrides = [
        Parameter("output", value=args.output),
        Parameter("regex", value=args.regex),
        Parameter("exclude_regex", value=args.exclude_regex),
        Parameter("include_hidden_topics", value=args.include_hidden_topics),
        Parameter("compression", value=args.compression),
        Parameter("use_sim_time", value=args.use_sim_time),
    ]
    if args.topics and not args.all:
        overrides.append(Parameter("topics", Parameter.Type.STRING_ARRAY, args.topics))
    if args.custom_data:
        overrides.append(Parameter("custom_data", Parameter.Type.STRING_ARRAY, args.custom_data))
    return run_node(lambda: RecorderNode(overrides), [])


def _play(args: argparse.Namespace) -> int:
    from rclpy.parameter import Parameter

    from los_interfaces_py import player_node

    overrides = [
        Parameter("bag", value=args.bag),
        Parameter("rate", value=float(args.rate)),
        Parameter("exclude_regex", value=args.exclude_regex),
        Parameter("loop", value=args.loop),
        Parameter("clock", value=args.clock is not None),
        Parameter("start_offset", value=float(args.start_offset)),
        Parameter("delay", value=float(args.delay)),
        Parameter("wait_for_subscribers", value=args.wait_for_subscribers),
    ]
    if args.clock is not None:
        overrides.append(Parameter("clock_frequency", value=float(args.clock)))
    if args.topics:
        overrides.append(Parameter("topics", Parameter.Type.STRING_ARRAY, args.topics))
    if args.remap:
        overrides.append(Parameter("remap", Parameter.Type.STRING_ARRAY, args.remap))
    return player_node.main([], parameter_overrides=overrides)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "info":
            print(store.format_info(store.info(args.bag)))
        elif args.command == "reindex":
            report = store.reindex(args.bag)
            per_topic = ", ".join(f"{t} {n}" for t, n in report.topics.items())
            print(
                f"recovered {report.messages} messages into {report.path} ({per_topic}); "
                f"reading stopped at: {report.stopped_at}; "
                f"the original file is kept as {report.damaged_file}"
            )
        elif args.command == "record":
            return _record(args)
        elif args.command == "play":
            return _play(args)
    except store.BagError as error:
        print(f"los_bag: error: {error}", file=sys.stderr)
        return EXIT_BAG_ERROR
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
