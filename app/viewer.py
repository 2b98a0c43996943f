"""One viewer: what one browser (or, in tests, the server) sees of a session: its view, its
panel, its selection and display units. A private session has one viewer; a shared one has one
per browser."""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser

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
        self.view = View(target, on_click=self.click)
        self.panel = Panel(self)
        if isinstance(target, viser.ClientHandle):
            target.camera.on_update(lambda _: self.view.on_camera())
        session.add_viewer(self.on_frame)

    @property
    def client_id(self) -> int | None:
        return self.target.client_id if isinstance(self.target, viser.ClientHandle) else None

    def on_frame(self, frame: Frame) -> None:
        with self._lock:
            if self._selection is not None and frame.spec is not self._sel_spec:
                self._selection = None  # another specimen: its ids mean other things
            sel = self._selection
            with self.target.atomic():
                self.view.update(frame, sel)
                self.panel.update(frame)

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

    def redraw(self) -> None:
        frame = self.session.last_frame
        if frame is not None:
            self.on_frame(frame)

    def close(self) -> None:
        self.session.remove_viewer(self.on_frame)
