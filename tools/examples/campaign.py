"""The example campaign: scattered Galileo liftoff events on two payload variants.

``python -m tools.examples.campaign OUT [--events 20] [--seed 17] [--stiffness 0.10]`` (from the source
checkout; ``make campaign``) writes into OUT:

* ``bags/liftoff_01 .. liftoff_NN``: force bags (``write_force_bag``, CRCs) of the
  Galileo liftoff forcing (:func:`tools.examples.galileo.liftoff_forcing`) with seeded
  flight-to-flight scatter (:func:`scatter`): thrust build-up time (ramp 0.40 s x
  U(0.75, 1.25), start +-20 ms), side loads (each lateral direction's peak x U(0.6, 1.4),
  pulse amplitudes x U(0.8, 1.2), starts +-30 ms), ringing (thrust overshoot amplitude
  x U(0.5, 1.5), frequency x U(0.9, 1.1), decay x U(0.8, 1.2); lateral oscillations
  amplitude x U(0.5, 1.5), frequency x U(0.9, 1.1)) and random roughness phases;
  every event's parameters are stored in its bag metadata (``scatter``);
* ``models/galileo_sc_k+10.yaml/.npz`` (one per ``--stiffness`` value): the Galileo
  spacecraft with every stiffness (and so every member-force coefficient, C_ba = K_e
  terms) scaled by 1 + value: frequencies x sqrt(1.1) for +10 %;
* ``campaign.yaml``: the events (a glob), payloads ``nominal`` (the shipped
  ``galileo_sc.yaml``) and the variants, the shipped LV ``galileo_lv.yaml``.

Event k uses ``numpy.random.default_rng([seed, k])``: the same seed gives the same files.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

# the shipped example's forcing shapes (half-cosine ramp, sin² pulse, decaying sine), scattered here
from tools.examples.galileo import cosine_ramp, decaying_sine, sine2_pulse

__all__ = ["nominal_parameters", "scatter", "forcing", "write_example_campaign", "main"]


def nominal_parameters() -> dict:
    """The parameters of the shipped Galileo liftoff forcing (:mod:`tools.examples.galileo`)."""
    from tools.examples import galileo as g

    return {
        "thrust": g.THRUST, "ramp_start": g.RAMP_START, "ramp_time": g.RAMP_TIME,
        "overshoot": list(g.OVERSHOOT), "roughness": [list(r) for r in g.ROUGHNESS],
        "lateral": {int(d): {"peak": p, "pulses": [list(x) for x in pulses], "oscillation": list(osc)}
                    for d, (p, pulses, osc) in g.LATERAL.items()},
    }


def scatter(rng: np.random.Generator) -> dict:
    """One event's parameters: the nominal ones with seeded scatter (module docstring)."""
    p = nominal_parameters()
    u = rng.uniform
    d_start = u(-0.02, 0.02)
    p["ramp_start"] += d_start
    p["ramp_time"] *= u(0.75, 1.25)
    a, f, dec = p["overshoot"]
    p["overshoot"] = [a * u(0.5, 1.5), f * u(0.9, 1.1), dec * u(0.8, 1.2)]
    p["roughness"] = [[a, f, u(0.0, 2.0 * math.pi)] for a, f, _ in p["roughness"]]
    for lat in p["lateral"].values():
        lat["peak"] *= u(0.6, 1.4)
        lat["pulses"] = [[a * u(0.8, 1.2), s + d_start + u(-0.03, 0.03), dur] for a, s, dur in lat["pulses"]]
        a, s, f, dec = lat["oscillation"]
        lat["oscillation"] = [a * u(0.5, 1.5), s + d_start, f * u(0.9, 1.1), dec]
    return p


def forcing(params: dict, sample_rate: float = 5000.0, duration: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """F_J(t) (n, 3), N, at the LV base for ``params`` (the shape of ``galileo.liftoff_forcing``).

    Returns
    -------
    times : (n,) ndarray
        ``k / sample_rate``, s.
    force : (n, 3) ndarray
        N, directions 1 (thrust), 2, 3 (lateral).
    """
    n = int(round(duration * sample_rate)) + 1
    t = np.arange(n) / sample_rate
    ramp = cosine_ramp(t, params["ramp_start"], params["ramp_time"])
    amp, f_os, decay = params["overshoot"]
    f1 = ramp + amp * decaying_sine(t, params["ramp_start"] + params["ramp_time"], f_os, decay)
    for a, f, ph in params["roughness"]:
        f1 = f1 + a * ramp * np.sin(2.0 * np.pi * f * t + ph)
    out = np.zeros((n, 3))
    out[:, 0] = params["thrust"] * f1
    for direction, lat in params["lateral"].items():
        f = np.zeros(n)
        for a, start, dur in lat["pulses"]:
            f += a * sine2_pulse(t, start, dur)
        a_osc, t_osc, f_osc, d_osc = lat["oscillation"]
        f += a_osc * decaying_sine(t, t_osc, f_osc, d_osc)
        out[:, int(direction) - 1] = lat["peak"] * f
    return t, out


def _variant_name(s: float) -> str:
    return f"k{100 * s:+g}"


def write_stiffness_variant(out_dir: Path, factor_minus_one: float) -> Path:
    """The shipped Galileo SC with stiffness and member coefficients x (1 + value); returns the YAML."""
    import yaml

    from gmss_ros.io.models import resolve_model_path

    src = resolve_model_path("galileo_sc.yaml")
    from gmss_ros.io.yaml_input import read_yaml

    data = read_yaml(src, "spacecraft model file")
    mats = np.load(src.parent / data["matrices"])
    scale = 1.0 + float(factor_minus_one)
    name = f"galileo_sc_{_variant_name(factor_minus_one)}"
    out_dir.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out_dir / f"{name}.npz", mass=mats["mass"], stiffness=mats["stiffness"] * scale,
                        member_coefficients=mats["member_coefficients"] * scale)
    data["name"] = name
    data["matrices"] = f"{name}.npz"
    data["description"] = (f"{data.get('description', '')} Campaign variant: every stiffness and member-force "
                           f"coefficient x {scale:g} (tools/examples/campaign.py).")
    data.pop("summary", None)
    head = (f"# Written by tools/examples/campaign.py: {src.name} with stiffness x {scale:g}.\n")
    (out_dir / f"{name}.yaml").write_text(head + yaml.safe_dump(data, sort_keys=False, width=110), encoding="utf-8")
    return out_dir / f"{name}.yaml"


def write_example_campaign(out_dir: str | Path, *, n_events: int = 20, seed: int = 17,
                           stiffness: Sequence[float] = (0.10,), sample_rate: float = 5000.0,
                           duration: float = 4.0, quiet: bool = True) -> Path:
    """Write the example campaign (module docstring); returns the campaign file."""
    import yaml

    from gmss_ros.io import models as mio
    from gmss_ros.io.bag import write_force_bag

    out = Path(out_dir)
    lv = mio.load_launch_vehicle(mio.resolve_model_path("galileo_lv.yaml"))
    bags = out / "bags"
    bags.mkdir(parents=True, exist_ok=True)
    for k in range(1, n_events + 1):
        params = scatter(np.random.default_rng([seed, k]))
        t, force = forcing(params, sample_rate, duration)
        meta = {"source": f"tools/examples/campaign.py (seed {seed}, event {k})",
                "description": "Galileo liftoff forcing with seeded scatter (thrust build-up, side loads, ringing)",
                "event": f"liftoff_{k:02d}", "launch_vehicle": "config/galileo_lv.yaml",
                "scatter": {**params, "lateral": {str(d): v for d, v in params["lateral"].items()}}}
        write_force_bag(bags / f"liftoff_{k:02d}", t, lv.modal_force_from(force), modal_channels=list(lv.mode_labels),
                        physical_force=force, physical_channels=list(lv.force_labels), metadata=meta, overwrite=True)
        if not quiet:
            print(f"wrote {bags / f'liftoff_{k:02d}'}", file=sys.stderr)
    payloads = {"nominal": "galileo_sc.yaml"}
    for s in stiffness:
        y = write_stiffness_variant(out / "models", s)
        payloads[_variant_name(s)] = str(y.relative_to(out))
    camp = {
        "kind": "campaign", "format_version": 1, "name": "galileo_liftoff_scatter",
        "description": f"{n_events} Galileo liftoff events with seeded scatter (seed {seed}) on "
                       f"{len(payloads)} payload variants",
        "launch_vehicle": "galileo_lv.yaml",
        "payloads": payloads,
        "events": ["bags/liftoff_*"],
        "gmss": {"method": "eq22", "tunings": [0.0, 0.05, -0.05], "bound_rule": "eq31", "dofs": "paper"},
        "outputs": ["acceleration", "interface_force", "member_load"],
        "srs": {"q": 10, "f_min": 5, "f_max": 500, "points_per_octave": 6},
    }
    path = out / "campaign.yaml"
    path.write_text("# Example campaign written by tools/examples/campaign.py; run: gmss campaign "
                    f"{path.name}\n" + yaml.safe_dump(camp, sort_keys=False, width=110), encoding="utf-8")
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of the generator."""
    p = argparse.ArgumentParser(prog="python -m tools.examples.campaign", description=__doc__.split("\n\n")[0])
    p.add_argument("output", help="directory to write (bags/, models/, campaign.yaml)")
    p.add_argument("--events", type=int, default=20, help="number of liftoff events (default 20)")
    p.add_argument("--seed", type=int, default=17, help="random seed (default 17)")
    p.add_argument("--stiffness", default="0.10",
                   help="comma-separated relative stiffness changes of the payload variants (default 0.10)")
    p.add_argument("--duration", type=float, default=4.0, help="event duration, s (default 4)")
    p.add_argument("--sample-rate", type=float, default=5000.0, help="Hz (default 5000)")
    a = p.parse_args(argv)
    stiff = [float(x) for x in a.stiffness.split(",") if x.strip()]
    path = write_example_campaign(a.output, n_events=a.events, seed=a.seed, stiffness=stiff,
                                  sample_rate=a.sample_rate, duration=a.duration, quiet=False)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
