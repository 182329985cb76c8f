"""The core every layer builds on: instances, trees, the one evaluator, bounds, results.

Imports only numpy, networkx and scipy (never Pyomo, pandas or matplotlib), and
nothing from the rest of the package.
"""
