"""The PNG a person looks at after ``romeo eval perception``: error histograms and overlays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from romeo_sdk.perception.overlay import draw_estimate


def write_report(rows: list[dict], methods: list[str], summaries: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(16, 10), dpi=90)
    gs = fig.add_gridspec(3, 4)
    colours = {"ours": "tab:blue", "seed": "tab:orange"}
    specs = [("position_mm", "rotation-axis point error (mm)", 60), ("axis_deg", "lever direction error (deg)", 20),
             ("normal_deg", "door normal error (deg)", 5)]
    for i, (key, title, cap) in enumerate(specs):
        ax = fig.add_subplot(gs[0, i])
        for m in methods:
            vals = [r["methods"][m].get(key) for r in rows if r["kind"] in ("plain", "hand")]
            vals = np.clip([v for v in vals if v is not None], 0, cap)
            if len(vals):
                ax.hist(vals, bins=30, range=(0, cap), alpha=0.6, color=colours.get(m), label=f"{m} (n={len(vals)})")
        ax.set_title(title)
        ax.set_xlabel(f"clipped at {cap}")
        ax.legend()
    ax = fig.add_subplot(gs[0, 3])
    for m in methods:
        xs = [r["distance_m"] for r in rows if r["methods"][m].get("position_mm") is not None]
        ys = [min(r["methods"][m]["position_mm"], 60) for r in rows if r["methods"][m].get("position_mm") is not None]
        ax.scatter(xs, ys, s=10, alpha=0.6, color=colours.get(m), label=m)
    ax.set_xlabel("distance to handle (m)")
    ax.set_ylabel("position error (mm, clipped 60)")
    ax.set_title("error vs distance")
    ax.legend()
    # overlays: the worst, a hand view, the best, a no-handle view... for the first method
    m0 = methods[0]
    judged = [r for r in rows if r["kind"] in ("plain", "hand")]
    picks: list[tuple[str, dict]] = []
    errs = sorted(judged, key=lambda r: r["methods"][m0].get("position_mm") or 1e9)
    if errs:
        picks.append(("best", errs[0]))
        picks.append(("median", errs[len(errs) // 2]))
        picks.append(("worst", errs[-1]))
    picks += [("hand", r) for r in rows if r["kind"] == "hand"][:3]
    picks += [("no handle", r) for r in rows if r["kind"] == "no_handle"][:2]
    for j, (label, r) in enumerate(picks[:8]):
        ax = fig.add_subplot(gs[1 + j // 4, j % 4])
        f = r["_frame"]
        res = r["methods"][m0]
        T_est = np.array(res["T_camera_handle"]) if res["T_camera_handle"] is not None else None
        ax.imshow(draw_estimate(f.rgb, f.intrinsics, T_est, np.array(r["T_camera_handle_true"])))
        err = f"{res['position_mm']:.1f} mm" if res.get("position_mm") is not None else res["status"]
        ax.set_title(f"{label}: view {r['index']} {r['handle']} {r['distance_m']:.2f} m - {m0}: {err}", fontsize=9)
        ax.axis("off")
    s = summaries[m0]
    fig.suptitle(f"handle localization ({m0}): detection {s['detection_rate']}, "
                 f"median error {s['position_error_mm_median']} mm; white cross = truth, ring = estimate")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
