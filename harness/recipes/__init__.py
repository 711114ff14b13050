"""Recipes for other co-simulation hosts: scripts that run a scenario's FMUs elsewhere.

Each recipe is a module runnable as ``python -m harness.recipes.<name>``; it needs its host's
packages, which mbss does not install (see docs/hosts.md, "mosaik 3 with mosaik-fmi").
"""
