"""``safemimic tasks``: list the registered tasks with their segments and embodiment gaps."""

from __future__ import annotations

import argparse
import json

HELP = "the registered tasks (paper Sec. IV) with their segments, success predicates and embodiment gaps"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")
    parser.add_argument("--task", default=None, help="only this task")


def run(args: argparse.Namespace) -> int:
    from safemimic.tasks.registry import TASKS, make_task

    names = list(TASKS)
    if args.task is not None:
        if args.task not in TASKS:
            print(f"safemimic tasks: unknown task {args.task!r}; valid tasks: {', '.join(TASKS)}")
            return 2
        names = [args.task]
    infos = [make_task(n).describe() for n in names]
    if args.json:
        print(json.dumps(infos, indent=2))
        return 0
    for info in infos:
        print(f"{info['name']}: {info['doc']}")
        for i, s in enumerate(info["segments"]):
            print(f"  {i}. [{s['type']}] {s['label']}")
        g = info["gap"]
        print(
            f"  gap (segment {g['segment']}, {', '.join(g['expected'])}): {g['description']}; "
            f"adapt: {g['adaptation']}"
        )
    return 0
