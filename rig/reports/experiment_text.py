"""Terminal text for ``rig experiment`` summaries."""

from __future__ import annotations


def render(summary: dict) -> str:
    """Readable lines for an experiment summary (the dict its ``summary()`` returns)."""
    lines = _RENDERERS[summary["experiment"]](summary)
    if "figure" in summary:
        lines.append(f"figure: {summary['figure']}")
    return "\n".join(lines)


def _static(s):
    out = [f"static characteristic: forced sine of {s['amplitude_deg']:g} deg, "
           f"{s['frequencies_hz'][0]:g} to {s['frequencies_hz'][-1]:g} Hz",
           "  current [A]   peak torque at lowest f [N m]   at highest f [N m]"]
    for c in s["per_current"]:
        out.append(f"  {c['current_a']:10.2f}   {c['peak_torque_at_lowest_f_nm']:29.3f}   "
                   f"{c['peak_torque_at_highest_f_nm']:18.3f}")
    return out


def _resonance(s):
    out = [f"resonance sweep: input torque {s['torque_amplitude_nm']:g} N m, "
           f"natural frequency sqrt(k/J)/2pi = {s['natural_frequency_hz']:.3f} Hz",
           "  current [A]   peak at frequency ratio"]
    for i, r in zip(s["currents_a"], s["peak_ratio_per_current"]):
        out.append(f"  {i:10.3f}   {r:.3f}")
    cross = s["zero_current_best_above_ratio"]
    out.append(f"  zero current gives the smallest angle above ratio: {'never' if cross is None else f'{cross:.3f}'}")
    out.append("claims of the paper against this model:")
    for c in s["claims"]:
        verdict = "reproduced" if c["reproduced"] else "NOT reproduced"
        out.append(f"  - {c['claim']}: paper {c['paper']}, model {c['model']} -> {verdict}")
    return out


def _drop(s):
    out = [f"drop test from {s['theta0_deg']:g} deg",
           "  model       current  undershoot [deg]  osc. [Hz]  settles (|theta| < 0.25 deg) [s]  final [deg]"]
    for r in s["runs"]:
        settle = "never" if r["settling_time_s"] is None else f"{r['settling_time_s']:.3f}"
        osc = "-" if r["oscillation_hz"] is None else f"{r['oscillation_hz']:.3f}"
        out.append(f"  {r['model']:<10}  {r['current_a']:5.2f} A  {r['first_undershoot_deg']:16.3f}  "
                   f"{osc:>9}  {settle:>32}  {r['final_angle_deg']:11.3f}")
    return out


def _loops(s):
    out = [f"hysteresis loops: forced sine {s['amplitude_deg']:g} deg at {s['frequency_hz']:g} Hz",
           "  model       current  dissipated [J/cycle]  peak torque [N m]"]
    for lp in s["loops"]:
        out.append(f"  {lp['model']:<10}  {lp['current_a']:5.2f} A  {lp['dissipated_energy_j_per_cycle']:20.4f}  "
                   f"{lp['peak_torque_nm']:17.3f}")
    return out


_RENDERERS = {"static": _static, "resonance": _resonance, "drop": _drop, "loops": _loops}
