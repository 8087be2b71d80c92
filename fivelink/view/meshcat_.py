"""meshcat rendering of a :class:`~fivelink.scene.Scene`: live (a meshcat server and its URL)
or as a self-contained HTML page that opens offline with no server (the meshcat viewer
script and the scene are embedded in it).

meshcat is imported here only; ``fivelink view`` and :func:`show` need it, nothing else does.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path as FsPath

import numpy as np

from ..study import Outcome
from .arrows import rotation_y_to
from .scene import ArrowItem, Ball, Mesh, Polyline, Scene, Segment, build_scene

#: The scene is drawn 10x enlarged (meshcat's default camera frames about a metre).
DISPLAY_SCALE = 10.0
#: Camera position in meshcat's y-up camera frame [display m].
CAMERA_POSITION = [0.25, 0.4, 1.05]


def _meshcat():
    try:
        import meshcat
        import meshcat.commands as mc
        import meshcat.geometry as mg
        from meshcat.path import Path
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        from ..exceptions import FivelinkError

        raise FivelinkError(f"the 3D view needs meshcat ({exc}); pip install meshcat") from None
    return meshcat, mc, mg, Path


def root_transform(scene: Scene) -> np.ndarray:
    """Trapezium frame [m] -> display frame: centred on the MC1 head, thumb tip up (-y -> +z),
    enlarged ``DISPLAY_SCALE`` times. A rotation and a uniform scale: directions are kept."""
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # x->x, y->-z, z->y
    t = np.eye(4)
    t[:3, :3] = DISPLAY_SCALE * rot
    t[:3, 3] = -DISPLAY_SCALE * rot @ scene.centre
    return t


def _placed(rotation, centre):
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = centre
    return t


def scene_commands(scene: Scene) -> list:
    """meshcat commands (set_object / set_transform / set_property) that draw the scene."""
    _, mc, mg, Path = _meshcat()  # noqa: N806

    def path(name):
        return Path(("meshcat", *name.split("/")))

    cmds = [mc.SetTransform(root_transform(scene), path("fivelink"))]

    def mesh(name, geometry, colour, opacity=1.0, basic=False, transform=None):
        mat_cls = mg.MeshBasicMaterial if basic else mg.MeshPhongMaterial
        mat = mat_cls(color=colour, opacity=opacity, transparent=opacity < 1.0)
        cmds.append(mc.SetObject(geometry, mat, path(name)))
        if transform is not None:
            cmds.append(mc.SetTransform(transform, path(name)))

    for name, item in scene.items.items():
        if isinstance(item, Segment):
            v = item.end - item.start
            geom = mg.Cylinder(
                float(np.linalg.norm(v)), radiusTop=item.radius_end, radiusBottom=item.radius_start
            )
            mesh(
                name,
                geom,
                item.colour,
                item.opacity,
                transform=_placed(rotation_y_to(v), 0.5 * (item.start + item.end)),
            )
        elif isinstance(item, Ball):
            mesh(
                name,
                mg.Sphere(item.radius),
                item.colour,
                item.opacity,
                transform=_placed(np.eye(3), item.centre),
            )
        elif isinstance(item, Polyline):
            mat = mg.LineBasicMaterial(
                color=item.colour,
                linewidth=item.width,
                opacity=item.opacity,
                transparent=item.opacity < 1.0,
            )
            geom = mg.PointsGeometry(np.asarray(item.points, dtype=np.float32).T)
            cmds.append(mc.SetObject(mg.Line(geom, mat), path=path(name)))
        elif isinstance(item, Mesh):
            geom = mg.TriangularMeshGeometry(np.asarray(item.vertices), np.asarray(item.faces))
            mesh(name, geom, item.colour, item.opacity)
        elif isinstance(item, ArrowItem):
            a = item.arrow
            mesh(
                f"{name}/shaft",
                mg.Cylinder(
                    a.shaft.height, radiusTop=a.shaft.radius_top, radiusBottom=a.shaft.radius_bottom
                ),
                item.colour,
                basic=True,
                transform=a.shaft.transform,
            )
            for k, head in enumerate(a.heads):
                mesh(
                    f"{name}/head{k}",
                    mg.Cylinder(
                        head.height, radiusTop=head.radius_top, radiusBottom=head.radius_bottom
                    ),
                    item.colour,
                    basic=True,
                    transform=head.transform,
                )
    cmds.append(
        mc.SetProperty(
            "position", CAMERA_POSITION, Path(("Cameras", "default", "rotated", "<object>"))
        )
    )
    cmds.append(mc.SetProperty("visible", False, Path(("Grid",))))
    cmds.append(mc.SetProperty("visible", False, Path(("Axes",))))
    cmds.append(mc.SetProperty("top_color", [1.0, 1.0, 1.0], Path(("Background",))))
    cmds.append(mc.SetProperty("bottom_color", [0.86, 0.88, 0.9], Path(("Background",))))
    return cmds


def _packed(cmd) -> str:
    import umsgpack

    return base64.b64encode(umsgpack.packb(cmd.lower())).decode("ascii")


def _legend_html(scene: Scene) -> str:
    rows = "".join(
        f'<div><span style="display:inline-block;width:14px;height:14px;margin-right:6px;'
        f'vertical-align:middle;background:#{colour:06x}"></span>{html.escape(text)}</div>'
        for text, colour in scene.legend
    )
    return (
        '<div id="fivelink-legend" style="position:absolute;top:10px;left:10px;padding:8px 10px;'
        'background:rgba(255,255,255,0.88);font:13px sans-serif;border-radius:4px;z-index:10">'
        f"<b>{html.escape(scene.title)}</b>{rows}</div>"
    )


def static_html(scene: Scene) -> str:
    """A self-contained page: the meshcat viewer, the scene and a legend; no server needed."""
    meshcat, *_ = _meshcat()
    viewer_js = (FsPath(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
    commands = "\n".join(
        f'fetch("data:application/octet-binary;base64,{_packed(c)}").then(r => r.arrayBuffer())'
        ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));"
        for c in scene_commands(scene)
    )
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>fivelink: {html.escape(scene.title)}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
{_legend_html(scene)}
<div id="meshcat-pane"></div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""


def write_html(scene: Scene, path) -> FsPath:
    """Write :func:`static_html` to ``path``."""
    path = FsPath(path)
    path.write_text(static_html(scene), encoding="utf-8")
    return path


def show(scene: Scene, vis=None, host: str = "127.0.0.1"):
    """Draw the scene in a live meshcat viewer; returns it. Without ``vis`` a server is
    started that listens on ``host`` only (loopback by default: others on the network do
    not see the scene) and ends with this process."""
    meshcat, *_ = _meshcat()
    if vis is None:
        from .server import start

        _proc, zmq_url, _web = start(host)
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis["fivelink"].delete()
    for cmd in scene_commands(scene):
        vis.window.send(cmd)
    return vis


def notebook(scene: Scene, height: int = 520):
    """The scene inline in Jupyter (a static snapshot that works with a remote kernel)."""
    from IPython.display import HTML

    doc = static_html(scene).replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height:{height}px;width:100%"><iframe srcdoc="{doc}" '
        'style="width:100%;height:100%;border:none"></iframe></div>'
    )


def view(result: Outcome, *, live: bool = False, height: int = 520):
    """One call for notebooks and scripts: the scene of a solved posture (an ``ok``
    :class:`~fivelink.study.Outcome`), inline (an IPython HTML object; the default)
    or in a live meshcat viewer (``live=True``; returns the Visualizer)."""
    scene = build_scene(result)
    return show(scene) if live else notebook(scene, height)
