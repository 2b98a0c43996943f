"""One viewer: what one browser (or, in tests, the server) sees of a session: its view, its
panel, its selection and display units. A private session has one viewer; a shared one has one
per browser."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import viser

from . import ack
from .ack import ACK_TIMEOUT_S, IN_FLIGHT, PACED_AHEAD
from .inspect import Pick, describe, pick
from .panel import Panel
from .session import Frame, Session
from .units import US, Units
from .view import View


class Viewer:
    def __init__(
        self,
        target,
        session: Session,
        *,
        shared: bool = False,
        may_lock: bool = False,
        on_lock: Callable[[Viewer, bool], None] | None = None,
    ):
        self.target = target  # viser.ClientHandle, or the ViserServer (tests)
        self.session = session
        self.shared = shared
        self.may_lock = may_lock
        self._on_lock = on_lock
        self.view_only = False
        self.units: Units = US
        self._lock = threading.Lock()
        self._selection: Pick | None = None
        self._sel_spec: object | None = None  # the specimen the selection belongs to
        # flow control (rigidint_app.ack): frames sent and acknowledged by the page, the time
        # of the last send, and the newest frame that waits for the acknowledgement
        self.sent_frames = 0
        self.acked = -1  # -1: this page never acknowledged (no script): every frame is sent
        self._sent_t = 0.0
        self.page_frame_s = 0.0  # the page's canvas frame time, as its acknowledgements say
        self._waiting: Frame | None = None
        self._asked: tuple[int, bool] | None = None  # (generation, running) of the last sent
        self._timer: threading.Timer | None = None
        self.skipped = 0  # frames replaced by a newer one while waiting (tests, measurements)
        self.view = View(target, on_click=self.click)
        self.panel = Panel(self)
        if isinstance(target, viser.ClientHandle):
            target.camera.on_update(lambda _: self._on_camera())
        session.add_viewer(self.on_frame)

    @property
    def client_id(self) -> int | None:
        return self.target.client_id if isinstance(self.target, viser.ClientHandle) else None

    def on_frame(self, frame: Frame) -> None:
        """Send ``frame`` to the browser, or keep it (the newest only) until the page shows the
        one in flight (see rigidint_app.ack)."""
        with self._lock:
            # a frame that shows what the user asked for (Pause, Run, Reset, a new specimen) goes
            # at once: the page draws the newest of the frames it holds, so it costs no backlog
            asked = (frame.generation, bool(frame.info.get("running")))
            paced = ack.flow_controlled(frame.spec.m)
            if paced and not self._may_send() and asked == self._asked:
                if self._waiting is not None:
                    self.skipped += 1
                self._waiting = frame
                self._arm()
                return
            self._send(frame)

    @property
    def caught_up(self) -> bool:
        """No frame waits for the page's acknowledgement: the browser got the newest."""
        with self._lock:
            return self._waiting is None

    def _may_send(self) -> bool:
        """Whether a frame may go now: the page never acknowledged (no script), fewer than
        IN_FLIGHT frames are unacknowledged, the last went out ACK_TIMEOUT_S ago, or (paced)
        fewer than PACED_AHEAD are and the last went out a page frame ago."""
        ahead = self.sent_frames - self.acked
        since = time.monotonic() - self._sent_t
        return (
            self.acked < 0
            or ahead < IN_FLIGHT
            or since >= ACK_TIMEOUT_S
            or (0 < self.page_frame_s <= since and ahead < PACED_AHEAD)
        )

    def _arm(self) -> None:  # (holding self._lock)
        """A timer for when the waiting frame may go without an acknowledgement."""
        paced = 0 < self.page_frame_s and self.sent_frames - self.acked < PACED_AHEAD
        wait = self.page_frame_s if paced else ACK_TIMEOUT_S
        if self._timer is not None:
            self._timer.cancel()
        delay = max(0.0, self._sent_t + wait - time.monotonic()) + 1e-3
        self._timer = threading.Timer(delay, self._flush)
        self._timer.daemon = True
        self._timer.start()

    def _send(self, frame: Frame) -> None:  # (holding self._lock)
        self._waiting = None
        self._asked = (frame.generation, bool(frame.info.get("running")))
        if self._selection is not None and frame.spec is not self._sel_spec:
            self._selection = None  # another specimen: its ids mean other things
        sel = self._selection
        self.sent_frames += 1
        self._sent_t = time.monotonic()
        with self.target.atomic():
            self.view.update(frame, sel)
            self.panel.update(frame, self.sent_frames, ack.flow_controlled(frame.spec.m))

    def on_ack(self, k: int, frame_s: float = 0.0) -> None:
        """The page has drawn frame k (its canvas frame takes ``frame_s``, 0: not known): send
        the frame that waits, if it may go."""
        with self._lock:
            self.acked = max(self.acked, min(k, self.sent_frames))
            if frame_s > 0:
                self.page_frame_s = frame_s
            self._send_waiting()

    def _flush(self) -> None:
        with self._lock:
            self._timer = None
            self._send_waiting()

    def _send_waiting(self) -> None:  # (holding self._lock)
        """Send the waiting frame if it may go now, else wait for when it may."""
        if self._waiting is not None:
            if self._may_send():
                self._send(self._waiting)
            else:
                self._arm()

    def allowed(self, e: viser.GuiEvent | None) -> bool:
        """Whether this viewer may change the run (not when another browser locked it)."""
        if self.view_only and e is not None and e.client is not None:
            e.client.add_notification(
                "View only", "Another browser locked the controls.", auto_close_seconds=4
            )
            return False
        return True

    def set_view_only(self, view_only: bool) -> None:
        self.view_only = view_only
        self.panel.set_view_only(view_only)

    def on_lock(self, locked: bool) -> None:
        if self._on_lock is not None:
            self._on_lock(self, locked)

    # -- selection and units (this viewer only) ------------------------------------------------
    def click(self, x: float, y: float) -> None:
        frame = self.session.last_frame
        if frame is None:
            return
        self.select(pick(frame.spec, (x, y)), frame.spec)

    def select(self, sel: Pick | None, spec: object | None = None) -> None:
        with self._lock:
            self._selection = sel
            frame = self.session.last_frame
            self._sel_spec = spec if spec is not None else (frame.spec if frame else None)
        self.redraw()

    @property
    def selection(self) -> Pick | None:
        return self._selection

    def describe(self, frame: Frame) -> str:
        sel = self._selection
        if sel is None:
            return "Click a particle or an interface."
        return describe(frame.spec, frame.state, frame.history, sel, self.units)

    def set_units(self, u: Units) -> None:
        self.units = u
        self.redraw()

    def _on_camera(self) -> None:
        self.view.on_camera()
        if self.view.widths_changed:  # the window's new shape: the quads at their new widths
            self.view.widths_changed = False
            self.redraw()

    def redraw(self) -> None:
        frame = self.session.last_frame
        if frame is not None:
            self.on_frame(frame)

    def close(self) -> None:
        self.session.remove_viewer(self.on_frame)
        with self._lock:
            self._waiting = None
            if self._timer is not None:
                self._timer.cancel()
