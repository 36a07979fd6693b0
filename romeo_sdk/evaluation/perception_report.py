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
    names = list(summaries[methods[0]]["by_view"])
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        rates = [summaries[m]["by_view"][b]["detection_rate"] or 0.0 for b in names]
        ax.barh(np.arange(len(names)) + i * width, rates, height=width, color=colours.get(m), label=m)
    ax.set_yticks(np.arange(len(names)) + width * (len(methods) - 1) / 2)
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_title("detection rate by view")
    ax.legend(fontsize=8)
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
        T_true = None if r["handle"] == "none" else np.array(r["T_camera_handle_true"])  # a bare door
        ax.imshow(draw_estimate(f.rgb, f.intrinsics, T_est, T_true))
        err = f"{res['position_mm']:.1f} mm" if res.get("position_mm") is not None else res["status"]
        ax.set_title(f"{label}: view {r['index']} {r['handle']} {r['distance_m']:.2f} m - {m0}: {err}", fontsize=9)
        ax.axis("off")
    s = summaries[m0]
    det = "n/a" if s["detection_rate"] is None else f"{s['detection_rate']:.3f}"
    med = "n/a" if s["position_error_mm_median"] is None else f"{s['position_error_mm_median']:.1f} mm"
    fig.suptitle(f"handle localization ({m0}): detection rate {det}, median axis-point error {med}; "
                 "white cross = truth, ring = estimate")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
