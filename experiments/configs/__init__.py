"""The registered experiments' configs, one module each, importable without the simulation.

Each module holds one experiment's config dataclass and the tables its parameters need, and
imports nothing heavy (MuJoCo, numba, scipy, python-control, matplotlib, Rerun, numpy): the
methods that build a model or a preset import those when called. ``testbed run NAME --help``
reads a config from here (docs/design.md, "Start-up"); the study module of the same name
(:mod:`experiments.studies`) imports it and runs it.
"""
