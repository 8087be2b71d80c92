"""The few XML helpers the OpenSim files share: a child with text, a vector, a body's
component path, a document."""

from __future__ import annotations

import xml.etree.ElementTree as ET


def vec(v) -> str:
    """A vector as OpenSim writes it: numbers separated by spaces (repr: no rounding)."""
    return " ".join(repr(float(x)) for x in v)


def sub(parent: ET.Element, tag: str, text: str | None = None, **attrib) -> ET.Element:
    """A child element, with text when given."""
    e = ET.SubElement(parent, tag, attrib)
    if text is not None:
        e.text = text
    return e


def body_path(name: str) -> str:
    """The OpenSim component path of body ``name`` (``ground`` or one of the body set)."""
    return "/ground" if name == "ground" else f"/bodyset/{name}"


def document(root: ET.Element) -> str:
    """The indented document text with its XML declaration."""
    ET.indent(root, space="\t")
    return (
        '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    )
