"""One explorer session: a scene, its ``rigidint.Simulation`` and a worker thread that steps it.

GUI callbacks only *ask* (``update_scene``, ``run``, ``step``, ...): they change a few fields
under ``self._cv`` and return at once. The worker owns the simulation: it rebuilds what a scene
change affects (through one ``Pipeline``, shared by the simulations of this session), steps, and
hands at most ``fps`` frames per second to its viewers (one per browser that follows this session);
events computed between two frames are not drawn. A scene change or a reset is seen between two
events, so a run is cancelled cleanly within one event (a few ms for the paper's specimen).

Every frame is made from ``Simulation.state(k)`` of the shown event k, so every viewer draws the
engine's state at that event, whatever path led there. Event 0 is the intact specimen at the
first crack's load (the paper's Fig. 4 view): a new or reset run computes its first event at
once, so event 0 is the same picture on every path.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rigidint import Simulation
from rigidint.errors import RigidintError
from rigidint.model.specimen import Specimen
from rigidint.pipeline import Pipeline
from rigidint.scene import Scene
from rigidint.solve.engine import State
from rigidint.solve.events import Event

from .layers import Cells, Lines, build_lines, cell_classes, shared_cells
from .meshes3d import NO_CELLS, is_3d, lines3d

GHOSTS = 3  # previous runs whose curves stay on the plots
#: sessions that build a simulation or draw a frame at the same time, at most: the rest wait
#: their turn. 30 sessions rebuilding at once all held Python's lock in turns of a few ms,
#: and every numpy call that let it go waited a turn to get it back: the last of 30 β changes
#: came after 1.6-2.0 s with no limit, 1.1-1.2 s with 1 or 2 (one alone takes 35-38 ms;
#: ``python tests/measure.py sessions -n 30``)
BUILD_SLOTS = 2
_slots = threading.BoundedSemaphore(BUILD_SLOTS)


def _slotted(method):
    """``method``, run while holding one of the BUILD_SLOTS; skipped (False) for a session that
    was closed meanwhile: a browser that left while its session waited for a slot costs no
    build (3,000 browsers that came and went in 4 minutes queued a build each, and under load
    their threads and half-built simulations were still there minutes later)."""

    @functools.wraps(method)
    def run(self, *args, **kwargs):
        with _slots:
            if self._stop:
                return False
            return method(self, *args, **kwargs)

    return run


#: parameters of a model that a switch turns off, and the switch's value that does: a change
#: to one of them while off leaves the run as it is
INERT = {
    "interfaces.G_F": ("interfaces.softening", "brittle"),
    "interfaces.cohesion": ("interfaces.shear", "elastic"),
    "interfaces.friction": ("interfaces.shear", "elastic"),
}


def inert(key: str, switches: dict[str, Any]) -> bool:
    """Whether ``key`` is a parameter of a model switched off in ``switches``
    ({switch key: value})."""
    switch = INERT.get(key)
    return switch is not None and switches.get(switch[0]) == switch[1]


MAX_SPEED = 200.0  # events/s the speed control allows (0 = as fast as the solver goes)


@dataclass(frozen=True)
class Ghost:
    """The curves of a previous run, drawn faded after a change: P-w and W_f-w."""

    label: str  # what it was, e.g. "beta 1.2"
    w: np.ndarray  # (n,) in, one per event
    P_peak: np.ndarray  # (n,) lbf
    P_after: np.ndarray  # (n,) lbf
    W_f: np.ndarray  # (n,) lbf*in


@dataclass(frozen=True)
class Frame:
    """Everything one picture needs; built by the worker, read by the viewers."""

    generation: int  # bumps whenever the specimen or the run restarts
    scene: Scene  # the scene this simulation runs
    spec: Specimen
    cells: Cells
    classes: np.ndarray  # (N,) str: cell class of each particle (see layers.cell_classes)
    lines: Lines
    state: State  # the shown event
    history: tuple[Event, ...]  # all events computed so far
    shown: int  # event on screen (0 = intact)
    ghosts: tuple[Ghost, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)
    #: the scene file's description while the scene is the file's; else "" (written from the
    #: parameters by words.scene_words)
    description: str = ""

    @property
    def cracked_now(self) -> np.ndarray:
        """(c,) int64: the interfaces that crack at the shown event."""
        if self.shown == 0:
            return np.zeros(0, np.int64)
        return np.asarray(self.history[self.shown - 1].cracked, np.int64)


def change_label(old: Scene, new: Scene) -> str:
    """What a ghost was, in the words of the change: "beta 1.2", "seed 0, notch 0 in"."""
    names = {
        "interfaces.beta": ("beta", ""),
        "notch.depth": ("notch", " in"),
        "particles.seed": ("seed", ""),
        "particles.gradation": ("", ""),
        "particles.d_max": ("d_max", " in"),
        "particles.d_min": ("d_min", " in"),
        "particles.q": ("q", ""),
    }
    parts = []
    for k, (name, unit) in names.items():
        a = old.get(k)
        if a != new.get(k):
            parts.append(f"{name} {a:g}{unit}".strip() if name else str(a))
    return ", ".join(parts) or "previous run"


class Session:
    """Scene -> Simulation, with commands from any thread and one worker thread."""

    def __init__(
        self,
        scene: Scene,
        *,
        fps: float = 30.0,
        speed: float = 20.0,
        autorun: bool = False,
        ready: tuple[Simulation, State] | None = None,
    ):
        """``ready``: ``scene``'s simulation and its state at event 0, already built (with
        this session's ``pipeline``, set by the caller), to start from instead of building."""
        self.fps = fps  # frames per second at most (small specimens)
        self.frame_fps = fps  # this specimen's: fewer for a large one (see frame_rate)
        self._cv = threading.Condition()
        # -- guarded by _cv (written by callbacks and the worker) ---------------------------
        self._scene = scene  # the scene on screen (last one that built)
        self.original = scene  # the scene the session opened with (its description is its own)
        self._pending: Scene | None = scene  # a scene to build next
        self._requested = scene  # the newest scene asked for (built, being built or pending)
        self._reverts = 0  # builds that failed, after which _requested went back to _scene
        self._reset = False
        self._running = autorun
        self._steps = 0  # steps forward asked for
        self._back = 0  # steps back asked for
        self._speed = speed  # events per second; 0 = as fast as the solver goes
        self._shown: int | None = 0  # None: follow the newest event
        self._redraw = True
        self._seq = 0  # commands given
        self._done = -1  # commands fully handled (built, stepped, drawn)
        self._stop = False
        self._error = ""
        self._info: dict[str, Any] = {}
        self._viewers: list[Callable[[Frame], None]] = []
        self.frames = 0  # frames handed to the viewers
        self.last_frame: Frame | None = None
        # -- owned by the worker ------------------------------------------------------------
        self.pipeline = Pipeline()
        self._sim: Simulation | None = None
        self._ghosts: list[Ghost] = []
        self._generation = 0
        self._last_state: tuple[Simulation, int, State] | None = None
        self._ready = ready
        #: called by the worker before its first build (rigidint_app.explorer: wait for the
        #: explorer's own build of the scene, and take ``ready`` and ``pipeline`` from it)
        self.prepare: Callable[[], tuple[Simulation, State] | None] | None = None
        self._thread = threading.Thread(target=self._loop, name="rigidint-session", daemon=True)

    def start(self) -> Session:
        """Start the worker (it builds the scene first)."""
        self._thread.start()
        return self

    # -- viewers -----------------------------------------------------------------------------
    def add_viewer(self, viewer: Callable[[Frame], None]) -> None:
        """``viewer(frame)`` is called (by the worker) with every frame; it gets one at once."""
        with self._cv:
            self._viewers.append(viewer)
            self._redraw = True
            self._seq += 1
            self._cv.notify_all()

    def remove_viewer(self, viewer: Callable[[Frame], None]) -> None:
        with self._cv:
            if viewer in self._viewers:
                self._viewers.remove(viewer)

    @property
    def viewers(self) -> int:
        with self._cv:
            return len(self._viewers)

    # -- commands (any thread) ---------------------------------------------------------------
    def _command(self, **fields: Any) -> None:
        with self._cv:
            for k, v in fields.items():
                setattr(self, k, v)
            self._seq += 1
            self._cv.notify_all()

    def update_scene(self, **dotted: Any) -> Scene:
        """Change ``{"table.key": value}`` of the newest scene; raises RigidintError if invalid."""
        with self._cv:
            base = self._requested
            switches = {k: dotted.get(k, base.get(k)) for k, _ in INERT.values()}
            dotted = {k: v for k, v in dotted.items() if not inert(k, switches)}
            if all(base.get(k) == v for k, v in dotted.items()):
                return base  # nothing changes (or only a switched-off model): the run goes on
            scene = base.with_values(**dotted)
            self._pending = self._requested = scene
            self._steps = self._back = 0  # steps asked for before the change are void
            self._seq += 1
            self._cv.notify_all()
            return scene

    def request_scene(self, scene: Scene) -> None:
        """Build ``scene`` (only the stages it changes) and restart the run."""
        self._command(_pending=scene, _requested=scene, _steps=0, _back=0)

    def reset(self) -> None:
        """Back to event 0 of the same specimen, paused."""
        self._command(_reset=True, _shown=0, _running=False, _steps=0, _back=0)

    def run(self) -> None:
        """Run on from the newest event (shown again); a finished run replays from event 0."""
        self._command(_running=True, _shown=None, _redraw=True, _steps=0, _back=0)

    def pause(self) -> None:
        # a redraw: a frame drawn "running" while this came in must not stay on screen
        self._command(_running=False, _redraw=True)

    def step(self, n: int = 1) -> None:
        """n events on (pauses a run): the next computed one, or a new one at the newest."""
        with self._cv:
            self._running = False
            self._steps += n
            self._seq += 1
            self._cv.notify_all()

    def step_back(self, n: int = 1) -> None:
        """Show the event before the shown one (pauses a run)."""
        with self._cv:
            self._running = False
            self._back += n
            self._seq += 1
            self._cv.notify_all()

    def set_speed(self, events_per_s: float) -> None:
        v = float(events_per_s)
        self._command(_speed=min(MAX_SPEED, max(0.0, v)) if np.isfinite(v) else self._speed)

    def show(self, k: int | None) -> None:
        """Show event k (None: follow the newest; clamped to those computed); pauses a run."""
        if k is None:
            self._command(_shown=None, _redraw=True)
        else:
            self._command(_shown=max(0, int(k)), _running=False, _redraw=True, _steps=0)

    def clear_ghosts(self) -> None:
        with self._cv:
            self._clear_ghosts = True
            self._redraw = True
            self._seq += 1
            self._cv.notify_all()

    _clear_ghosts = False

    def redraw(self) -> None:
        self._command(_redraw=True)

    @property
    def worker(self) -> threading.Thread:
        """The thread that steps and draws (it ends soon after ``close``)."""
        return self._thread

    def close(self, timeout: float = 5.0) -> None:
        self._command(_stop=True)
        if self._thread.is_alive():
            self._thread.join(timeout)

    # -- queries (any thread) ----------------------------------------------------------------
    @property
    def scene(self) -> Scene:
        """The newest scene asked for."""
        with self._cv:
            return self._requested

    @property
    def speed(self) -> float:
        with self._cv:
            return self._speed

    def info(self) -> dict[str, Any]:
        """Counts, peak, shown state, timings, the last error: what the status shows."""
        with self._cv:
            return dict(self._info, error=self._error, running=self._running, reverts=self._reverts)

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until every command so far is built, stepped and drawn (a run: until it ends)."""
        end = time.monotonic() + timeout
        with self._cv:
            while self._done < self._seq or (self._running and not self._info.get("finished")):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
            return True

    def wait_frames(self, n: int = 1, timeout: float = 10.0) -> bool:
        """Wait until at least n frames were drawn (False: timeout, or no specimen could be
        built; ``info()["error"]`` says why)."""
        end = time.monotonic() + timeout
        with self._cv:
            while self.frames < n:
                if self._sim is None and self._done >= self._seq:
                    return False
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
            return True

    def history(self) -> tuple[Event, ...]:
        with self._cv:
            return self._info.get("history", ())

    @property
    def simulation(self) -> Simulation | None:
        """The simulation on screen (read it only while the session is idle)."""
        return self._sim

    # -- the worker --------------------------------------------------------------------------
    def _loop(self) -> None:
        next_frame = 0.0
        next_step = 0.0
        dirty = False
        while True:
            with self._cv:
                while True:
                    sim = self._sim
                    busy = (
                        self._pending is not None
                        or self._reset
                        or self._steps
                        or self._back
                        or self._redraw
                        or dirty
                        or (self._running and sim is not None)
                    )
                    if self._stop or busy:
                        break
                    self._done = self._seq
                    self._cv.notify_all()
                    self._cv.wait()
                if self._stop:
                    return
                seq = self._seq
                pending, self._pending = self._pending, None
                reset, self._reset = self._reset, False
                steps, self._steps = self._steps, 0
                back, self._back = self._back, 0
                clear, self._clear_ghosts = self._clear_ghosts, False
                dirty |= self._redraw
                self._redraw = False
                running, speed = self._running, self._speed
            if clear:
                self._ghosts.clear()
            if self.prepare is not None:
                prepare, self.prepare = self.prepare, None
                self._ready = prepare()
            if pending is not None:
                dirty |= self._build(pending)
            elif reset and self._sim is not None:
                self._restart(self._scene)
                dirty = True
            sim = self._sim
            if sim is None:
                self._publish(seq, None)
                dirty = False
                continue
            if running and sim.finished and self._following():
                sim = self._restart(self._scene)  # Run at the end: replay from event 0
                with self._cv:
                    self._shown = None
                dirty = True
            now = time.perf_counter()
            if steps or back:
                self._walk(sim, steps, back)
                dirty = True
            elif running and not sim.finished:
                if speed > 0:
                    if now >= next_step:
                        self._step(sim)
                        dirty = True
                        next_step = max(next_step + 1.0 / speed, now - 0.1)
                else:  # as fast as it goes until the next frame is due
                    deadline = max(next_frame, now + 0.5 / self.frame_fps)
                    while time.perf_counter() < deadline and self._pending is None:
                        if not self._step(sim):
                            break
                    dirty = True
            if running and sim.finished:
                with self._cv:
                    self._running = False  # the run is over: paused at its last event
                    # not idle until that last event is drawn and published (wait_idle must
                    # not wake on the draw's notify and read the info of the frame before)
                    self._done = min(self._done, seq - 1)
                dirty = True
            now = time.perf_counter()
            live = running and not sim.finished
            if dirty and (not live or now >= next_frame):
                self._draw(sim)
                next_frame = now + 1.0 / self.frame_fps
                dirty = False
            self._publish(seq, sim, done=not dirty)
            if live or dirty:
                wake = min(next_frame if dirty else np.inf, next_step if speed > 0 else 0.0)
                delay = wake - time.perf_counter()
                if delay > 0:
                    with self._cv:
                        if self._seq == seq:
                            self._cv.wait(delay)

    def _following(self) -> bool:
        with self._cv:
            return self._shown is None

    def _walk(self, sim: Simulation, steps: int, back: int) -> None:
        """Steps forward through computed events (computing at the newest), then back."""
        n = len(sim.engine.history)
        with self._cv:
            shown = n if self._shown is None else min(self._shown, n)
        for _ in range(steps):
            if shown < n:
                shown += 1
            elif self._step(sim):
                n += 1
                shown = n
            else:
                break
        shown = max(0, shown - back)
        with self._cv:
            self._shown = None if shown == n and not back else shown

    @_slotted
    def _build(self, scene: Scene) -> bool:
        ready, self._ready = self._ready, None
        if ready is not None and ready[0].scene is scene and len(ready[0].engine.history) <= 1:
            sim = ready[0]
            with self._cv:
                self._scene, self._error = scene, ""
            fresh = not sim.engine.history
            self._set(sim)
            if not fresh:  # (a state of event 0 made before the first event is not event 0's)
                self._last_state = (sim, 0, ready[1])  # (the first frame's state: see _draw)
            return True
        try:
            sim = Simulation(scene, pipeline=self.pipeline)
        except Exception as e:  # RigidintError, or a solver bug: it must not kill the worker
            msg = str(e) if isinstance(e, RigidintError) else f"{type(e).__name__}: {e}"
            with self._cv:
                self._error = msg
                if self._requested is scene:  # nothing newer asked: back to the scene on screen
                    self._requested = self._scene
                    self._reverts += 1
            return True  # redraw: the status shows the error
        old = self._sim
        if old is not None and old.engine.history and old.scene.values != scene.values:
            self._keep_ghost(old, change_label(old.scene, scene))
        with self._cv:
            self._scene, self._error = scene, ""
        self._set(sim)
        return True

    def _keep_ghost(self, sim: Simulation, label: str) -> None:
        h = sim.engine.history
        self._ghosts.append(
            Ghost(
                label=label,
                w=np.array([ev.w for ev in h]),
                P_peak=np.array([ev.P_peak for ev in h]),
                P_after=np.array([ev.P_after for ev in h]),
                W_f=np.array([ev.W_f for ev in h]),
            )
        )
        del self._ghosts[:-GHOSTS]

    def _restart(self, scene: Scene) -> Simulation:
        sim = Simulation(scene, pipeline=self.pipeline)  # every stage cached: engine only
        self._set(sim)
        return sim

    def _set(self, sim: Simulation) -> None:
        if not sim.engine.history and not sim.finished:
            self._step(sim)  # event 0 is drawn at the first crack's load (see the docstring)
        self._sim = sim
        self.frame_fps = frame_rate(self.fps, sim.specimen.m)
        self._generation += 1
        with self._cv:  # a new run shows event 0 (a running one follows its newest event)
            if self._shown is not None or not self._running:
                self._shown = 0

    def _step(self, sim: Simulation) -> bool:
        try:
            ev = sim.step()
        except Exception as e:
            eng = sim.engine
            eng.finished, eng.stop_reason = True, f"error: {type(e).__name__}: {e}"
            with self._cv:
                self._error = eng.stop_reason
            return False
        return ev is not None

    def cells_of(self, spec: Specimen) -> Cells:
        if is_3d(spec):  # (the 3D view draws spheres or power cells itself)
            return NO_CELLS
        return shared_cells(spec)  # (built once for every session: layers.shared_cells)

    @_slotted
    def _draw(self, sim: Simulation) -> None:
        spec = sim.specimen
        cells = self.cells_of(spec)
        history = tuple(sim.engine.history)
        n = len(history)
        with self._cv:
            shown = n if self._shown is None else min(self._shown, n)
            if self._shown is not None:
                self._shown = shown
            viewers = list(self._viewers)
            running = self._running
        last = self._last_state
        # an event's state never changes: a redraw of it (a browser joining, Pause, units) reuses
        # it (a past event is re-solved: 0.3-1 s for a 24k-interface specimen)
        state = last[2] if last and last[0] is sim and last[1] == shown else sim.state(shown)
        self._last_state = (sim, shown, state)
        same = sim.scene.values == self.original.values
        frame = Frame(
            generation=self._generation,
            scene=sim.scene,
            spec=spec,
            cells=cells,
            classes=cell_classes(spec, state.active),
            lines=lines3d(spec, state) if is_3d(spec) else build_lines(spec, state),
            state=state,
            history=history,
            shown=shown,
            ghosts=tuple(self._ghosts),
            info=self._summary(sim, shown, state, running),
            description=self.original.description if same else "",
        )
        self.last_frame = frame
        for viewer in viewers:
            try:
                viewer(frame)
            except Exception as e:  # a browser that left mid-send must not stop the others
                if not _closing(e):
                    with self._cv:
                        self._error = f"view: {type(e).__name__}: {e}"
        with self._cv:
            self.frames += 1
            self._cv.notify_all()

    def _summary(self, sim: Simulation, shown: int, state: State, running: bool) -> dict:
        n = len(sim.engine.history)
        spec = sim.specimen
        t = sim.timings
        return {
            "generation": self._generation,
            "particles": spec.n_kept,
            "generated": spec.n_generated,
            "interfaces": spec.m,
            "events": n,
            "shown": shown,
            "w": state.w,
            "P": state.P,
            "peak": sim.peak,
            "cracked": int(state.cracked.sum()),
            "left": int((~state.active & spec.kept).sum()),
            "time_per_event": t.get("run_s", 0.0) / n if n else 0.0,
            "finished": sim.finished,
            "stop_reason": sim.stop_reason,
            "running": running and not sim.finished,
            "runs": dict(self.pipeline.runs),
        }

    def _publish(self, seq: int, sim: Simulation | None, done: bool = True) -> None:
        with self._cv:
            if sim is not None:
                self._info.update(
                    events=len(sim.engine.history),
                    finished=sim.finished,
                    stop_reason=sim.stop_reason,
                    history=tuple(sim.engine.history),
                    runs=dict(self.pipeline.runs),
                )
                if self.last_frame is not None:
                    self._info.update(
                        {
                            k: v
                            for k, v in self.last_frame.info.items()
                            if k not in ("events", "running")
                        }
                    )
                    self._info["drawn_events"] = self.last_frame.info["events"]
            if done:
                self._done = max(self._done, seq)
            self._cv.notify_all()


FRAME_INTERFACES = 8000.0  # interfaces a browser redraws fps times a second at full rate
MIN_FPS = 5.0


def frame_rate(fps: float, m: int) -> float:
    """Frames per second for a specimen of m interfaces: ``fps`` up to FRAME_INTERFACES
    interfaces, then fewer (never under MIN_FPS), so that a software-rendered browser keeps up
    with a large specimen (a 24k-interface scene: 10 /s; each browser also takes a frame only
    when it has shown the one before, see rigidint_app.ack)."""
    return float(min(fps, max(MIN_FPS, fps * FRAME_INTERFACES / max(m, 1))))


def _closing(e: Exception) -> bool:
    """An error from sending to a browser that just left (not worth a status line)."""
    return type(e).__name__ in ("ConnectionClosed", "ConnectionClosedOK", "ConnectionClosedError")
