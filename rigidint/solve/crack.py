"""The crack state: the one owner of what changed in a run, and its log.

``CrackState`` holds the row stiffness k of every row of B (``rows`` per interface: the normal
first, then the shear components), the masks derived from it (``cracked``: no tensile strength
left; ``gone``: the interface left with a particle), the particles still in the system and the
anchors (particles whose lateral motion is prescribed). Every change goes through it and is
written to the log of the event it belongs to (entry 0: the setup before the first event), so
``state(j)`` replays the log to the specimen after j events, whatever the law.

It also keeps what the solver has to be told: the rows changed since the last solve, or that the
prescribed DOFs (a new anchor) or the free set (particles that left, for a solver that cannot
hold their DOFs) changed and the linear algebra starts over (``take_changes``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.specimen import Specimen
from .rowops import set_rows


@dataclass(frozen=True)
class Snapshot:
    """The crack state after some number of events (``CrackState.state``)."""

    k: np.ndarray  # (rows * m,) lbf/in: row stiffness (0 on gone interfaces)
    cracked: np.ndarray  # (m,) bool: no tensile strength left
    gone: np.ndarray  # (m,) bool: interfaces of particles that left
    active: np.ndarray  # (N,) bool: particles still in the system
    anchors: np.ndarray  # (N,) bool: particles with a prescribed lateral displacement (active)


@dataclass
class _Entry:
    """What one event changed, in order (lists of arrays, joined when replayed)."""

    rows: list[np.ndarray]
    values: list[np.ndarray]
    failed: list[np.ndarray]
    left: list[np.ndarray]
    anchors: list[np.ndarray]


def _new_entry() -> _Entry:
    return _Entry([], [], [], [], [])


class CrackState:
    """The mutable crack state of one run; ``state(j)`` replays its log."""

    def __init__(self, spec: Specimen, k0: np.ndarray, rows: int, holds_free_dofs: bool):
        m, N = spec.m, spec.packing.n
        self.spec = spec
        self.rows = rows  # rows of B per interface
        self.k0 = k0.copy()  # (rows * m,) lbf/in: the row stiffness before anything changed
        self.k = k0.copy()  # (rows * m,) lbf/in: the current row stiffness
        #: (rows * m,) 1/k of the live springs, 0 elsewhere: the stored energy is sum q^2 / k
        self.inv_k = np.divide(1.0, k0, out=np.zeros(len(k0)), where=k0 > 0)
        self.cracked = np.zeros(m, bool)
        self.gone = np.zeros(m, bool)
        self.dead = np.zeros(m, bool)  # cracked | gone
        self.no_normal = k0[0::rows] == 0  # (m,) the normal row carries nothing
        #: (m,) the interface carries nothing at all (gone, or every row at 0)
        self.no_rows = self.gone | (k0.reshape(m, rows) == 0).all(axis=1)
        self.active = spec.kept.copy()
        self.anchors = np.zeros(N, bool)
        self.anchors[spec.anchor] = True
        self.log: list[_Entry] = [_new_entry()]
        self._holds = holds_free_dofs
        self._pending: np.ndarray | None = None  # rows changed since the last solve
        self._free: np.ndarray | None = None  # None: to be made again

    # -- changes -------------------------------------------------------------------------------
    def begin_event(self) -> None:
        """Changes from here on belong to the next event."""
        self.log.append(_new_entry())

    def rows_of(self, es: np.ndarray) -> np.ndarray:
        """(rows * len(es),) the rows of B of interfaces ``es``, interface by interface."""
        r = self.rows
        return (r * es[:, None] + np.arange(r)).ravel()

    def set_rows(self, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
        """k[rows] = values; returns the rows that really changed (logged, told the solver)."""
        # k, 1/k and the changed interfaces' masks in one compiled call (rowops.py)
        rows, values = set_rows(
            self.k, self.inv_k, self.no_normal, self.no_rows, self.gone,
            np.asarray(rows, np.int64), np.asarray(values, np.float64), self.rows,
        )  # fmt: skip
        if not len(rows):
            return rows
        entry = self.log[-1]
        entry.rows.append(rows)
        entry.values.append(values)
        self._tell(rows)
        return rows

    def fail(self, es: np.ndarray) -> None:
        """Interfaces ``es`` have no tensile strength left."""
        if not len(es):
            return
        self.cracked[es] = True
        self.dead[es] = True
        self.log[-1].failed.append(np.asarray(es, np.int64).copy())

    def remove(self, ps: np.ndarray, es: np.ndarray) -> None:
        """Particles ``ps`` leave the system with their interfaces ``es`` (not gone before)."""
        self.active[ps] = False
        self.gone[es] = True
        self.dead[es] = True
        self.no_rows[es] = True
        self.log[-1].left.append(np.asarray(ps, np.int64).copy())
        rows = self.rows_of(es)
        self.k[rows] = 0.0
        self.inv_k[rows] = 0.0
        self.no_normal[es] = True
        self._free = None
        if self._holds:  # the solver holds the DOFs that left: their rows go by updates
            self._tell(rows)
        else:  # the free set changed: start the linear algebra over
            self._pending = None

    def add_anchors(self, ps: np.ndarray) -> None:
        """Particles ``ps`` get a prescribed lateral displacement (a part that lost the anchor)."""
        if not len(ps):
            return
        self.anchors[ps] = True
        self.log[-1].anchors.append(np.asarray(ps, np.int64).copy())
        self._pending, self._free = None, None  # a prescribed DOF more: start over

    def _tell(self, rows: np.ndarray) -> None:
        if self._pending is not None:
            self._pending = np.concatenate([self._pending, rows])

    # -- what the solver reads -----------------------------------------------------------------
    def free(self) -> np.ndarray:
        """(dof * N,) bool, the free DOFs; the same array until particles leave or anchors are
        added (the solvers compare it by identity)."""
        if self._free is None:
            self._free = self.spec.free_mask(self.active, self.anchors)
        return self._free

    def take_changes(self) -> np.ndarray | None:
        """The rows changed since the last call (None: start the linear algebra over)."""
        out, self._pending = self._pending, np.zeros(0, np.int64)
        return out

    def restart(self) -> None:
        """The next solve starts over (a fresh factorization)."""
        self._pending = None

    # -- the past ------------------------------------------------------------------------------
    @property
    def events(self) -> int:
        """Events logged so far (the setup is entry 0)."""
        return len(self.log) - 1

    def state(self, j: int) -> Snapshot:
        """The crack state after j events (0: the setup), replayed from the log."""
        k = self.k0.copy()
        m = self.spec.m
        cracked = np.zeros(m, bool)
        active = self.spec.kept.copy()
        anchors = np.zeros_like(active)
        anchors[self.spec.anchor] = True
        for entry in self.log[: j + 1]:
            for rows, vals in zip(entry.rows, entry.values, strict=True):
                k[rows] = vals
            for es in entry.failed:
                cracked[es] = True
            for ps in entry.left:
                active[ps] = False
            for ps in entry.anchors:
                anchors[ps] = True
        gone = ~(active[self.spec.i] & active[self.spec.j])
        k[self.rows_of(np.flatnonzero(gone))] = 0.0
        return Snapshot(k, cracked, gone, active, anchors & active)
