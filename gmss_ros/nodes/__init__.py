"""ROS 2 nodes of gmss_ros: the data path player -> coupling -> bounds.

``player``, ``coupling``, ``bounds``: the nodes (wiring: parameters, topics, callbacks);
``topics``: every topic name and QoS; ``stream`` and ``bounds_state``: the ROS-free stream and
event state; ``diagnostics``: the ``/diagnostics`` reporter; ``models``: model loading;
``runtime``: process set-up (single-threaded BLAS is set there, for node processes only:
importing this package changes no environment variable); ``_params``: the parameter tables.
"""
