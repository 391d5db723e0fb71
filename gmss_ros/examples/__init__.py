"""Example models shipped with gmss_ros.

:mod:`gmss_ros.examples.galileo` builds the paper's numerical example (a Galileo-like
spacecraft on a Shuttle/Centaur-like launch vehicle) deterministically from physical
finite-element models; ``tools/make_galileo.py`` writes it to ``config/``.
"""
