"""The loaded specimen: notch cut, pruning of particles that carry nothing, supports, stiffness.

MODEL.md: bottom particles (influence circle crosses y = 0) have u_y = 0, top particles (crossing
y = H) have u_y = w, u_x = 0 at the anchor (the leftmost kept bottom particle); rotations free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .errors import RigidintError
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
    depth: float = 0.0  # in, from the left edge; 0 = no notch
    y: float | None = None  # in; None = height / 2

    def level(self, height: float) -> float:
        return height / 2 if self.y is None else self.y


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
    bottom: np.ndarray  # (nb,) int64: kept particles with u_y = 0
    top: np.ndarray  # (nt,) int64: kept particles with u_y = w
    anchor: int  # kept particle with u_x = 0

    # per-interface geometry of existing interfaces (views into the network)
    @property
    def i(self) -> np.ndarray:
        return self.network.i[self.network_id]

    @property
    def j(self) -> np.ndarray:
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
    yn = notch.level(packing.height)
    xi, xj = packing.x[network.i], packing.x[network.j]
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
) -> Specimen:
    H = packing.height
    if not (np.isfinite(thickness) and thickness > 0):
        raise RigidintError(f"specimen.thickness: must be > 0, got {thickness}")
    if not (np.isfinite(notch.depth) and 0 <= notch.depth < packing.width):
        raise RigidintError(
            f"notch.depth: must be in [0, width = {packing.width:.4g}), got {notch.depth}"
        )
    yn = notch.level(H)
    if not (np.isfinite(yn) and 0 < yn < H):
        raise RigidintError(f"notch.y: must be inside (0, height = {H:.4g}), got {yn}")
    R = network.beta * packing.r
    y = packing.x[:, 1]
    is_bottom = y - R < 0
    is_top = y + R > H
    cut = notch_cut(packing, network, notch)
    alive = ~cut
    n = packing.n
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
    bottoms = np.flatnonzero(kept & is_bottom)
    if len(bottoms) == 0:
        raise RigidintError("specimen: no particle reaches the bottom edge: nothing supports it")
    xb = packing.x[bottoms, 0]
    anchor = int(bottoms[np.lexsort((bottoms, xb))[0]])
    graph = csr_matrix((np.ones(int(e.sum())), (network.i[e], network.j[e])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    kept &= label == label[anchor]
    if not np.any(kept & is_top):
        raise RigidintError(
            "specimen: no load path: no particle connected to the supports reaches the top edge "
            "(raise interfaces.beta or make the packing denser)"
        )
    if np.any(kept & is_top & is_bottom):
        k = int(np.flatnonzero(kept & is_top & is_bottom)[0])
        raise RigidintError(
            f"specimen.height: particle {k} reaches both the top and the bottom edge; "
            "the specimen is too low for its particles"
        )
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
    )
