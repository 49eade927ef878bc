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


def _controllers(s):
    laws = list(s["rms_deg"])
    lo, hi = s["rms_deg"]["passive_0A"], s["rms_deg"]["passive_1A"]
    out = [f"controller comparison: steady RMS arm angle [deg] and mean current [A]; natural frequency "
           f"{s['natural_frequency_hz']:.3f} Hz; + marks a law at or below the better passive setting "
           f"(within 3 %), - one above it"]
    width = max(11, max(len(k) for k in laws) + 1)
    for a_i, amp in enumerate(s["amplitudes_nm"]):
        out.append(f"  sine drum torque {amp:g} N m")
        out.append("    ratio " + "".join(f"{k:>{width + 7}s}" for k in laws))
        for r_i, r in enumerate(s["ratios"]):
            best = min(lo[a_i][r_i], hi[a_i][r_i])
            cells = []
            for k in laws:
                v, c = s["rms_deg"][k][a_i][r_i], s["mean_current_a"][k][a_i][r_i]
                mark = " " if k in ("passive_0A", "passive_1A") else ("+" if v <= 1.03 * best else "-")
                cells.append(f"{v:{width}.3f}{mark}{c:5.2f}A"[-(width + 7):].rjust(width + 7))
            out.append(f"    {r:5.3f} " + "".join(cells))
    bb, bc = s["broadband_rms_deg"], s.get("broadband_mean_current_a", {})
    if bb:
        road = s.get("road") or {}
        best = min(bb["passive_0A"], bb["passive_1A"])
        out.append(f"  random road ({road.get('rms_nm', '?')} N m RMS, seed {road.get('seed', '?')}): RMS angle "
                   f"[deg], against the better passive setting, mean current [A]")
        for k, v in bb.items():
            c = bc.get(k, float("nan"))
            out.append(f"    {k:{width}s} {v:8.4f}  {100 * (v / best - 1):+6.1f} %  {c:5.2f} A")
    worst = s.get("worst_over_best_passive", {})
    if worst:
        out.append("  worst sine RMS over the better passive setting's: " +
                   ", ".join(f"{k} {v:.3f}" for k, v in worst.items()))
    return out


_RENDERERS = {"static": _static, "resonance": _resonance, "drop": _drop, "loops": _loops,
              "controllers": _controllers}
