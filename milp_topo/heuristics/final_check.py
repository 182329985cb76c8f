"""The time a method leaves for the final check after it, at scale.

The dispatcher lets the final check (the one evaluator, the cost-neutral pass and the
reported bound) run :data:`FINAL_CHECK_GRACE` seconds past a method's deadline.  At n =
5000 the evaluator and the cost-neutral pass alone took 7 s (``--time-limit 120``:
129.6 s whole command), so ``local`` and ``milp`` end the rest of that estimate earlier.
"""

from __future__ import annotations

import time

from ..core.contract.result import Deadline

__all__ = ["FINAL_CHECK_SECONDS_PER_N2", "FINAL_CHECK_GRACE", "before_final_check"]

#: Seconds per ``n^2`` of the final check after a method (the evaluator and the cost-neutral
#: pass): 7 s at n = 5000 on the shared machine (2.0 s and 4.9 s), of which the dispatcher's
#: grace covers :data:`FINAL_CHECK_GRACE`; the methods ``local`` and ``milp`` end the rest earlier.
FINAL_CHECK_SECONDS_PER_N2 = 2.8e-7
#: Seconds the final check may run past a method's deadline: ``dispatch.FINAL_GRACE`` (a
#: method module does not import the dispatcher).
FINAL_CHECK_GRACE = 2.0


def before_final_check(deadline: Deadline, n: int) -> Deadline:
    """``deadline``, earlier by the final check's estimate beyond its grace (unchanged below n ~ 2700).

    Examples
    --------
    >>> before_final_check(Deadline.never(), 5000).at is None
    True
    >>> 59 < before_final_check(Deadline.after(60.0), 1000).remaining()  # n = 1000: within the grace
    True
    >>> 50 < before_final_check(Deadline.after(60.0), 5000).remaining() < 56  # 7 s estimated, 2 s of grace
    True
    """
    if deadline.at is None:
        return deadline
    reserve = max(0.0, FINAL_CHECK_SECONDS_PER_N2 * float(n) ** 2 - FINAL_CHECK_GRACE)
    if reserve == 0.0:
        return deadline
    return Deadline(max(time.perf_counter(), deadline.at - reserve))
