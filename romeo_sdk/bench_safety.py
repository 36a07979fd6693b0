"""``romeo bench safety``: random velocity commands against the safety layer on PyBullet, in free space.

The same seeded commands run twice in one process: through the safety layer
with a braking plan (the profile's, or the one ``--acceleration`` and
``--joint-acceleration`` give), and through the same layer without it (no
acceleration limits), the baseline. The figures are the worst joint past
its URDF limit and the worst joint speed over its URDF velocity limit, and
how many control ticks broke the issue's bounds (2 mrad, 1.1x), with the
robot touching nothing (``romeo_sdk.testing.abuse``).
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from romeo_sdk.figures import write_figures

PAST_TOLERANCE = 0.002  # rad past a URDF limit that counts
SPEED_TOLERANCE = 1.1  # times a URDF velocity limit that counts


def _variant(profile, commands, arm: str, seed: int, label: str) -> tuple[dict, float]:
    from tqdm import tqdm

    from romeo_sdk import open_robot
    from romeo_sdk.testing.abuse import free_space, run_abuse

    t0 = time.perf_counter()
    with tqdm(total=len(commands), desc=f"safety: {label}", unit="cmd", file=sys.stderr) as bar, \
            open_robot("pybullet", profile=profile, world=free_space(seed), seed=seed) as robot:
        stats = run_abuse(robot, arm, commands, PAST_TOLERANCE, SPEED_TOLERANCE, on_command=bar.update)
    return stats.to_dict(), time.perf_counter() - t0


def _planned(prof, acceleration: float | None, joints: list[str]):
    """The profile with the braking plan the command line gives (``--acceleration``, ``--joint-acceleration``)."""
    from romeo_sdk.errors import RomeoError
    from romeo_sdk.profiles.profile import control_spec

    per = dict(prof.control.accelerations)
    for item in joints:
        name, _, value = item.partition("=")
        try:
            per[name] = float(value)
        except ValueError:
            raise RomeoError(f"--joint-acceleration {item!r}: expected JOINT=RAD_PER_S2") from None
    raw = {"tick": prof.control.tick, "watchdog_timeout": prof.control.watchdog_timeout,
           "position_margin": prof.control.position_margin, "velocity_scale": prof.control.velocity_scale,
           "acceleration": prof.control.acceleration if acceleration is None else acceleration, "accelerations": per}
    control = control_spec(raw, "the command line")
    if control.acceleration <= 0.0 and not any(a > 0.0 for _, a in control.accelerations):
        raise RomeoError(f"profile '{prof.name}' has no braking plan ([control] acceleration is 0): give one with "
                         "--acceleration RAD_PER_S2 (and --joint-acceleration JOINT=RAD_PER_S2)")
    return dataclasses.replace(prof, control=control)


def run_bench_safety(args) -> int:
    from romeo_sdk.profiles.profile import load_profile
    from romeo_sdk.testing.abuse import random_commands

    prof = _planned(load_profile(args.profile), args.acceleration, args.joint_acceleration or [])
    n_joints = len((*prof.arms[args.arm].joints, *prof.arms[args.arm].whole_body_joints))
    commands = random_commands(np.random.default_rng(args.seed), n_joints, args.commands)
    bare = dataclasses.replace(prof, control=dataclasses.replace(prof.control, acceleration=0.0, accelerations=()))
    planned, t_planned = _variant(prof, commands, args.arm, args.seed, "with the braking plan")
    baseline, t_base = _variant(bare, commands, args.arm, args.seed, "without it (baseline)")
    figures: dict = {"commands": args.commands, "seed": args.seed, "arm": args.arm,
                     "acceleration_rad_s2": prof.control.acceleration,
                     "accelerations_rad_s2": dict(prof.control.accelerations)}
    for name, d, t in (("", planned, t_planned), ("_baseline", baseline, t_base)):
        figures[f"past_limit_mrad_max{name}"] = d["past_limit_rad"]["value"] * 1e3
        figures[f"past_limit_joint{name}"] = d["past_limit_rad"]["joint"]
        figures[f"speed_ratio_max{name}"] = d["speed_ratio"]["value"]
        figures[f"speed_ratio_joint{name}"] = d["speed_ratio"]["joint"]
        figures[f"ticks_past_limit{name}"] = d["samples_past_limit"]
        figures[f"ticks_over_speed{name}"] = d["samples_over_speed"]
        figures[f"ticks_breaking_a_bound_near_a_stop{name}"] = d["samples_breaking_a_bound_near_a_stop"]
        figures[f"ticks{name}"] = d["samples"]
        figures[f"ticks_touching{name}"] = d["touching_samples"]
        figures[f"seconds{name}"] = t
    figures["target_met_past_limit"] = figures["ticks_past_limit"] == 0
    figures["target_met_speed"] = figures["ticks_over_speed"] == 0
    figures["note"] = (f"free space (the door 1.4 m away); past limit = over {PAST_TOLERANCE * 1e3:g} mrad past a "
                       f"URDF limit, over speed = over {SPEED_TOLERANCE:g}x a URDF velocity limit, counted in "
                       "control ticks without contact")
    for k, v in figures.items():
        print(f"{k:34s} {v:.4g}" if isinstance(v, float) else f"{k:34s} {v}")
    if args.json:
        write_figures(args.json, figures)
    return 0


__all__ = ["run_bench_safety"]
