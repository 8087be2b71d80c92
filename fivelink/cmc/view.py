"""The CMC1 model as a page: the bones at the simulation's last pose, the MC1 cartilage faces
in contact coloured by pressure, ligaments and muscles as tubes coloured by force (the 3D view's
colour map), with a legend. A still of the final pose (an animation is left for later)."""

from __future__ import annotations

import numpy as np

from ..colours import force_colour
from ..view.scene import BONE_COLOUR, ColourBar, Mesh, Scene, Tube

MM = 1e-3


def cmc_scene(model, start, sim) -> Scene:
    from .sim import wrench

    rot, pos = sim.rotations[-1], sim.positions[-1]
    items: dict[str, object] = {}
    for name in ("trapezium", "second_metacarpal"):
        m = model.meshes[name]
        items[f"cmc/bones/{name}"] = Mesh(m.vertices, m.faces, BONE_COLOUR, 0.5)
    mc1 = model.meshes["metacarpal"]
    items["cmc/bones/metacarpal"] = Mesh(
        (mc1.vertices - model.com_ref) @ rot.T + pos, mc1.faces, BONE_COLOUR, 0.6
    )
    contact = model.contact(rot, pos)
    cart = model.mc1_cartilage
    verts = cart.vertices @ rot.T + pos
    pmax = max(float(contact.pressure.max()), 1e-9)
    levels = np.digitize(contact.pressure / pmax, [1e-9, 0.25, 0.5, 0.75])
    for k in range(1, 5):
        faces = cart.faces[levels == k]
        if len(faces):
            items[f"cmc/contact/{k}"] = Mesh(verts, faces, force_colour(k / 4), 0.9)
    act = np.array([sim.activations.get(e.group, 0.0) for e in model.muscles])
    _, _, _, tension = wrench(model, start, rot, pos, act)
    a, u, length = model.lines(rot, pos)
    fmax = max(float(tension.max()), 1e-9)
    for k, e in enumerate(model.elements):
        pts = np.array([a[k], a[k] + u[k] * length[k]])
        items[f"cmc/elements/{e.name}"] = Tube(
            pts, (0.3 + 1.0 * tension[k] / fmax) * MM, force_colour(tension[k] / fmax)
        )
    legend = (
        (
            "MC1 cartilage in contact: light -> dark = up to %.2f MPa" % (pmax / 1e6),
            force_colour(1.0),
        ),
        (
            f"ligaments and muscles: tube and colour = tension, up to {fmax:.1f} N",
            force_colour(0.5),
        ),
    )
    title = (
        f"CMC1 at {sim.t[-1]:g} s: abduction {sim.abduction_deg[-1]:+.1f}, flexion "
        f"{sim.flexion_deg[-1]:+.1f}, pronation {sim.pronation_deg[-1]:+.1f} deg"
    )
    return Scene(
        items, 1.0, 1.0, 1.0, title, legend, pos, (), ColourBar("tension [N]", fmax), "meshes"
    )


def write_cmc_html(model, start, sim, path) -> None:
    from ..view.meshcat_ import write_html

    write_html(cmc_scene(model, start, sim), path)
