"""Interface laws beyond the 1987 model: sawtooth softening, Mohr-Coulomb shear, friction, closure.

The paper's interface is brittle in tension (one event: ``phi = 0``) and elastic in shear. Each
option here keeps the algorithm sequentially linear (every state is one linear solve with secant
row stiffnesses) and the per-interface critical ratio closed-form under proportional loading, so
the engine still advances one event per solve (plus, with closure or friction, a few solves of a
contact iteration that the reference engine does the same way).

**Sawtooth softening** (``softening = "linear" | "exponential"``, ``G_F`` lbf/in, ``teeth`` n).
The envelope is the softening law in crack opening w_cr = v - F / k_n, F = A t f(w_cr):
linear ``f = f_t (1 - w_cr / w_f)``, exponential ``f = f_t exp(-w_cr / w_ch)``; in the force-
opening plane it encloses exactly ``G_F A t`` (the elastic rise to R_v and its recovery along
k_n cancel). Tooth rule: tooth s = 0..n-1 has strength ``F_s = R_v (1 - s / n)`` (equal force
steps) and its peak on a scaled envelope at crack opening ``lambda w_s`` (w_s: the envelope's
opening at F_s); its secant stiffness is ``k_s = F_s / v_s``, v_s = F_s / k_n + lambda w_s. After
tooth n-1 the normal stiffness is 0. The per-interface scale lambda (solved once by bisection)
makes the area under the sawtooth, ``sum_s k_s (v_s^2 - v_{s-1}^2) / 2``, equal ``G_F A t``
exactly: the dissipated energy of a fully cracked interface does not depend on its size or
stiffness. An interface whose elastic energy at peak ``R_v^2 / (2 k_n)`` already exceeds
``G_F A t`` (``g = G_F A t k_n / R_v^2 < 1/2``) cannot dissipate that little by any sawtooth from
R_v: its strength is lowered to ``sqrt(2 G_F A t k_n)`` (the crack band's regularized strength)
and it snaps in one tooth, dissipating exactly ``G_F A t`` (``brittle`` counts them).

**Shear failure** (``shear = "mohr_coulomb"``, ``cohesion`` c psi, ``friction`` mu): an interface
that has not failed fails when ``|Q_t| >= c A t phi_s + mu max(-Q_n, 0)`` (phi_s = F_s / R_v, the
cohesion softens with the normal). Under proportional loading Q = w Qbar, so the critical ratio is
``(|Qbar_t| - mu max(-Qbar_n, 0)) / (c A t phi_s)``, in closed form. A failed interface is cracked
(its tensile strength is gone too).

**Cracked shear** (``cracked_shear``): "keep" (the paper: k_t stays), "drop" (k_t follows the
normal's secant damage, k_t k_s / k_n, and is 0 once failed), "friction" (as drop, but a failed
interface in contact transmits ``|Q_t| <= mu (-Q_n)`` through a secant shear stiffness that the
contact iteration lowers until the bound holds; it needs closure).

**Closure** (``closure = true``): a damaged or failed interface whose normal opening is negative is
in contact and carries compression with the full k_n (an opening within 1e-9 of the largest is
zero: that interface keeps its state, so round-off never decides). The contact set is iterated
each event (a solve per change, in the engine's step) until it is consistent; the iteration is
capped (an error). A set that comes back within an event (cycles) is resolved by the rule of
docs/kernel.md (``closure_cycles = "resolve"``, the default: the state of the cycle with the
least potential energy), or is an error (``"error"``), or, with ``"open"``, the interfaces that
flip are held open for the rest of that event.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.specimen import Specimen
from .brittle import BrittleLaw
from .law import Contact, Law, LawChange, LawStats

SOFTENING = ("brittle", "linear", "exponential")
SHEAR = ("elastic", "mohr_coulomb")
CRACKED_SHEAR = ("keep", "drop", "friction")
#: what a contact set that cycles within an event does: "resolve" (the default) takes the state
#: of the cycle that the rule of docs/kernel.md picks; "error" stops (exact or nothing); "open"
#: holds the interfaces that flip open for the rest of that event (an approximation)
CLOSURE_CYCLES = ("resolve", "error", "open")
#: friction updates of one interface within an event before it slips freely (k_t = 0)
SLIP_ROUNDS = 6
#: a failed interface in contact slips when |Q_t| exceeds mu (-Q_n) by this relative margin
FRICTION_TOL = 1e-6
#: a normal opening (a force) is zero within this fraction of the largest opening of the
#: candidates (the largest force): round-off must not decide contact or slip
CONTACT_TOL = 1e-9


@dataclass(frozen=True)
class LawParams:
    """The interface law of a run (scene table [interfaces]); the defaults are the paper's."""

    softening: str = "brittle"
    G_F: float = 0.005  # lbf/in: fracture energy per unit interface area (A t)
    teeth: int = 10
    shear: str = "elastic"
    cohesion: float = 710.0  # psi
    friction: float = 0.5  # tan(phi)
    cracked_shear: str = "keep"
    closure: bool = False
    closure_cycles: str = "resolve"

    @property
    def paper(self) -> bool:
        """True when this is the 1987 law (``make_law`` then gives the brittle law)."""
        return (
            self.softening == "brittle"
            and self.shear == "elastic"
            and self.cracked_shear == "keep"
            and not self.closure
        )


def tooth_table(softening: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(F_hat, omega), each (n,): tooth strengths over R_v and the envelope's crack openings at
    them in units of its length scale (linear: w_f; exponential: w_ch)."""
    F = 1.0 - np.arange(n) / n
    omega = (1.0 - F) if softening == "linear" else -np.log(F)
    return F, omega


def sawtooth_area(p: np.ndarray, F: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(m,) area under the sawtooth over R_v^2 / k_n, for scaled envelope lengths p (m,) (in
    units of R_v / k_n): openings v_s = F_s + p omega_s, stiffnesses F_s / v_s."""
    v = F[None, :] + p[:, None] * omega[None, :]
    prev = np.concatenate([np.zeros((len(p), 1)), v[:, :-1]], axis=1)
    return np.sum(F[None, :] * (v**2 - prev**2) / (2 * v), axis=1)


def solve_scale(g: np.ndarray, F: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(m,) p with sawtooth_area(p) = g (g >= 1/2), by bisection to rounding."""
    lo = np.zeros_like(g)
    hi = np.maximum(4 * g, 2.0)
    while np.any(bad := sawtooth_area(hi, F, omega) < g):
        hi[bad] *= 2
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        below = sawtooth_area(mid, F, omega) < g
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def make_law(spec: Specimen, params: LawParams | None, rows: int) -> Law:
    """The law of ``params`` (None: the paper's) over ``spec``; ``rows``: rows of B per
    interface (the normal first, then the shear components)."""
    if params is None or params.paper:
        return BrittleLaw(spec, rows)
    return SawtoothLaw(spec, params, rows)


class SawtoothLaw:
    """Per-interface state of one run, as arrays: sawtooth softening, shear failure, friction and
    closure (the module's text); one implementation of the law protocol (law.py)."""

    def __init__(self, spec: Specimen, params: LawParams, rows: int):
        self.params = params
        self.rows_per = rows  # rows of B per interface: the normal, then the shear components
        m = spec.m
        self.kn0 = spec.kn  # (m,) lbf/in
        self.kt0 = spec.kt  # (m,) lbf/in
        self.R = spec.strength.copy()  # (m,) lbf: the tensile strength (regularized below)
        area = spec.network.A[spec.network_id] * spec.thickness  # (m,) in^2: A t
        soft = params.softening != "brittle"
        n = params.teeth if soft else 1
        #: (m,) int: teeth passed (0 = intact; n_teeth = failed)
        self.stage = np.zeros(m, np.int64)
        self.n_teeth = np.full(m, n, np.int64)
        # (n,) each: tooth strengths over R_v, envelope openings in its length scale
        self.F_hat: np.ndarray
        self.omega: np.ndarray
        self.F_hat, self.omega = (
            tooth_table(params.softening, n) if soft else (np.ones(1), np.zeros(1))
        )
        self.scale = np.zeros(m)  # (m,): envelope length p per interface, units R_v / k_n
        self.brittle = 0  # interfaces that snap in one tooth (G_F A t below R_v^2 / (2 k_n))
        if soft:
            g = params.G_F * area * self.kn0 / self.R**2  # 0 where R_v is infinite (bonded)
            snap = (g < 0.5) & np.isfinite(self.R)
            self.brittle = int(snap.sum())
            self.n_teeth[snap] = 1
            # energy-regularized strength (Bazant-Oh's crack band for an element too large):
            # an interface whose brittle snap R_v^2 / (2 k_n) would exceed G_F A t gets the
            # strength sqrt(2 G_F A t k_n), so its one tooth dissipates exactly G_F A t
            self.R[snap] = np.sqrt(2 * params.G_F * area[snap] * self.kn0[snap])
            if np.any(~snap):
                self.scale[~snap] = solve_scale(g[~snap], self.F_hat, self.omega)
        self.inv_F = 1.0 / self.R  # (m,) 1/lbf: inverse strength of the current tooth
        # softening that degrades the shear too is driven by the energy of both springs
        self.rho = self.kn0 / self.kt0 if soft and params.cracked_shear != "keep" else None
        # (m,) lbf: c A t; a bonded interface (infinite R_v, specimen.bonded_layer) never fails
        self.cohesion = np.where(np.isfinite(self.R), params.cohesion * area, np.inf)
        self.c_now = self.cohesion.copy()  # (m,) lbf: c A t phi_s at the current tooth
        self.failed = np.zeros(m, bool)  # (m,) the interface has no tensile strength left
        self.contact_set = np.zeros(m, bool)  # (m,) damaged/failed and closed (closure on)
        self.kt_slip = self.kt0.copy()  # (m,) lbf/in: secant shear stiffness in friction
        self.rounds = np.zeros(m, np.int64)  # (m,) friction updates in the current event
        #: (m,) lbf in: the energy each interface's own springs released at its stiffness drops,
        #: ``(k_old - k_new) v^2 / 2`` per row at the event's w_c; sums to the run's W_f
        self.released_by = np.zeros(m)

    @property
    def has_contact(self) -> bool:
        """Closure or friction: the engine iterates the contact set per event."""
        return bool(self.params.closure or self.params.cracked_shear == "friction")

    @property
    def cycle_rule(self) -> str:
        """What a contact set that cycles within an event does (``closure_cycles``)."""
        return self.params.closure_cycles

    # -- per-tooth quantities -----------------------------------------------------------------
    def _secant(self, es: np.ndarray) -> np.ndarray:
        """(len(es),) secant normal stiffness at each interface's current stage (0 if failed)."""
        st = self.stage[es]
        out = np.zeros(len(es))
        live = st < self.n_teeth[es]
        stl = st[live]
        F, om = self.F_hat[stl], self.omega[stl]
        out[live] = self.kn0[es[live]] * F / (F + self.scale[es[live]] * om)
        return out

    def _strength_fraction(self, es: np.ndarray) -> np.ndarray:
        st = self.stage[es]
        return np.where(st < self.n_teeth[es], self.F_hat[np.minimum(st, len(self.F_hat) - 1)], 0)

    def _normal(self, es: np.ndarray, closed: np.ndarray) -> np.ndarray:
        """(len(es),) the normal row stiffness of interfaces ``es`` with contact ``closed``."""
        return np.where(closed, self.kn0[es], self._secant(es))

    def rows(self, es: np.ndarray) -> np.ndarray:
        """(rows * len(es),) lbf/in: the row stiffnesses of interfaces ``es`` from their state,
        interface by interface (the normal, then each shear row)."""
        p = self.params
        ks = self._secant(es)
        kn = np.where(self.contact_set[es], self.kn0[es], ks)
        if p.cracked_shear == "keep":
            kt = self.kt0[es]
        else:
            kt = self.kt0[es] * ks / self.kn0[es]
            if p.cracked_shear == "friction":
                fc = self.failed[es] & self.contact_set[es]
                kt = np.where(fc, self.kt_slip[es], kt)
        out = np.empty((len(es), self.rows_per))
        out[:, 0] = kn
        out[:, 1:] = kt[:, None]
        return out.ravel()

    def _tension(self, Qn: np.ndarray, Qt: np.ndarray, es: np.ndarray | None = None) -> np.ndarray:
        """Tension ratio against the current tooth: Q_n / F_s, or with the shear degraded along
        (``rho`` = k_n / k_t), the energy-equivalent force sqrt(max(Q_n, 0)^2 + rho Q_t^2) / F_s."""
        inv = self.inv_F if es is None else self.inv_F[es]
        if self.rho is None:
            return Qn * inv
        rho = self.rho if es is None else self.rho[es]
        return np.sqrt(np.maximum(Qn, 0.0) ** 2 + rho * Qt**2) * inv

    # -- the law protocol ----------------------------------------------------------------------
    def ratios(self, Qn: np.ndarray, Qt: np.ndarray, dead: np.ndarray) -> np.ndarray:
        """(m,) critical ratio per interface for the w = 1 solution (event at w = 1 / max):
        tension against the current tooth, and Mohr-Coulomb shear; -inf where nothing can
        happen (failed or gone)."""
        s = self._tension(Qn, Qt)
        if self.params.shear == "mohr_coulomb":
            c = self.c_now
            with np.errstate(divide="ignore", invalid="ignore"):
                st = (np.abs(Qt) - self.params.friction * np.maximum(-Qn, 0.0)) / c
            s = np.maximum(s, np.where(c > 0, st, -np.inf))
        s[dead | self.failed] = -np.inf
        return s

    def apply(
        self, crack: np.ndarray, k: np.ndarray, Qn: np.ndarray, Qt: np.ndarray, w: float
    ) -> LawChange:
        """One event at the interfaces ``crack``: each passes a tooth (or fails in shear). The
        dissipated energy: sum of (k_old - k_new) v^2 / 2 over the rows that lose stiffness, v
        from the w = 1 state, times w^2. ``k``: the current row stiffness (read only)."""
        p = self.params
        r = self.rows_per
        self.rounds[:] = 0  # a new event: friction starts over
        # the event's w_c = 1 / (the crack's largest ratio), for the per-interface energy
        tens = self._tension(Qn[crack], Qt[crack], crack)
        Y = float(np.max(tens, initial=0.0))
        shear_fail = np.zeros(len(crack), bool)
        if p.shear == "mohr_coulomb":
            c = self.c_now[crack]
            with np.errstate(divide="ignore", invalid="ignore"):
                sh = (np.abs(Qt[crack]) - p.friction * np.maximum(-Qn[crack], 0.0)) / c
            shear_fail = (c > 0) & (sh > tens)
            Y = max(Y, float(np.max(np.where(c > 0, sh, -np.inf), initial=0.0)))
        self.stage[crack] += 1
        self.stage[crack[shear_fail]] = self.n_teeth[crack[shear_fail]]
        done = crack[self.stage[crack] >= self.n_teeth[crack]]
        self.failed[done] = True
        self.kt_slip[done] = k[r * done + 1]  # friction starts from the shear stiffness it had
        if p.closure:
            # a shear failure in compression stays closed
            self.contact_set[done] = Qn[done] < 0
        live = crack[~self.failed[crack]]
        self.inv_F[live] = 1.0 / (self.R[live] * self.F_hat[self.stage[live]])
        self.c_now[crack] = self.cohesion[crack] * self._strength_fraction(crack)
        rows = (r * crack[:, None] + np.arange(r)).ravel()
        k_old = k[rows]
        k_new = self.rows(crack)
        # the shear rows share one stiffness: the shear's magnitude on the first of them, zero
        # on the others, gives their energy (3D: |Q_t|^2 = Q_t1^2 + Q_t2^2)
        zero = np.zeros(len(crack))
        q = np.column_stack([Qn[crack], Qt[crack]] + [zero] * (r - 2)).ravel()
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(k_old > 0, q / k_old, 0.0)
        # released by the stiffness drops (a contact that stiffens a row dissipates nothing)
        drop = np.maximum(k_old - k_new, 0.0) * v**2 / 2
        # the rows interface by interface; the sum in the order normals, then shears
        drop2 = drop.reshape(len(crack), r)
        energy = float(np.sum(drop2.T.ravel()))
        if Y > 0:
            self.released_by[crack] += drop2.sum(axis=1) / Y**2
        return LawChange(rows, k_new, done.copy(), energy * w**2)

    def candidates(self, gone: np.ndarray) -> np.ndarray:
        """Interfaces whose contact or slip can change: damaged and still in the system."""
        return np.flatnonzero((self.stage > 0) & ~gone)

    def contact(
        self, es: np.ndarray, vn: np.ndarray, Qn: np.ndarray, Qt: np.ndarray, held: np.ndarray
    ) -> Contact | None:
        """The change the solved state asks of the candidates ``es`` (openings ``vn``; forces
        Qn, Qt (m,)): closure flips (an interface ``held`` open stays open), then, on the set
        after them, friction slips; None when the state is consistent. Changes nothing."""
        p = self.params
        flip = np.zeros(0, np.int64)
        closed = np.zeros(0, bool)
        now = self.contact_set[es]
        if p.closure and len(es):
            # an opening within CONTACT_TOL of the largest is zero: it keeps its state (either
            # is consistent), so that round-off does not decide (an interface that slips to
            # vn = -1e-16 in one engine and 0.0 in another flipped only there)
            tol = CONTACT_TOL * float(np.max(np.abs(vn), initial=0.0))
            want = np.where(now, vn <= tol, vn < -tol) & ~held[es]
            moved = want != now
            flip, closed = es[moved], want[moved]
        slip = np.zeros(0, np.int64)
        kt = np.zeros(0)
        if p.cracked_shear == "friction" and len(es):
            after = self.contact_set.copy()
            after[flip] = closed
            fc = es[self.failed[es] & after[es]]
            bound = p.friction * np.maximum(-Qn[fc], 0.0)
            # a force within CONTACT_TOL of the largest is zero (an interface in contact at
            # vn = 0 carries round-off, 1e-15 of the largest force, that differs by engine)
            zero = CONTACT_TOL * max(np.max(np.abs(Qn)), np.max(np.abs(Qt)))
            over = np.abs(Qt[fc]) > bound * (1 + FRICTION_TOL) + zero
            slip = fc[over]
            if len(slip):
                # secant update; an interface over its bound again (its force direction set by
                # statics) is lowered faster, and slips freely after SLIP_ROUNDS rounds
                rounds = self.rounds[slip] + 1
                power = 2.0 ** (rounds - 1)
                factor = (bound[over] / np.abs(Qt[slip])) ** power
                kt = self.kt_slip[slip] * np.where(rounds >= SLIP_ROUNDS, 0.0, factor)
        if not len(flip) and not len(slip):
            return None
        return Contact(flip, closed, slip, kt)

    def commit(self, change: Contact) -> np.ndarray:
        """Take the change; returns the interfaces whose rows may have changed."""
        self.contact_set[change.flip] = change.closed
        self.rounds[change.slip] += 1
        self.kt_slip[change.slip] = change.kt
        return np.unique(np.concatenate([change.flip, change.slip]))

    def contact_key(self) -> bytes:
        return self.contact_set.tobytes()

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.contact_set.copy(), self.kt_slip.copy(), self.rounds.copy()

    def restore(self, snap: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """Back to a snapshot; returns the interfaces whose rows may have changed."""
        contact, kt, rounds = snap
        es = np.flatnonzero((contact != self.contact_set) | (kt != self.kt_slip))
        self.contact_set[:] = contact
        self.kt_slip[:] = kt
        self.rounds[:] = rounds
        return es

    def potential_change(self, change: Contact, vn: np.ndarray, k_normal: np.ndarray) -> float:
        """lbf in (per unit w^2): how much the potential energy of the solved state grows when
        its flipping interfaces take the stiffness their openings ``vn`` ask for (k_normal: their
        normal row stiffness now): sum of (k_asked - k_now) vn^2 / 2."""
        k_new = self._normal(change.flip, change.closed)
        return float(np.sum((k_new - k_normal) * vn * vn) / 2)

    def stats(self) -> LawStats:
        return LawStats(self.R.copy(), self.stage > 0, self.brittle)
