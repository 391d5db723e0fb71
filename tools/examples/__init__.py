"""Generators of the shipped example and of the example campaign (not installed with the package).

:mod:`tools.examples.galileo` builds the paper's numerical example (a Galileo-like
spacecraft on a Shuttle/Centaur-like launch vehicle) deterministically from physical
finite-element models; ``tools/make_galileo.py`` writes it to ``config/`` and ``bags/``.
:mod:`tools.examples.campaign` writes the example load campaign (``make campaign``).
"""
