"""The PNG a person looks at after ``romeo eval perception``: error histograms and overlays."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_estimate(rgb: np.ndarray, k, T_est: np.ndarray | None, T_true: np.ndarray, length: float = 0.1
                  ) -> np.ndarray:
    """The estimated handle frame (x red, y green, z blue; a ring on the axis) over the RGB,
    the true axis point as a white cross."""
    import cv2

    img = np.ascontiguousarray(rgb.copy())

    def uv(T, p):
        q = T[:3, :3] @ p + T[:3, 3]
        return (round(float(k.fx * q[0] / q[2] + k.cx)), round(float(k.fy * q[1] / q[2] + k.cy)))

    o = uv(T_true, np.zeros(3))
    cv2.drawMarker(img, o, (255, 255, 255), cv2.MARKER_CROSS, 14, 2)
    if T_est is not None:
        o = uv(T_est, np.zeros(3))
        for axis, col in ((0, (230, 40, 40)), (1, (40, 200, 40)), (2, (40, 90, 255))):
            e = np.zeros(3)
            e[axis] = length if axis == 0 else length / 2
            cv2.line(img, o, uv(T_est, e), col, 2, cv2.LINE_AA)
        cv2.circle(img, o, 6, (255, 220, 0), 2, cv2.LINE_AA)
    return img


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
