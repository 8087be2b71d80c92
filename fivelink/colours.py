"""One colour per muscle, everywhere: force tables, bar charts, tendon labels in the 3D view.
And the force colour map of the 3D view (light yellow -> dark red), kept apart from the hinge
axes' cool colours."""

from __future__ import annotations

#: The nine muscles (colour-blind-friendlier Tableau set); other muscles (transfer donors)
#: take :data:`EXTRA` in order.
MUSCLE_COLOURS: dict[str, int] = {
    "FPL": 0x1F77B4,
    "FPB": 0x6BAED6,
    "EPL": 0x2CA02C,
    "EPB": 0x98DF8A,
    "OPP": 0x9467BD,
    "ADP": 0x8C564B,
    "APL": 0xE377C2,
    "APB": 0x7F7F7F,
    "FDI": 0x17BECF,
}
EXTRA = (0xBCBD22, 0x393B79, 0x637939, 0x843C39)

#: Force colour map stops, from no force to the colour bar's maximum (ColorBrewer YlOrRd).
FORCE_STOPS = (0xFFEDA0, 0xFEB24C, 0xFD8D3C, 0xF03B20, 0xBD0026)


def muscle_colour(name: str, names=()) -> int:
    """The muscle's colour (a transfer donor: the next extra colour, by its place in ``names``)."""
    if name in MUSCLE_COLOURS:
        return MUSCLE_COLOURS[name]
    extra = [n for n in names if n not in MUSCLE_COLOURS]
    k = extra.index(name) if name in extra else 0
    return EXTRA[k % len(EXTRA)]


def hex_colour(c: int) -> str:
    return f"#{c:06x}"


def force_colour(fraction: float) -> int:
    """The force colour map at ``fraction`` (0..1) of the colour bar, linearly between stops."""
    f = min(max(fraction, 0.0), 1.0) * (len(FORCE_STOPS) - 1)
    k = min(int(f), len(FORCE_STOPS) - 2)
    t = f - k
    a, b = FORCE_STOPS[k], FORCE_STOPS[k + 1]
    ch = [round(((a >> s) & 255) * (1 - t) + ((b >> s) & 255) * t) for s in (16, 8, 0)]
    return (ch[0] << 16) | (ch[1] << 8) | ch[2]
