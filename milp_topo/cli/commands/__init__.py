"""Sub-commands of ``milp-topo``: each module defines ``NAME``, ``HELP``,
``configure(parser)`` and ``run(args) -> int`` and is found automatically."""
