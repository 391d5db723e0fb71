"""ROS 2 nodes of gmss_ros: the data path player -> coupling -> bounds.

``player``, ``coupling``, ``bounds``: the nodes (wiring: parameters, topics, callbacks) over ROS-free state
(``playback``, ``stream``, ``bounds_pipeline`` with ``bounds_state``); ``topics``: every topic name, type, unit and
QoS; ``params``: the parameter tables; ``launch``: signals, ``--help`` and the process launcher; ``runtime``: the
process environment (single-threaded BLAS is set there, for node processes only: importing this package changes no
environment variable); ``diagnostics`` and ``messages``: ``/diagnostics`` and the result messages.
"""
