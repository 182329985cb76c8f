"""The reconfiguration: messages, the hop schedule and its simulator (:mod:`.schedule`), pictures (:mod:`.draw`)."""

from .schedule import Hop, Message, Plan, ScheduleError, build_plan, format_plan, simulate

__all__ = ["Hop", "Message", "Plan", "ScheduleError", "build_plan", "format_plan", "simulate"]
