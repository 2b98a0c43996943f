"""Who may connect to the explorer, and which frames of theirs reach viser (docs/security.md).

A websocket connection passes ``Gate.opened`` before viser reads its first frame:

- **Starting.** Until the explorer is built (``open``), every connection is closed ("starting":
  the page tries again).
- **Origin.** A browser's websocket carries the page's Origin. It must name this server:
  ``http://`` and the address the connection came in on (or ``localhost`` on loopback, or this
  machine's host name), with the port it came in on; or be one of ``allow_origins`` (a proxy's
  ``https://`` address, e.g.). A page of another site (a
  cross-site websocket) is refused. A client without an Origin is not a browser, so no web
  page can make it connect; the token is what keeps such clients out.
- **Token.** With a token, the websocket's query must carry it (``?token=...``; the page copies
  its own query there). A connection without it, or with another, is closed with a reason the
  page shows as a form; it was sent nothing, and none of its frames reached viser (those it
  sent with its handshake are dropped: the frame check is in place before the close).

Every frame of an accepted connection then passes ``Gate.frame`` before viser decodes it. It
is dropped unless it decodes as one of the ``ACCEPTED`` messages, with the fields and types that
message declares, finite numbers, a size within ``MAX_SMALL`` (a picture: ``MAX_FRAME``), and
the ``Guard``'s rate and value checks. So a ShareUrlRequest (a public tunnel), an upload, a form
message and anything else a browser could send is dropped. A dropped frame is logged as one line,
at most one per client address per LOG_EVERY_S (counting the rest).
"""

from __future__ import annotations

import dataclasses
import functools
import hmac
import ipaddress
import logging
import math
import socket
import threading
import time
import urllib.parse
from dataclasses import dataclass, field
from typing import Any

import msgspec

from . import _viser_compat as compat
from .guard import Guard

log = logging.getLogger("rigidint_app.gate")

m = compat.messages
#: what a browser may send: message class -> whether it counts as a fast message (the camera,
#: a download's acknowledgements) for the rate limit; everything else is dropped
ACCEPTED: dict[type, bool] = {
    m.ViewerCameraMessage: True,
    m.GuiUpdateMessage: False,
    m.SceneNodeClickMessage: False,
    m.ScenePointerMessage: False,
    m.GetRenderResponseMessage: False,  # the picture export's screenshot
    m.FileTransferPartAck: True,  # a download's acknowledgements
}
MAX_SMALL = 64 * 1024  # bytes: the largest frame, but for a screenshot
MAX_FRAME = 16 * 1024 * 1024  # bytes: a screenshot (a larger frame closes the connection)
MAX_PX = 16384  # a camera's image sides: 1 .. this
MAX_TEXT = 256  # characters in a message's names
LOG_EVERY_S = 60.0  # one log line per client address per this, at most

#: close codes (4000-4999: the application's) and reasons; the page shows the reason
STARTING = (1013, "rigidint: starting")
TOKEN_NEEDED = (4401, "rigidint: token needed")
WRONG_TOKEN = (4401, "rigidint: wrong token")
ORIGIN_REFUSED = (4403, "rigidint: origin not allowed")


@dataclass
class Client:
    address: str  # the remote address (the log's key)
    query: dict[str, str]  # the websocket's query (the page's own, see rigidint_app.page)


@dataclass
class _Said:
    t: float = -math.inf  # when the last line was logged
    more: int = 0  # drops since, not logged


@dataclass
class Gate:
    guard: Guard = field(default_factory=Guard)
    token: str | None = None
    allow_origins: frozenset[str] = frozenset()
    server: Any = None  # the ViserServer (make_server sets it)
    ready: bool = False
    #: counts, for tests: connections refused and frames dropped, by reason
    refused: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._clients: dict[int, Client] = {}
        self._said: dict[str, _Said] = {}

    def open(self, token: str | None = None, allow_origins: tuple[str, ...] = ()) -> None:
        """Accept connections from now on, with ``token`` (None: none needed) and the extra
        origins ``allow_origins`` (see ``origin``)."""
        self.token = token
        self.allow_origins = frozenset(origin(o) for o in allow_origins)
        _host_names()  # (looked up now, not on the event loop when the first browser comes)
        self.ready = True

    # -- connections ---------------------------------------------------------------------------
    async def opened(self, client_id: int, connection) -> None:
        # every frame passes ``frame`` from the start, a refused connection's too: frames it sent
        # with its handshake are buffered, and viser's reader would still hand them to viser's
        # handlers after the close below (a ShareUrlRequest without the token opened a tunnel)
        compat.check_frames(connection, client_id, self.frame)
        address = _address(connection)
        try:
            refusal = self.refusal(connection)
        except Exception:  # (a request too odd to read)
            refusal = ORIGIN_REFUSED
        if refusal is not None:
            with self._lock:
                self.refused[refusal[1]] = self.refused.get(refusal[1], 0) + 1
            if refusal is not STARTING:
                self._say(address, f"refused a connection from {address} ({refusal[1][10:]})")
            try:
                await connection.close(*refusal)
            except Exception:
                pass
            return
        with self._lock:
            self._clients[client_id] = Client(address, _query(connection.request.path))
        protocol = getattr(connection, "protocol", None)
        if protocol is not None and hasattr(protocol, "max_message_size"):
            protocol.max_message_size = MAX_FRAME  # (websockets: read per frame)

    def closed(self, client_id: int) -> None:
        with self._lock:
            self._clients.pop(client_id, None)
        self.guard.forget(client_id)

    def clients(self) -> int:
        """Connections accepted and not yet closed."""
        with self._lock:
            return len(self._clients)

    def query(self, client_id: int) -> dict[str, str]:
        """The query of a client's websocket (``token``, and what else its page's address
        holds); empty for one that is gone."""
        with self._lock:
            c = self._clients.get(client_id)
        return dict(c.query) if c is not None else {}

    def refusal(self, connection) -> tuple[int, str] | None:
        """Why ``connection`` is refused (its close code and reason), or None."""
        if not self.ready:
            return STARTING
        request = connection.request
        given_origin = request.headers.get("Origin")
        if given_origin is not None and not self.origin_ok(given_origin, connection):
            return ORIGIN_REFUSED
        if self.token is not None:
            given = _query(request.path).get("token")
            if given is None:
                return TOKEN_NEEDED
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return WRONG_TOKEN
        return None

    def origin_ok(self, given: str, connection) -> bool:
        """``given`` (an Origin header) names this server, as the connection reached it, or is
        one of ``allow_origins``."""
        try:
            o = origin(given)
        except ValueError:
            return False
        if o in self.allow_origins:
            return True
        u = urllib.parse.urlsplit(o)
        local = connection.local_address  # (the server serves http only: a page of it is http)
        ok = u.scheme == "http" and (u.port or 80) == local[1]
        return ok and (u.hostname or "") in own_names(local[0])

    # -- frames --------------------------------------------------------------------------------
    def frame(self, client_id: int, raw: object) -> bytes | None:
        """The frame to hand to viser (``raw``, or a corrected GUI update), or None: dropped."""
        with self._lock:
            c = self._clients.get(client_id)
        if c is None:
            return None
        try:
            why, out = self._check(client_id, raw)
        except Exception as e:  # (never out of viser's reader: it would end the connection)
            why, out = f"a frame that could not be checked ({type(e).__name__})", None
        if why is not None:
            self._drop(c.address, why)
            return None
        return out

    def _check(self, client_id: int, raw: object) -> tuple[str | None, bytes | None]:
        if not isinstance(raw, bytes):
            return "a text frame", None
        if not raw:
            return "an empty frame", None
        if len(raw) > MAX_FRAME:
            return f"a frame of {len(raw)} bytes", None
        try:
            mapping = msgspec.msgpack.decode(raw)
        except Exception:
            return "a frame that is not msgpack", None
        if not isinstance(mapping, dict):
            return f"a msgpack {type(mapping).__name__}, not a message", None
        name = mapping.pop("type", None)
        cls = _ACCEPTED_BY_NAME.get(name) if isinstance(name, str) else None
        if cls is None:
            kind = f"{name[:40]!r}" if isinstance(name, str) else "no type"
            return f"a message of {kind} (not accepted)", None
        limit = MAX_FRAME if cls is m.GetRenderResponseMessage else MAX_SMALL
        if len(raw) > limit:
            return f"a {name} of {len(raw)} bytes", None
        problem = _fields_problem(cls, mapping)
        if problem is None:
            try:
                message = compat.decode(raw)  # (as viser will: it must not raise there)
            except Exception:
                problem = "does not decode"
        if problem is not None:
            return f"a {name} that {problem}", None
        problem = _values_problem(message)
        if problem is not None:
            return f"a {name} with {problem}", None
        client = None
        if cls is m.GuiUpdateMessage and self.server is not None:
            client = self.server.get_clients().get(client_id)
        checked = self.guard.check(client_id, message, client, fast=ACCEPTED[cls])
        if checked is None:
            return None, None  # (the guard counts its own drops, and tells the browser)
        if checked is not message:
            return None, _encode_update(checked)
        return None, raw

    # -- the log -------------------------------------------------------------------------------
    def _drop(self, address: str, why: str) -> None:
        key = why.split(" (")[0] if why.startswith("a message of") else why
        with self._lock:
            self.dropped[key] = self.dropped.get(key, 0) + 1
        self._say(address, f"dropped {why} from {address}")

    def _say(self, address: str, text: str) -> None:
        """Log ``text``, unless a line for ``address`` went out less than LOG_EVERY_S ago."""
        now = time.monotonic()
        with self._lock:
            said = self._said.setdefault(address, _Said())
            if now - said.t < LOG_EVERY_S:
                said.more += 1
                return
            more, said.t, said.more = said.more, now, 0
            if len(self._said) > 1024:  # (forget addresses quiet for a while)
                for k in [k for k, s in self._said.items() if now - s.t > LOG_EVERY_S]:
                    del self._said[k]
        extra = f" (and {more} more in the last minute)" if more else ""
        log.warning("rigidint explorer: %s%s", text, extra)


_ACCEPTED_BY_NAME = {cls.__name__: cls for cls in ACCEPTED}
_FIELDS = {cls: {f.name: f for f in dataclasses.fields(cls) if f.init} for cls in ACCEPTED}


def _fields_problem(cls: type, mapping: dict) -> str | None:
    """What is wrong with ``mapping`` as the fields of ``cls`` (names and types, as viser's
    message declares them), or None."""
    fields = _FIELDS[cls]
    extra = set(mapping) - set(fields)
    if extra:
        return f"has unknown fields {sorted(map(str, extra))[:3]}"
    try:
        msgspec.convert(mapping, cls)
    except Exception as e:
        return f"has wrong fields ({str(e)[:80]})"
    return None


def _values_problem(message) -> str | None:
    """What is wrong with the values of a decoded message, or None."""
    if not _finite(message.__dict__):
        return "a number that is not finite"
    if isinstance(message, m.ViewerCameraMessage):
        if not (1 <= message.image_width <= MAX_PX and 1 <= message.image_height <= MAX_PX):
            return f"an image of {message.image_width} x {message.image_height} px"
        if not (0.0 < message.fov < math.pi and 0.0 < message.near < message.far):
            return "a field of view or clip planes out of range"
        if not (any(message.wxyz) and any(message.up_direction)):
            return "a zero orientation"
    elif isinstance(message, m.ScenePointerMessage):
        if len(message.screen_pos) > 2:
            return f"{len(message.screen_pos)} screen points"
    elif isinstance(message, m.SceneNodeClickMessage):
        if len(message.name) > MAX_TEXT or len(message.owner) > MAX_TEXT:
            return "a name too long"
    elif isinstance(message, m.GuiUpdateMessage):
        if len(message.uuid) > MAX_TEXT or len(message.updates) > 8:
            return "too many updates"
    elif isinstance(message, m.FileTransferPartAck):
        if message.transferred_bytes < 0 or message.total_bytes < 0:
            return "a negative size"
    return None


def _finite(v: object, depth: int = 0) -> bool:
    if isinstance(v, float):
        return math.isfinite(v)
    if depth > 4:
        return True
    if isinstance(v, dict):
        return all(_finite(x, depth + 1) for x in v.values())
    if isinstance(v, (list, tuple)):
        return all(_finite(x, depth + 1) for x in v)
    return True


def _encode_update(message) -> bytes:
    return msgspec.msgpack.encode(
        {"type": "GuiUpdateMessage", "uuid": message.uuid, "updates": message.updates}
    )


def _query(path: str) -> dict[str, str]:
    """A websocket path's query, first values (empty when it has more than 32 fields)."""
    try:
        q = urllib.parse.parse_qs(urllib.parse.urlsplit(path or "").query, max_num_fields=32)
    except ValueError:
        return {}
    return {k: v[0] for k, v in q.items()}


def _address(connection) -> str:
    try:
        return str(connection.remote_address[0])
    except Exception:
        return "?"


def origin(text: str) -> str:
    """``text`` as an origin ``scheme://host[:port]`` (lower case); ValueError when it is not
    one (a path, a query, another scheme)."""
    u = urllib.parse.urlsplit(text.strip().lower())
    if u.scheme not in ("http", "https") or not u.hostname or u.path not in ("", "/"):
        raise ValueError(f"not an origin (http://host:port): {text!r}")
    if u.query or u.fragment or u.username or u.password:
        raise ValueError(f"not an origin (http://host:port): {text!r}")
    _ = u.port  # (raises ValueError for a port that is not one)
    return f"{u.scheme}://{u.netloc}"


def own_names(local_ip: str) -> set[str]:
    """The names a browser may give this machine when it reached it at ``local_ip``: that
    address, ``localhost`` and the loopback addresses when it is a loopback one, and this
    machine's host names."""
    names = {local_ip.lower()}
    try:
        ip = ipaddress.ip_address(local_ip.split("%")[0])
    except ValueError:
        return names
    mapped = getattr(ip, "ipv4_mapped", None)
    if mapped is not None:
        ip = mapped
        names.add(str(ip))
    if ip.is_loopback:
        names |= {"localhost", "127.0.0.1", "::1"}
    names |= _host_names()
    return names


@functools.cache
def _host_names() -> frozenset[str]:
    """This machine's host name and fully qualified name (looked up once)."""
    names = set()
    for f in (socket.gethostname, socket.getfqdn):
        try:
            names.add(f().lower())
        except OSError:
            pass
    return frozenset(names)
