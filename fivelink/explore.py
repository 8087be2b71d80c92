"""``fl.explore()``: an interactive explorer in Jupyter (ipywidgets).

Sliders for the five joint angles, the load's magnitude and direction (azimuth and elevation
in the distal phalanx frame), the solver and the criterion, and a choice of paralysed muscles;
the force table, a bar chart of the forces (one colour per muscle, as everywhere) and the 3D
scene update on every change (one posture solves in well under a millisecond with the exact
solver; the scene is the slower part). Needs the ``notebook`` extra
(``pip install .[notebook]``: JupyterLab and ipywidgets).

The widgets and the update are separate from the display: :class:`Explorer` holds them,
``Explorer.update()`` re-solves from the widgets' values, and the tests drive it by setting a
widget's value as a user would.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field

import numpy as np

from .colours import hex_colour, muscle_colour
from .criteria import CRITERIA
from .exceptions import FivelinkError
from .paths import PathModel
from .solvers.registry import BACKENDS
from .spec import JOINT_NAMES, Load, Posture
from .study import Outcome, Scenario, solve_posture
from .units import DEG


def _widgets():
    try:
        import ipywidgets
    except ImportError as exc:
        raise FivelinkError(
            f"the explorer needs ipywidgets ({exc}): pip install 'fivelink[notebook]'"
        ) from None
    return ipywidgets


def direction_from_angles(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector [x volar, y proximal, z radial]: azimuth in the x-z plane from +x toward
    +z, elevation toward +y."""
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])


def angles_from_direction(d: np.ndarray) -> tuple[float, float]:
    d = np.asarray(d, dtype=float) / np.linalg.norm(d)
    return (
        math.degrees(math.atan2(d[2], d[0])),
        math.degrees(math.asin(max(-1.0, min(1.0, d[1])))),
    )


@dataclass
class Explorer:
    """The explorer's widgets, its last outcome and its outputs (see module docstring)."""

    paths: PathModel
    posture: Posture
    controls: dict
    table: object  # ipywidgets.HTML
    bars: object  # ipywidgets.HTML
    scene: object  # ipywidgets.HTML (the 3D page in an iframe)
    box: object  # the whole layout
    outcome: Outcome | None = None
    history: list = field(default_factory=list)  # (setting, ok) per update, for tests
    draw_scene: bool = True

    def settings(self) -> dict:
        c = self.controls
        return {
            "angles_deg": {j: float(c[j].value) for j in JOINT_NAMES},
            "load_n": float(c["load"].value),
            "azimuth_deg": float(c["azimuth"].value),
            "elevation_deg": float(c["elevation"].value),
            "solver": c["solver"].value,
            "criterion": c["criterion"].value,
            "without": tuple(c["without"].value),
        }

    def update(self, _change=None) -> Outcome:
        """Solve with the widgets' values and refresh the outputs."""
        s = self.settings()
        q = np.array([s["angles_deg"][j] * DEG for j in JOINT_NAMES])
        base = self.posture.load
        assert base is not None
        load = Load(
            base.body,
            base.point,
            direction_from_angles(s["azimuth_deg"], s["elevation_deg"]),
            "explorer",
        )
        posture = Posture(self.posture.name, self.posture.angles, load)
        sc = Scenario(
            label="explorer" if s["without"] else "intact",
            without=s["without"],
            criterion=s["criterion"],
        )
        out = solve_posture(
            self.paths,
            posture,
            scenario=sc,
            load_n=s["load_n"],
            solver=s["solver"],
            q=q,
            allow_out_of_range=True,
        )
        self.outcome = out
        self.history.append((s, out.ok))
        self.table.value = _table_html(self.paths, out)  # type: ignore[attr-defined]
        self.bars.value = _bars_html(self.paths, out)  # type: ignore[attr-defined]
        if self.draw_scene:
            self.scene.value = _scene_html(out)  # type: ignore[attr-defined]
        return out


def _forces(pm: PathModel, out: Outcome) -> dict[str, float]:
    sol = out.solved()
    f = dict(zip(sol.problem.muscles, sol.forces, strict=True))
    return {m: float(f.get(m, 0.0)) for m in pm.names}


def _table_html(pm: PathModel, out: Outcome) -> str:
    if not out.ok:
        return f"<b>cannot be balanced</b>: {html.escape(out.reason)}"
    forces = _forces(pm, out)
    pcsa = dict(zip(out.solved().problem.muscles, out.solved().problem.pcsa, strict=True))
    rows = "".join(
        f'<tr><td style="color:{hex_colour(muscle_colour(m, pm.names))}"><b>{m}</b></td>'
        f"<td>{forces[m]:.1f}</td>"
        f"<td>{forces[m] / (pcsa[m] * 1e4) if m in pcsa else 0.0:.1f}</td></tr>"
        for m in pm.names
    )
    rx = out.reactions
    joints = "".join(
        f"<tr><td>{s.upper()}</td><td>{np.linalg.norm(r.force):.1f}</td></tr>"
        for s, r in rx.items()
    )
    return (
        "<table><tr><th>muscle</th><th>force [N]</th><th>stress [N/cm^2]</th></tr>"
        f"{rows}</table><table><tr><th>joint</th><th>|F| [N]</th></tr>{joints}</table>"
    )


def _bars_html(pm: PathModel, out: Outcome) -> str:
    if not out.ok:
        return ""
    forces = _forces(pm, out)
    top = max(max(forces.values()), 1e-9)
    bars = "".join(
        f'<div style="display:flex;align-items:center;margin:1px 0">'
        f'<span style="width:3.5em">{m}</span><span style="display:inline-block;height:0.9em;'
        f"width:{100 * forces[m] / top:.1f}%;max-width:70%;"
        f'background:{hex_colour(muscle_colour(m, pm.names))}"></span>'
        f'<span style="margin-left:0.4em">{forces[m]:.1f} N</span></div>'
        for m in pm.names
    )
    return f"<div><b>muscle force [N]</b>{bars}</div>"


def _scene_html(out: Outcome, height: int = 460) -> str:
    if not out.ok:
        return ""
    from .view.meshcat_ import static_html
    from .view.scene import build_scene

    doc = static_html(build_scene(out)).replace("&", "&amp;").replace('"', "&quot;")
    return f'<iframe srcdoc="{doc}" style="width:100%;height:{height}px;border:none"></iframe>'


def explore(
    paths: PathModel | None = None,
    posture: str | Posture = "key-pinch",
    *,
    draw_scene: bool = True,
) -> Explorer:
    """The explorer on ``paths`` (default: the default model) starting at ``posture``;
    display ``explorer.box`` (a notebook shows it when it is the cell's value)."""
    w = _widgets()
    from .io import load_posture, load_skeleton, load_tendons
    from .model import build_thumb_model
    from .paths import compile_paths

    if paths is None:
        paths = compile_paths(build_thumb_model(load_skeleton()), load_tendons())
    skel = paths.thumb.skeleton
    if isinstance(posture, str):
        posture = load_posture(posture, skeleton=skel)
    assert posture.load is not None
    az, el = angles_from_direction(posture.load.direction)

    def slider(value, lo, hi, step, text):
        return w.FloatSlider(
            value=value, min=lo, max=hi, step=step, description=text, continuous_update=False
        )

    controls: dict = {
        j: slider(posture.angles[j] / DEG, lo / DEG, hi / DEG, 1.0, f"{j} [deg]")
        for j, lo, hi in zip(JOINT_NAMES, skel.lower, skel.upper, strict=True)
    }
    controls["load"] = slider(10.0, 0.0, 100.0, 1.0, "load [N]")
    controls["azimuth"] = slider(az, -180.0, 180.0, 5.0, "load az [deg]")
    controls["elevation"] = slider(el, -90.0, 90.0, 5.0, "load el [deg]")
    controls["solver"] = w.Dropdown(options=list(BACKENDS), value="exact", description="solver")
    controls["criterion"] = w.Dropdown(
        options=list(CRITERIA), value="squared-stress", description="criterion"
    )
    controls["without"] = w.SelectMultiple(
        options=list(paths.names), value=(), description="paralyse", rows=5
    )
    table, bars, scene = w.HTML(), w.HTML(), w.HTML()
    left = w.VBox(list(controls.values()))
    box = w.VBox([w.HBox([left, w.VBox([table, bars])]), scene])
    ex = Explorer(paths, posture, controls, table, bars, scene, box, draw_scene=draw_scene)
    for c in controls.values():
        c.observe(ex.update, names="value")
    ex.update()
    return ex
