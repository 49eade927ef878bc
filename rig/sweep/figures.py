"""One summary figure per metric: for each drum torque, the spread of the metric per law (box: quartiles,
whiskers 5 to 95 %, over draws and durations), so robustness and the best law and gain read off at once."""

from __future__ import annotations

import math
from pathlib import Path

LABELS = {"rms_angle_deg": "RMS arm angle [deg]", "peak_angle_deg": "peak arm angle [deg]",
          "mean_current_a": "mean current [A]", "torque_tracking_error_nm": "torque-tracking error RMS [N m]"}


def law_label(law: str, schedule: str) -> str:
    return f"{schedule}" if law == "schedule" else law


def plot_metric(cols: dict[str, list], metric: str, path: Path, title: str) -> Path:
    """Draw ``metric`` of the table ``cols`` and save it as PNG at ``path``."""
    import matplotlib.pyplot as plt

    from rig.figures.saving import save_figure  # Agg backend, one-line storage errors

    torques = list(dict.fromkeys(cols["torque"]))
    labels = list(dict.fromkeys(law_label(a, s) for a, s in zip(cols["law"], cols["schedule"])))
    fig, axes = plt.subplots(1, len(torques), figsize=(max(5.0, 1.0 + 0.6 * len(labels)) * len(torques) ** 0.5 + 2,
                                                        4.5), squeeze=False)
    for ax, torque in zip(axes[0], torques):
        data, names = [], []
        for lab in labels:
            v = [x for x, t, a, s, st in zip(cols[metric], cols["torque"], cols["law"], cols["schedule"],
                                             cols["status"]) if t == torque and law_label(a, s) == lab
                 and st == "ok" and math.isfinite(x)]
            if v:
                data.append(v)
                names.append(lab)
        if data:
            ax.boxplot(data, whis=(5, 95), showfliers=True)
            ax.set_xticks(range(1, len(names) + 1), names, rotation=35, ha="right", fontsize=8)
        else:
            ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(f"torque {torque}", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel(LABELS.get(metric, metric))
    fig.suptitle(title, fontsize=10)
    save_figure(fig, Path(path))
    return Path(path)
