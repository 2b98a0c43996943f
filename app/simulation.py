"""The one simulation that every browser shares, stepped by a worker thread.

GUI callbacks only *ask* (``request_scene``, ``run``, ``step``, ...): they change a few fields
under ``self._cv`` and return at once. The worker owns the pipeline and the engine: it rebuilds
what a scene change affects (through ``rigidint.pipeline.Pipeline``), steps the engine, and hands
at most ``fps`` frames per second to ``on_frame``; events computed between two frames are not
drawn. A scene change or a reset is seen between two events, so a run is cancelled cleanly
within one event (a few ms for the paper's specimen).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rigidint.errors import RigidintError
from rigidint.model.pipeline import Pipeline, make_engine
from rigidint.model.specimen import Specimen
from rigidint.scene import Scene
from rigidint.solve.engine import Engine, State
from rigidint.solve.events import Event

from .layers import Cells, Lines, build_cells, build_lines, cell_classes

CELL_CACHE = 8  # (packing, beta) pairs whose cells are kept


@dataclass(frozen=True)
class Frame:
    """Everything one picture needs; built by the worker, read by the view."""

    generation: int  # bumps whenever the specimen or the run restarts
    spec: Specimen
    cells: Cells
    classes: np.ndarray  # (N,) str: cell class of each particle (see layers.cell_classes)
    lines: Lines
    state: State  # the shown event
    history: tuple[Event, ...]  # all events computed so far
    shown: int  # event on screen (0 = intact)
    info: dict[str, Any] = field(default_factory=dict)


class Simulation:
    """Scene -> specimen -> engine, with commands from any thread and one worker thread."""

    def __init__(
        self,
        scene: Scene,
        on_frame: Callable[[Frame], None] | None = None,
        *,
        fps: float = 30.0,
        speed: float = 20.0,
        autorun: bool = True,
    ):
        self.on_frame = on_frame
        self.fps = fps
        self._cv = threading.Condition()
        # -- guarded by _cv (written by callbacks and the worker) ---------------------------
        self._scene = scene  # the scene on screen (last one that built)
        self._pending: Scene | None = scene  # a scene to build next
        self._requested = scene  # the newest scene asked for (built, being built or pending)
        self._reverts = 0  # builds that failed, after which _requested went back to _scene
        self._reset = False
        self._running = autorun
        self._steps = 0  # single steps asked for
        self._speed = speed  # events per second; 0 = as fast as the solver goes
        self._shown: int | None = None  # None: follow the newest event
        self._redraw = True
        self._seq = 0  # commands given
        self._done = -1  # commands fully handled (built, stepped, drawn)
        self._stop = False
        self._error = ""
        self._info: dict[str, Any] = {}
        self.frames = 0  # frames handed to on_frame
        self.last_frame: Frame | None = None
        # -- owned by the worker ------------------------------------------------------------
        self.pipeline = Pipeline()
        self._engine: Engine | None = None
        # cells of the last few (packing, beta): a notch change keeps them, going back to a beta
        # seen before finds them; the packing is held so its id stays its own
        self._cells: dict[tuple[int, float], tuple[object, Cells]] = {}
        self._generation = 0
        self._step_time = 0.0  # s, solver time of the events of this run
        self._build_time = 0.0  # s, the last rebuild
        self._thread = threading.Thread(target=self._loop, name="rigidint-solver", daemon=True)

    def start(self) -> Simulation:
        """Start the worker (it builds the scene first)."""
        self._thread.start()
        return self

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
            if all(base.get(k) == v for k, v in dotted.items()):
                return base  # nothing changes: keep the run going
            scene = base.with_values(**dotted)
            self._pending = self._requested = scene
            self._seq += 1
            self._cv.notify_all()
            return scene

    def request_scene(self, scene: Scene) -> None:
        """Build ``scene`` (only the stages it changes) and restart the run."""
        self._command(_pending=scene, _requested=scene)

    def reset(self) -> None:
        """Back to event 0 of the same specimen, paused."""
        self._command(_reset=True, _shown=None, _running=False)

    def run(self) -> None:
        """Run (on from the newest event, which is shown again)."""
        self._command(_running=True, _shown=None, _redraw=True)

    def pause(self) -> None:
        self._command(_running=False)

    def step(self, n: int = 1) -> None:
        """Compute exactly n more events (pauses a run) and show the newest."""
        with self._cv:
            self._running = False
            self._steps += n
            self._shown = None
            self._seq += 1
            self._cv.notify_all()

    def set_speed(self, events_per_s: float) -> None:
        self._command(_speed=max(0.0, float(events_per_s)))

    def show(self, k: int | None) -> None:
        """Show event k (None: follow the newest); pauses a run so the event stays on screen."""
        if k is None:
            self._command(_shown=None, _redraw=True)
        else:
            self._command(_shown=int(k), _running=False, _redraw=True)

    def note_error(self, message: str) -> None:
        """Show ``message`` in the status until the next successful build."""
        self._command(_error=message, _redraw=True)

    def redraw(self) -> None:
        self._command(_redraw=True)

    def close(self, timeout: float = 5.0) -> None:
        self._command(_stop=True)
        self._thread.join(timeout)

    # -- queries (any thread) ----------------------------------------------------------------
    @property
    def scene(self) -> Scene:
        with self._cv:
            return self._requested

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
                if self._engine is None and self._done >= self._seq:
                    return False
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
            return True

    def history(self) -> tuple[Event, ...]:
        with self._cv:
            return self._info.get("history", ())

    # -- the worker --------------------------------------------------------------------------
    def _loop(self) -> None:
        next_frame = 0.0
        next_step = 0.0
        dirty = False
        while True:
            with self._cv:
                while True:
                    eng = self._engine
                    busy = (
                        self._pending is not None
                        or self._reset
                        or self._steps
                        or self._redraw
                        or dirty
                        or (self._running and eng is not None and not eng.finished)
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
                dirty |= self._redraw
                self._redraw = False
                running, speed = self._running, self._speed
            if pending is not None:
                dirty |= self._build(pending)
            elif reset and self._engine is not None:
                self._restart(self._engine.spec, self._scene)
                dirty = True
            eng = self._engine
            if eng is None:
                self._publish(seq, None)
                dirty = False
                continue
            now = time.perf_counter()
            if steps:
                for _ in range(steps):
                    if not self._step(eng):
                        break
                dirty = True
            elif running and not eng.finished:
                if speed > 0:
                    if now >= next_step:
                        self._step(eng)
                        dirty = True
                        next_step = max(next_step + 1.0 / speed, now - 0.1)
                else:  # as fast as it goes until the next frame is due
                    deadline = max(next_frame, now + 0.5 / self.fps)
                    while time.perf_counter() < deadline and self._pending is None:
                        if not self._step(eng):
                            break
                    dirty = True
            now = time.perf_counter()
            live = running and not eng.finished
            if dirty and (not live or now >= next_frame):
                self._draw(eng)
                next_frame = now + 1.0 / self.fps
                dirty = False
            self._publish(seq, eng, done=not dirty)
            if live or dirty:
                wake = min(next_frame if dirty else np.inf, next_step if speed > 0 else 0.0)
                delay = wake - time.perf_counter()
                if delay > 0:
                    with self._cv:
                        if self._seq == seq:
                            self._cv.wait(delay)

    def _build(self, scene: Scene) -> bool:
        t0 = time.perf_counter()
        try:
            spec = self.pipeline.specimen(scene)
        except Exception as e:  # RigidintError, or a solver bug: it must not kill the worker
            msg = str(e) if isinstance(e, RigidintError) else f"{type(e).__name__}: {e}"
            with self._cv:
                self._error = msg
                if self._requested is scene:  # nothing newer asked: back to the scene on screen
                    self._requested = self._scene
                    self._reverts += 1
            return True  # redraw: the status shows the error
        self._build_time = time.perf_counter() - t0
        with self._cv:
            self._scene, self._error = scene, ""
        self._restart(spec, scene)
        return True

    def _restart(self, spec: Specimen, scene: Scene) -> None:
        self._engine = make_engine(scene, spec)
        self._generation += 1
        self._step_time = 0.0
        with self._cv:
            self._shown = None

    def _step(self, eng: Engine) -> bool:
        t0 = time.perf_counter()
        try:
            ev = eng.step()
        except Exception as e:
            eng.finished, eng.stop_reason = True, f"error: {type(e).__name__}: {e}"
            with self._cv:
                self._error = eng.stop_reason
            return False
        self._step_time += time.perf_counter() - t0
        return ev is not None

    def _draw(self, eng: Engine) -> None:
        spec = eng.spec
        key = (id(spec.packing), spec.network.beta)
        if key not in self._cells:
            if len(self._cells) >= CELL_CACHE:
                del self._cells[next(iter(self._cells))]  # the oldest
            self._cells[key] = (spec.packing, build_cells(spec))
        cells = self._cells[key][1]
        n = len(eng.history)
        with self._cv:
            shown = n if self._shown is None else min(self._shown, n)
        state = eng.state_at(shown)
        frame = Frame(
            generation=self._generation,
            spec=spec,
            cells=cells,
            classes=cell_classes(spec, state.active),
            lines=build_lines(spec, state),
            state=state,
            history=tuple(eng.history),
            shown=shown,
            info=self._summary(eng, shown, state),
        )
        self.last_frame = frame
        if self.on_frame is not None:
            try:
                self.on_frame(frame)
            except Exception as e:  # a failed send (e.g. server closing) must not stop the run
                with self._cv:
                    self._error = f"view: {type(e).__name__}: {e}"
        self.frames += 1

    def _summary(self, eng: Engine, shown: int, state: State) -> dict[str, Any]:
        n = len(eng.history)
        spec = eng.spec
        return {
            "generation": self._generation,
            "particles": spec.n_kept,
            "generated": spec.n_generated,
            "interfaces": spec.m,
            "events": n,
            "shown": shown,
            "w": state.w,
            "P": state.P,
            "peak": eng.peak,
            "cracked": int(state.cracked.sum()),
            "left": int((~state.active & spec.kept).sum()),
            "time_per_event": self._step_time / n if n else 0.0,
            "build_time": self._build_time,
            "finished": eng.finished,
            "stop_reason": eng.stop_reason,
            "runs": dict(self.pipeline.runs or {}),
        }

    def _publish(self, seq: int, eng: Engine | None, done: bool = True) -> None:
        with self._cv:
            if eng is not None:
                self._info.update(
                    events=len(eng.history),
                    finished=eng.finished,
                    stop_reason=eng.stop_reason,
                    history=tuple(eng.history),
                    runs=dict(self.pipeline.runs or {}),
                )
                if self.last_frame is not None:
                    self._info.update(
                        {k: v for k, v in self.last_frame.info.items() if k != "events"}
                    )
                    self._info["drawn_events"] = self.last_frame.info["events"]
            if done:
                self._done = max(self._done, seq)
            self._cv.notify_all()
