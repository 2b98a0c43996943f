"""Checks that keep a wrong answer from being written: before the run and at every event.

Before the run (``check_material``, ``check_carries``): material magnitudes inside a documented
range, and an initial secant stiffness P0 = P/w that is a real load path, not roundoff through a
mechanism. At every state (engine.py): the equilibrium residual, and Clapeyron's energy identity
P w = u^T K u = sum of k v^2 over the springs (a solution with a huge mechanism component passes
the residual but not this). At every event: w finite and within the specimen's size, 0 <= P_after
<= P_peak (to 1e-8 of P0 w), the released energy >= 0. A failed check is an error naming the event.
"""

from __future__ import annotations

import numpy as np

from ..errors import RigidintError

#: documented material range (psi): E from soft gels to beyond diamond (1.5e8 psi), with room
#: for other consistent unit systems; the ratios keep the linear algebra well scaled
E_RANGE = (1e-3, 1e12)
G_OVER_E = (1e-4, 1e2)
FT_OVER_E = (1e-9, 1e-1)
#: P0 below this fraction of E * t * width / height (a homogeneous plate) is roundoff through
#: a mechanism, not a load path (real specimens, notched and sparse ones included: above 1e-3)
CARRY_TOL = 1e-7
#: tolerance of the per-event checks, relative to P0 * w (P_after in [0, P_peak]) and of the
#: energy identity, relative to P0
EVENT_TOL = 1e-8
ENERGY_TOL = 1e-8
#: the specimen has separated when its secant stiffness P/w falls below this fraction of the
#: initial one: what is left is rounding noise, not a load path; a P_after within this much of
#: zero (relative to P0 w) is written as exactly 0
SEPARATED = 1e-7


def _num(x: float) -> str:
    """x as short as it reads back exactly (1e+12, but 1.0000001e+12, not 1e+12)."""
    return next(t for p in range(6, 18) if float(t := f"{x:.{p}g}") == x or p == 17)


def _inside(x: float, lo: float, hi: float) -> bool:
    """lo <= x <= hi, the documented bounds included despite the ratio's rounding
    (1e-7 / 1e-3 = 9.999999999999999e-05)."""
    return bool(np.isfinite(x) and lo * (1 - 1e-12) <= x <= hi * (1 + 1e-12))


def check_material(E: float, G: float, ft: float) -> None:
    """Refuse material magnitudes outside the documented range (one line naming the key)."""
    lo, hi = E_RANGE
    if not (np.isfinite(E) and lo <= E <= hi):
        raise RigidintError(f"material.E: must be in [{lo:g}, {hi:g}] psi, got {_num(E)}")
    lo, hi = G_OVER_E
    if not _inside(G / E, lo, hi):
        raise RigidintError(
            f"material.G: G/E must be in [{lo:g}, {hi:g}], got G = {_num(G)} (G/E = {G / E:.3g})"
        )
    lo, hi = FT_OVER_E
    if not _inside(ft / E, lo, hi):
        raise RigidintError(
            f"material.ft: ft/E must be in [{lo:g}, {hi:g}], got ft = {_num(ft)} "
            f"(ft/E = {ft / E:.3g})"
        )


def plate_stiffness(spec) -> float:
    """lbf/in: E * t * width / height, the secant stiffness of a homogeneous plate (3D:
    E * width * depth / height, of a homogeneous prism)."""
    p = spec.packing
    across = p.depth if p.dim == 3 else spec.thickness
    return spec.material.E * across * p.width / p.height


def check_carries(P0: float, spec) -> None:
    """Refuse a specimen that carries (almost) nothing: its top moves without deforming any
    interface (a mechanism on the load path)."""
    scale = plate_stiffness(spec)
    if not (np.isfinite(P0) and P0 > CARRY_TOL * scale):
        notch = spec.notch
        across = spec.packing.height if notch.edge == "bottom" else spec.packing.width
        # the parameters that make a load path: the notch first where it cuts most of the way
        if notch.depth > 0.5 * across:
            remedy = (
                f"notch.depth = {notch.depth:g} in cuts {notch.depth / across:.0%} of the "
                "specimen: make it shallower, or raise interfaces.beta"
            )
        else:
            remedy = "raise interfaces.beta, or pack the particles denser (particles.gap)"
        raise RigidintError(
            f"specimen: carries (almost) nothing: its initial stiffness P/w is "
            f"{abs(P0) / scale:.1g} of E*t*width/height, roundoff through a mechanism (the top "
            f"moves without deforming any interface); {remedy}"
        )


def rounded(
    P_peak: float, P_after: float, released: float, w: float, P0: float
) -> tuple[float, float]:
    """(P_after, released energy after the event) as an event writes them, from the solved
    P_after and the energy released before the event: round-off below zero within the
    documented tolerance is exactly 0 (P_after within SEPARATED P0 w of zero, a separated
    specimen's noise; the released energy within EVENT_TOL P0 w^2 / 2, one event's rounding of
    w (P_peak - P_after) / 2). Anything further below zero is left to ``check_event``."""
    if -SEPARATED * abs(P0) * w <= P_after < 0:
        P_after = 0.0
    released = released + w * (P_peak - P_after) / 2
    if -EVENT_TOL * abs(P0) * w * w / 2 <= released < 0:
        released = 0.0
    return P_after, released


def check_event(
    index: int,
    w: float,
    P_peak: float,
    P_after: float,
    w_bound: float,
    P0: float,
    released: float = 0.0,
) -> None:
    """The per-event invariants; an error names the event and the check that failed. The
    tolerance is relative to P0 * w, the load of the intact specimen at that w: near separation
    P_after is roundoff of that size around zero (the engine writes it as 0, ``rounded``)."""
    where = f"solver: event {index}: "
    if not (np.isfinite(w) and 0 < w <= w_bound):
        raise RigidintError(where + f"w = {w:.3g} in is not in (0, {w_bound:.3g}]")
    if not (np.isfinite(P_peak) and P_peak > 0):
        raise RigidintError(where + f"P_peak = {P_peak:.3g} lbf is not positive")
    tol = EVENT_TOL * abs(P0) * w
    if not (np.isfinite(P_after) and -tol <= P_after <= P_peak + tol):
        raise RigidintError(
            where + f"P_after = {P_after:.6g} lbf is not in [0, P_peak = {P_peak:.6g}]: cracking "
            "cannot stiffen the specimen"
        )
    if not (np.isfinite(released) and released >= -tol * w / 2):
        raise RigidintError(
            where + f"the released energy {released:.6g} lbf in is negative: the loads after "
            "the events are above their peaks"
        )


def check_contact(
    index: int, P_peak: float, P_after: float, w: float, P0: float, cycles: str
) -> None:
    """With closure, a consistent contact set cannot stiffen the specimen either (cracking only
    lowers the energy that the unilateral contact problem minimizes): P_after above P_peak means
    the contact set of an earlier state was not the consistent one (held open by
    ``closure_cycles = "open"``), and the loads of those states are wrong."""
    if P_after <= P_peak + EVENT_TOL * abs(P0) * w:
        return
    key = "interfaces.closure_cycles" if cycles == "open" else "interfaces.closure"
    if cycles == "resolve":  # pragma: no cover - the contact loop keeps its state admissible
        cycles = "error"
    cause = (
        'contacts held open at an earlier event (closure_cycles = "open") closed again'
        if cycles == "open"
        else "the contact set closed"
    )
    raise RigidintError(
        f"{key}: event {index}: P_after = {P_after:.6g} lbf exceeds P_peak = {P_peak:.6g}: "
        f"{cause} and stiffened the specimen, so the loads before it are not exact; "
        'refine interfaces.teeth, lower interfaces.friction or use closure_cycles = "resolve"'
    )
