"""Paper 002's experiments on the carpus model (sec. III), each against the paper's figures.

1. the parameter check (:func:`fivelink.carpus.sim.parameter_check`): the net force and moment
   of contact and ligaments on the scaphoid where it was imaged;
2. neutral start without ligaments, gravity dorsal and palmar, 6 s;
3. extended start without ligaments, gravity dorsal (6 s) and palmar (15 s);
4. extended start with ligaments, gravity palmar, 6 s.
"""

from __future__ import annotations

from typing import Any

from .model import CarpusModel, build_carpus_model
from .sim import Simulation, simulate

#: (label, simulate keywords, the paper's (translation mm, rotation deg), what the paper saw)
EXPERIMENTS: tuple[tuple[str, dict[str, Any], tuple[float, float], str], ...] = (
    (
        "2 neutral, dorsal",
        dict(posture="neutral", gravity="dorsal", ligaments=False, t_end=6.0),
        (-0.56, 1.41),
        "stays",
    ),
    (
        "2 neutral, palmar",
        dict(posture="neutral", gravity="palmar", ligaments=False, t_end=6.0),
        (1.41, 1.45),
        "stays",
    ),
    (
        "3 extension, dorsal",
        dict(posture="extension", gravity="dorsal", ligaments=False, t_end=6.0),
        (-0.07, 3.16),
        "stays",
    ),
    (
        "3 extension, palmar",
        dict(posture="extension", gravity="palmar", ligaments=False, t_end=15.0),
        (-5.28, -2.45),
        "dislocates",
    ),
    (
        "4 extension, palmar, ligaments",
        dict(posture="extension", gravity="palmar", ligaments=True, t_end=6.0),
        (-0.99, -2.45),
        "stays",
    ),
)
#: the paper's parameter check: net force [N] and moment (mean, sd), and the scaphoid's weight
PAPER_CHECK: dict[str, Any] = {"force_N": (0.15, 0.09), "moment": (0.74, 0.51), "weight_N": 0.03}


def run_experiments(
    model: CarpusModel | None = None, **kw
) -> list[tuple[str, Simulation, tuple, str]]:
    """Experiments 2-4 (module docstring): (label, simulation, paper figures, paper outcome)."""
    model = model or build_carpus_model()
    return [
        (label, simulate(model, **args, **kw), paper, seen)
        for label, args, paper, seen in EXPERIMENTS
    ]
