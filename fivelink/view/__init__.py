"""The 3D view: the scene as data (``scene``), arrow geometry (``arrows``), meshcat live viewer
and self-contained pages (``meshcat_``), headless-Chromium screenshots (``browser``)."""

from __future__ import annotations

from .meshcat_ import notebook, show, static_html, view, write_html
from .scene import Scene, build_scene

__all__ = ["Scene", "build_scene", "notebook", "show", "static_html", "view", "write_html"]
