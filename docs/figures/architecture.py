"""Draw docs/architecture.png: romeo_sdk's layers, and what one control tick passes through them.

    source .venv/bin/activate && python docs/figures/architecture.py
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

OUT = Path(__file__).resolve().parents[1] / "architecture.png"

# one colour per layer: (band fill, box fill, edge)
TOOLS = ("#f3ecfa", "#ffffff", "#7b5aa6")
APPS = ("#e8f4ea", "#ffffff", "#3f8a4f")
CORE = ("#e7eef8", "#ffffff", "#3d67a8")
BACKENDS = ("#fbefe3", "#ffffff", "#b86a24")
FLOW = ("#ffffff", "#fffbe6", "#8a7a1e")


def band(ax, x, y, w, h, colours, title, note=""):
    fill, _, edge = colours
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.12",
                                fc=fill, ec=edge, lw=1.6))
    ax.text(x + 0.15, y + h - 0.12, title, ha="left", va="top", fontsize=13, weight="bold", color=edge)
    if note:
        ax.text(x + w - 0.15, y + h - 0.14, note, ha="right", va="top", fontsize=9.5, color=edge, style="italic")


def box(ax, x, y, w, h, colours, title, lines=(), size=9.5):
    _, fill, edge = colours
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.08",
                                fc=fill, ec=edge, lw=1.1))
    ax.text(x + w / 2, y + h - 0.1, title, ha="center", va="top", fontsize=10.5, weight="bold")
    if lines:
        ax.text(x + w / 2, y + h - 0.42, "\n".join(lines), ha="center", va="top", fontsize=size,
                linespacing=1.25, color="#333333")


def arrow(ax, x0, y0, x1, y1, colour="#555555", style="-|>", lw=1.6, rad=0.0, ls="-"):
    ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1), arrowstyle=style, mutation_scale=14, color=colour, lw=lw,
                                 connectionstyle=f"arc3,rad={rad}", linestyle=ls))


def layers(ax):
    # ---------------------------------------------------------------- tools on top
    band(ax, 0.3, 8.35, 11.2, 1.2, TOOLS, "Commands on top", "romeo ... (romeo_sdk/cli, the apps' plugins)")
    box(ax, 0.5, 8.45, 3.5, 0.72, TOOLS, "romeo door / snapshot", ["run the app on a backend; --record"])
    box(ax, 4.15, 8.45, 3.5, 0.72, TOOLS, "romeo eval door | perception | servo",
        ["judged from simulator ground truth"])
    box(ax, 7.8, 8.45, 3.5, 0.72, TOOLS, "romeo bench | replay | diff | inspect",
        ["figures, bit-for-bit checks"])

    # ---------------------------------------------------------------- apps
    band(ax, 0.3, 6.3, 11.2, 1.8, APPS, "Apps: apps/door_opening", "found through entry points: romeo_sdk.apps")
    box(ax, 0.5, 6.4, 2.6, 1.25, APPS, "machine + graph",
        ["Phase, Outcome, Retry, Machine", "OPEN and CLOSE graphs as data"])
    box(ax, 3.25, 6.4, 2.6, 1.25, APPS, "phases/",
        ["look, localize, approach, pbvs,", "over, grasp, unlatch, pull, ...", "one file each, one check each"])
    box(ax, 6.0, 6.4, 2.6, 1.25, APPS, "skills/",
        ["plan, moves, held, swing,", "panel, ways, press, sense, hand"])
    box(ax, 8.75, 6.4, 2.55, 1.25, APPS, "per-robot config",
        ["config.py sections", "robots/romeo.toml", "--set section.name=VALUE"])

    # ---------------------------------------------------------------- core
    band(ax, 0.3, 2.35, 11.2, 3.7, CORE, "romeo_sdk core", "imports no app and no backend (tests/test_layering.py)")
    # upper row: what apps use
    box(ax, 0.5, 4.2, 3.0, 1.35, CORE, "Robot (open_robot)",
        ["parts: right_arm, right_hand,", "head, camera; clock; events", "romeo_sdk/robot.py, parts/"])
    box(ax, 3.65, 4.2, 2.5, 1.35, CORE, "perception",
        ["HandleLocalizer (plane, lever,", "tracking, SE(3) filter)", "SeedLocalizer (2017)"])
    box(ax, 6.3, 4.2, 2.5, 1.35, CORE, "control",
        ["PlaCo whole-body QP", "ArmLoop moves, PBVS", "kinematic IK, head aim"])
    box(ax, 8.95, 4.2, 2.35, 1.35, CORE, "profiles",
        ["romeo.toml: arms, hands,", "head, camera, postures", "(Pepper: a new file)"])
    # lower row: what a command passes on its way to a backend (the recording tap only when recording)
    box(ax, 0.5, 2.5, 2.8, 1.4, CORE, "safety layer",
        ["checks, velocity and", "position limits with", "margins, 100 ms watchdog"])
    box(ax, 3.7, 2.5, 2.3, 1.4, CORE, "recording",
        ["MCAP tap (record=...)", "reader, compare,", "diff, inspect"])
    box(ax, 6.4, 2.5, 2.4, 1.4, CORE, "Hardware interface",
        ["joints, commands, hands,", "cameras; FK by default", "romeo_sdk/hardware.py"])
    box(ax, 9.0, 2.5, 2.3, 1.4, CORE, "clock, events",
        ["backend time only", "EventSink: phases,", "estimates, metadata"])

    # ---------------------------------------------------------------- backends
    band(ax, 0.3, 0.25, 11.2, 1.8, BACKENDS, "Backends",
         "found through entry points: romeo_sdk.backends, chosen by URI")
    box(ax, 0.5, 0.35, 3.5, 1.25, BACKENDS, "pybullet",
        ["backends/pybullet", "ROMEO and a latched door, lock-step,", "SR300-like depth, ground truth"])
    box(ax, 4.15, 0.35, 3.5, 1.25, BACKENDS, "replay:FILE.mcap",
        ["backends/replay", "recorded sensors on a replay clock,", "commands held to the recorded ones"])
    box(ax, 7.8, 0.35, 3.5, 1.25, BACKENDS, "naoqi://HOST:PORT",
        ["backends/naoqi_stub", "registered placeholder:", "not implemented yet"])

    # who uses whom: each arrow ends at the layer it uses
    for x in (2.2, 5.9, 9.5):
        arrow(ax, x, 8.43, x, 8.12, TOOLS[2])
    for x in (1.8, 4.55, 7.3, 10.0):
        arrow(ax, x, 6.38, x, 6.07, APPS[2])
    arrow(ax, 2.0, 4.18, 2.0, 3.93, CORE[2])  # parts -> safety
    arrow(ax, 3.32, 3.2, 3.68, 3.2, CORE[2])  # safety -> recording tap
    arrow(ax, 6.02, 3.2, 6.38, 3.2, CORE[2])  # recording tap -> hardware
    arrow(ax, 7.6, 2.48, 7.6, 2.07, BACKENDS[2])  # hardware -> the backend the URI chose


def data_flow(ax):
    x, w, h = 11.95, 3.3, 0.86
    ax.text(x + w / 2, 9.5, "One control tick", ha="center", va="top", fontsize=13, weight="bold",
            color=FLOW[2])
    ax.text(x + w / 2, 9.12, "10 ms of backend time", ha="center", va="top", fontsize=9.5, color=FLOW[2],
            style="italic")
    steps = [
        ("sensor", "backend: joints, RGB-D frame, hand"),
        ("perception", "handle pose, door angle"),
        ("app", "the phase picks a goal"),
        ("control", "QP step: joint velocities"),
        ("safety", "checked, limited, watchdog"),
        ("backend", "motors move; clock advances"),
    ]
    top = 8.55
    gap = 0.42
    ys = []
    for k, (title, line) in enumerate(steps):
        y = top - k * (h + gap) - h
        ys.append(y)
        box(ax, x, y, w, h, FLOW, f"{k + 1}. {title}", [line], size=9.5)
    for y0, y1 in itertools.pairwise(ys):
        arrow(ax, x + w / 2, y0 - 0.02, x + w / 2, y1 + h + 0.02, FLOW[2], lw=2.0)
    # the loop closes: the backend's next reading is the next tick's sensor
    xr = x + w + 0.3
    y_end, y_start = ys[-1] + h / 2, ys[0] + h / 2
    ax.plot([x + w + 0.02, xr, xr], [y_end, y_end, y_start], color=FLOW[2], lw=1.6, ls="--")
    arrow(ax, xr, y_start, x + w + 0.02, y_start, FLOW[2], lw=1.6)
    ax.text(xr + 0.12, (y_start + y_end) / 2, "next tick", rotation=90, ha="left", va="center",
            fontsize=10, color=FLOW[2])


def main() -> Path:
    fig = plt.figure(figsize=(16, 10), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, 16)
    ax.set_ylim(0, 10)
    ax.axis("off")
    ax.text(0.3, 9.9, "romeo_sdk: layers, and the path of one control tick", ha="left", va="top", fontsize=15,
            weight="bold")
    layers(ax)
    data_flow(ax)
    fig.savefig(OUT, dpi=100)
    plt.close(fig)
    # a palette of 64 colours keeps the file small (the drawing has few colours) without visible loss
    from PIL import Image

    with Image.open(OUT) as im:
        im.convert("RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT).save(OUT, optimize=True)
    return OUT


if __name__ == "__main__":
    print(f"wrote {main()}")
