"""The event-by-event (secant) engine: one crack event per ``step()``.

docs/model.md, steps 1-3: solve for w = 1, ask the law for the critical ratio of every interface
(the paper's: Qbar_n / R_v), w_c = 1 / Y, the law changes every interface with a ratio within
Y (1 - 1e-9), solve again. The pieces (docs/kernel.md): the crack state (crack.py) owns every
change and its log; the law (law.py) says what changes; the solver (solver.py) is told which rows
changed. Particles and clusters that lose their load path leave at the event that loosens them
(rigidity.py); mechanisms that stay are pinned by the solvers (mechanisms.py). With a contact
set, the contact iteration runs here, in the step, with its rule for a set that cycles. Before
the run the engine refuses material outside the documented range and a specimen that carries
(almost) nothing; every state and every event is checked (checks.py): a failed check is an
error, never a silent wrong answer.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ..errors import RigidintError
from ..model.specimen import Specimen
from . import checks, guard
from .assembly import Kinematics
from .capture import CAUGHT
from .checks import SEPARATED
from .crack import CrackState
from .events import Event, StopRules
from .forces import ForcePass, Solved
from .law import Contact, Law
from .laws import LawParams, make_law
from .linalg import RESIDUAL_TOL
from .reference import ReferenceSolver
from .rigidity import Rigidity, split_clusters
from .solver import Solver
from .solvers import make_solver

__all__ = ["SEPARATED", "TIE_TOL", "Engine", "EventIndexError", "State"]


class EventIndexError(RigidintError, IndexError):
    """An event index that is not an integer in 0..len(history): a RigidintError (one line on
    the command line) that is still the IndexError a sequence raises."""


TIE_TOL = 1e-9
#: contact iterations per event before giving up
MAX_CONTACT_ITERATIONS = 100
#: potentials within this relative margin tie (the first state of the cycle wins)
POTENTIAL_TIE = 1e-9


@dataclass(frozen=True)
class State:
    """The specimen at one instant; all arrays at the state's actual w (not per unit w)."""

    event: int  # 0 = intact; k = during/after event k
    w: float  # in
    P: float  # lbf
    cracked: np.ndarray  # (m,) bool
    gone: np.ndarray  # (m,) bool: interfaces of particles that left
    active: np.ndarray  # (N,) bool: particles still in the system
    u: np.ndarray  # (N, dof): u_x, u_y (in), omega (rad) in 2D; u_x, u_y, u_z, w_x, w_y, w_z in 3D
    Qn: np.ndarray  # (m,) lbf: normal force (positive = tension)
    Qt: np.ndarray  # (m,) lbf: shear force (3D: its magnitude)
    ratio: np.ndarray  # (m,) Qn / R_v (0 on cracked and gone interfaces)
    opening: np.ndarray  # (m,) in: v_n = n . (u_j - u_i) at the interface centre (+ = opening)
    slip: np.ndarray  # (m,) in: v_t = t . (u_j - u_i) - a_i omega_i - a_j omega_j (3D: |v_t|)


@dataclass(frozen=True)
class Snapshot:
    """The engine's solution after one event, per unit w (Engine.snapshot)."""

    event: int
    u: np.ndarray  # (n_dof,) in per in of w
    Qn: np.ndarray  # (m,) lbf per in of w
    Qt: np.ndarray  # (m,) lbf per in of w
    P: float  # lbf per in of w: the secant stiffness
    cracked: np.ndarray  # (m,) bool
    gone: np.ndarray  # (m,) bool
    active: np.ndarray  # (N,) bool


@dataclass
class Numerics:
    """What the checks of every state found (summary.json "numerics" reads it)."""

    max_residual: float = 0.0  # largest relative equilibrium residual of any state solved
    max_energy_error: float = 0.0  # largest |P - u^T K u| / max(u^T K u, P0) (w = 1)
    resolves: int = 0  # states solved again from the factor after a failed check
    fresh_starts: int = 0  # states solved again from a fresh factorization
    condition0: float = 1.0  # condition estimate of the pinned, unit-diagonal K_FF at the start
    caught0: int = 0  # solver messages captured before this engine (capture.CAUGHT)
    P0: float = 0.0  # lbf/in: the initial secant stiffness (0 until the first solve)
    fill: guard.FactorEstimate | None = None  # the factor's estimated fill (large specimens)
    contact_solves: int = 0  # solves of the contact iteration, all events
    contact_cycles: int = 0  # events whose contact set cycled (resolved by the rule)


class Engine:
    """The event-by-event algorithm over one specimen; ``history`` holds the events so far.

    ``solver`` picks the linear algebra behind it ("auto", "reference", "lowrank", "cholmod":
    what the scene's ``run.engine`` and ``--engine`` name); ``law`` the interface law (None:
    the paper's).
    """

    def __init__(
        self,
        spec: Specimen,
        stop: StopRules | None = None,
        solver: str = "auto",
        batch_tol: float = 0.0,
        law: LawParams | None = None,
    ):
        mat = spec.material
        checks.check_material(mat.E, mat.G, mat.ft)
        self.spec = spec
        self.stop = stop or StopRules()
        #: the geometry's B, the prescribed unit field, DOFs per particle, rows per interface
        self.kin = Kinematics.of(spec)
        #: the interface law (law.py): the paper's brittle one, or laws.py's
        self.law: Law = make_law(spec, law, self.kin.rows)
        #: the factor's fill after ordering, before any factorization: a specimen whose factor
        #: would not fit in memory is refused here (guard.py; None for small specimens)
        self.num = Numerics(caught0=CAUGHT["messages"], fill=guard.check_factor(spec, solver))
        # ties crack together; batch_tol > 0 is an approximate mode: every interface within
        # batch_tol of the maximum ratio cracks in the same event (fewer solves)
        self.tie_tol = max(TIE_TOL, batch_tol)
        self.solver: Solver = make_solver(solver, self.kin.B, self.kin.u0, self.kin.dof)
        self.rigidity = Rigidity(spec)
        self.forces = ForcePass.of(spec, self.kin.B, self.kin.Bt, self.kin.u0)
        self.crack = CrackState(
            spec, self.kin.initial_rows(spec), self.kin.rows, self.solver.holds_free_dofs
        )
        self.history: list[Event] = []
        self.finished = False
        self.stop_reason = ""
        self._peak = (0.0, 0.0)  # (P_peak, w) of the highest load so far
        self._settle(np.flatnonzero(spec.kept))
        unit = self._solve(initial=True)
        pins = self.solver.pins
        #: condition estimate of the pinned, unit-diagonal K_FF at the start (mechanisms.py)
        self.num.condition0 = float(pins.condition) if pins is not None else 1.0
        checks.check_carries(unit[3], spec)
        self.num.P0 = unit[3]  # lbf/in: initial secant stiffness
        self._unit: Solved = self._verify_energy(unit, self.crack.k, self.crack.free())

    # -- what others read ----------------------------------------------------------------------
    @property
    def P0(self) -> float:
        """lbf/in: the initial secant stiffness P/w of the intact specimen."""
        return self.num.P0

    @property
    def peak(self) -> tuple[float, float]:
        """(P_peak, w) of the highest load so far."""
        return self._peak

    @property
    def cracked(self) -> np.ndarray:
        """(m,) bool: interfaces with no tensile strength left (the crack state's)."""
        return self.crack.cracked

    @property
    def gone(self) -> np.ndarray:
        """(m,) bool: interfaces of particles that left."""
        return self.crack.gone

    @property
    def B(self):
        return self.kin.B

    @property
    def Bt(self):
        return self.kin.Bt

    @property
    def u0(self) -> np.ndarray:
        return self.kin.u0

    @property
    def w_bound(self) -> float:
        """in: a displacement larger than the specimen is outside the model (small
        displacements)."""
        return float(max(self.spec.packing.width, self.spec.packing.height))

    @property
    def contact_solves(self) -> int:
        """Solves of the contact iteration so far, all events."""
        return self.num.contact_solves

    @property
    def contact_cycles(self) -> int:
        """Events whose contact set cycled (or stiffened) and were resolved by the rule."""
        return self.num.contact_cycles

    def unit_solution(self) -> Solved:
        """(u, Qn, Qt, P) of the current state for w = 1 (copies)."""
        u, Qn, Qt, P = self._unit
        return u.copy(), Qn.copy(), Qt.copy(), P

    # -- solving one state ---------------------------------------------------------------------
    def _solve(self, initial: bool = False) -> Solved:
        """Solve the current state for w = 1 and check its equilibrium, whatever the solver.

        The relative residual ||K_FF u_F - f_F|| / ||f_F|| comes from the same two sparse
        products that give the forces. A state that fails it is solved again from the factor,
        then from a fresh factorization, then with the regularized, refined solve; a state that
        still fails is an error, never a silent wrong answer.
        """
        k, free, sv = self.crack.k, self.crack.free(), self.solver
        u = sv.solve(k, free, self.crack.take_changes())
        out, res = self._forces(u, k, free)
        if not res <= RESIDUAL_TOL:
            self.num.resolves += 1
            out, res = self._forces(sv.resolve(), k, free)
        if not res <= RESIDUAL_TOL:
            self.num.fresh_starts += 1
            out, res = self._forces(sv.factorize(k, free), k, free)
        if not res <= RESIDUAL_TOL:
            out, res = self._forces(sv.regularized(k, free), k, free)
        self.num.max_residual = max(self.num.max_residual, res)
        if not res <= RESIDUAL_TOL:
            raise RigidintError(
                f"solver: event {len(self.history) + 1}: no equilibrium solution "
                f"(relative residual {res:.3g})"
            )
        if initial:
            return out
        return self._verify_energy(out, k, free)

    def _verify_energy(self, out: Solved, k: np.ndarray, free: np.ndarray) -> Solved:
        """Clapeyron's identity for the solved state; a fresh start once, then an error."""
        err = self._energy_error(out)
        if not err <= checks.ENERGY_TOL:
            self.num.fresh_starts += 1
            out, _ = self._forces(self.solver.factorize(k, free), k, free)
            err = self._energy_error(out)
        self.num.max_energy_error = max(self.num.max_energy_error, err)
        if not err <= checks.ENERGY_TOL:
            raise RigidintError(
                f"solver: event {len(self.history) + 1}: the solution breaks the energy "
                f"identity P w = u^T K u (relative error {err:.3g}): a near-mechanism"
            )
        return out

    def _energy_error(self, out: Solved) -> float:
        """|P - u^T K u| for w = 1 (Clapeyron) over the initial stiffness P0 (or the state's own
        energy where larger): the equilibrium residual bounds u_F . r_F relative to the loads,
        not to a small energy near separation; a solution with a mechanism's garbage in it is
        off by the order of P itself."""
        _, qn, qt, P = out
        energy = self.forces.energy(qn, qt, self.crack.inv_k)
        P0 = self.num.P0 or checks.plate_stiffness(self.spec)
        return abs(P - energy) / max(energy, abs(P0))

    def _forces(self, u: np.ndarray, k: np.ndarray, free: np.ndarray):
        return self.forces(u, k, free)

    def openings(self, u: np.ndarray, es: np.ndarray) -> np.ndarray:
        """(len(es),) in: normal openings v_n of the interfaces ``es`` for the field u (their
        normal rows of B), without a product over all of B where the geometry is at hand."""
        return self.forces.openings(u, es, self.kin.dof)

    # -- particles that leave ------------------------------------------------------------------
    def _settle(self, candidates: np.ndarray) -> np.ndarray:
        """Remove particles that came loose; returns their ids."""
        c = self.crack
        left = self.rigidity.loose(
            candidates, c.active, c.no_normal, c.no_rows, c.anchors.astype(float)
        )
        all_left = [left]
        while len(left):
            self._remove(left)
            more, new_anchors = split_clusters(self.spec, c.active, c.no_rows, c.anchors)
            c.add_anchors(new_anchors)  # a prescribed DOF more: the linear algebra starts over
            if len(more):
                self._remove(more)
                all_left.append(more)
            nb = self._neighbors(np.concatenate([left, more]))
            left = self.rigidity.loose(
                nb, c.active, c.no_normal, c.no_rows, c.anchors.astype(float)
            )
            all_left.append(left)
        return np.unique(np.concatenate(all_left)).astype(np.int64)

    def _neighbors(self, ps: np.ndarray) -> np.ndarray:
        if not len(ps):
            return np.zeros(0, np.int64)
        es = self.rigidity.incident(ps)
        return np.unique(np.concatenate([self.spec.i[es], self.spec.j[es]]))

    def _remove(self, ps: np.ndarray) -> None:
        es = self.rigidity.incident(ps)
        self.crack.remove(ps, es[~self.crack.gone[es]])

    # -- the contact set -------------------------------------------------------------------------
    def _set_interfaces(self, es: np.ndarray) -> None:
        """The rows of interfaces ``es`` from the law's state."""
        if len(es):
            self.crack.set_rows(self.crack.rows_of(es), self.law.rows(es))

    def _contacts(self, unit: Solved, P_before: float) -> Solved:
        """The contact iteration of one event: solve, ask the law what the state flips or slips,
        change it, until the law is content. A contact set that comes back (a cycle) follows
        ``closure_cycles``: "resolve" takes the state of the cycle that the rule picks (docs/
        kernel.md); "open" holds the interfaces that flip open; "error" stops. A settled state
        stiffer than the one before the event (P above P_before) is resolved by the same rule
        over all states of the event."""
        law, crack = self.law, self.crack
        mode = law.cycle_rule
        es = law.candidates(crack.gone)
        held = np.zeros(self.spec.m, bool)
        seen: dict[bytes, int] = {}
        #: the states of this event that changed the contact set: (law snapshot, potential, P)
        trail: list[tuple[object, float, float]] = []
        for _ in range(MAX_CONTACT_ITERATIONS):
            u, Qn, Qt, P = unit
            vn = self.openings(u, es) if len(es) else np.zeros(0)
            change = law.contact(es, vn, Qn, Qt, held)
            if change is not None and len(change.flip):
                key = law.contact_key()
                if key in seen:
                    if mode == "error":
                        raise self._cycle_error(change.flip)
                    if mode == "resolve":
                        return self._resolve(trail[seen[key] :], trail, P_before)
                    # "open": the interfaces that flip stay open for the rest of this event
                    # (no tension on a crack; a slight overlap instead)
                    held[change.flip] = True
                    self.num.contact_cycles += 1
                    change = law.contact(es, vn, Qn, Qt, held)
                    seen.clear()
                seen[key] = len(trail)
            if change is None:
                if mode == "resolve" and trail and not self._admissible(P, P_before):
                    return self._resolve([], trail, P_before)
                return unit
            trail.append((law.snapshot(), self._potential(u, P, change), P))
            self._set_interfaces(law.commit(change))
            self.num.contact_solves += 1
            unit = self._solve()
        raise RigidintError(
            f"interfaces.closure: event {len(self.history) + 1}: the contact iteration did not "
            f"settle in {MAX_CONTACT_ITERATIONS} solves ({int(held.sum())} interfaces whose "
            "contact cycled were held open)"
        )

    def _potential(self, u: np.ndarray, P: float, change: Contact | None) -> float:
        """lbf in per unit w^2: the potential energy of a solved state with each flipping
        interface at the stiffness its opening asks for (P / 2 is the state's own energy)."""
        if change is None or not len(change.flip):
            return P / 2
        vn = self.openings(u, change.flip)
        k_now = self.crack.k[self.kin.rows * change.flip]
        return P / 2 + self.law.potential_change(change, vn, k_now)

    def _admissible(self, P: float, P_before: float) -> bool:
        """A state after an event carries no more than the one before it (to the event check's
        tolerance): cracking cannot stiffen the specimen."""
        return P <= P_before + checks.EVENT_TOL * abs(self.num.P0)

    def _resolve(self, cycle: list, trail: list, P_before: float) -> Solved:
        """The rule: among the states of the cycle (all of the event's states where there is no
        cycle, or no admissible state in it), the admissible one of least potential energy, the
        first of them on a tie; its contact set is restored and solved once more."""
        for group in (cycle, trail):
            ok = [t for t in group if self._admissible(t[2], P_before)]
            if ok:
                break
        else:
            ok = cycle or trail
        low = min(t[1] for t in ok)
        pick = next(t for t in ok if t[1] <= low + POTENTIAL_TIE * abs(low))
        self._set_interfaces(self.law.restore(pick[0]))
        self.num.contact_cycles += 1
        self.num.contact_solves += 1
        return self._solve()

    def _cycle_error(self, flip: np.ndarray) -> RigidintError:
        ids = ", ".join(str(int(e)) for e in flip[:5])
        return RigidintError(
            f"interfaces.closure: event {len(self.history) + 1}: the contact set cycles "
            f"({len(flip)} flipping between open and closed: interface "
            f"{ids}{', ...' if len(flip) > 5 else ''}); interfaces.closure_cycles = "
            '"resolve" takes the state of the cycle of least potential energy'
        )

    # -- stepping ----------------------------------------------------------------------------
    def step(self) -> Event | None:
        """Advance exactly one crack event; None when the run is over (see ``stop_reason``)."""
        if self.finished:
            return None
        st, crack, P0 = self.stop, self.crack, self.num.P0
        if st.max_events is not None and len(self.history) >= st.max_events:
            return self._finish("max_events")
        u, Qn, Qt, P = self._unit
        if P <= SEPARATED * P0:
            return self._finish("separated")
        s = self.law.ratios(Qn, Qt, crack.dead)
        Y = float(s.max()) if len(s) else -np.inf
        if not Y > 0:
            return self._finish("no_tension")
        w_c = 1.0 / Y
        if w_c > st.w_limit(self._peak[1]):
            return self._finish("w_max")
        if w_c > self.w_bound:
            return self._finish("w_beyond_size")
        ids = np.flatnonzero(s >= Y * (1 - self.tie_tol))
        P_peak = P * w_c
        crack.begin_event()
        change = self.law.apply(ids, crack.k, Qn, Qt, w_c)
        crack.set_rows(change.rows, change.values)
        crack.fail(change.failed)
        left = self._settle(np.unique(np.concatenate([self.spec.i[ids], self.spec.j[ids]])))
        unit = self._solve()
        if self.law.has_contact:  # closure, friction: the contact set after the event
            unit = self._contacts(unit, P)
        self._unit = unit
        last = self.history[-1] if self.history else None
        P_after = unit[3] * w_c
        index = len(self.history) + 1
        if self.law.has_contact:
            checks.check_contact(index, P_peak, P_after, w_c, P0, self.law.cycle_rule)
        P_after, released = checks.rounded(
            P_peak, P_after, last.energy_released if last else 0.0, w_c, P0
        )
        checks.check_event(index, w_c, P_peak, P_after, self.w_bound, P0, released)
        if P_peak > self._peak[0]:
            self._peak = (P_peak, w_c)
        ev = Event(
            index=index,
            w=w_c,
            P_peak=P_peak,
            P_after=P_after,
            cracked=tuple(int(e) for e in ids),
            W_f=(last.W_f if last else 0.0) + change.energy,
            energy_released=released,
            left=tuple(int(p) for p in left),
        )
        self.history.append(ev)
        if st.stop_load_ratio is not None and P_after < st.stop_load_ratio * self._peak[0]:
            self.finished, self.stop_reason = True, "stop_load_ratio"
        return ev

    def _finish(self, reason: str) -> Event | None:
        """End the run; None, what ``step`` returns at the end."""
        self.finished, self.stop_reason = True, reason
        return None

    def run(self) -> Iterator[Event]:
        """Yield events until a stop rule ends the run."""
        while (ev := self.step()) is not None:
            yield ev

    def numerics(self) -> dict[str, float | int]:
        """What the linear algebra did (summary.json "numerics")."""
        sv = self.solver.stats()
        fill = self.num.fill
        return {
            "max_relative_residual": self.num.max_residual,
            "max_energy_identity_error": self.num.max_energy_error,
            "initial_stiffness_over_plate": self.num.P0 / checks.plate_stiffness(self.spec),
            "initial_condition_estimate": self.num.condition0,
            "regularized_solves": sv.regularized_solves,
            "factorizations": sv.factorizations,
            "rank_one_updates": sv.updates,
            "mechanisms_pinned": sv.pinned,
            "mechanisms_pinned_by_updates": sv.pins_added,
            "resolves": self.num.resolves,
            "fresh_starts": self.num.fresh_starts,
            "solver_messages_captured": CAUGHT["messages"] - self.num.caught0,
            "factor_entries": sv.factor_entries,
            "factor_entries_estimated": fill.entries if fill is not None else 0,
        }

    # -- the state at any past event ---------------------------------------------------------
    def _current_state(self) -> State:
        return self.current_state()

    def current_state(self, w: float | None = None) -> State:
        """The engine's newest state, after the last event's cracks, at ``w`` (default: that
        event's w; before any event the intact specimen), from its own solution: no solve."""
        if w is None:
            w = self.history[-1].w if self.history else 0.0
        return self.state_from(self.snapshot(), w)

    def snapshot(self) -> Snapshot:
        """The newest state per unit w, copied (a few vector copies: cheap enough for every
        event); ``state_from(snapshot, w)`` makes a State of it later, without a solve."""
        u, Qn, Qt, P = self._unit
        c = self.crack
        return Snapshot(
            len(self.history), u.copy(), Qn.copy(), Qt.copy(), float(P),
            c.cracked.copy(), c.gone.copy(), c.active.copy(),
        )  # fmt: skip

    def state_from(self, snap: Snapshot, w: float, event: int | None = None) -> State:
        """The State of ``snap`` at ``w`` (its event, or ``event``: e.g. the next event's, for
        the state just before that event's cracks, which has the same masks)."""
        kin = self.kin
        uw = snap.u * w
        v = kin.B @ uw  # (rows m,): v_n, v_t of every interface (B's rows)
        return State(
            event=snap.event if event is None else event,
            w=w,
            P=snap.P * w,
            cracked=snap.cracked,
            gone=snap.gone,
            active=snap.active,
            u=uw.reshape(-1, kin.dof),
            Qn=snap.Qn * w,
            Qt=snap.Qt * w,
            ratio=np.where(snap.cracked | snap.gone, 0.0, snap.Qn * w / self.spec.strength),
            opening=v[0 :: kin.rows],
            slip=kin.shear(v),
        )

    def masks_at(self, k: int, before: bool = False):
        """(cracked, gone, active) after event k (before its cracks if ``before``)."""
        snap = self.crack.state(k - 1 if before else k)
        return snap.cracked, snap.gone, snap.active

    def state_at(self, k: int, before: bool = False, *, resolve: bool = False) -> State:
        """The specimen at event k (0: intact at the first event's w), re-solved from the crack
        state's log; the newest state (k = len(history), after its cracks) comes from the
        engine's own solution, without a solve (``resolve=True`` re-solves it too)."""
        if isinstance(k, bool) or not isinstance(k, numbers.Integral):
            raise EventIndexError(f"k: an event index is an integer, got {k!r:.40}")
        if not 0 <= k <= len(self.history):
            raise EventIndexError(f"k: event {k} is not computed (0..{len(self.history)})")
        k = int(k)
        if k == len(self.history) and k > 0 and not before and not resolve:
            return self._current_state()
        if k == 0:
            before, kk = True, 1
        else:
            kk = k
        w = self.history[kk - 1].w if self.history else 0.0
        snap = self.crack.state(kk - 1 if before else kk)
        kin = self.kin
        free = self.spec.free_mask(snap.active, snap.anchors)
        u = ReferenceSolver(kin.B, kin.u0, kin.dof).factorize(snap.k, free)
        q = snap.k * (kin.B @ u) * w
        P = float((kin.Bt @ q)[self.forces.load_dofs] @ self.forces.load_sign)
        Qn, Qt = q[0 :: kin.rows], kin.shear(q)
        ratio = np.where(snap.cracked | snap.gone, 0.0, Qn / self.spec.strength)
        v = kin.B @ (u * w)
        return State(
            event=k,
            w=w,
            P=P,
            cracked=snap.cracked,
            gone=snap.gone,
            active=snap.active,
            u=(u * w).reshape(-1, kin.dof),
            Qn=Qn,
            Qt=Qt,
            ratio=ratio,
            opening=v[0 :: kin.rows],
            slip=kin.shear(v),
        )
