"""The ``romeo`` command line."""

from __future__ import annotations

import argparse
import os
import sys

from romeo_sdk.cli.arguments import seed as seed_arg
from romeo_sdk.cli.signals import Interrupted, stop_on_signals
from romeo_sdk.errors import RomeoError
from romeo_sdk.evaluation.executor import add_executor_arguments


def cmd_backends(args: argparse.Namespace) -> int:
    from romeo_sdk.registry import installed_backends, load_backend

    infos = installed_backends()
    if not infos:
        print("no backends installed (pip install ./backends/pybullet)")
        return 1
    for name, info in infos.items():
        try:
            b = load_backend(name)
            status = "ready" if b.available else "not implemented yet"
            desc = b.description
        except RomeoError as e:
            status, desc = "broken", str(e)
        print(f"{name:10s} {status:20s} {desc}  [{info.distribution}]")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from romeo_sdk.bench import run_bench

    return run_bench(args)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="romeo", description="romeo_sdk command line")
    sub = ap.add_subparsers(dest="cmd", required=True)

    sub.add_parser("backends", help="list the installed backends").set_defaults(fn=cmd_backends)

    bp = sub.add_parser("bench", help="benchmarks (print figures, write JSON)")
    bsub = bp.add_subparsers(dest="bench", required=True)
    bs = bsub.add_parser("sim", help="simulated RGB-D rate and real-time factor")
    bs.add_argument("--backend", default="pybullet")
    bs.add_argument("--door-seed", type=seed_arg, default=0)
    bs.add_argument("--frames", type=int, default=30, help="frames per resolution")
    bs.add_argument("--sim-seconds", type=float, default=5.0, help="length of the real-time-factor run")
    bs.add_argument("--renderers", default="tiny,egl,raycast",
                    help="render paths of the pybullet backend to measure side by side, the first the "
                         "baseline of the ratios (comma-separated: tiny, egl, raycast)")
    bs.add_argument("--json", help="write the figures here")
    bs.set_defaults(fn=cmd_bench)
    bsf = bsub.add_parser("safety", help="random velocity commands against the safety layer (PyBullet, free "
                          "space): joints past their limits and over their speeds, with and without its braking plan")
    bsf.add_argument("--profile", default="romeo")
    bsf.add_argument("--arm", default="right_arm")
    bsf.add_argument("--seed", type=seed_arg, default=1)
    bsf.add_argument("--commands", type=int, default=2000, help="random commands per variant (about 25/s)")
    bsf.add_argument("--acceleration", type=float, help="rad/s^2 the plan brakes every joint at (default: the "
                     "profile's [control] acceleration)")
    bsf.add_argument("--joint-acceleration", action="append", metavar="JOINT=A",
                     help="one joint's braking acceleration (repeat for more)")
    bsf.add_argument("--json", help="write the figures here")
    bsf.set_defaults(fn=cmd_bench_safety)
    bc = bsub.add_parser("control", help="whole-body QP solve time (PlaCo vs OSQP) and the control tick")
    bc.add_argument("--backend", default="pybullet")
    bc.add_argument("--profile", default="romeo")
    bc.add_argument("--seed", type=seed_arg, default=0)
    bc.add_argument("--solves", type=int, default=2000, help="QP solves per solver")
    bc.add_argument("--ticks", type=int, default=500, help="control ticks on the backend")
    bc.add_argument("--json", help="write the figures here")
    bc.set_defaults(fn=cmd_bench_control)
    br = bsub.add_parser("record", help="recording's cost per control tick, and file size")
    br.add_argument("--backend", default="pybullet")
    br.add_argument("--seed", type=seed_arg, default=0)
    br.add_argument("--seconds", type=float, default=80.0, help="simulated seconds of the loop, all blocks")
    br.add_argument("--block", type=float, default=1.0, help="simulated seconds per block, recorded or not")
    br.add_argument("--camera-hz", type=float, default=15.0)
    br.add_argument("--repeats", type=int, default=3, help="timed replays of the episode")
    br.add_argument("--door-seed", type=seed_arg, default=109, help="the door episode recorded and replayed")
    br.add_argument("--episodes", choices=("both", "open_close", "open"), default="both",
                    help="which door episodes are recorded and replayed (open then close, the opening alone)")
    br.add_argument("--app", default="door_opening", help="the installed app whose episode is recorded and replayed")
    br.add_argument("--json", help="write the figures here")
    br.set_defaults(fn=cmd_bench_record)

    bpl = bsub.add_parser("plane", help="the door plane's RANSAC against open3d's: time, accuracy, repeatability")
    bpl.add_argument("--views", type=int, default=20, help="door views (each a random door in PyBullet)")
    bpl.add_argument("--repeats", type=int, default=10, help="searches per view and method, interleaved")
    bpl.add_argument("--busy", type=int, default=2, help="threads keeping the machine busy meanwhile")
    bpl.add_argument("--seed", type=seed_arg, default=0)
    bpl.add_argument("--json", help="write the figures here")
    bpl.set_defaults(fn=cmd_bench_plane)

    ip = sub.add_parser("inspect", help="summary of an MCAP recording (channels, counts, metadata, drops)")
    ip.add_argument("file")
    ip.add_argument("--json", help="also write the summary here")
    ip.set_defaults(fn=cmd_inspect)

    rp = sub.add_parser("replay", help="re-run the recorded app on its recording; --check exits 1 where it departs")
    from romeo_sdk.cli.replay import add_arguments as replay_arguments

    replay_arguments(rp)
    rp.set_defaults(fn=cmd_replay)

    fp = sub.add_parser("diff", help="are two runs the same, bit for bit? two recordings, or two result JSONs")
    from romeo_sdk.cli.diff import add_arguments as diff_arguments

    diff_arguments(fp)
    fp.set_defaults(fn=cmd_diff)

    ep = sub.add_parser("eval", help="evaluations against simulator ground truth (print a table, write JSON + PNG)")
    esub = ep.add_subparsers(dest="eval", required=True)
    pe = esub.add_parser("perception", help="handle localization on random rendered door views")
    pe.add_argument("--views", type=int, default=100, help="number of views (each a new random door)")
    pe.add_argument("--seed", type=seed_arg, default=0)
    pe.add_argument("--method", choices=["ours", "seed", "both"], default="ours",
                    help="ours, the 2017 seed pipeline, or both side by side on the same frames")
    pe.add_argument("--noise", choices=["sr300", "none"], default="sr300", help="depth noise model")
    pe.add_argument("--frames", type=int, default=5, help="frames per view (first detection, then tracking)")
    pe.add_argument("--backend", default="pybullet",
                    help="the simulator the views are rendered on, with its options: pybullet?renderer=egl "
                         "or pybullet?renderer=raycast for the other render paths")
    pe.add_argument("--handles", help="folder of mesh-handle folders (default: ../shared/handles or $ROMEO_HANDLES)")
    pe.add_argument("--only", choices=["plain", "hand", "no_handle"],
                    help="sample one kind of view only (default: 70%% plain, 20%% hand, 10%% no handle)")
    pe.add_argument("--workers", type=int, default=1, help="parallel processes (each view is independent)")
    add_executor_arguments(pe)
    pe.add_argument("--json", default="out/eval_perception.json", help="write the figures here")
    pe.add_argument("--png", help="report image (default: next to the JSON)")
    pe.set_defaults(fn=cmd_eval_perception)
    se = esub.add_parser("servo", help="PBVS convergence from random starts to random handle offsets")
    se.add_argument("--starts", type=int, default=50)
    se.add_argument("--seed", type=seed_arg, default=0)
    se.add_argument("--timeout", type=float, default=5.0, help="simulated seconds per run")
    se.add_argument("--gain", type=float, nargs=3, default=[1.5, 0.12, 8.0], metavar=("L0", "LINF", "SLOPE"),
                    help="adaptive gain lambda(0), lambda(inf), lambda'(0) (default: 2017's 1.5 0.12 8)")
    se.add_argument("--json", default="out/eval_servo.json")
    se.set_defaults(fn=cmd_eval_servo)
    # the apps' own commands (romeo door, romeo eval door, ...), from their plugins
    from romeo_sdk.app_plugins import CommandGroups, load_apps, load_command_plugins

    groups = CommandGroups(root=sub, eval=esub, bench=bsub)
    for plugin in load_apps():
        plugin.add_commands(groups)
    # commands a backend brings (romeo naoqi-stub, romeo bench naoqi): functions of the groups
    for add in load_command_plugins():
        add(groups)
    return ap


def cmd_inspect(args: argparse.Namespace) -> int:
    from romeo_sdk.recording.inspect import render, summarize

    summary = summarize(args.file)
    print(render(summary))
    if args.json:
        from romeo_sdk.figures import write_figures

        write_figures(args.json, summary.to_dict())
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from romeo_sdk.cli.replay import run

    return run(args)


def cmd_diff(args: argparse.Namespace) -> int:
    from romeo_sdk.cli.diff import run

    return run(args)


def cmd_bench_record(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_record import run_bench_record

    return run_bench_record(args)


def cmd_bench_plane(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_plane import run_bench_plane

    return run_bench_plane(args)


def cmd_bench_safety(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_safety import run_bench_safety

    return run_bench_safety(args)


def cmd_bench_control(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_control import run_bench_control

    return run_bench_control(args)


def cmd_eval_servo(args: argparse.Namespace) -> int:
    from romeo_sdk.evaluation.servo_eval import run_servo_eval

    return run_servo_eval(args)


def cmd_eval_perception(args: argparse.Namespace) -> int:
    from romeo_sdk.evaluation.perception_eval import run_perception_eval

    return run_perception_eval(args)


EXIT_READER_GONE = 141  # 128 + SIGPIPE, as the shell reports a command a closed pipe stopped


def main(argv: list[str] | None = None) -> int:
    """Run one command: 0 or 1 as the command says, 2 for a RomeoError (one line on stderr), 130 on Ctrl-C,
    143 on SIGTERM (cli/signals.py).

    Output piped into a reader that stops early (``romeo inspect f | head -1``) ends the command quietly
    with 141, what the shell reports for a command SIGPIPE stopped (``cat``'s, ``yes``'s), so a script
    under ``set -o pipefail`` can still tell the output was cut. Why stdout is flushed here: a closed
    pipe shows on the last write, which would otherwise come at exit, past every handler.
    """
    args = build_parser().parse_args(argv)
    # the messages are written while a second signal is still ignored (signals.py)
    with stop_on_signals():
        try:
            code = int(args.fn(args) or 0)
            sys.stdout.flush()
            return code
        except RomeoError as e:
            print(f"romeo: error: {e}", file=sys.stderr)
            return 2
        except KeyboardInterrupt as e:
            name = e.name if isinstance(e, Interrupted) else "SIGINT"
            print(f"romeo: interrupted ({name}); the robot was stopped", file=sys.stderr)
            return e.exit_code if isinstance(e, Interrupted) else 130
        except BrokenPipeError:
            if not _reader_gone():  # a robot's socket, say: not ours to hide
                raise
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the exit's flush writes nowhere
            return EXIT_READER_GONE


def _reader_gone() -> bool:
    """Whether stdout is a pipe (or socket) its reader has closed: poll says so at once, with POLLERR."""
    import select
    import stat

    try:
        fd = sys.stdout.fileno()
        mode = os.fstat(fd).st_mode
        if not (stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)):
            return False
        if not hasattr(select, "poll"):
            return True
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (OSError, ValueError):  # no stdout to speak of (closed, replaced)
        return False


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["build_parser", "main"]
