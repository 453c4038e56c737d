"""Main job: a wrench-feasibility report of the config's query poses.

``python -m cable_hexapod_planner.main_job [--config FILE]`` (default: the shipped
robot2_sphere.yaml).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .cli import OneLineParser, guarded
from .config import DEFAULT_CONFIG, PlannerConfig, load_config, shipped_config_path
from .feasibility import binding_constraint, evaluate_tilt_torsion, tension_margins


def report(cfg: PlannerConfig) -> str:
    """Table of the query poses: params, feasible, min tension margin, binding constraint, det J."""
    head = ["query", "params", "feasible", "min tension margin [N]", "binding", "det J"]
    rows = []
    for name, lam in cfg.queries.items():
        feas = evaluate_tilt_torsion(cfg.robot, *cfg.constraint.pose(lam))
        binding, value = binding_constraint(feas.margins)
        rows.append([name, "(" + ", ".join(f"{v:.4f}" for v in lam) + ")", "yes" if feas.feasible else "no",
                     f"{float(np.min(tension_margins(feas.margins))):.4f}", f"{binding} = {value:.4g}",
                     f"{float(feas.det_J):.4g}"])
    widths = [max(len(r[k]) for r in [head] + rows) for k in range(len(head))]
    title = (f"{cfg.robot.name} ({type(cfg.constraint).__name__}, parameters "
             f"{', '.join(cfg.constraint.param_names)}) from {cfg.source}")
    return "\n".join([title] + ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head] + rows])


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m cable_hexapod_planner.main_job", description=__doc__.splitlines()[0])
    parser.add_argument("--config", help=f"planner YAML (default: the shipped {DEFAULT_CONFIG})")
    args = parser.parse_args(argv)

    def job() -> int:
        print(report(load_config(args.config or shipped_config_path(DEFAULT_CONFIG))))
        return 0

    return guarded(job)


if __name__ == "__main__":
    raise SystemExit(main())
