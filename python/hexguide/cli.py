"""The `hexguide` command line: experiments, benchmarks, the demo and the robot's configuration.

Subcommands under `bench` and `run` are discovered from the modules of the `hexguide.bench`
and `hexguide.experiments` packages: each module defines `NAME`, `HELP`,
`add_arguments(parser)` and `run(args) -> int`, so adding one needs no edit here.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from types import ModuleType
from typing import List, Optional, Sequence

from ._version import __version__


def _commands(package_name: str) -> List[ModuleType]:
    package = importlib.import_module(package_name)
    modules = []
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{package_name}.{info.name}")
        if all(hasattr(module, attr) for attr in ("NAME", "HELP", "add_arguments", "run")):
            modules.append(module)
    return modules


def _add_group(
    subparsers: argparse._SubParsersAction,
    name: str,
    help_text: str,
    package: str,
    record: bool = False,
) -> None:
    group = subparsers.add_parser(name, help=help_text)
    commands = group.add_subparsers(dest="command", metavar="NAME", required=True)
    for module in _commands(package):
        parser = commands.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(parser)
        parser.set_defaults(handler=module.run)
        if record:
            _add_record(parser)


def _add_record(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--record",
        dest="record_session",
        metavar="FILE.mcap",
        default=None,
        help="record every guide controller the command runs into an MCAP file (Foxglove)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hexguide", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"hexguide {__version__}")
    subparsers = parser.add_subparsers(dest="group", metavar="COMMAND", required=True)
    _add_group(
        subparsers, "bench", "measure speed against reference implementations", "hexguide.bench"
    )
    _add_group(
        subparsers, "run", "run an experiment or scenario", "hexguide.experiments", record=True
    )
    demo = subparsers.add_parser("demo", help="the main job: a simulated scene end to end")
    demo.add_argument("--out", default="out/demo", help="directory for the figures and logs")
    demo.add_argument("--seed", type=int, default=0, help="seed of the simulated scene")
    _add_record(demo)
    demo.set_defaults(handler=_run_demo)
    _add_config(subparsers)
    _add_table(subparsers)
    _add_replay(subparsers)
    return parser


def _add_table(subparsers: argparse._SubParsersAction) -> None:
    from .experiments.scenario import add_override_argument

    table = subparsers.add_parser(
        "table",
        help="seeded trials of a scenario under the four CBF variants (Tables III and IV)",
        description="Run the same seeded trials of SCENARIO under each CBF variant and print "
        "the success table, on local worker processes or a Dask cluster (--scheduler).",
    )
    table.add_argument("scenario", help="built-in name (q1..q5, crowd) or a scenario file")
    table.add_argument("--trials", type=int, default=24, help="trials per variant")
    table.add_argument("--first-seed", type=int, default=0, help="seed of the first trial")
    table.add_argument("--workers", type=int, default=1, help="local worker processes")
    table.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler to run on")
    table.add_argument(
        "--cbf", action="append", help="only this variant (repeatable; default: all four)"
    )
    add_override_argument(table)
    table.add_argument("--json", action="store_true", help="print every trial as JSON")
    table.set_defaults(handler=_run_table)


def _run_table(args: argparse.Namespace) -> int:
    from .experiments.table import run

    return run(args)


def _add_replay(subparsers: argparse._SubParsersAction) -> None:
    replay = subparsers.add_parser(
        "replay",
        help="run a recorded ROS 2 bag or MCAP file through the guide loop",
        description="Run a recorded robot run (a ROS 2 bag directory with sqlite3 or MCAP "
        "storage, or a .db3/.mcap file) through the guide loop offline; writes the same "
        "metrics and figures as a simulated run. Topics: the configuration's replay section.",
    )
    replay.add_argument("file", metavar="FILE", help="the bag directory or file")
    replay.add_argument("--config", metavar="FILE", default=None, help="a YAML configuration")
    replay.add_argument("--out", default="out/replay", help="directory for metrics and figures")
    replay.add_argument(
        "--route",
        metavar="X,Y",
        nargs="+",
        default=None,
        help="waypoints of the route to follow until the bag brings one",
    )
    _add_record(replay)
    replay.set_defaults(handler=_replay)


def _replay(args: argparse.Namespace) -> int:
    import json

    from .controller.config import GuideConfig
    from .planning import Route
    from .replay import replay, write_run_report

    config = GuideConfig() if args.config is None else GuideConfig.from_yaml(args.config)
    route = None
    if args.route is not None:
        try:
            points = [[float(v) for v in p.split(",")] for p in args.route]
        except ValueError:
            raise ValueError(f"--route takes X,Y waypoints, got {args.route}") from None
        route = Route(points)
    result = replay(args.file, config, route)
    if not result.records:
        raise ValueError(f"{args.file}: no message on the pose topic {config.replay.pose!r}")
    metrics = write_run_report(
        result.records, args.out, result.route, title=f"replay of {args.file}"
    )
    print(json.dumps(metrics, indent=2))
    return 0


def _add_config(subparsers: argparse._SubParsersAction) -> None:
    group = subparsers.add_parser("config", help="print or check the robot's configuration")
    commands = group.add_subparsers(dest="command", metavar="NAME", required=True)
    dump = commands.add_parser(
        "dump",
        help="print the configuration tree as YAML",
        description="Print the whole configuration tree as YAML: the defaults, or with --from "
        "the file's tree with every key it leaves out filled in.",
    )
    dump.add_argument("--from", dest="source", metavar="FILE", help="a configuration file to load")
    dump.set_defaults(handler=_config_dump)
    check = commands.add_parser(
        "check",
        help="load a configuration file and report the first error",
        description="Load a configuration file: print ok, or the error naming the key's path "
        "(exit status 2).",
    )
    check.add_argument("file", metavar="FILE", help="the configuration file")
    check.set_defaults(handler=_config_check)


def _config_dump(args: argparse.Namespace) -> int:
    from .controller.config import GuideConfig

    config = GuideConfig() if args.source is None else GuideConfig.from_yaml(args.source)
    sys.stdout.write(config.to_yaml())
    return 0


def _config_check(args: argparse.Namespace) -> int:
    from .controller.config import GuideConfig

    GuideConfig.from_yaml(args.file)
    print("ok")
    return 0


def _run_demo(args: argparse.Namespace) -> int:
    from . import demo  # imported on use: it pulls in the simulator and matplotlib

    code = demo.run(args)
    if args.record_session is not None:
        from .recording import active_recorder

        recorder = active_recorder()
        if recorder is not None and recorder.ticks == 0:
            # The perception demo drives no controller: record the guide loop on the
            # simulator's corridor as well, and report it beside the demo's figures.
            from .experiments import guide_loop
            from .planning import Route
            from .replay import write_run_report

            records = guide_loop.simulate(20.0, args.seed)
            write_run_report(records, os.path.join(args.out, "guide-loop"), Route(guide_loop.ROUTE))
    return code


def _handle(args: argparse.Namespace) -> int:
    """Run the command; with `--record FILE.mcap`, inside a recording session."""
    path = getattr(args, "record_session", None)
    if path is None:
        return int(args.handler(args) or 0)
    from .recording import recording_session

    with recording_session(path) as recorder:
        code = int(args.handler(args) or 0)
    if recorder.ticks == 0:
        print(f"hexguide: {path}: the command ran no guide controller; nothing recorded")
    else:
        print(f"hexguide: recorded {recorder.ticks} ticks into {path} ({recorder.dropped} dropped)")
    return code


def _scenario_shorthand(argv: List[str]) -> List[str]:
    """`run SCENARIO ...` is `run scenario SCENARIO ...` unless SCENARIO names an experiment."""
    if len(argv) >= 2 and argv[0] == "run" and not argv[1].startswith("-"):
        names = {m.NAME for m in _commands("hexguide.experiments")}
        if argv[1] not in names:
            return ["run", "scenario", *argv[1:]]
    return argv


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_scenario_shorthand(list(sys.argv[1:] if argv is None else argv)))
    try:
        return _handle(args)
    except (ValueError, TypeError) as error:
        print(f"hexguide: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # an output directory that cannot be written, a missing file
        print(f"hexguide: error: {error}", file=sys.stderr)
        return 2
    except MemoryError:
        print("hexguide: error: out of memory (a size argument too large?)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
