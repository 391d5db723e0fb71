"""ament_python package definition for gmss_ros.

``colcon build`` installs the console scripts under ``lib/gmss_ros`` (see
``setup.cfg``) so that ``ros2 run gmss_ros <exe>`` finds them; ``pip install .``
puts the same scripts on the virtual environment's PATH.
"""
from glob import glob

from setuptools import find_packages, setup

package_name = "gmss_ros"

setup(
    name=package_name,
    version="0.1.0",
    # the product only: test/, bench/ (with the validation lab) and tools/ (the example generators) stay in the checkout
    packages=find_packages(include=["gmss_ros", "gmss_ros.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.npz")),
        ("share/" + package_name + "/bags/galileo_liftoff", glob("bags/galileo_liftoff/*")),
        ("share/" + package_name + "/docs", glob("docs/*.md")),
    ],
    package_data={package_name: ["data/*"]},
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "numba"],
    extras_require={"test": ["pytest", "pyyeti"]},
    zip_safe=False,
    maintainer="gmss_ros developers",
    maintainer_email="gmss-ros@example.invalid",
    description="Generalized modal shock spectra (GMSS) spacecraft loads monitoring for ROS 2 Jazzy.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # gmss_ros.nodes.launch: signal handlers and --help before rclpy/numpy are imported
            "player = gmss_ros.nodes.launch:player",
            "coupling = gmss_ros.nodes.launch:coupling",
            "bounds = gmss_ros.nodes.launch:bounds",
            "gmss = gmss_ros.cli:main",
        ],
        # the public pytest plugin: fixtures ros_env and gmss_pipeline (gmss_ros.testing)
        "pytest11": ["gmss_ros = gmss_ros.testing.plugin"],
    },
)
