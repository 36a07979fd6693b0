"""``romeo replay FILE.mcap [--check]``: re-run the recorded app on its recording and say where it departs.

The recording names the app and its configuration (metadata ``romeo.app``);
the app runs unchanged on the ``replay`` backend, which feeds it the recorded
sensors and holds its commands, phase events and estimates to the recorded
ones. ``--set NAME=VALUE`` changes a parameter of the re-run (e.g.
``perception.plane_threshold=0.02``) to see what that parameter does to it.
``--repeat N`` re-runs it N times: a check is only worth trusting if every
re-run agrees with the recording and with the others, so a source of
non-repeatability shows as disagreeing re-runs rather than as a check that
fails now and then.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from typing import Any

from romeo_sdk.errors import RomeoError
from romeo_sdk.recording.compare import ReplayReport
from romeo_sdk.recording.recorder import RecordingError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="an MCAP recording of an app run (romeo door --record FILE.mcap)")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when the re-run departs from the recording (the regression test of a bug)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change an app parameter for the re-run; perception.NAME for the localizer's")
    p.add_argument("--tolerance", type=float, default=0.0,
                   help="value tolerance (default: bit-exact for simulator recordings, 1e-3 otherwise)")
    p.add_argument("--speed", type=float, default=0.0, help="pace at this many times real time (default: flat out)")
    p.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="re-run N times; with --check, exit 0 only if every re-run agrees with the recording "
                        "and all agree with each other")
    p.add_argument("--json", help="write the re-run's result and the comparison here")
    p.add_argument("--profile", metavar="NAME|PATH",
                   help="the robot profile to re-run on, by name or TOML file (default: the profile the recording "
                        "names; a profile of your own must be given by its file)")


def parse_overrides(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, raw = item.partition("=")
        if not sep or not name.strip():
            raise RomeoError(f"--set needs NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = json.loads(raw)
        except ValueError:
            out[name.strip()] = raw  # a bare word is a string
    return out


def run(args: argparse.Namespace) -> int:
    from romeo_sdk.figures import write_figures
    from romeo_sdk.recording.inspect import summarize

    if args.repeat < 1:
        raise RomeoError(f"--repeat takes a number of re-runs, 1 or more, not {args.repeat}")
    overrides = parse_overrides(args.set)
    summary = summarize(args.file)
    if summary.metadata_problem:  # refused before anything runs on it (a clock that never advances, say)
        raise RecordingError(summary.metadata_problem)
    app_meta = summary.metadata.get("romeo.app")
    if not app_meta or not app_meta.get("app"):
        raise RomeoError(f"{args.file} holds no app run to replay (no romeo.app metadata naming the app); "
                         "record one with an app's --record, e.g. `romeo door --record FILE.mcap`")
    robot_name = replay_profile(args.file, args.profile, summary.metadata.get("romeo", {}).get("robot"))
    if summary.recovered_note:
        print(f"recording: {summary.recovered_note}", file=sys.stderr)
    from romeo_sdk.app_plugins import load_app

    rerun = load_app(app_meta["app"]).episode(app_meta, overrides, progress=True)
    query = "&".join(f"{k}={v}" for k, v in (("speed", args.speed), ("tolerance", args.tolerance)) if v)
    uri = f"replay:{args.file}" + (f"?{query}" if query else "")
    runs = []
    for i in range(args.repeat):
        runs.append(_rerun_once(uri, robot_name, rerun, summary.start_s or 0.0))
        if args.repeat > 1:
            r = runs[-1]
            print(f"re-run {i + 1}/{args.repeat}: {'SAME' if r.report.ok else 'DEPARTS'} "
                  f"(digest {r.report.digest[:12]}, {r.wall_s:.1f} s)", file=sys.stderr)
    first = runs[0]
    if first.result is not None:
        print(first.result.one_line())
    print(first.report.render())
    departing = next((r for r in runs[1:] if not r.report.ok), None)
    if departing is not None and first.report.ok:
        print(departing.report.render())
    speed = first.replayed_s / first.wall_s if first.wall_s > 0 else float("inf")
    print(f"replayed {first.replayed_s:.1f} s of recording in {first.wall_s:.1f} s wall: {speed:.1f}x real time")
    agree = len({r.fingerprint for r in runs}) == 1
    all_same = all(r.report.ok for r in runs)
    if args.repeat > 1:
        print(_repeat_summary(runs, agree, all_same))
    if args.json:
        data = {"file": args.file, "overrides": overrides,
                "result": first.result.to_dict() if first.result is not None else None,
                "check": first.report.to_dict(), "wall_s": first.wall_s, "replayed_s": first.replayed_s,
                "replay_speed_x": speed}
        if args.repeat > 1:
            data.update(repeat=args.repeat, all_same=all_same, agree=agree,
                        reruns=[{"ok": r.report.ok, "digest": r.report.digest, "wall_s": r.wall_s,
                                 "first_departure": next((s.first_departure for s in r.report.streams
                                                          if s.first_departure), "")} for r in runs])
        write_figures(args.json, data)
    if args.check:
        return 0 if all_same and agree else 1
    return 0 if first.result is not None and first.result.success and agree else 1


def replay_profile(file: str, given: str | None, recorded: str | None) -> str:
    """The profile (name or TOML path) to re-run ``file`` on, checked before the app runs.

    The replay backend refuses a profile other than the recorded one; this
    says so with the names of both, and tells where a profile that is not
    installed here must come from (``--profile PATH``).
    """
    from romeo_sdk.errors import ProfileError
    from romeo_sdk.profiles import available_profiles, load_profile

    if given is None:
        if (recorded or "romeo") not in available_profiles():
            raise ProfileError(f"{file} was recorded on robot profile '{recorded}', which is not installed here: "
                               f"give its TOML file with --profile PATH")
        return recorded or "romeo"
    name = load_profile(given).name
    if recorded is not None and name != recorded:
        raise ProfileError(f"{file} was recorded on robot profile '{recorded}', but --profile {given} is "
                           f"'{name}': give that profile's name or TOML file, or leave --profile out")
    return given


@dataclass
class _Rerun:
    result: Any  # the app's result, or None where the re-run stopped (ran past the recording)
    report: ReplayReport
    replayed_s: float
    wall_s: float

    @property
    def fingerprint(self) -> tuple[str, str]:
        """What two re-runs must share to count as the same: every output, and the app's verdict."""
        from romeo_sdk.evaluation.result_diff import strip_timings

        res = json.dumps(strip_timings(self.result.to_dict()), sort_keys=True) if self.result is not None else ""
        return self.report.digest, res


def _rerun_once(uri: str, robot_name: str, rerun, start_s: float) -> _Rerun:
    from romeo_sdk.registry import open_robot

    w0 = time.perf_counter()
    with open_robot(uri, profile=robot_name) as robot:
        try:
            result = rerun(robot)
        except RomeoError as e:  # the re-run may outrun the recording; the comparison says where
            print(f"the re-run stopped: {e}", file=sys.stderr)
            result = None
        report = robot.hardware.replay_report()
        replayed_s = robot.clock.now() - start_s
    return _Rerun(result, report, replayed_s, time.perf_counter() - w0)


def _repeat_summary(runs: list[_Rerun], agree: bool, all_same: bool) -> str:
    n = len(runs)
    same = sum(r.report.ok for r in runs)
    line = f"{n} re-runs: {same} of {n} SAME as the recording; "
    if agree:
        return line + f"all {n} agree with each other, bit for bit (digest {runs[0].report.digest[:12]})"
    groups: dict[tuple[str, str], list[int]] = {}
    for i, r in enumerate(runs, 1):
        groups.setdefault(r.fingerprint, []).append(i)
    parts = "; ".join(f"runs {', '.join(map(str, g))}" for g in groups.values())
    return line + (f"they DISAGREE with each other: {len(groups)} different outcomes ({parts}). Something on the "
                   "path from frame to command is not repeatable (a thread pool, an unseeded generator, a branch "
                   "on wall time); run again with the JSON to see where each departs")
