"""The reconfiguration: messages, the hop schedule and its simulator (:mod:`.schedule`), pictures (:mod:`.draw`).

Every public field names nodes by the user's ids (:class:`Hop`, :class:`Message`,
:attr:`Plan.moving`, :attr:`Plan.hops`, ...); node indices stay internal.
"""

from .schedule import Hop, Message, NoTreeError, Plan, ScheduleError, build_plan, format_plan, simulate

__all__ = ["Hop", "Message", "NoTreeError", "Plan", "ScheduleError", "build_plan", "format_plan", "simulate"]
