"""The ``rig diagnose --report DIR`` output: residual plots and a markdown summary."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from models.identification.model import simulate_rows  # noqa: E402
from rig.figures.saving import save_figure  # noqa: E402


#: The files a report consists of; a folder that holds one of them holds a report already.
REPORT_FILES = ("diagnosis.md", "residuals.png", "residual_vs_state.png", "residual_leads.png")


def write_report(folder: Path, d, train, held, *, force: bool = False) -> Path:
    """Residuals of the baseline and extended models on every test, and ``diagnosis.md``.

    A folder that already holds a report is refused (``OutputExistsError``) unless ``force``."""
    from rig.outputs import check_new_files, write_new_file

    folder = Path(folder)
    check_new_files(folder, REPORT_FILES, force=force, what="report file")
    from models.identification.fit import estimate_theta0
    from models.identification.model import SystemModel
    from rig.plants import plant_from_dict

    base = SystemModel(plant_from_dict(_plant_dict(d.baseline["params"], d.extended_model)))
    models = {"baseline": base, "extended": d.extended_model}
    tests = train + held
    residual = {name: [] for name in models}
    fig, axes = plt.subplots(len(tests), 1, figsize=(9, 1.8 * len(tests)), sharex=True, squeeze=False)
    for ax, t in zip(axes[:, 0], tests):
        for name, m in models.items():
            th0 = estimate_theta0(m, t)
            sim = simulate_rows([(m, t, th0)], 2)[0]
            residual[name].append((t, sim, t.theta_rad - sim))
            ax.plot(t.t_s, np.degrees(t.theta_rad - sim), lw=0.8, label=name)
        ax.axhline(math.degrees(d.floor_rad), color="k", ls=":", lw=0.6)
        ax.axhline(-math.degrees(d.floor_rad), color="k", ls=":", lw=0.6)
        ax.set_ylabel("deg", fontsize=8)
        ax.set_title(f"{t.name} ({'held out' if t in held else 'training'})", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    save_figure(fig, folder / "residuals.png", dpi=100)
    _restoring_plots(folder / "residual_vs_state.png", residual)
    md = ["# Diagnosis", "", f"Sensor floor: {math.degrees(d.floor_rad):.4f} deg RMS.", "",
          "| model | held-out RMSE [deg] | over floor |", "|---|---|---|"]
    for name, rmse in (("nominal", d.nominal["rmse_held_out"]), ("baseline (refitted)", d.baseline["rmse_held_out"]),
                       ("extended", d.extended["rmse_held_out"])):
        md.append(f"| {name} | {math.degrees(rmse):.4f} | {rmse / d.floor_rad:.2f} |")
    md += ["", "## Findings", ""]
    md += [f"- **{f.effect}** {f.params}: {math.degrees(f.rmse_before):.4f} -> {math.degrees(f.rmse_after):.4f} deg. "
           f"{f.evidence}" for f in d.findings] or ["- none: no candidate lowers the held-out error significantly"]
    md += ["", "## Candidates tried", "", "| round | effect | score (share of the cost it could remove) | "
                                           "held-out RMSE [deg] | decision |", "|---|---|---|---|---|"]
    for c in d.candidates:
        held_rmse = f"{math.degrees(c['rmse_held_out']):.4f}" if "rmse_held_out" in c else "(not shortlisted)"
        md.append(f"| {c['round']} | {c['effect']} | {c['score']:.3g} | {held_rmse} | {c.get('decision', '')} |")
    md += ["", "## Findings as parameters", "", "| effect | parameter | value | unit |", "|---|---|---|---|"]
    md += [f"| {f.effect} | {k} | {v:.5g} | {_unit(k)} |" for f in d.findings for k, v in f.params.items()] or [
        "| none | | | |"]
    leads = d.evidence.get("leads", [])
    if leads:
        from models.identification.residual_leads import describe_lead

        md += ["", "## What the final model's held-out residual still follows", "",
               "| signal | correlation | lag [ms] |", "|---|---|---|"]
        md += [f"| {x['signal']} | {x['correlation']:+.2f} | {_lag_ms(x)} |" for x in leads[:6]]
        md += ["", "Leads: " + "; ".join(describe_lead(x) for x in leads[:3]) + "."]
        _leads_plot(folder / "residual_leads.png", leads)
        md += ["", "![residual leads](residual_leads.png)"]
    md += ["", "## Not testable with these data", ""] + [f"- {u}" for u in d.untestable] + [""]
    md += [f"**Warning:** {w}" for w in d.warnings]
    md += ["", "![residuals](residuals.png)", "", "![residual against the state](residual_vs_state.png)", ""]
    path = folder / "diagnosis.md"
    write_new_file(path, lambda tmp: tmp.write_text("\n".join(md)), what="report file")
    return path


def _restoring_plots(path: Path, residual: dict) -> None:
    """Residual against velocity, angle and current (where a missing force lives), both models."""
    fig, axes = plt.subplots(len(residual), 3, figsize=(12, 3.2 * len(residual)), squeeze=False)
    for row, (name, items) in zip(axes, residual.items()):
        v = np.concatenate([np.gradient(sim, t.t_s) for t, sim, _ in items])
        a = np.concatenate([sim for _, sim, _ in items])
        i = np.concatenate([t.current_a for t, _, _ in items])
        r = np.degrees(np.concatenate([res for _, _, res in items]))
        for ax, x, label in zip(row, (v, np.degrees(a), i), ("velocity [rad/s]", "angle [deg]", "current [A]")):
            ax.plot(x, r, ".", ms=0.8, alpha=0.5)
            ax.set_xlabel(label)
            ax.set_ylabel(f"{name} residual [deg]")
            ax.grid(alpha=0.3)
    save_figure(fig, path, dpi=90)


def _lag_ms(lead: dict) -> str:
    return "" if lead["lag_s"] is None else f"{1e3 * lead['lag_s']:.0f}"


def _unit(name: str) -> str:
    """The unit in a parameter's name (``..._nm_per_rad3`` -> N m/rad^3), else from the known delays."""
    units = {"_nm_per_rad3": "N m/rad^3", "_nm_per_rad": "N m/rad", "_rad_s": "rad/s", "_nm": "N m", "_s": "s"}
    return next((u for suffix, u in units.items() if name.endswith(suffix)), "1")


def _leads_plot(path: Path, leads: list[dict]) -> None:
    fig, ax = plt.subplots(figsize=(7, 3))
    labels = [x["signal"] + ("" if not x["lag_s"] else f" ({1e3 * x['lag_s']:+.0f} ms)") for x in leads]
    ax.barh(labels[::-1], [x["correlation"] for x in leads][::-1])
    ax.set_xlabel("correlation with the held-out residual")
    ax.axvline(0, color="k", lw=0.6)
    save_figure(fig, path, dpi=90)


def _plant_dict(base_params: dict, extended) -> dict:
    """The baseline plant: the extended model's plant with the baseline's fitted values and no effects."""
    import dataclasses

    from models.plant import PlantExtensions

    plant = dataclasses.replace(extended.plant, extensions=PlantExtensions())
    plant = plant.from_vector(list(base_params), list(base_params.values()))
    return dataclasses.asdict(plant)
