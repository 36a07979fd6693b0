"""The PNG of ``romeo eval door``: success by door parameter, where failures happen, time per phase."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_door_report(rows: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = sorted({r["mode"] for r in rows}, key=lambda m: m != "ours")
    params = [("width", lambda d: d["width"], "door width (m)"),
              ("standoff", lambda d: d["handle"]["standoff"], "grip stand-off (m)"),
              ("lever", lambda d: d["handle"]["lever_length"], "lever length (m)"),
              ("unlock", lambda d: np.degrees(d["latch"]["unlock_angle"]), "unlock angle (deg)")]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    for ax, (_, get, label) in zip(axes.flat[:4], params, strict=True):
        for m in modes:
            sel = [r for r in rows if r["mode"] == m]
            x = np.array([get(r["door"]) for r in sel])
            y = np.array([r["success"] for r in sel], float)
            edges = np.linspace(x.min(), x.max() + 1e-9, 6)
            idx = np.clip(np.digitize(x, edges) - 1, 0, 4)
            centers = (edges[:-1] + edges[1:]) / 2
            rate = [y[idx == i].mean() if np.any(idx == i) else np.nan for i in range(5)]
            ax.plot(centers, rate, "o-", label=m)
        ax.set_xlabel(label)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend()
    ax = axes.flat[4]
    for k, m in enumerate(modes):
        fails: dict[str, int] = {}
        for r in rows:
            if r["mode"] == m and not r["success"]:
                fails[r["failed_phase"]] = fails.get(r["failed_phase"], 0) + 1
        names = sorted(fails, key=lambda n: -fails[n])
        ax.barh([f"{m}: {n}" for n in names], [fails[n] for n in names], color=f"C{k}")
    ax.set_xlabel("failed episodes")
    ax.set_title("where episodes fail")
    ax = axes.flat[5]
    ours = [r for r in rows if r["mode"] == modes[0]]
    names: list[str] = []
    for r in ours:
        for p in r["phases"]:
            if p["name"] not in names:
                names.append(p["name"])
    data = [[p["sim_time_s"] for r in ours for p in r["phases"] if p["name"] == n] for n in names]
    if data:
        ax.boxplot(data, orientation="horizontal", tick_labels=names)
    ax.set_xlabel("simulated time per phase (s)")
    ax.set_title(f"time per phase ({modes[0]})")
    fig.suptitle(f"door episodes: {len(ours)} doors, success rate "
                 + ", ".join(f"{m} {np.mean([r['success'] for r in rows if r['mode'] == m]):.2f}" for m in modes))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
