"""Numbers and sentences both diagnosis reports share: a value with its unit, a parameter table, a gain
stated one way (the held-out error before and after, and how much lower), a paired test's outcome."""

from __future__ import annotations

import math
import re


def number(value, digits: int = 3, trim: bool = False) -> str:
    """``value`` to ``digits`` significant digits, in plain notation from 1e-4 to 1e6 (1500, not 1.5e+03);
    ``trim`` drops trailing zeros (a table's 0.5 rather than 0.5000).

    >>> number(0.10047298930598203), number(1500.0), number(0.0301234), number(2.35e7), number(-0.5)
    ('0.100', '1500', '0.0301', '2.35e+07', '-0.500')
    >>> number(0.5, 4, trim=True), number(11002.3, 4, trim=True)
    ('0.5', '11002')
    """
    if value is None:
        return ""
    if not isinstance(value, float) or value == 0 or not math.isfinite(value):
        return str(value)
    magnitude = math.floor(math.log10(abs(value)))
    if not -4 <= magnitude < 6:
        return f"{value:.{digits - 1}e}"
    text = f"{value:.{max(0, digits - 1 - magnitude)}f}"
    return text.rstrip("0").rstrip(".") if trim and "." in text else text


def quantity(value: float, unit: str, digits: int = 3) -> str:
    """``"0.100 N m"``; a dimensionless value (unit ``"1"``) without one."""
    return number(float(value), digits) + ("" if unit in ("", "1") else f" {unit}")


def param_table(rows) -> list[str]:
    """Markdown rows of a parameter table (name, value, unit, meaning)."""
    out = ["| parameter | value | unit | meaning |", "|---|---|---|---|"]
    out += [f"| `{r['name']}` | {number(r['value'], 4, trim=True)} | {r['unit']} | {r.get('description', '')} |"
            for r in rows]
    return out


def percent_lower(before: float, after: float) -> float:
    """How much lower ``after`` is than ``before``, in per cent (negative: higher)."""
    return 100.0 * (1.0 - after / before) if before > 0 else 0.0


def gain_text(what: str, before: float, after: float, fmt=lambda v: f"{v:.4f}") -> str:
    """The one way a gain is stated: ``"held-out NRMSE 0.4100 -> 0.2900 (29 % lower)"``.

    The percentage is of the quantity shown (never of its square), so the numbers check by eye.

    >>> gain_text("held-out NRMSE", 0.41, 0.29)
    'held-out NRMSE 0.4100 -> 0.2900 (29 % lower)'
    """
    return f"{what} {fmt(before)} -> {fmt(after)} ({change_cell(before, after)})"


def paired_text(paired: dict | None, alpha: float, short: bool = False) -> str:
    """The paired test's outcome without its squared-error gain: blocks, p-value and significance
    (``short``: the p-value alone, for a table)."""
    if not paired or paired.get("n_blocks") is None:
        return ""
    p = paired.get("p_value", 1.0)
    if short:
        return f"p = {p:.2g}"
    verdict = "significant" if p < alpha else "not significant"
    return f"paired test over {paired['n_blocks']} blocks of the held-out tests: p = {p:.2g} ({verdict} at {alpha:g})"


def rule_text(what: str, min_gain: float, alpha: float) -> str:
    """The acceptance rule in the report's own quantity."""
    return (f"A candidate is accepted when its {what} is at least {100 * min_gain:.0f} % lower than at the start "
            f"of its round (pooled over the paired blocks) and a paired test over blocks of the held-out tests "
            f"finds it lower (p < {alpha:g}). Each round decides on its best refit; the other refits' rows give "
            f"their paired test alone, with no decision.")


def capitalised(text: str) -> str:
    return text[:1].upper() + text[1:]


def round_starts(candidates: list[dict], first: float, held_key: str, applied=lambda c: False) -> list[float]:
    """The current model's held-out error when each candidate's round began (what the candidate's own figure
    compares with): ``first`` for the first round, then the figure of each round's accepted candidate. A
    candidate ``applied`` at once (a form measured from the data) moves it for the next candidate already."""
    starts, start, pending, round_no = [], first, None, None
    for c in candidates:
        if c["round"] != round_no:
            start, pending, round_no = (start if pending is None else pending), None, c["round"]
        starts.append(start)
        if applied(c):
            start = c[held_key]
        elif c.get("decision") == "accepted":
            pending = c[held_key]
    return starts


def change_cell(before: float, after) -> str:
    """``"29 % lower"`` for a candidates table (empty when the candidate was not refitted)."""
    if after is None or not math.isfinite(after):
        return "" if after is None else "diverged"
    pct = percent_lower(before, after)
    digits = 0 if abs(pct) >= 10 else 1  # 0.3 % higher is not 0 % higher
    return f"{pct:.{digits}f} % lower" if pct >= 0 else f"{-pct:.{digits}f} % higher"


def decision_cell(c: dict, alpha: float, warned=()) -> str:
    """A candidate's decision and its paired test, or the note of one that was not judged; a reason among
    the report's ``warned`` sentences is pointed to, not said again."""
    if "paired_test" not in c:
        return c.get("verdict", c.get("note", ""))
    parts = [c["decision"]] if c.get("decision") else []
    why = _NEEDS.sub("", c.get("verdict", ""))
    if why and "paired blocks" not in why:  # a plausibility rule's reason, or too few blocks to test
        parts.append("the reason is under Warnings" if why in warned else why)
    parts.append(paired_text(c["paired_test"], alpha, short=True))
    return "; ".join(p for p in parts if p)


#: The acceptance rule's squared-error threshold, which a report states once as an NRMSE gain instead.
_NEEDS = re.compile(r"\s*\(needs \d+ % lower: a \d+ % lower NRMSE\)\s*$")
