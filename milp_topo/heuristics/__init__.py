"""Heuristics: the paper's own algorithms (:mod:`.paper`) and local search (:mod:`.local`)."""
