"""``gmss check-model FILE``: the model-check report of a spacecraft model file."""
from __future__ import annotations

import argparse
import json
import sys

from gmss_ros import exit_codes, inputs
from gmss_ros.cli import common

NAME = "check-model"
HELP = "model-check report of a spacecraft model file"
DESCRIPTION = "Print the model-check report of a spacecraft model file."
EPILOG = """\
examples:
  gmss check-model config/galileo_sc.yaml
  gmss check-model config/galileo.yaml          # the spacecraft of a parameters file
  gmss check-model my_sc.yaml --json

Checks symmetry/definiteness, k_ii rank, free-free rigid-body modes, mass/CG/inertia
and effective-mass fractions. Exit status 1 when the check fails.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="spacecraft model YAML file (or a parameters file naming one)")
    p.add_argument("--json", action="store_true", help="print the check as JSON")


def main(args: argparse.Namespace) -> int:
    """Print the model-check report; exit 1 if it fails."""
    from gmss_ros.io import models as mio

    p = inputs.existing_file(args.file, "model file", "a spacecraft model YAML file, e.g. config/galileo_sc.yaml")
    _, data = mio.read_model_yaml(p)
    kind = data.get("kind")
    if kind is None and any(isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
        pp, params = mio.ros_parameters(p)
        if not isinstance(params.get("spacecraft"), str):
            raise common.CLIError(f"{p}: missing field 'ros__parameters.spacecraft'")
        p = mio.resolve_model_path(params["spacecraft"], pp.parent)
        kind = "spacecraft"
    if kind != "spacecraft":
        raise common.CLIError(f"{p}: field 'kind': {kind!r}; check-model checks spacecraft models (kind: spacecraft)")
    rep = mio.load_spacecraft(p).check()
    if args.json:
        print(json.dumps({"file": str(p), **rep.to_dict()}, indent=1))
    else:
        print(f"File: {common.display(p)}")
        print(str(rep))
    if not rep.ok:
        print(f"{common.PROG} {NAME}: error: {common.display(p)}: model check FAILED ({'; '.join(rep.errors)})",
              file=sys.stderr)
        return exit_codes.FAILURE
    return exit_codes.OK
