"""What a browser may send: every message of a client passes here before viser handles it.

- **Rate limit.** Each client has a token bucket; a message beyond it is dropped (the client is
  told once in a while), so a flood from one client cannot starve the others (viser runs GUI
  callbacks on one shared thread pool).
- **GUI updates.** Only a control's ``value`` may change, only for a control that exists and is
  enabled, and only to a value of the control's own type: a finite number (not NaN, not a
  string) for numbers and sliders, one of the options for a dropdown, a string of bounded
  length for text. Anything else is dropped before viser casts it (viser's cast raises and
  logs a traceback), and the control is put back in that browser. Numbers are clamped to the
  control's range here; the panel's callbacks check the rest.
- **Gate.** Until ``open_`` says so (e.g. a token given), a client's messages reach only the
  handles it was given (the token modal).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

from viser import _messages

MAX_TEXT = 200  # characters a text box may send


@dataclass
class Bucket:
    rate: float  # messages per second, sustained
    burst: float  # messages at once
    tokens: float = 0.0
    t: float = field(default_factory=time.monotonic)
    dropped: int = 0
    told: float = 0.0

    def __post_init__(self) -> None:
        self.tokens = self.burst

    def take(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        self.dropped += 1
        return False


class Guard:
    """Installed once per server (``install``) and per client (``watch``)."""

    def __init__(self, rate: float = 30.0, burst: float = 60.0, camera_rate: float = 240.0):
        self.rate, self.burst, self.camera_rate = rate, burst, camera_rate
        self._lock = threading.Lock()
        self._buckets: dict[int, tuple[Bucket, Bucket]] = {}
        self.dropped = 0  # messages dropped, all clients (tests)
        self.refused = 0  # GUI updates refused as malformed (tests)

    def _bucket(self, client_id: int, camera: bool) -> Bucket:
        with self._lock:
            b = self._buckets.get(client_id)
            if b is None:
                b = (Bucket(self.rate, self.burst), Bucket(self.camera_rate, self.camera_rate))
                self._buckets[client_id] = b
            return b[1] if camera else b[0]

    def forget(self, client_id: int) -> None:
        with self._lock:
            self._buckets.pop(client_id, None)

    def admit(self, client_id: int, message) -> bool:
        camera = isinstance(message, _messages.ViewerCameraMessage)
        ok = self._bucket(client_id, camera).take()
        if not ok:
            self.dropped += 1
        return ok

    def install(self, server) -> None:
        """Rate-limit the server-wide handlers too (camera messages, server-scoped GUI)."""
        ws = server._websock_server
        original = ws._handle_incoming_message

        async def guarded(client_id, message) -> None:
            if self.admit_server(client_id, message):
                await original(client_id, message)

        ws._handle_incoming_message = guarded

    def admit_server(self, client_id: int, message) -> bool:
        # the client-scoped handler below counts GUI messages; the server side sees the same
        # message: only camera messages are counted here
        if isinstance(message, _messages.ViewerCameraMessage):
            return self.admit(client_id, message)
        return True

    def watch(self, client, notify=None) -> None:
        """Check every message of ``client`` before its own (client-scoped) handlers."""
        conn = client._websock_connection
        original = conn._handle_incoming_message
        gui = client.gui

        async def guarded(client_id, message) -> None:
            if isinstance(message, _messages.ViewerCameraMessage):
                await original(client_id, message)
                return
            # the page's frame acknowledgements (rigidint_app.ack) count as camera messages
            ack = isinstance(message, _messages.GuiUpdateMessage) and _is_ack(gui, message)
            if ack and not self._bucket(client_id, True).take():
                return
            if not ack and not self.admit(client_id, message):
                b = self._bucket(client_id, False)
                now = time.monotonic()
                if notify is not None and now - b.told > 5.0:
                    b.told = now
                    notify("Too many changes", "Some were dropped; slow down a little.")
                return
            if isinstance(message, _messages.GuiUpdateMessage):
                message = self.check_update(gui, message)
                if message is None:
                    return
            await original(client_id, message)

        conn._handle_incoming_message = guarded

    def check_update(self, gui, message):
        """The message with its value checked (clamped), or None (dropped; the browser's control
        is put back)."""
        handle = gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None:
            return None
        impl = handle._impl
        props = impl.props
        updates = message.updates
        if set(updates) != {"value"} or getattr(props, "disabled", False):
            return self._put_back(impl)
        value = updates["value"]
        current = impl.value
        ok = True
        if isinstance(current, bool):
            ok = isinstance(value, bool)
        elif isinstance(current, (int, float)):
            ok = (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and math.isfinite(value)
            )
            if ok:
                lo, hi = getattr(props, "min", None), getattr(props, "max", None)
                if lo is not None:
                    value = max(lo, value)
                if hi is not None:
                    value = min(hi, value)
                if isinstance(current, int):
                    value = int(round(value))
        elif isinstance(current, str):
            options = getattr(props, "options", None)
            ok = isinstance(value, str) and len(value) <= MAX_TEXT
            if ok and options is not None:
                ok = value in options
        elif isinstance(current, tuple):
            ok = False  # no tuple-valued controls in this panel
        if not ok:
            return self._put_back(impl)
        # the value this message brings, for the panel's callbacks: viser runs them later on a
        # thread pool, when the handle may already hold another value (a refusal's or a frame's
        # put-back, or the next message's); see ``received``
        impl.received = value
        if value != updates["value"]:
            # clamped: the browser shows what it typed; send the value the server holds
            message = _messages.GuiUpdateMessage(message.uuid, {"value": value})
            impl.gui_api._websock_interface.queue_message(
                _messages.GuiUpdateMessage(impl.uuid, {"value": value})
            )
        return message

    def _put_back(self, impl):
        self.refused += 1
        impl.gui_api._websock_interface.queue_message(
            _messages.GuiUpdateMessage(impl.uuid, {"value": impl.value})
        )
        return None


def received(handle, e) -> object:
    """The value a GUI callback for event ``e`` should act on: the last value its browser sent
    (checked above), or the handle's own value for a change made at the server (``e.client`` is
    None: viser then calls the callbacks at once, in the assigning thread)."""
    if e.client is None:
        return handle.value
    return getattr(handle._impl, "received", handle.value)


def _is_ack(gui, message) -> bool:
    from .ack import ACK_LABEL

    handle = gui._gui_input_handle_from_uuid.get(message.uuid)
    return handle is not None and handle.label == ACK_LABEL
