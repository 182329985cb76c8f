"""The paper's experiments and past them (:mod:`.run`), and their report (:mod:`.report`)."""
