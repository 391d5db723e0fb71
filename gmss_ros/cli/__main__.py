"""``python -m gmss_ros.cli``: the ``gmss`` command."""
import sys

from gmss_ros.cli import main

sys.exit(main())
