"""The element-level ``rig diagnose --report DIR``: measured and modelled force, residuals, a summary."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def write_element_report(folder: Path, model: str, d, train, held) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tests = train + held
    fig, axes = plt.subplots(len(tests), 2, figsize=(11, 2.0 * len(tests)), squeeze=False)
    for (a_loop, a_res), t in zip(axes, tests):
        substeps = max(2, int(np.ceil(t.dt_s / 2.5e-4)))
        base = d.baseline_model.predict(t, substeps)
        ext = d.extended_model.predict(t, substeps)
        a_loop.plot(t.velocity, t.force, ".", ms=1, color="k", label="measured")
        a_loop.plot(t.velocity, ext, lw=0.8, label="model")
        a_loop.set_title(f"{t.name} ({'held out' if t in held else 'training'})", fontsize=8)
        a_loop.set_xlabel("velocity [m/s]", fontsize=7)
        a_loop.set_ylabel("force [N]", fontsize=7)
        a_res.plot(t.t_s, t.force - base, lw=0.6, label="baseline")
        if d.findings:
            a_res.plot(t.t_s, t.force - ext, lw=0.6, label="extended")
        a_res.set_ylabel("residual [N]", fontsize=7)
        a_res.set_xlabel("time [s]", fontsize=7)
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "element_residuals.png", dpi=90)
    plt.close(fig)
    md = [f"# Element diagnosis: {model}", "",
          "NRMSE = force RMSE over its standard deviation (15 % burn-in per test).", "",
          "| test | role | baseline NRMSE |", "|---|---|---|"]
    md += [f"| {k} | training | {v:.4f} |" for k, v in d.baseline["nrmse_train"].items()]
    md += [f"| {k} | held out | {v:.4f} |" for k, v in d.baseline["nrmse_held_out"].items()]
    md += ["", f"Held-out NRMSE (RMS over tests): baseline {d.baseline['nrmse_held_out_rms']:.4f}, extended "
               f"{d.extended['nrmse_held_out_rms']:.4f}.", "", "## Findings", ""]
    md += [f"- **{f['effect']}** {f['params']}: {f['nrmse_before']:.4f} -> {f['nrmse_after']:.4f}" for f in d.findings] \
        or ["- none: no candidate lowers the held-out error by 10 %"]
    md += ["", "## Candidates", "", "| round | effect | held-out NRMSE |", "|---|---|---|"]
    md += [f"| {c['round']} | {c['effect']} | {c['nrmse_held_out']:.4f} |" for c in d.candidates]
    md += ["", "![residuals](element_residuals.png)", ""]
    path = folder / "diagnosis.md"
    path.write_text("\n".join(md))
    return path
