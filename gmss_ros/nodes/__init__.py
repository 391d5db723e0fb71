"""ROS 2 nodes of gmss_ros (thin rclpy shells over :mod:`gmss_ros.dynamics`).

Importing this package before numpy (as every node executable does) keeps the BLAS
single-threaded unless the environment says otherwise: the node matrices are small, the
three nodes share the machine's cores, and a multi-threaded OpenBLAS GEMM on a loaded
2-core machine was measured 5-10x slower than a single-threaded one.
"""
import os as _os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
