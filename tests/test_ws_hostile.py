"""Raw websocket clients (not browsers) against the explorer's gate (rigidint_app.gate,
docs/security.md): without the token a client is sent nothing and none of its frames is read;
another site's page is refused; a share tunnel or an upload is never opened; malformed frames
are dropped with one log line, no traceback; and a client's resources go when it goes, even one
that leaves before its viewer is built."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import os
import random
import threading
import time

import msgspec
import pytest
import viser
import websockets
import zstandard
from helpers import wait_for
from measure import camera_fields
from rigidint_app import build_app, gate
from rigidint_app._viser_compat import uuid_of
from rigidint_app.explorer import TRIM_AFTER_S, trim_pending
from rigidint_app.page import make_server

PROTO = f"viser-v{viser.__version__}"
TOKEN = "s3cret-t0ken"
ALLOWED = "http://teacher-pc.local:8080"
#: the soak's connect/disconnect cycles (CI: a few dozen; by hand: RIGIDINT_SOAK=3000)
SOAK = int(os.environ.get("RIGIDINT_SOAK", "40"))


def camera(height: int = 600, width: int = 800, **change) -> dict:
    return {**camera_fields(height, width), **change}


def enc(message: dict) -> bytes:
    return msgspec.msgpack.encode(message)


def types_in(frame: bytes) -> list[str]:
    """The message types in one of viser's frames (zstd-compressed msgpack, then binaries)."""
    size = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + size])
    return [m["type"] for m in msgspec.msgpack.decode(inner)["messages"]]


class Explorer:
    def __init__(self, **kw):
        self.server = make_server("127.0.0.1", 0)
        self.app = build_app(self.server, **kw)
        self.port = self.server.get_port()

    def url(self, token: str | None = TOKEN) -> str:
        return f"ws://127.0.0.1:{self.port}/" + (f"?token={token}" if token else "")

    def close(self) -> None:
        self.app.close()
        self.server.stop()


@pytest.fixture(scope="module")
def explorer():
    e = Explorer(token=TOKEN, allow_origins=(ALLOWED,))
    yield e
    e.close()


async def connect(url: str, origin: str | None = None, **kw):
    headers = {"Origin": origin} if origin else None
    return await websockets.connect(
        url, subprotocols=[PROTO], additional_headers=headers, max_size=None, **kw
    )


async def frames_until_closed(ws, timeout: float = 10.0) -> list:
    got = []
    try:
        while True:
            got.append(await asyncio.wait_for(ws.recv(), timeout))
    except websockets.ConnectionClosed:
        pass
    return got


async def frames_for(ws, seconds: float) -> list:
    got = []
    end = time.monotonic() + seconds
    try:
        while (left := end - time.monotonic()) > 0:
            try:
                got.append(await asyncio.wait_for(ws.recv(), left))
            except TimeoutError:
                break
    except websockets.ConnectionClosed:
        pass
    return got


def test_without_the_token_a_client_is_sent_nothing_and_heard_by_no_one(explorer):
    async def main():
        ok = await connect(explorer.url())
        await ok.send(enc(camera()))
        assert wait_for(lambda: len(explorer.app.viewers) == 1)
        await frames_for(ok, 1.0)  # (the explorer's first picture)
        viewers = dict(explorer.app.viewers)
        for given, reason in ((None, "token needed"), ("wrong", "wrong token")):
            bad = await connect(explorer.url(given))
            try:  # (sent before the close arrives, if it is quick enough: never read)
                await bad.send(enc(camera()))
                await bad.send(enc({"type": "GuiFormDirtyMessage", "uuid": "x", "dirty": True}))
            except websockets.ConnectionClosed:
                pass
            assert await frames_until_closed(bad) == []
            assert (bad.close_code, bad.close_reason) == (4401, f"rigidint: {reason}")
        # the authenticated browser heard nothing of theirs, and nothing was built for them
        heard = [t for f in await frames_for(ok, 1.0) for t in types_in(f)]
        assert "GuiFormDirtyMessage" not in heard
        assert dict(explorer.app.viewers) == viewers
        # its own form message is dropped too (viser would broadcast it to every browser)
        other = await connect(explorer.url())
        await other.send(enc(camera()))
        assert wait_for(lambda: len(explorer.app.viewers) == 2)
        await other.send(enc({"type": "GuiFormDirtyMessage", "uuid": "x", "dirty": True}))
        heard = [t for f in await frames_for(ok, 1.0) for t in types_in(f)]
        assert "GuiFormDirtyMessage" not in heard
        for ws in (ok, other):
            await ws.close()

    asyncio.run(main())
    assert wait_for(lambda: not explorer.app.viewers)
    assert explorer.server.gate.refused["rigidint: token needed"] >= 1
    assert explorer.server.gate.refused["rigidint: wrong token"] >= 1


def test_only_pages_of_this_server_or_an_allowed_origin_connect(explorer):
    p = explorer.port

    async def outcome(origin: str | None) -> int | None:
        ws = await connect(explorer.url(), origin)
        got = await frames_for(ws, 0.5)
        code = ws.close_code
        await ws.close()
        return code if not got else None  # None: accepted (it was sent the explorer)

    async def main():
        refused = ("http://evil.example", f"http://evil.example:{p}", f"http://127.0.0.1:{p + 1}")
        for o in (*refused, f"https://localhost:{p}", "null", "file://", f"ftp://127.0.0.1:{p}"):
            assert await outcome(o) == 4403, o
        for o in (None, f"http://127.0.0.1:{p}", f"http://localhost:{p}", ALLOWED):
            assert await outcome(o) is None, o

    asyncio.run(main())


def test_a_share_tunnel_or_an_upload_is_never_opened(explorer, monkeypatch):
    asked = []
    monkeypatch.setattr(explorer.server, "request_share_url", lambda *a, **k: asked.append(1))
    g = explorer.server.gate
    before = dict(g.dropped)

    async def main():
        ws = await connect(explorer.url())
        await ws.send(enc(camera()))
        await ws.send(enc({"type": "ShareUrlRequest"}))
        await ws.send(enc({"type": "ShareUrlDisconnect"}))
        start = {
            "type": "FileTransferStartUpload",
            "source_component_uuid": "x",
            "transfer_uuid": "t",
            "filename": "a.bin",
            "mime_type": "application/octet-stream",
            "part_count": 20,
            "size_bytes": 20 * 2**20,
        }
        await ws.send(enc(start))
        part = {"type": "FileTransferPart", "source_component_uuid": "x", "transfer_uuid": "t"}
        for k in range(20):
            await ws.send(enc({**part, "part_index": k, "content": os.urandom(2**20)}))
        assert await frames_for(ws, 1.0)  # still connected, and served
        # a frame beyond MAX_FRAME closes the connection (websockets: 1009, message too big)
        await ws.send(enc({**part, "part_index": 0, "content": bytes(gate.MAX_FRAME + 1)}))
        await frames_until_closed(ws)
        assert ws.close_code == 1009

    asyncio.run(main())
    time.sleep(0.5)
    assert asked == []
    new = {k: v - before.get(k, 0) for k, v in g.dropped.items()}
    assert new["a message of 'ShareUrlRequest'"] == 1
    assert new["a message of 'ShareUrlDisconnect'"] == 1
    assert new["a message of 'FileTransferStartUpload'"] == 1
    assert new["a message of 'FileTransferPart'"] == 20


def test_a_refused_client_reaches_no_handler_with_what_it_sent_first(explorer, monkeypatch):
    """Frames a client sends with its handshake are buffered before the gate closes it: they
    must not reach viser's handlers either (a ShareUrlRequest without the token, sent at once,
    opened the tunnel in 4 of 10 tries)."""
    asked = []
    monkeypatch.setattr(explorer.server, "request_share_url", lambda *a, **k: asked.append(1))

    async def main():
        for k in range(20):
            ws = await connect(explorer.url(None if k % 2 else "wrong"))
            with contextlib.suppress(websockets.ConnectionClosed):
                await ws.send(enc({"type": "ShareUrlRequest"}))
                await ws.send(enc({"type": "ShareUrlDisconnect"}))
            assert await frames_until_closed(ws) == []
            assert ws.close_code == 4401

    asyncio.run(main())
    time.sleep(0.5)
    assert asked == []


def malformed_frames() -> list[tuple[str, bytes | str]]:
    rng = random.Random(0)
    nan = camera(fov=math.nan)
    return [
        ("empty binary", b""),
        ("text frame", "hello"),
        ("msgpack int", enc(5)),
        ("msgpack list", enc([1, 2, 3])),
        ("unknown type", enc({"type": "NoSuchMessage"})),
        ("missing type", enc({"uuid": "x"})),
        ("type not a string", enc({"type": 7})),
        ("NaN camera", enc(nan)),
        ("infinite camera", enc(camera(position=[0.0, math.inf, 1.0]))),
        ("camera of height 0", enc(camera(height=0))),
        ("camera of width 0", enc(camera(width=0))),
        ("camera without fields", enc({"type": "ViewerCameraMessage"})),
        ("camera with a string", enc(camera(fov="wide"))),
        ("camera with an extra field", enc(camera(extra=1))),
        ("4e9-element array header", b"\xdd\xee\x6b\x28\x00"),
        ("4e9-entry map header", b"\xdf\xee\x6b\x28\x00"),
        ("4e9-byte string header", b"\xdb\xee\x6b\x28\x00"),
        ("invalid UTF-8", b"\x81\xa4type\xa3\xff\xfe\xfd"),
        ("ext type", b"\x81\xa4type\xc7\x01\x05a"),
        ("ext at top", b"\xc7\x05\x01abcde"),
        ("GUI update not a dict", enc({"type": "GuiUpdateMessage", "uuid": "x", "updates": 3})),
        (
            "click with NaN",
            enc(
                {
                    "type": "SceneNodeClickMessage",
                    "name": "/cells",
                    "instance_index": None,
                    "ray_origin": [0.0, 0.0, math.nan],
                    "ray_direction": [0.0, 0.0, -1.0],
                    "screen_pos": [0.5, 0.5],
                    "modifier": None,
                    "owner": "x",
                }
            ),
        ),  # fmt: skip
        ("10 MB garbage", bytes(rng.getrandbits(8) for _ in range(4096)) * 2560),
    ]


def test_malformed_frames_are_dropped_with_one_log_line(explorer, capfd, caplog):
    caplog.set_level(logging.WARNING)
    g = explorer.server.gate
    g._said.clear()  # (a fresh minute for this client's address)
    frames = malformed_frames()

    async def main():
        ws = await connect(explorer.url())
        await ws.send(enc(camera()))
        assert wait_for(lambda: len(explorer.app.viewers) == 1)
        viewer = next(iter(explorer.app.viewers.values()))
        before = sum(g.dropped.values())
        for _, f in frames:
            await ws.send(f)
        assert wait_for(lambda: sum(g.dropped.values()) - before == len(frames), 10), g.dropped
        # still served: a Step from this client goes through
        step = {"type": "GuiUpdateMessage", "uuid": uuid_of(viewer.panel.step)}
        await ws.send(enc({**step, "updates": {"value": True}}))
        assert wait_for(lambda: viewer.session.info().get("events") == 1, 30)
        await ws.close()

    asyncio.run(main())
    lines = [r for r in caplog.records if r.name == "rigidint_app.gate"]
    assert len(lines) == 1 and "dropped" in lines[0].getMessage()
    err = capfd.readouterr().err
    assert "Traceback" not in err and "ZeroDivisionError" not in err, err
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def test_connections_are_refused_until_the_explorer_is_built():
    server = make_server("127.0.0.1", 0)
    try:

        async def main():
            ws = await connect(f"ws://127.0.0.1:{server.get_port()}/")
            assert await frames_until_closed(ws) == []
            return ws.close_code, ws.close_reason

        assert asyncio.run(main()) == gate.STARTING
    finally:
        server.stop()


def test_every_client_resource_goes_with_the_client(explorer):
    """Connect, say hello (a camera message) and leave, SOAK times; a third of them within a few
    ms (before viser has run the connect callback: the race that left a session per client)."""
    app, g = explorer.app, explorer.server.gate
    assert wait_for(lambda: not app.viewers and g.clients() == 0)
    # (sessions that earlier tests in this process left open keep their threads: not this
    # explorer's clients')
    others = {t for t in threading.enumerate() if t.name.startswith("rigidint-session")}

    async def cycle(k: int) -> None:
        ws = await connect(explorer.url())
        await ws.send(enc(camera()))
        if k % 3:
            await asyncio.sleep(random.Random(k).uniform(0.0, 0.05))
        await ws.close()

    def settled() -> bool:
        return (
            not app.viewers
            and not app.sessions
            and g.clients() == 0
            and g.guard.clients() == 0
            and not explorer.server.get_clients()
        )

    async def cycles(n: int) -> None:
        for k in range(n):
            await cycle(k)

    asyncio.run(cycles(10))  # warm-up: viser's thread pool grows to what it keeps
    assert wait_for(settled, 30)
    assert wait_for(lambda: not workers(others) and not trim_pending(), 10 * TRIM_AFTER_S)
    time.sleep(0.5)
    threads0, rss0, t0 = own_threads(), rss_mib(), time.monotonic()
    asyncio.run(cycles(SOAK))
    assert wait_for(settled, 60), (len(app.viewers), len(app.sessions), g.clients())
    assert wait_for(lambda: own_threads() <= threads0, 30), sorted(_own_names())
    # the freed memory goes back to the system once the closed sessions' threads have ended
    assert wait_for(lambda: not trim_pending(), 10 * TRIM_AFTER_S)
    time.sleep(0.5)
    rss1 = rss_mib()
    print(
        f"{SOAK} connect/disconnect cycles in {time.monotonic() - t0:.0f} s: RSS {rss0:.0f} -> "
        f"{rss1:.0f} MiB, threads {threads0} -> {own_threads()} (+ viser's pool: {POOL} at most)"
    )
    assert rss1 < rss0 + 50
    pool = [t for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor-")]
    assert len(pool) <= POOL  # (viser's callback pool: it keeps up to POOL threads)


POOL = 32  # viser's callback thread pool's size (viser 1.1: ThreadPoolExecutor(max_workers=32))


def _own_names() -> list[str]:
    return [t.name for t in threading.enumerate() if not t.name.startswith("ThreadPoolExecutor-")]


def rss_mib() -> float:
    for line in open("/proc/self/status").read().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS in /proc/self/status")


def workers(others: tuple | set = ()) -> list[str]:
    """The sessions' worker threads still running (but ``others``)."""
    return [
        t.name
        for t in threading.enumerate()
        if t.name.startswith("rigidint-session") and t not in others
    ]


def own_threads() -> int:
    """Threads but those of viser's callback pool (which grows to POOL and stays)."""
    return len(_own_names())
