"""The loaded specimen: notch cut, pruning of particles that carry nothing, supports, stiffness.

MODEL.md: bottom particles (influence circle crosses y = 0) have u_y = 0, top particles (crossing
y = H) have u_y = w, u_x = 0 at the anchor (the leftmost kept bottom particle); rotations free.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import RigidintError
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
    """A straight notch from an edge: "left" (MODEL.md: from (0, y) to (depth, y)) or "bottom"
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
EDGES = ("bottom", "top", "left", "right")


@dataclass(frozen=True)
class Support:
    """Boundary condition on a region: an edge (particles whose influence circle crosses it) or a
    box [x0, y0, x1, y1] (particles whose centers lie inside). Each component u_x, u_y, omega is
    free, fixed (0), or prescribed to +w ("load") or -w ("-load"); P is the sum of the reactions
    on the loaded components, each times its sign. ``anchor`` fixes u_x of the region's leftmost
    kept particle (removes the rigid-body mode)."""

    region: str | tuple[float, float, float, float] = "bottom"
    ux: str = FREE
    uy: str = FREE
    rotation: str = FREE
    anchor: bool = False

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
        x0, y0, x1, y1 = reg  # type: ignore[misc]
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


#: MODEL.md's tension specimen: bottom u_y = 0 (anchor u_x = 0), top u_y = w
TENSION = (Support("bottom", uy=FIXED, anchor=True), Support("top", uy=LOAD))


@dataclass(frozen=True)
class Specimen:
    """Everything the engine needs, over the interfaces that exist (after notch and pruning).

    Interface ids 0..m-1 index the arrays below (lexicographic (i, j) order over existing ones);
    ``network_id`` maps them back to the Network. Particle ids stay those of the Packing.
    """

    packing: Packing
    network: Network
    material: Material
    notch: Notch
    thickness: float  # in
    cut: np.ndarray  # (M_network,) bool: interface removed by the notch
    kept: np.ndarray  # (N,) bool: particle carries load (after pruning and connectivity)
    network_id: np.ndarray  # (m,) int64: existing interface -> Network row
    kn: np.ndarray  # (m,) float64, lbf/in: normal stiffness E*A*t/h
    kt: np.ndarray  # (m,) float64, lbf/in: tangential stiffness G*A*t/h
    strength: np.ndarray  # (m,) float64, lbf: tensile strength R_v = A*t*ft
    bottom: np.ndarray  # (nb,) int64: kept supported particles (tension: the bottom, u_y = 0)
    top: np.ndarray  # (nt,) int64: kept loaded particles (tension: the top, u_y = w)
    anchor: int  # kept particle with u_x = 0
    fixed_dofs: np.ndarray  # (nf,) int64: DOFs 3p + c held at 0 (the anchor's u_x included)
    loaded_dofs: np.ndarray  # (nl,) int64: DOFs prescribed to load_sign * w
    load_sign: np.ndarray  # (nl,) float64: +1 or -1
    supports: tuple[Support, ...] = TENSION

    def free_mask(self, active: np.ndarray, anchors: np.ndarray) -> np.ndarray:
        """(3N,) bool: DOFs solved for, given the active particles and extra u_x anchors."""
        free = np.repeat(active, 3)
        free[self.fixed_dofs] = False
        free[self.loaded_dofs] = False
        free[3 * np.flatnonzero(anchors)] = False
        return free

    def unit_displacement(self) -> np.ndarray:
        """(3N,) prescribed displacements for w = 1 (zero elsewhere)."""
        u0 = np.zeros(3 * self.packing.n)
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
        return self.packing.n

    @property
    def n_kept(self) -> int:
        return int(self.kept.sum())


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
) -> Specimen:
    H, W = packing.height, packing.width
    if not (np.isfinite(thickness) and thickness > 0):
        raise RigidintError(f"specimen.thickness: must be > 0, got {thickness}")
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
    R = network.beta * packing.r
    n = packing.n
    # per particle and component: 0 free, 1 fixed, +-2 loaded (sign of w)
    code = np.zeros((n, 3), np.int8)
    anchor_region = np.zeros(n, bool)
    for k, sup in enumerate(supports):
        mem = sup.members(packing, R)
        for c, what in enumerate((sup.ux, sup.uy, sup.rotation)):
            if what == FREE:
                continue
            val = {FIXED: 1, LOAD: 2, NEG_LOAD: -2}[what]
            clash = mem & (code[:, c] != 0) & (code[:, c] != val)
            if clash.any():
                raise RigidintError(_clash(supports, k, int(np.argmax(clash)), c, packing, R))
            code[mem, c] = val
        if sup.anchor:
            anchor_region |= mem
    is_bottom = np.any(code == 1, axis=1)  # supported
    is_top = np.any(np.abs(code) == 2, axis=1)  # loaded
    if not anchor_region.any() and not np.any(code[:, 0] != 0):
        anchor_region = is_bottom
    cut = notch_cut(packing, network, notch)
    alive = ~cut
    kept = np.ones(n, bool)
    # remove, repeatedly, every particle with fewer than 2 interfaces
    while True:
        e = alive & kept[network.i] & kept[network.j]
        deg = np.bincount(network.i[e], minlength=n) + np.bincount(network.j[e], minlength=n)
        drop = kept & (deg < 2)
        if not drop.any():
            break
        kept &= ~drop
    e = alive & kept[network.i] & kept[network.j]
    bottoms = np.flatnonzero(kept & (anchor_region | is_bottom))
    if not kept.any() or (is_bottom.any() and not np.any(kept & is_bottom)):
        what = "every particle" if not kept.any() else "every particle of the supports"
        raise RigidintError(
            f"interfaces.beta: pruning removed {what} (a particle needs at least 2 interfaces "
            f"to carry load; beta = {network.beta:g} gives {int(alive.sum())} interfaces among "
            f"{n} particles): raise interfaces.beta or make the packing denser"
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
    if np.any(kept & is_top & is_bottom):
        k = int(np.flatnonzero(kept & is_top & is_bottom)[0])
        raise RigidintError(
            f"specimen.height: particle {k} is both supported and loaded (e.g. it reaches the "
            "top and the bottom edge): the specimen is too small for its particles"
        )
    code[~kept] = 0
    code[anchor, 0] = code[anchor, 0] or 1
    flat = code.reshape(-1)
    exist = alive & kept[network.i] & kept[network.j]
    nid = np.flatnonzero(exist)
    A = network.A[nid] * thickness
    h = network.h[nid]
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
        kt=material.G * A / h,
        strength=material.ft * A,
        bottom=np.flatnonzero(kept & is_bottom),
        top=np.flatnonzero(kept & is_top),
        anchor=anchor,
        fixed_dofs=np.flatnonzero(flat == 1),
        loaded_dofs=np.flatnonzero(np.abs(flat) == 2),
        load_sign=np.sign(flat[np.abs(flat) == 2]).astype(np.float64),
        supports=tuple(supports),
    )


def _clash(
    supports: tuple[Support, ...], k: int, p: int, c: int, packing: Packing, R: np.ndarray
) -> str:
    """The message for particle p given two conditions on component c by support k: names
    interfaces.beta where the influence circles (radius beta r) alone make the regions meet."""
    comp = ("ux", "uy", "rotation")[c]
    ones = [s.members(packing, packing.r)[p] for s in supports[: k + 1]]
    if not (ones[k] and any(ones[:k])):  # with beta = 1 particle p is not in both regions
        return (
            f"interfaces.beta: {R[p] / packing.r[p]:g} is too large for this specimen: particle "
            f"{p}'s influence circle (radius beta r = {R[p]:.4g} in) reaches two supports with "
            f"different conditions on {comp}; lower interfaces.beta"
        )
    where = "supports" if supports != TENSION else "the default supports (bottom, top)"
    return f"supports[{k}]: particle {p} gets two different conditions on {comp} ({where} overlap)"
