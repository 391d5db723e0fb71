"""The package's tests use its public pytest plugin (``gmss_ros.testing.plugin``: ``ros_env``, ``gmss_pipeline``).

The plugin is loaded through its ``pytest11`` entry point once the package is installed
(``make venv``: ``pip install -e .``); it is registered here when it was not (plugin autoloading
off, ``PYTHONPATH`` runs from a bare checkout), so there is one implementation either way.
"""
import pytest

import ros_helpers  # noqa: F401  (LOCALHOST discovery and ROS_LOG_DIR for the session, before rclpy)


def pytest_configure(config):
    if not config.pluginmanager.has_plugin("gmss_ros"):
        from gmss_ros.testing import plugin

        config.pluginmanager.register(plugin, "gmss_ros")


@pytest.fixture(scope="module")
def models():
    """The shipped Galileo example (``config/galileo.yaml``: spacecraft, launch vehicle and event), once per module;
    a module that needs other models defines its own ``models``."""
    from gmss_ros.io.models import load_model_set

    return load_model_set(ros_helpers.REPO / "config" / "galileo.yaml")
