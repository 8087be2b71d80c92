r"""Tendon lengths as OpenSim ``ExpressionBasedFunction`` s (Lepton expressions of the joint
angles), for the function-based paths of the OpenSim export (:mod:`.osim`).

A muscle's length is the sum of its blocks' lengths, and each block depends only on the pose
of the bodies its nodes sit on relative to the most proximal of them: its points are placed
in that body's frame by the rotations about the hinges in between (every body frame is the
trapezium frame at the reference posture, so the rotations are about the skeleton's reference
axes, :func:`relative_point`). Each block kind says which form it takes
(:attr:`fivelink.blocks.BlockKind.lepton`, from the forms :class:`Forms` offers):

* ``closed_form`` (A straight, E 1.0265 x chord): fivelink's own block function
  (:mod:`fivelink.blocks`) evaluated on CasADi symbols and written out as a Lepton expression
  (:func:`casadi_to_lepton`): exact, unless its tree exceeds :data:`MAX_TREE`.
* ``cylinder`` (W), when the block's nodes sit on at most two bodies one hinge apart: the
  points' offsets are then trigonometric polynomials of that hinge's angle (linear or
  quadratic in its cosine and sine), identified exactly by least squares on samples
  (:func:`trig_poly`), and the cylinder's closed form (tangent lines, helical arc; straight
  when the line clears it) is written over them (:func:`cylinder_expression`): exact, and
  small. (Written out by :func:`casadi_to_lepton` the same block is a 10^4-node tree that
  OpenSim takes minutes to differentiate: Lepton copies every shared subexpression.)
* none (B Landsmeer III and F quartic arc, whose shape changes with the joint angles; S): a
  polynomial of the hinges they cross fitted to the block's own lengths and moment arms
  (:func:`fivelink.export.polyfit.fit_length`); no closed form small enough exists for them.

Lepton has no ``atan2`` and no ``select``: an angle in [0, 2 pi) is
:math:`\pi - 2\arctan(Y / (\sqrt{X^2 + Y^2} - X))` and a switch is ``step(c) a + (1 - step(c)) b``
(both branches finite everywhere they are evaluated). Its derivatives (the moment arms
OpenSim reports) are Lepton's symbolic ones.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ..blocks import BLOCK_KINDS
from ..model import ThumbModel
from ..spec import JOINT_NAMES, Tendon

#: Largest unfolded tree (nodes) written by :func:`casadi_to_lepton`; larger blocks are fitted.
MAX_TREE = 2000


def _num(v: float) -> str:
    return repr(float(v)) if v >= 0 else f"({float(v)!r})"


def _chain(thumb: ThumbModel):
    return sorted(thumb.skeleton.joints, key=lambda j: thumb.body_index(j.child))


def relative_point(thumb: ThumbModel, position, body: str, base: str, q: ca.SX) -> ca.SX:
    """A point fixed in ``body`` (reference position [m]) in the frame of ``base`` (a body
    proximal of it or itself), as CasADi expressions of the angles ``q`` (5,) [rad]."""
    x = ca.SX(np.asarray(position, dtype=float))
    chain = _chain(thumb)
    bi, ci = thumb.body_index(base), thumb.body_index(body)
    for j in reversed(chain[bi:ci]):
        k, c = np.asarray(j.direction, float), np.asarray(j.point, float)
        a = q[JOINT_NAMES.index(j.name)]
        v = x - c
        kx = ca.vertcat(
            k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]
        )
        kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2]
        x = c + ca.cos(a) * v + ca.sin(a) * kx + (1 - ca.cos(a)) * kv * ca.SX(k)
    return x


def block_nodes(thumb: ThumbModel, t: Tendon, k: int):
    """The nodes (name, body, reference position [m]) block ``k``'s length depends on."""
    from ..paths import _tendon_nodes
    from .strands import single_block

    return _tendon_nodes(thumb, single_block(t, k))


def block_length_sx(thumb: ThumbModel, t: Tendon, k: int, q: ca.SX) -> ca.SX:
    """Block ``k``'s length [m] as a CasADi expression of ``q``, fivelink's block function on
    its nodes placed in the frame of their most proximal body."""
    from ..paths import tendon_length
    from .strands import single_block

    nodes = block_nodes(thumb, t, k)
    base = min((nd.body for nd in nodes), key=thumb.body_index)
    pos = {nd.name: relative_point(thumb, nd.position, nd.body, base, q) for nd in nodes}
    length, _ = tendon_length(single_block(t, k), pos)
    return length


def tree_size(f: ca.Function) -> int:
    """Nodes of the expression tree of ``f``'s (scalar) output, shared subexpressions unfolded."""
    size: dict[int, int] = {}
    for i in range(f.n_instructions()):
        op, ins = f.instruction_id(i), f.instruction_input(i)
        if op in (ca.OP_INPUT, ca.OP_CONST):
            size[f.instruction_output(i)[0]] = 1
        elif op == ca.OP_OUTPUT:
            return size[ins[0]]
        else:
            size[f.instruction_output(i)[0]] = 1 + sum(size[j] for j in ins)
    raise ValueError("function without output")


_BINARY = {
    "OP_ADD": "({a}+{b})",
    "OP_SUB": "({a}-{b})",
    "OP_MUL": "({a}*{b})",
    "OP_DIV": "({a}/{b})",
    "OP_POW": "({a}^{b})",
    "OP_CONSTPOW": "({a}^{b})",
    "OP_FMIN": "min({a},{b})",
    "OP_FMAX": "max({a},{b})",
    "OP_LT": "(1-step({a}-{b}))",
    "OP_LE": "step({b}-{a})",
    "OP_AND": "({a}*{b})",
    "OP_OR": "max({a},{b})",
    "OP_IF_ELSE_ZERO": "({a}*{b})",
}
_UNARY = {
    "OP_ASSIGN": "{a}",
    "OP_NEG": "(-{a})",
    "OP_SQRT": "sqrt({a})",
    "OP_SQ": "({a}^2)",
    "OP_TWICE": "(2*{a})",
    "OP_SIN": "sin({a})",
    "OP_COS": "cos({a})",
    "OP_TAN": "tan({a})",
    "OP_ASIN": "asin({a})",
    "OP_ACOS": "acos({a})",
    "OP_ATAN": "atan({a})",
    "OP_EXP": "exp({a})",
    "OP_LOG": "log({a})",
    "OP_FABS": "abs({a})",
    "OP_NOT": "(1-{a})",
    "OP_INV": "(1/{a})",
}


def casadi_to_lepton(f: ca.Function, variables: list[str], prefix: str) -> tuple[str, list[str]]:
    """The output of ``f`` (one vector input whose element i is ``variables[i]``) as a Lepton
    name and its definitions (``name = expression``; intermediate names start with
    ``prefix``). Raises ValueError on an operation Lepton lacks."""
    binary = {getattr(ca, k): v for k, v in _BINARY.items()}
    unary = {getattr(ca, k): v for k, v in _UNARY.items()}
    defs: list[str] = []
    out = None

    def w(i: int) -> str:
        return f"{prefix}{i}"

    for i in range(f.n_instructions()):
        op, ins = f.instruction_id(i), f.instruction_input(i)
        if op == ca.OP_OUTPUT:
            out = w(ins[0])
            continue
        if op == ca.OP_INPUT:
            e = variables[ins[1]]
        elif op == ca.OP_CONST:
            e = _num(f.instruction_constant(i))
        elif op in binary:
            e = binary[op].format(a=w(ins[0]), b=w(ins[1]))
        elif op in unary:
            e = unary[op].format(a=w(ins[0]))
        else:
            raise ValueError(f"CasADi operation {op} has no Lepton form")
        defs.append(f"{w(f.instruction_output(i)[0])} = {e}")
    assert out is not None
    return out, defs


#: Angles [rad] at which :func:`trig_poly` identifies a polynomial.
TRIG_SAMPLES = np.linspace(-math.pi, math.pi, 17, endpoint=False)


def trig_poly(y: np.ndarray, degree: int) -> np.ndarray:
    """Coefficients of the values ``y`` at :data:`TRIG_SAMPLES` in the basis 1, cos q, sin q
    and, for ``degree`` 2, cos 2q, sin 2q: exact (to rounding) when they are such a
    polynomial (a point's coordinate, or a product of two, under one rotation). Raises
    ValueError when they are not."""
    basis = _trig_basis(TRIG_SAMPLES, degree)
    c, *_ = np.linalg.lstsq(basis, y, rcond=None)
    if np.abs(basis @ c - y).max() > 1e-12 * max(1.0, np.abs(y).max()):
        raise ValueError("not a trigonometric polynomial of that degree")
    return c


def _trig_basis(q: np.ndarray, degree: int) -> np.ndarray:
    cols = [np.ones_like(q), np.cos(q), np.sin(q)]
    if degree == 2:
        cols += [np.cos(2 * q), np.sin(2 * q)]
    return np.column_stack(cols)


def _trig_text(c: np.ndarray, names: tuple[str, ...]) -> str:
    terms = [_num(c[0])] + [f"{_num(v)}*{n}" for v, n in zip(c[1:], names, strict=False) if v != 0]
    return "(" + "+".join(terms) + ")"


def cylinder_expression(
    thumb: ThumbModel, t: Tendon, names: tuple[str, str, str, str], radius: float, prefix: str
) -> tuple[str, list[str]] | None:
    """The length of ``t`` from its point ``names[0]`` to ``names[1]`` held on one side of a
    cylinder of ``radius`` [m] whose axis runs from its point ``names[2]`` to ``names[3]``
    (:func:`fivelink.blocks.length_w`) as a Lepton name and definitions, when the four points
    sit on at most two bodies one hinge apart (else None: see the module doc)."""
    from ..model import axis_rotation

    pts = [t.point(n) for n in names]
    bodies = sorted({p.body for p in pts}, key=thumb.body_index)
    if len(bodies) > 2:
        return None
    cyl = pts[2].body
    if pts[3].body != cyl:
        return None
    hinge = None
    if len(bodies) == 2:
        lo, hi = (thumb.body_index(x) for x in bodies)
        if hi - lo != 1:
            return None
        hinge = _chain(thumb)[lo]
    chain_sign = 1.0 if hinge is None or thumb.body_index(cyl) == thumb.body_index(hinge.parent) else -1.0

    def place(p, q: np.ndarray) -> np.ndarray:
        """(n, 3) offsets of point p in the cylinder body's frame at hinge angles q."""
        x = np.asarray(p.position, float)
        if hinge is None or p.body == cyl:
            return np.tile(x, (len(q), 1))
        c = np.asarray(hinge.point, float)
        return np.array([c + axis_rotation(hinge.direction, chain_sign * a) @ (x - c) for a in q])

    c0, c1 = (np.asarray(p.position, float) for p in pts[2:])
    u = (c1 - c0) / np.linalg.norm(c1 - c0)
    r = float(radius)

    def parts(q):
        a, bb = place(pts[0], q) - c0, place(pts[1], q) - c0
        za, zb = a @ u, bb @ u
        an, bn = a - np.outer(za, u), bb - np.outer(zb, u)
        return {
            "X": (an * bn).sum(axis=1),
            "Y": np.cross(an, bn) @ u,
            "DA2": (an * an).sum(axis=1),
            "DB2": (bn * bn).sum(axis=1),
            "DZ": zb - za,
            "S2": ((bb - a) ** 2).sum(axis=1),
        }

    var = hinge.name if hinge is not None else None
    p = prefix
    trig = (f"{p}c1", f"{p}s1", f"{p}c2", f"{p}s2")
    defs = []  # in dependency order (see length_expression)
    if var is not None:
        defs += [
            f"{p}c1 = cos({var})",
            f"{p}s1 = sin({var})",
            f"{p}c2 = cos(2*{var})",
            f"{p}s2 = sin(2*{var})",
        ]
    samples = parts(TRIG_SAMPLES)
    for key in ("X", "Y", "DA2", "DB2", "DZ", "S2"):
        if var is None:
            text = _num(samples[key][0])
        else:
            text = _trig_text(trig_poly(samples[key], 2), trig)
        defs.append(f"{p}{key} = {text}")
    rr = _num(r)
    defs += [
        f"{p}ta = sqrt(max({p}DA2-{rr}^2,0))",
        f"{p}tb = sqrt(max({p}DB2-{rr}^2,0))",
        f"{p}ph = {_num(math.pi)}-2*atan({p}Y/max(sqrt({p}X^2+{p}Y^2)-{p}X,1e-300))",
        f"{p}th = {p}ph-atan({p}ta/{rr})-atan({p}tb/{rr})",
        f"{p}pl = {p}ta+{p}tb+{rr}*{p}th",
        f"{p}wr = sqrt({p}pl^2+{p}DZ^2)",
        f"{p}on = step({p}th)",
        f"{p}L = {p}on*{p}wr+(1-{p}on)*sqrt(max({p}S2,0))",
    ]
    return f"{p}L", defs


def polynomial_text(coordinates: tuple[int, ...], order: int, coefficients: np.ndarray) -> str:
    """A :class:`~fivelink.export.polyfit.PolyFit` polynomial as a Lepton expression of the
    coordinates' names."""
    from .polyfit import exponents

    terms = []
    for e, c in zip(exponents(len(coordinates), order), coefficients, strict=True):
        if c == 0:
            continue
        factors = [_num(c)]
        for j, n in zip(coordinates, e, strict=True):
            if n == 1:
                factors.append(JOINT_NAMES[j])
            elif n > 1:
                factors.append(f"{JOINT_NAMES[j]}^{n}")
        terms.append("*".join(factors))
    return "(" + ("+".join(terms) or "0") + ")"


class Forms:
    """The Lepton forms of a thumb model's blocks
    (:class:`fivelink.blocks.LeptonForms`), for the block kinds to choose from."""

    def __init__(self, thumb: ThumbModel):
        self.thumb = thumb

    def closed_form(self, t: Tendon, k: int, prefix: str) -> tuple[str, list[str]] | None:
        """Block ``k``'s own length function written out (:func:`casadi_to_lepton`), or None
        when its tree exceeds :data:`MAX_TREE`."""
        q = ca.SX.sym("q", 5)
        f = ca.Function(
            "L", [q], [block_length_sx(self.thumb, t, k, q)], {"live_variables": False}
        )
        if tree_size(f) > MAX_TREE:
            return None
        return casadi_to_lepton(f, list(JOINT_NAMES), prefix)

    def cylinder(
        self, t: Tendon, names: tuple[str, str, str, str], radius: float, prefix: str
    ) -> tuple[str, list[str]] | None:
        """:func:`cylinder_expression`."""
        return cylinder_expression(self.thumb, t, names, radius, prefix)


def exact_block(thumb: ThumbModel, t: Tendon, k: int, prefix: str) -> tuple[str, list[str]] | None:
    """Block ``k`` as an exact Lepton expression (name, definitions): its kind's form
    (:attr:`fivelink.blocks.BlockKind.lepton`), or None when it has none small enough (the
    kind has no form; a W across more than one hinge; an A or E block whose tree exceeds
    :data:`MAX_TREE`)."""
    form = BLOCK_KINDS[t.blocks[k].kind].lepton
    return None if form is None else form(t, k, Forms(thumb), prefix)


def length_expression(
    thumb: ThumbModel, t: Tendon, fits: dict
) -> tuple[str, tuple[int, ...], dict[int, str]]:
    """The length [m] of ``t`` as one Lepton expression (the sum of its blocks, definitions
    after it), the coordinates (indices) it names, and per block how it is written
    (``exact`` or ``polynomial``). ``fits``: block index -> PolyFit, for the blocks with no
    exact form (:func:`exact_block` None)."""
    terms: list[str] = []
    defs: list[str] = []
    how: dict[int, str] = {}
    for k, _b in enumerate(t.blocks):
        ex = exact_block(thumb, t, k, f"b{k}w")
        if ex is not None:
            name, d = ex
            terms.append(name)
            defs += d
            how[k] = "exact"
        else:
            f = fits[k]
            terms.append(polynomial_text(f.coordinates, f.order, f.coefficients))
            how[k] = "polynomial"
    text = "+".join(terms)
    used = tuple(j for j, n in enumerate(JOINT_NAMES) if _names(text + ";" + ";".join(defs), n))
    return "; ".join([text, *defs[::-1]]), used, how


def _names(text: str, name: str) -> bool:
    import re

    return re.search(rf"(?<![A-Za-z0-9_]){name}(?![A-Za-z0-9_])", text) is not None
