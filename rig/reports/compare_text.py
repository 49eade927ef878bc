"""The terminal text of ``rig compare``: the fit table and, with ``--resid``, the residual-correlation table."""

from __future__ import annotations

ROLE_TEXT = {"train": "train", "held_out": "held out", None: "-"}


def _width(names, least: int, most: int = 60) -> int:
    return max(least, min(most, max((len(n) for n in names), default=least)))


def fit_table(result: dict, unit: str, factor: float) -> list[str]:
    rows, key = result["tests"], result["rmse_key"]
    w = _width([r["name"] for r in rows], 4)
    floor = result["sensor_floor"]
    lines = [f"rig compare: {result['plant']} ({result['model']}, {result['level']} level) against {len(rows)} "
             f"test{'s' * (len(rows) != 1)}; output: {result['output']}",
             f"  {'test':{w}s}  {'role':8s}  {'fit %':>7s}  {'RMSE [' + unit + ']':>12s}  {'x floor':>7s}"]
    for r in rows:
        if r["diverged_at_s"] is not None:
            lines.append(f"  {r['name']:{w}s}  {ROLE_TEXT[r['role']]:8s}  the simulation diverged at "
                         f"{r['diverged_at_s']:.6g} s")
            continue
        over = f"{r['rmse_over_floor']:7.2f}" if r["rmse_over_floor"] is not None else f"{'':7s}"
        fit = f"{r['fit_percent']:7.2f}" if r["fit_percent"] is not None else f"{'-':>7s}"
        lines.append(f"  {r['name']:{w}s}  {ROLE_TEXT[r['role']]:8s}  {fit}  {r[key] * factor:12.4g}  {over}"
                     + ("  (the measured output is constant: no fit %)" if r["fit_percent"] is None else ""))
    lines.append(f"  fit % = 100 (1 - |y - model| / |y - mean y|), as MATLAB's compare; sensor floor "
                 f"{floor * factor:.4g} {unit} RMS (what a perfect model leaves)")
    if result.get("burn_in"):
        lines.append(f"  scored after the first {100 * result['burn_in']:.0f} % of each test (the hysteresis "
                     f"state forgets its unknown start), as the bench fit scores")
    lines.append(f"  roles: {result['roles_from'] or 'none given (no --held-out, manifest roles or split in the file)'}")
    return lines


def _at(x: dict) -> str:
    lag = f"{1e3 * x['lag_s']:.3g} ms" if x["lag_s"] is not None else f"{x['lag']} samples"
    return f"{x['r']:+.2f} at {lag}"


def _cell(s: dict | None) -> str:
    """One correlation in a table cell: ``inside``, or its excursions (the largest, and the other sign's too
    when it also leaves the bound: a dead time shows as a dip at 0 and a peak at its lag) and how many lags
    leave the bound."""
    if s is None:
        return "constant input"
    if s["within"]:
        return "inside"
    big = s["largest"]
    other = s["most_negative"] if big["r"] > 0 else s["most_positive"]
    both = _at(big) + (f", {_at(other)}" if abs(other["r"]) > s["bound"] and other["r"] * big["r"] < 0 else "")
    return f"{both} ({s['lags_beyond']} beyond)"


def resid_table(result: dict, correlations: dict) -> list[str]:
    r = result["resid"]
    inputs = list(dict.fromkeys(k for c in correlations.values() for k in c.cross))
    w = _width(list(correlations), 6)
    cols = ["autocorrelation"] + [f"with {k}" for k in inputs]
    lines = [f"residual (measured - model) correlations at lags -{r['max_lag']}..{r['max_lag']} samples, "
             f"{r['mode']}; a positive lag: the residual follows the input late",
             f"  {'test':{w}s}  {'samples':>8s}  {'bound':>6s}  " + "  ".join(f"{c:40s}" for c in cols)]
    for name, c in correlations.items():
        s = c.summary()
        cells = [_cell(s["autocorrelation"])] + [_cell(s["cross"].get(k)) for k in inputs]
        lines.append(f"  {name:{w}s}  {s['n_samples']:8d}  {s['bound']:6.3f}  " + "  ".join(f"{x:40s}" for x in cells))
    lines.append("  bound: +-2.58/sqrt(N), the 99 % band of a white residual (MATLAB's resid); 'inside': no more "
                 "lags beyond it than a white residual leaves in 99 % of cases")
    if r["not_correlated"]:
        lines.append(f"  not correlated (diverged): {', '.join(r['not_correlated'])}")
    return lines


def render(result: dict, correlations: dict, unit: str, factor: float) -> str:
    lines = fit_table(result, unit, factor)
    if "resid" in result:
        lines += resid_table(result, correlations)
    for key in ("figure", "resid_figure"):
        if key in result:
            lines.append(f"  {key.replace('_', ' ')}: {result[key]}")
    return "\n".join(line.rstrip() for line in lines)
