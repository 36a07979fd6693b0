"""``romeo diff A B``: are two runs the same, bit for bit?

Two recordings (``.mcap``) are compared stream by stream, sensors included
(``recording/diff.py``); two result files (``romeo door --json``, ``romeo
eval door --json``) value by value, wall-clock timings aside
(``evaluation/result_diff.py``). It exits 0 when they agree and 1 where they
do not, so "this refactor changed nothing" and "this seed repeats on a busy
machine" are one command each.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from romeo_sdk.errors import RomeoError
from romeo_sdk.recording.reader import MAGIC


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", help="a recording (.mcap) or a result file (.json)")
    p.add_argument("b", help="another of the same kind, held to the first")
    p.add_argument("--tolerance", type=float, default=0.0,
                   help="recordings: value tolerance (default: bit for bit where both come from the simulator)")
    p.add_argument("--json", help="write the comparison here")


def _is_mcap(path: str) -> bool:
    p = Path(path)
    if not p.is_file():
        raise RomeoError(f"file not found: {p}")
    with p.open("rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def run(args: argparse.Namespace) -> int:
    from romeo_sdk.figures import write_figures

    kinds = {_is_mcap(args.a), _is_mcap(args.b)}
    if len(kinds) != 1:
        raise RomeoError("romeo diff compares two recordings or two result files, not one of each")
    if kinds == {True}:
        from romeo_sdk.recording.diff import diff_recordings

        report = diff_recordings(args.a, args.b, args.tolerance)
        print(report.render())
        if args.json:
            write_figures(args.json, report.to_dict())
        return 0 if report.ok else 1
    from romeo_sdk.evaluation.result_diff import diff_results, load_result

    diffs, items = diff_results(load_result(args.a), load_result(args.b))
    what = f"{items} episodes" if items > 1 else "the run"
    if diffs:
        print(f"diff of {args.b} against {args.a}: DIFFERS ({len(diffs)} differences, wall-clock timings aside)")
        for line in diffs:
            print(f"  {line}")
    else:
        print(f"diff of {args.b} against {args.a}: SAME: {what}, every value but wall-clock timings, to the bit")
    if args.json:
        write_figures(args.json, {"a": args.a, "b": args.b, "same": not diffs, "items": items, "differences": diffs})
    return 0 if not diffs else 1
