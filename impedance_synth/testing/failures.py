"""The message of a failed check: what was asserted, on which spec, and every required claim that
does not hold (its id, its statement, and the numbers against the bound, pose by pose)."""

from __future__ import annotations

from impedance_synth.core.claims import Report

__all__ = ["failure_message", "raise_unless_passed"]


def failure_message(what: str, source: str, report: Report) -> str:
    """``what`` fails for ``source``, then one line per required claim that does not hold."""
    lines = [f"{what} fails for {source}:"]
    for c in report.failed:
        lines.append(f"  [{c.id or 'claim'}] {c.name}: {c.detail}")
    return "\n".join(lines)


def raise_unless_passed(what: str, source: str, report: Report) -> Report:
    """``report`` if it passed; `AssertionError` with `failure_message` otherwise."""
    __tracebackhide__ = True
    if not report.passed:
        raise AssertionError(failure_message(what, source, report))
    return report
