"""``safemimic`` command line. Each verb lives in its own module under ``safemimic.cli`` exposing

``HELP: str``, ``add_arguments(parser: argparse.ArgumentParser) -> None`` and
``run(args: argparse.Namespace) -> int``. Modules are imported only when their verb runs, so
``safemimic --help`` stays fast and a heavy dependency (torch, ray) loads only where it is needed.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import TextIO

# verb -> (module, one-line help). The order is the pipeline's order.
VERBS: dict[str, tuple[str, str]] = {
    "info": ("safemimic.cli.info", "robot joints, sensors and failure modes"),
    "tasks": ("safemimic.cli.tasks", "the registered tasks and their segments"),
    "record-demo": (
        "safemimic.cli.record_demo",
        "perform a task with a simulated human; write a human track",
    ),
    "parse": ("safemimic.cli.parse", "parse a human track into labelled robot-frame segments"),
    "collect": ("safemimic.cli.collect", "collect safety data in randomized training scenes"),
    "train-sqf": ("safemimic.cli.train_sqf", "train the safety Q-function ensemble"),
    "eval-sqf": ("safemimic.cli.eval_sqf", "evaluate the safety Q-function ensemble"),
    "run": ("safemimic.cli.run_task", "run SafeMimic on one task"),
    "benchmark": ("safemimic.cli.benchmark", "SafeMimic and baselines over tasks and trials"),
    "memory": ("safemimic.cli.memory", "train or evaluate the policy memory"),
    "demo": ("safemimic.cli.demo", "the main job: SafeMimic end to end on the default task"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="safemimic",
        description="Safe and autonomous human-to-robot imitation for mobile manipulation (MuJoCo TIAGo++).",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    for verb, (_module, help_) in VERBS.items():
        sub.add_parser(verb, help=help_, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in VERBS:
        if argv and argv[0] not in ("-h", "--help"):
            parser.print_help(sys.stderr)
            print(
                f"\nsafemimic: unknown verb {argv[0]!r}; choose one of: {', '.join(VERBS)}", file=sys.stderr
            )
            return 2
        parser.print_help()
        return 0
    verb, rest = argv[0], argv[1:]
    module_name, help_ = VERBS[verb]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            print(f"safemimic {verb}: this verb is not available in this version", file=sys.stderr)
            return 2
        raise
    sub = argparse.ArgumentParser(prog=f"safemimic {verb}", description=getattr(module, "HELP", help_))
    module.add_arguments(sub)
    args = sub.parse_args(rest)
    try:
        with _plain_warnings(verb):
            return int(module.run(args))
    except BrokenPipeError:
        # the reader went away (``safemimic tasks --json | head``): no traceback; stdout goes to devnull so
        # the interpreter's final flush cannot raise again (the recipe in Python's ``signal`` docs)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell tool killed by the broken pipe reports
    except OSError as exc:
        # a file the verb could not read or write that its own checks did not foresee: the message, not a
        # traceback (SAFEMIMIC_TRACEBACK=1 shows it)
        if os.environ.get("SAFEMIMIC_TRACEBACK"):
            raise
        where = f" {exc.filename}:" if getattr(exc, "filename", None) else ""  # (none: no empty field)
        print(f"safemimic {verb}: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 1


@contextlib.contextmanager
def _plain_warnings(verb: str) -> Iterator[None]:
    """Warnings printed as ``safemimic VERB: warning: MESSAGE`` (a user reads the message, not our source
    line), restored afterwards."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        print(f"safemimic {verb}: warning: {message}", file=file or sys.stderr)

    old = warnings.showwarning
    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = old


if __name__ == "__main__":
    raise SystemExit(main())
