"""Developer tools of gmss_ros (scripts and example generators; not installed with the package).

A package only so that the example generators import by their full name from a source
checkout (``tools.examples.galileo``); the scripts run as ``python tools/<script>.py``.
"""
