"""The planar leg model: thigh, shank and foot, derived by SymPy and reduced like a table.

Stages 2 and 3 for the leg (``docs/leg_model.md``): :func:`derive_leg`
writes the chain with :mod:`sympy.physics.mechanics` and forms Kane's
equations, ``M(q) q̈ = τ + f(q, q̇, base, load)``; :func:`reduce_leg` turns
them into two straight-line blocks with ``sympy.cse(order='canonical')``,
the same for every target:

- ``inverse``: ``τ = M q̈ − f``, three outputs;
- ``forward``: the six entries of the symmetric ``M`` (upper triangle, row
  by row) and ``r = τ + f``; the templates solve ``M q̈ = r`` by a
  straight-line LDLᵀ (``M`` is symmetric positive definite), which costs
  fewer operations than printing the symbolic inverse (measured:
  :func:`operation_counts`).

Conventions (fixed; ``pspb_codegen.dynamics.leg`` and the tests code
against them).  Lab frame x forward, y up, seen from the subject's right,
counter-clockwise positive.  ``q = (hip, knee, ankle)`` in rad: hip flexion,
knee flexion, ankle dorsiflexion positive.  The hip joint centre moves with
lab acceleration ``(ax, ay)``; the pelvis has angle ``φ`` (0 upright), rate
and acceleration.  Absolute segment angles from the downward vertical:
``θ1 = φ + q_hip``, ``θ2 = θ1 − q_knee``, ``θ3 = θ2 + q_ankle``.  The load is
a force ``(fx, fy)`` at the point ``(px, py)`` relative to the hip in lab
axes, plus a free moment ``mz``, all acting on the foot.  ``τ`` are the
generalised forces of ``q`` (the moment the proximal segment exerts on the
distal one, in the sign of the coordinate), so power is ``τ·q̇``.

Nothing here renders: :func:`pspb_codegen.compiler.render.render_leg` prints
a :class:`ReducedLeg` with a target's printer and templates.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

#: The kernels' parameter vector, in this order (SI units).
PARAMETERS = ("thigh_mass", "shank_mass", "foot_mass", "thigh_length", "shank_length",
              "thigh_com", "shank_com", "foot_com_forward", "foot_com_up",
              "thigh_inertia", "shank_inertia", "foot_inertia", "gravity")
#: A row of the base motion: hip acceleration (m/s²), pelvis angle, rate, acceleration.
BASE_FIELDS = ("ax", "ay", "pelvis_angle", "pelvis_rate", "pelvis_acceleration")
#: A row of the foot load: force (N), its point relative to the hip (m), free moment (N·m).
LOAD_FIELDS = ("fx", "fy", "px", "py", "mz")
JOINTS = ("hip", "knee", "ankle")
#: Short symbol names of the parameters, as the generated code spells them.
_PARAMETER_SYMBOLS = ("m1", "m2", "m3", "l1", "l2", "c1", "c2", "cf", "cu", "I1", "I2", "I3", "g")


@dataclass(frozen=True)
class LegSymbols:
    """The plain SymPy symbols the equations are written in, one group per kernel argument.

    Attributes
    ----------
    parameters, q, qd, qdd, tau, base, load : tuple of sympy.Symbol
        In the order of :data:`PARAMETERS`, :data:`JOINTS` (three each),
        :data:`BASE_FIELDS` and :data:`LOAD_FIELDS`.
    """

    parameters: tuple[sp.Symbol, ...]
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]
    tau: tuple[sp.Symbol, ...]
    base: tuple[sp.Symbol, ...]
    load: tuple[sp.Symbol, ...]


def leg_symbols() -> LegSymbols:
    """The symbols of :class:`LegSymbols` (the same objects every call: SymPy interns them)."""
    return LegSymbols(
        parameters=sp.symbols(_PARAMETER_SYMBOLS, real=True),
        q=sp.symbols("q_hip q_knee q_ankle", real=True),
        qd=sp.symbols("qd_hip qd_knee qd_ankle", real=True),
        qdd=sp.symbols("qdd_hip qdd_knee qdd_ankle", real=True),
        tau=sp.symbols("tau_hip tau_knee tau_ankle", real=True),
        base=sp.symbols("ax ay phi phid phidd", real=True),
        load=sp.symbols("fx fy px py mz", real=True),
    )


@dataclass(frozen=True)
class LegEquations:
    """Kane's equations of the leg, ``M(q) q̈ = τ + f``, in plain symbols.

    Attributes
    ----------
    symbols : LegSymbols
    mass_matrix : tuple of tuple of sympy.Expr
        ``M`` (3×3, symmetric), a function of ``q``, the pelvis angle and
        the parameters.
    forcing : tuple of sympy.Expr
        ``f``: velocity, gravity, base-motion and load terms, without ``τ``.
    """

    symbols: LegSymbols
    mass_matrix: tuple[tuple[sp.Expr, ...], ...]
    forcing: tuple[sp.Expr, ...]

    def inverse_dynamics(self) -> tuple[sp.Expr, ...]:
        """``τ = M q̈ − f``."""
        qdd = self.symbols.qdd
        return tuple(sum((m * a for m, a in zip(row, qdd, strict=True)), sp.S.Zero) - f
                     for row, f in zip(self.mass_matrix, self.forcing, strict=True))

    def forward_terms(self) -> tuple[sp.Expr, ...]:
        """The upper triangle of ``M`` row by row, then ``r = τ + f``: nine expressions."""
        upper = tuple(self.mass_matrix[i][j] for i in range(3) for j in range(i, 3))
        return upper + tuple(t + f for t, f in zip(self.symbols.tau, self.forcing, strict=True))


def derive_leg() -> LegEquations:
    """Kane's equations of the thigh–shank–foot chain (:mod:`sympy.physics.mechanics`).

    The chain hangs from the hip point ``H``, whose lab velocity is a pair of
    specified functions of time (only their derivatives, the accelerations,
    survive); the pelvis angle is a specified function too.  The load acts
    at the foot-fixed point that coincides with ``H + p`` at this instant,
    which is all a generalised force needs.
    """
    from sympy.physics import mechanics as me  # its import is most of the derivation's time

    s = leg_symbols()
    m1, m2, m3, l1, l2, c1, c2, cf, cu, inertia1, inertia2, inertia3, g = s.parameters
    fx, fy, px, py, mz = s.load
    q = me.dynamicsymbols("leg_q0:3")
    u = me.dynamicsymbols("leg_u0:3")
    phi, vx, vy = me.dynamicsymbols("leg_phi leg_vx leg_vy")
    t = me.dynamicsymbols._t

    lab = me.ReferenceFrame("N")
    # Each segment frame is the lab rotated by the segment's absolute angle:
    # its -y axis runs down the segment (from the downward vertical, CCW).
    rates = (u[0], u[0] - u[1], u[0] - u[1] + u[2])
    angles = (q[0], q[0] - q[1], q[0] - q[1] + q[2])
    frames = []
    for name, angle, rate in zip(("A", "B", "C"), angles, rates, strict=True):
        frame = lab.orientnew(name, "Axis", (phi + angle, lab.z))
        frame.set_ang_vel(lab, (phi.diff(t) + rate) * lab.z)
        frames.append(frame)
    thigh, shank, foot = frames

    origin = me.Point("O")
    hip = origin.locatenew("H", 0 * lab.x)
    hip.set_vel(lab, vx * lab.x + vy * lab.y)
    knee = _fixed_point("K", hip, -l1 * thigh.y, lab, thigh)
    ankle = _fixed_point("E", knee, -l2 * shank.y, lab, shank)
    centres = (_fixed_point("G1", hip, -c1 * thigh.y, lab, thigh),
               _fixed_point("G2", knee, -c2 * shank.y, lab, shank),
               _fixed_point("G3", ankle, cf * foot.x + cu * foot.y, lab, foot))
    offset = (px * lab.x + py * lab.y) - ankle.pos_from(hip)
    pressure = _fixed_point("P", ankle, offset.express(foot), lab, foot)

    bodies = [me.RigidBody(name, centre, frame, mass, (me.inertia(frame, 0, 0, izz), centre))
              for name, centre, frame, mass, izz in zip(
                  ("thigh", "shank", "foot"), centres, frames, (m1, m2, m3),
                  (inertia1, inertia2, inertia3), strict=True)]
    loads = [(centre, -mass * g * lab.y) for centre, mass in zip(centres, (m1, m2, m3),
                                                                 strict=True)]
    loads += [(pressure, fx * lab.x + fy * lab.y), (foot, mz * lab.z)]
    kane = me.KanesMethod(lab, q_ind=q, u_ind=u,
                          kd_eqs=[qi.diff(t) - ui for qi, ui in zip(q, u, strict=True)])
    kane.kanes_equations(bodies, loads)

    ax, ay, phi_s, phid, phidd = s.base
    # xreplace, not subs: whole nodes swapped, no re-simplification (10x faster).
    # Second derivatives before first ones, then the functions themselves.
    derivatives = {vx.diff(t): ax, vy.diff(t): ay, phi.diff(t, 2): phidd, phi.diff(t): phid}
    derivatives |= {qi.diff(t): v for qi, v in zip(q, s.qd, strict=True)}
    functions = {**dict(zip(u, s.qd, strict=True)), **dict(zip(q, s.q, strict=True)),
                 phi: phi_s}

    def plain(expr: sp.Expr) -> sp.Expr:
        return expr.xreplace(derivatives).xreplace(functions)

    mass = kane.mass_matrix
    forcing = kane.forcing
    return LegEquations(
        symbols=s,
        mass_matrix=tuple(tuple(plain(mass[i, j]) for j in range(3)) for i in range(3)),
        forcing=tuple(plain(forcing[i]) for i in range(3)),
    )


def _fixed_point(name, parent, offset, lab, frame):
    """A point fixed in ``frame`` at ``offset`` from ``parent``, its lab velocity set."""
    point = parent.locatenew(name, offset)
    point.v2pt_theory(parent, lab, frame)
    return point


@dataclass(frozen=True)
class LegBlock:
    """Straight-line code of one kernel body, for every target.

    Attributes
    ----------
    name : str
        ``"inverse"`` or ``"forward"``.
    arguments : tuple of (str, tuple of sympy.Symbol)
        The kernel's array arguments and the symbols each one's entries bind.
    subexpressions : tuple of (sympy.Symbol, sympy.Expr)
        ``x0 = ...`` in order of dependence.
    outputs : tuple of sympy.Expr
        The block's results (three torques; or ``M``'s upper triangle and ``r``).
    """

    name: str
    arguments: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    subexpressions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class ReducedLeg:
    """The leg model's IR as the renderer consumes it: its two blocks.

    Attributes
    ----------
    equations : LegEquations
    inverse, forward : LegBlock
    """

    equations: LegEquations
    inverse: LegBlock
    forward: LegBlock


def _block(name: str, arguments: tuple[tuple[str, tuple[sp.Symbol, ...]], ...],
           outputs: tuple[sp.Expr, ...]) -> LegBlock:
    used = set().union(*(e.free_symbols for e in outputs))
    taken = {str(x) for _, group in arguments for x in group}
    # CSE names that cannot meet an argument's (x0, x1, ... are not among them).
    names = (sp.Symbol(f"x{i}") for i in range(10**6) if f"x{i}" not in taken)
    replacements, reduced = sp.cse(list(outputs), symbols=names, order="canonical")
    unknown = used - {x for _, group in arguments for x in group}
    if unknown:  # the derivation read something no argument binds
        raise AssertionError(f"leg block {name}: unbound symbols {sorted(map(str, unknown))}")
    return LegBlock(name, arguments, tuple(replacements), tuple(reduced))


def reduce_leg(equations: LegEquations) -> ReducedLeg:
    """The two straight-line blocks of the kernels (``sympy.cse``, canonical order)."""
    s = equations.symbols
    inverse = _block("inverse", (("params", s.parameters), ("q", s.q), ("qd", s.qd),
                                 ("qdd", s.qdd), ("base", s.base), ("load", s.load)),
                     equations.inverse_dynamics())
    forward = _block("forward", (("params", s.parameters), ("q", s.q), ("qd", s.qd),
                                 ("tau", s.tau), ("base", s.base), ("load", s.load)),
                     equations.forward_terms())
    return ReducedLeg(equations, inverse, forward)


def operation_counts(reduced: ReducedLeg) -> dict[str, int]:
    """SymPy's operation counts of the two blocks (and of a symbolic inverse, for comparison).

    ``forward`` counts ``M``, ``r`` and the LDLᵀ solve of the templates
    (27 operations: 3 reciprocals are 3 divisions, the rest products and
    sums); ``forward_symbolic_inverse`` the same outputs through
    ``M.inv()`` (adjugate over determinant), which is what the LDLᵀ is
    chosen against.
    """
    def ops(block: LegBlock) -> int:
        return int(sum(sp.count_ops(e) for _, e in block.subexpressions)
                   + sum(sp.count_ops(e) for e in block.outputs))

    m = sp.Matrix(3, 3, sp.symbols("M0:9"))
    m = (m + m.T) / 2
    adjugate_solve = m.adjugate() * sp.Matrix(sp.symbols("r0:3")) / m.det()
    return {"inverse": ops(reduced.inverse), "forward": ops(reduced.forward) + LDL_OPERATIONS,
            "forward_symbolic_inverse": ops(reduced.forward) + int(sp.count_ops(adjugate_solve))}


#: Operations of the templates' 3×3 LDLᵀ solve (pivots, multipliers, two sweeps).
LDL_OPERATIONS = 27
