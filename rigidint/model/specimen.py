"""The loaded specimen: notch cut, pruning of particles that carry nothing, supports, stiffness.

docs/model.md: bottom particles (influence circle crosses y = 0) have u_y = 0, top particles
(crossing y = H) have u_y = w, u_x = 0 at the anchor (the leftmost kept bottom particle);
rotations free.
That is ``boundary = "particles"``, the paper's first way. With ``boundary = "interfaces"`` (the
paper's second way, boundary.py) the displacements of an edge region are prescribed at the centers
of boundary interfaces on the edge instead, which are point particles appended after the discs.
``bonded_layer`` makes the interfaces near a loaded or supported region unbreakable (R_v = inf).

Stiffness: ``stiffness = "gap"`` is the paper's k_n = E A t / h, k_t = G A t / h over the mortar
gap h; ``stiffness = "length"`` uses the center distance l = a_i + a_j instead, k_n = E A t / l,
k_t = (G / E) k_n (for a boundary interface l = a_i, the distance of the disc's center from the
edge: docs/power.md derives why that keeps the patch test exact).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import RigidintError
from .boundary import EDGES, FACES, boundary_interfaces, edge_distance, with_boundary
from .cracks import crack_cut
from .network import Network
from .packing import Packing


@dataclass(frozen=True)
class Material:
    E: float = 2.84e6  # psi, Young's modulus of the interface mortar
    G: float = 1.42e6  # psi, shear modulus of the interface mortar
    ft: float = 355.0  # psi, tensile strength of the interface mortar

    def __post_init__(self) -> None:
        for name in ("E", "G", "ft"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise RigidintError(f"material.{name}: must be a positive number, got {v}")


@dataclass(frozen=True)
class Notch:
    """A straight notch from an edge: "left" (docs/model.md: from (0, y) to (depth, y)) or "bottom"
    (from (x, 0) to (x, depth), e.g. a notched beam)."""

    depth: float = 0.0  # in, from the edge; 0 = no notch
    y: float | None = None  # in, left-edge notch level; None = height / 2
    edge: str = "left"
    x: float | None = None  # in, bottom-edge notch position; None = width / 2

    def level(self, height: float) -> float:
        return height / 2 if self.y is None else self.y

    def position(self, width: float) -> float:
        return width / 2 if self.x is None else self.x

    def segment(self, width: float, height: float) -> np.ndarray:
        """(2, 2): the notch's two ends."""
        if self.edge == "bottom":
            xn = self.position(width)
            return np.array([[xn, 0.0], [xn, self.depth]])
        yn = self.level(height)
        return np.array([[0.0, yn], [self.depth, yn]])


#: what a support does to one DOF component
FREE, FIXED, LOAD, NEG_LOAD = "free", "fixed", "load", "-load"
#: where the displacements are prescribed (paper, before the algorithm): at the centers of the
#: particles whose influence circle crosses the edge, or at boundary interface centers on it
BOUNDARIES = ("particles", "interfaces")
#: the length that an interface's stiffness divides by: the mortar gap h (the paper's) or the
#: center distance l = a_i + a_j
STIFFNESSES = ("gap", "length")


@dataclass(frozen=True)
class Support:
    """Boundary condition on a region: an edge (particles whose influence circle crosses it) or a
    box [x0, y0, x1, y1] (particles whose centers lie inside; in 3D through the depth, and the
    faces "front", "back" too). Each component u_x, u_y, omega (3D: u_z too, and ``rotation``
    for all three rotations) is free, fixed (0), or prescribed to +w ("load") or -w ("-load");
    P is the sum of the reactions on the loaded components, each times its sign. ``anchor``
    fixes u_x (3D: u_x and u_z) of the region's leftmost kept particle (removes the rigid-body
    mode)."""

    region: str | tuple[float, float, float, float] = "bottom"
    ux: str = FREE
    uy: str = FREE
    rotation: str = FREE
    anchor: bool = False
    uz: str = FREE  # 3D: u_z (``rotation`` then holds all three rotations)

    @property
    def acts(self) -> bool:
        """Whether the support prescribes anything (a loaded or supported region)."""
        return self.anchor or any(c != FREE for c in (self.ux, self.uy, self.rotation))

    def components(self, dim: int) -> tuple[str, ...]:
        """What the support does to each DOF of a particle: (u_x, u_y, omega) in 2D,
        (u_x, u_y, u_z, w_x, w_y, w_z) in 3D."""
        if dim == 3:
            return (self.ux, self.uy, self.uz, self.rotation, self.rotation, self.rotation)
        return (self.ux, self.uy, self.rotation)

    def distance(
        self, points: np.ndarray, width: float, height: float, depth: float = 0.0
    ) -> np.ndarray:
        """(n,) in: distance of ``points`` (n, 2) from the region (its edge line, or its box;
        0 inside the box); in 3D of points (n, 3) from a face's plane (a box spans the depth)."""
        if isinstance(self.region, str):
            return np.abs(edge_distance(points, self.region, width, height, depth))
        x0, y0, x1, y1 = self.region
        dx = np.maximum(np.maximum(x0 - points[:, 0], points[:, 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - points[:, 1], points[:, 1] - y1), 0.0)
        return np.hypot(dx, dy)

    def members(self, packing: Packing, R: np.ndarray) -> np.ndarray:
        x, y = packing.x[:, 0], packing.x[:, 1]
        reg = self.region
        if reg == "bottom":
            return y - R < 0
        if reg == "top":
            return y + R > packing.height
        if reg == "left":
            return x - R < 0
        if reg == "right":
            return x + R > packing.width
        if reg == "front":
            return packing.x[:, 2] - R < 0
        if reg == "back":
            return packing.x[:, 2] + R > packing.depth
        assert not isinstance(reg, str)
        x0, y0, x1, y1 = reg
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


#: docs/model.md's tension specimen: bottom u_y = 0 (anchor u_x = 0), top u_y = w
TENSION = (Support("bottom", uy=FIXED, anchor=True), Support("top", uy=LOAD))


@dataclass(frozen=True)
class Specimen:
    """Everything the engine needs, over the interfaces that exist (after notch and pruning).

    Interface ids 0..m-1 index the arrays below (lexicographic (i, j) order over existing ones);
    ``network_id`` maps them back to the Network. Particle ids stay those of the Packing; with
    ``boundary = "interfaces"`` ``packing`` and ``network`` are the input ones with the boundary
    interfaces' center points (radius 0, ids from ``n_discs`` on) and those interfaces added.
    """

    packing: Packing
    network: Network
    material: Material
    notch: Notch
    thickness: float  # in
    cut: np.ndarray  # (M_network,) bool: interface removed by the notch
    kept: np.ndarray  # (N,) bool: particle carries load (after pruning and connectivity)
    network_id: np.ndarray  # (m,) int64: existing interface -> Network row
    kn: np.ndarray  # (m,) float64, lbf/in: normal stiffness E*A*t/h (or /l: ``stiffness``)
    kt: np.ndarray  # (m,) float64, lbf/in: tangential stiffness G*A*t/h (or /l)
    strength: np.ndarray  # (m,) float64, lbf: tensile strength R_v = A*t*ft
    bottom: np.ndarray  # (nb,) int64: kept supported particles (tension: the bottom, u_y = 0)
    top: np.ndarray  # (nt,) int64: kept loaded particles (tension: the top, u_y = w)
    anchor: int  # kept particle with u_x = 0
    fixed_dofs: np.ndarray  # (nf,) int64: DOFs 3p + c held at 0 (the anchor's u_x included)
    loaded_dofs: np.ndarray  # (nl,) int64: DOFs prescribed to load_sign * w
    load_sign: np.ndarray  # (nl,) float64: +1 or -1
    supports: tuple[Support, ...] = TENSION
    boundary: str = "particles"  # where the displacements are prescribed (BOUNDARIES)
    #: discs are particles 0..n_discs-1; n_discs..N-1 are the centers of boundary interfaces
    #: (point particles of radius 0, boundary.py); -1: all particles are discs
    n_discs: int = -1
    stiffness: str = "gap"  # the length k divides by (STIFFNESSES)

    @property
    def dim(self) -> int:
        """2 or 3."""
        return self.packing.dim

    @property
    def dof(self) -> int:
        """DOFs per particle: 3 in 2D (u_x, u_y, omega), 6 in 3D (u, w)."""
        return 3 if self.packing.dim == 2 else 6

    def free_mask(self, active: np.ndarray, anchors: np.ndarray) -> np.ndarray:
        """(dof N,) bool: DOFs solved for, given the active particles and extra anchors (u_x
        held; in 3D u_x and u_z)."""
        d = self.dof
        free = np.repeat(active, d)
        free[self.fixed_dofs] = False
        free[self.loaded_dofs] = False
        ps = np.flatnonzero(anchors)
        free[d * ps] = False
        if d == 6:
            free[d * ps + 2] = False
        return free

    def unit_displacement(self) -> np.ndarray:
        """(dof N,) prescribed displacements for w = 1 (zero elsewhere)."""
        u0 = np.zeros(self.dof * self.packing.n)
        u0[self.loaded_dofs] = self.load_sign
        return u0

    # per-interface geometry of existing interfaces (views into the network)
    @cached_property
    def i(self) -> np.ndarray:
        """(m,) int64: first particle of each existing interface."""
        return self.network.i[self.network_id]

    @cached_property
    def j(self) -> np.ndarray:
        """(m,) int64: second particle of each existing interface."""
        return self.network.j[self.network_id]

    @property
    def m(self) -> int:
        return len(self.network_id)

    @property
    def n_generated(self) -> int:
        """Discs generated (boundary-interface points not counted)."""
        return self.packing.n if self.n_discs < 0 else self.n_discs

    @property
    def n_kept(self) -> int:
        """Discs that carry load."""
        return int(self.kept[: self.n_generated].sum())

    @cached_property
    def is_point(self) -> np.ndarray:
        """(N,) bool: particles that are boundary-interface centers, not discs."""
        return np.arange(self.packing.n) >= self.n_generated

    @cached_property
    def is_boundary(self) -> np.ndarray:
        """(m,) bool: boundary interfaces (a disc against a point on a loaded/supported edge)."""
        return self.is_point[self.j]

    @property
    def bonded(self) -> np.ndarray:
        """(m,) bool: interfaces that never crack (``bonded_layer``: infinite strength)."""
        return ~np.isfinite(self.strength)


def notch_cut(packing: Packing, network: Network, notch: Notch) -> np.ndarray:
    """(M,) bool: interfaces whose center-to-center segment crosses the notch segment."""
    if notch.depth <= 0:
        return np.zeros(network.m, bool)
    xi, xj = packing.x[network.i], packing.x[network.j]
    if notch.edge == "bottom":
        xn = notch.position(packing.width)
        si, sj = xi[:, 0] - xn, xj[:, 0] - xn
        crosses = si * sj < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            yc = xi[:, 1] + (xn - xi[:, 0]) / (xj[:, 0] - xi[:, 0]) * (xj[:, 1] - xi[:, 1])
        return crosses & (yc >= 0) & (yc <= notch.depth)
    yn = notch.level(packing.height)
    si, sj = xi[:, 1] - yn, xj[:, 1] - yn
    crosses = si * sj < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = xi[:, 0] + (yn - xi[:, 1]) / (xj[:, 1] - xi[:, 1]) * (xj[:, 0] - xi[:, 0])
    return crosses & (xc >= 0) & (xc <= notch.depth)


def build_specimen(
    packing: Packing,
    network: Network,
    material: Material,
    notch: Notch,
    thickness: float = 1.0,
    supports: tuple[Support, ...] = TENSION,
    boundary: str = "particles",
    boundary_strength: float = 1.0,
    bonded_layer: float = 0.0,
    cracks: tuple[tuple[tuple[float, float], ...], ...] = (),
    stiffness: str = "gap",
) -> Specimen:
    """The specimen over ``packing`` and ``network``; see the module docstring and boundary.py.

    boundary: "particles" (docs/model.md) or "interfaces" (edge regions get boundary interfaces, the
    displacement prescribed at their centers; box regions still prescribe the particles whose
    centers lie in them). boundary_strength scales R_v of the boundary interfaces.
    bonded_layer (in): interfaces whose centers lie within this distance of a loaded or supported
    region (its edge line, or its box) never crack (their R_v is infinite).
    cracks: pre-crack polylines (cracks.py), which cut the interfaces they cross like the notch.
    stiffness: "gap" (k over the mortar gap h, the paper's) or "length" (over l = a_i + a_j).
    In 3D (docs/model3d.md) the facet area replaces A t (``thickness`` is not used), the faces
    replace the edges, and the anchor holds u_x and u_z of one support particle and the
    farthest one along x holds its u_z (the rotation about y).
    """
    H, W, D = packing.height, packing.width, packing.depth
    dim = packing.dim
    if dim == 3:
        thickness = 1.0  # the facet area is A t
    names = FACES if dim == 3 else EDGES
    if not (np.isfinite(thickness) and thickness > 0):
        raise RigidintError(f"specimen.thickness: must be > 0, got {thickness}")
    if boundary not in BOUNDARIES:
        raise RigidintError(
            f"specimen.boundary: {boundary!r} unknown (one of: {', '.join(BOUNDARIES)})"
        )
    if stiffness not in STIFFNESSES:
        raise RigidintError(
            f"interfaces.stiffness: {stiffness!r} unknown (one of: {', '.join(STIFFNESSES)})"
        )
    if not (np.isfinite(boundary_strength) and boundary_strength > 0):
        raise RigidintError(f"specimen.boundary_strength: must be > 0, got {boundary_strength}")
    if not (np.isfinite(bonded_layer) and bonded_layer >= 0):
        raise RigidintError(f"specimen.bonded_layer: must be >= 0 (0: none), got {bonded_layer}")
    across = H if notch.edge == "bottom" else W
    if not (np.isfinite(notch.depth) and 0 <= notch.depth < across):
        side = "height" if notch.edge == "bottom" else "width"
        raise RigidintError(
            f"notch.depth: must be in [0, {side} = {across:.4g}), got {notch.depth}"
        )
    if notch.edge == "bottom":
        xn = notch.position(W)
        if not (np.isfinite(xn) and 0 < xn < W):
            raise RigidintError(f"notch.x: must be inside (0, width = {W:.4g}), got {xn}")
    else:
        yn = notch.level(H)
        if not (np.isfinite(yn) and 0 < yn < H):
            raise RigidintError(f"notch.y: must be inside (0, height = {H:.4g}), got {yn}")
    n_discs = packing.n
    discs = packing
    R = network.beta * packing.r
    on_edge = boundary == "interfaces"
    if on_edge:
        for k, sup in enumerate(supports):
            if isinstance(sup.region, str) and sup.rotation != FREE:
                raise RigidintError(
                    f"supports[{k}].rotation: {sup.rotation!r} on an edge with boundary = "
                    '"interfaces": the displacement is prescribed at interface centers, '
                    'points without a rotation; use "free" or boundary = "particles"'
                )
        edges = tuple(e for e in names if any(s.region == e and s.acts for s in supports))
        bnd = boundary_interfaces(packing, network, edges)
        packing, network = with_boundary(packing, network, bnd)
    n = packing.n
    point = np.arange(n) >= n_discs
    # per particle and component: 0 free, 1 fixed, +-2 loaded (sign of w)
    dof = 3 if dim == 2 else 6
    code = np.zeros((n, dof), np.int8)
    anchor_region = np.zeros(n, bool)
    for k, sup in enumerate(supports):
        if on_edge and isinstance(sup.region, str):
            mem = np.zeros(n, bool)
            mem[n_discs:] = bnd.edge == names.index(sup.region)
        else:
            mem = np.zeros(n, bool)
            mem[:n_discs] = sup.members(discs, R)
        for c, what in enumerate(sup.components(dim)):
            if what == FREE:
                continue
            val = {FIXED: 1, LOAD: 2, NEG_LOAD: -2}[what]
            clash = mem & (code[:, c] != 0) & (code[:, c] != val)
            if clash.any():
                raise RigidintError(_clash(supports, k, int(np.argmax(clash)), c, discs, R))
            code[mem, c] = val
        if sup.anchor:
            anchor_region |= mem
    # a particle with a loaded component is loaded (the load path's end), even where other
    # components are held (a clamped grip: u_x fixed, u_y = w); supported: held, not loaded
    is_top = np.any(np.abs(code) == 2, axis=1)
    is_bottom = np.any(code == 1, axis=1) & ~is_top
    if not anchor_region.any() and not np.any(code[:, 0] != 0):
        anchor_region = is_bottom
    cut = notch_cut(packing, network, notch) | crack_cut(packing, network, cracks)
    alive = ~cut
    kept = np.ones(n, bool)
    # remove, repeatedly, every disc with fewer than 2 interfaces to other discs (a boundary
    # interface is a roller or a hinge to the edge: a disc hanging on it and on one more
    # interface is a mechanism or a two-force member, as a lone edge disc is with particles).
    # In a power diagram a corner cell may have one inner facet and one on a loaded or
    # supported edge: a hinge and a roller fix it, and pruning it would leave a hole in the
    # tiling (the patch test is exact only over the whole specimen), so there the boundary
    # interfaces count
    disc_pair = ~point[network.j] | (network.geometry == "power")
    while True:
        e = alive & disc_pair & kept[network.i] & kept[network.j]
        deg = np.bincount(network.i[e], minlength=n) + np.bincount(network.j[e], minlength=n)
        drop = kept & ~point & (deg < 2)
        if not drop.any():
            break
        kept &= ~drop
    # a point stays with its disc, unless the notch cuts their interface
    has = np.zeros(n, bool)
    b = alive & point[network.j] & kept[network.i]
    has[network.j[b]] = True
    kept &= ~point | has
    e = alive & kept[network.i] & kept[network.j]
    bottoms = np.flatnonzero(kept & (anchor_region | is_bottom))
    if not kept.any() or (is_bottom.any() and not np.any(kept & is_bottom)):
        what = "every particle" if not kept.any() else "every particle of the supports"
        raise RigidintError(
            f"interfaces.beta: pruning removed {what} (a particle needs at least 2 interfaces "
            f"to carry load; beta = {network.beta:g} gives {int((alive & disc_pair).sum())} "
            f"interfaces among {n_discs} particles): raise interfaces.beta or make the packing "
            "denser"
        )
    if not np.any(kept & is_bottom):
        raise RigidintError("specimen: no particle lies in a support region: nothing supports it")
    if np.any(kept & anchor_region):
        bottoms = np.flatnonzero(kept & anchor_region)
    xb = packing.x[bottoms, 0]
    anchor = int(bottoms[np.lexsort((bottoms, xb))[0]])
    graph = csr_matrix((np.ones(int(e.sum())), (network.i[e], network.j[e])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    kept &= label == label[anchor]
    if not np.any(kept & is_top):
        raise RigidintError(
            "specimen: no load path: no particle connected to the supports is loaded "
            "(raise interfaces.beta or make the packing denser)"
        )
    code[~kept] = 0
    code[anchor, 0] = code[anchor, 0] or 1
    if dim == 3:
        code[anchor, 2] = code[anchor, 2] or 1
        twist, comp = _twist(packing.x, bottoms[kept[bottoms]], anchor)
        code[twist, comp] = code[twist, comp] or 1
        code[kept & point, 3:] = 1  # a point's rotation acts on nothing: hold it
    else:
        code[kept & point, 2] = 1  # a point's rotation acts on nothing (a_j = 0): hold it
    flat = code.reshape(-1)
    exist = alive & kept[network.i] & kept[network.j]
    nid = np.flatnonzero(exist)
    A = network.A[nid] * thickness
    if stiffness == "length":
        h = network.a_i[nid] + network.a_j[nid]
    else:
        h = network.h[nid]
    strength = material.ft * A
    if on_edge:
        strength = np.where(point[network.j[nid]], boundary_strength * strength, strength)
    if bonded_layer > 0:
        centers = network.c[nid]
        near = np.zeros(len(nid), bool)
        for sup in supports:
            if sup.acts:
                near |= sup.distance(centers, W, H, D) < bonded_layer
        strength = np.where(near, np.inf, strength)
    return Specimen(
        packing=packing,
        network=network,
        material=material,
        notch=notch,
        thickness=float(thickness),
        cut=cut,
        kept=kept,
        network_id=nid,
        kn=material.E * A / h,
        kt=material.G * A / h,  # = (G / E) k_n
        strength=strength,
        bottom=np.flatnonzero(kept & is_bottom),
        top=np.flatnonzero(kept & is_top),
        anchor=anchor,
        fixed_dofs=np.flatnonzero(flat == 1),
        loaded_dofs=np.flatnonzero(np.abs(flat) == 2),
        load_sign=np.sign(flat[np.abs(flat) == 2]).astype(np.float64),
        supports=tuple(supports),
        boundary=boundary,
        n_discs=n_discs if on_edge else -1,
        stiffness=stiffness,
    )


def _twist(x: np.ndarray, bottoms: np.ndarray, anchor: int) -> tuple[int, int]:
    """3D: (particle, component) that holds the rotation about y left by a support that fixes
    u_y only: the support particle farthest from the anchor along x (the lowest id on a tie),
    its u_z; u_x where it lies beside the anchor along z instead."""
    dx = np.abs(x[bottoms, 0] - x[anchor, 0])
    dz = np.abs(x[bottoms, 2] - x[anchor, 2])
    k = int(np.lexsort((bottoms, -dx))[0])
    if dx[k] > 0:
        return int(bottoms[k]), 2
    k = int(np.lexsort((bottoms, -dz))[0])
    return int(bottoms[k]), 0


def _clash(
    supports: tuple[Support, ...], k: int, p: int, c: int, discs: Packing, R: np.ndarray
) -> str:
    """The message for particle p given two conditions on component c by support k: names
    interfaces.beta where the influence circles (radius beta r) alone make the regions meet."""
    comps = ("ux", "uy", "rotation") if discs.dim == 2 else ("ux", "uy", "uz") + ("rotation",) * 3
    comp = comps[c]
    if p < discs.n:
        ones = [s.members(discs, discs.r)[p] for s in supports[: k + 1]]
        if not (ones[k] and any(ones[:k])):  # with beta = 1 particle p is not in both regions
            return (
                f"interfaces.beta: {R[p] / discs.r[p]:g} is too large for this specimen: "
                f"particle {p}'s influence circle (radius beta r = {R[p]:.4g} in) reaches two "
                f"supports with different conditions on {comp}; lower interfaces.beta"
            )
    return (
        f"supports[{k}]: particle {p} gets two different conditions on {comp} (regions overlap, "
        "or the particle reaches two edges: the specimen is too small for its particles)"
    )
