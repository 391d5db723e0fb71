"""Benchmarks and the validation campaign of gmss_ros (scripts, not installed).

A package only so that the laboratories import by their full name from a source checkout
(``bench.validation.lab``); the scripts themselves run as ``python bench/<script>.py``.
"""
