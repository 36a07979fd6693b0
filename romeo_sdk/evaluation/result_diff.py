"""Two result files of what should be the same run, compared value by value, timings aside.

``romeo door --json`` and ``romeo eval door --json`` write every float as
Python's shortest round-trip repr, so equal text is equal bits. A seeded run
must repeat them exactly on any load; only the wall-clock timings may differ.
For an evaluation, episodes are matched by (mode, door index) and every
difference is reported per door, so "the same doors opened" and "the same
final angles, to the bit" are one command.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from romeo_sdk.errors import RomeoError

# keys whose values are wall-clock measurements: no two runs share them
TIMING_KEYS = ("wall", "elapsed", "_ms", "hz")


def is_timing(key: str) -> bool:
    return any(t in key for t in TIMING_KEYS)


def strip_timings(x: Any) -> Any:
    """``x`` without its wall-clock timings: what two runs of one seed must share to the bit."""
    if isinstance(x, dict):
        return {k: strip_timings(v) for k, v in x.items() if not is_timing(str(k))}
    if isinstance(x, list):
        return [strip_timings(v) for v in x]
    return x


def load_result(path: str | Path) -> dict:
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise RomeoError(f"result file not found: {p}") from None
    except (OSError, ValueError) as e:
        raise RomeoError(f"{p} is not a result file (JSON): {e}") from None
    if not isinstance(data, dict):
        raise RomeoError(f"{p} is not a result file (its JSON is not an object)")
    return data


def diff_results(a: dict, b: dict) -> tuple[list[str], int]:
    """(differences, number of items compared): episodes for an evaluation, else one."""
    evals = [isinstance(r.get("episodes"), list) for r in (a, b)]
    if evals[0] != evals[1]:
        raise RomeoError("one file is an evaluation's (romeo eval door --json) and the other is not: "
                         "compare two of the same kind")
    if evals[0]:
        return _diff_eval(a, b)
    return [f"{path}: {va!r} against {vb!r}" for path, va, vb in _walk(a, b, "")], 1


def _diff_eval(a: dict, b: dict) -> tuple[list[str], int]:
    def key(row: dict) -> tuple[str, int]:
        return str(row.get("mode", "")), int(row.get("index", -1))

    ea = {key(r): r for r in a["episodes"]}
    eb = {key(r): r for r in b["episodes"]}
    out = []
    for k in sorted(set(ea) | set(eb)):
        name = f"door {k[1]} ({k[0]})"
        if k not in ea or k not in eb:
            out.append(f"{name}: in only one of the two runs")
            continue
        diffs = list(_walk(ea[k], eb[k], ""))
        if diffs:
            out.append(f"{name}: " + "; ".join(f"{p} {va!r} against {vb!r}" for p, va, vb in diffs[:4])
                       + (f"; and {len(diffs) - 4} more" if len(diffs) > 4 else ""))
    rest_a, rest_b = ({k: v for k, v in r.items() if k != "episodes"} for r in (a, b))
    for rest in (rest_a, rest_b):  # where each run wrote its failing doors' specs is not a result
        rest["failing_doors"] = [{k: v for k, v in f.items() if k != "spec"} for f in rest.get("failing_doors", [])]
    out += [f"{p}: {va!r} against {vb!r}" for p, va, vb in _walk(rest_a, rest_b, "")]
    return out, len(set(ea) | set(eb))


def _walk(a: Any, b: Any, path: str):
    """(path, a's value, b's value) wherever they differ, skipping timings."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if is_timing(str(k)):
                continue
            sub = f"{path}.{k}" if path else str(k)
            if k not in a or k not in b:
                yield sub, a.get(k, "<absent>"), b.get(k, "<absent>")
            else:
                yield from _walk(a[k], b[k], sub)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{path} (length)", len(a), len(b)
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from _walk(x, y, f"{path}[{i}]")
    elif a != b or type(a) is not type(b):
        yield path, a, b
