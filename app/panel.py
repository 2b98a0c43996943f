"""The side panel: scene inputs, run controls, event slider, live plots, status, legend, export.

The panel is ``server.gui``, so every browser sees the same controls and values (one shared
simulation). Callbacks are thin: they ask the Simulation and return. The worker assigns only the
event slider (an update without a client, ignored); scene inputs assigned in code (tests, the
revert of an invalid value) go through their callbacks like a browser's change.
"""

from __future__ import annotations

import html
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
import viser.uplot as vu

from rigidint.errors import RigidintError

from . import export
from .layers import BAND_LABELS, BAND_WIDTH, COLORS
from .simulation import Frame, Simulation

EVENT_HOLD_S = 0.5  # the worker leaves the event slider alone this long after a browser moved it
W_UNIT = 1e-3  # plots show w in 10^-3 in
E_UNIT = 1e-3  # and energies in 10^-3 lbf*in


def _hex(name: str) -> str:
    return "#{:02x}{:02x}{:02x}".format(*COLORS[name])


def legend_html() -> str:
    rows = []
    for k, (name, label) in enumerate(
        zip(("band40", "band60", "band80"), BAND_LABELS, strict=True)
    ):
        rows.append(
            f'<span style="display:inline-block;width:28px;height:{BAND_WIDTH[k] + 0.5:.1f}px;'
            f'background:{_hex(name)};vertical-align:middle"></span> Qn/R<sub>v</sub> {label}'
        )
    rows.append(f'<span style="color:{_hex("crack")}">&#8767;&#8767;</span> crack (wavy chord)')
    for name, label in (
        ("particle", "particle"),
        ("edge_particle", "supported / loaded particle"),
        ("left", "particle that left (or carries nothing)"),
    ):
        rows.append(
            f'<span style="display:inline-block;width:14px;height:14px;background:{_hex(name)};'
            f'border:1px solid #999;vertical-align:middle"></span> {label}'
        )
    for name, label in (
        ("support", "support (tension: bottom edge, u<sub>y</sub> = 0)"),
        ("load", "loaded (tension: top edge, u<sub>y</sub> = w)"),
        ("notch", "notch"),
    ):
        rows.append(
            f'<span style="display:inline-block;width:28px;height:5px;background:{_hex(name)};'
            f'vertical-align:middle"></span> {label}'
        )
    return '<div style="font-size:0.8em;line-height:1.6">' + "<br>".join(rows) + "</div>"


def status_markdown(info: dict[str, Any], error: str = "") -> str:
    if not info:
        return "building the specimen ..." + (f"\n\n**error:** {error}" if error else "")
    P_peak, w_peak = info["peak"]
    runs = info["runs"]
    state = "running" if info.get("running") and not info["finished"] else "paused"
    if info["finished"]:
        state = f"finished ({info['stop_reason']})"
    lines = [
        f"**{info['particles']} particles** ({info['generated']} generated), "
        f"**{info['interfaces']} interfaces**",
        f"{info['events']} events, {state}",
        f"event {info['shown']}: w = {info['w']:.4g} in, P = {info['P']:.4g} lbf; "
        f"{info['cracked']} cracked, {info['left']} left",
        f"peak {P_peak:.4g} lbf at w = {w_peak:.4g} in",
        f"{1e3 * info['time_per_event']:.2f} ms/event; rebuilt in "
        f"{1e3 * info['build_time']:.0f} ms (runs: packing {runs.get('packing', 0)}, "
        f"network {runs.get('network', 0)}, specimen {runs.get('specimen', 0)})",
    ]
    if error:
        lines.append(f"**error:** {html.escape(error)}")
    return "  \n".join(lines)


def curve_data(frame: Frame) -> tuple[np.ndarray, ...]:
    """P-w sawtooth: (w, P, shown) with w in 10^-3 in; two points per event (and a last x with
    no y, see _pad_x), the shown event marked."""
    h = frame.history
    n = len(h)
    w = np.zeros(2 * n + 1)
    P = np.zeros(2 * n + 1)
    if n:
        w[1::2] = w[2::2] = [ev.w for ev in h]
        P[1::2] = [ev.P_peak for ev in h]
        P[2::2] = [ev.P_after for ev in h]
    mark = np.full_like(P, np.nan)
    k = frame.shown
    idx = [0] if k == 0 else [2 * k - 1, 2 * k]
    mark[idx] = P[idx]
    return _pad_x((w / W_UNIT, P, mark))


def energy_data(frame: Frame) -> tuple[np.ndarray, ...]:
    """(w, W_f, energy released, shown W_f): one point per event, energies in 10^-3 lbf*in."""
    h = frame.history
    w = np.array([0.0] + [ev.w for ev in h]) / W_UNIT
    Wf = np.array([0.0] + [ev.W_f for ev in h]) / E_UNIT
    rel = np.array([0.0] + [ev.energy_released for ev in h]) / E_UNIT
    mark = np.full_like(Wf, np.nan)
    mark[frame.shown] = Wf[frame.shown]
    return _pad_x((w, Wf, rel, mark))


def _pad_x(data: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """One more x, 4 % beyond the largest, with no y: viser fits x to the data, and the mark
    of the newest event would sit on the plot's edge."""
    x = data[0]
    right = 1.04 * x.max() if x.max() > 0 else 1.0
    return (np.append(x, right), *(np.append(y, np.nan) for y in data[1:]))


def nice_ceiling(x: float) -> float:
    """The smallest of 1, 1.5, 2, 3, 5, 7.5 x 10^k at or above x (axis ranges change rarely)."""
    if not x > 0:
        return 1.0
    e = 10.0 ** np.floor(np.log10(x))
    for m in (1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0):
        if m * e >= x * (1 - 1e-12):
            return float(m * e)
    return float(10 * e)


def _scales(ymax: float) -> dict[str, vu.Scale]:
    # a fixed y range: uPlot's auto range turns NaN (the gaps of the "shown" marker) into NaN
    return {
        "x": vu.Scale(time=False, auto=True),
        "y": vu.Scale(auto=False, range=(0.0, ymax)),
    }


class Panel:
    def __init__(self, server: viser.ViserServer, sim: Simulation):
        self.server, self.sim = server, sim
        gui = server.gui
        gui.configure_theme(control_width="large", show_logo=False)
        gui.main_panel.dock_right()
        self.status = gui.add_markdown("building the specimen ...")
        self._last: dict[str, Any] = {}
        self._event_touched = 0.0  # time.monotonic() of a browser's last event-slider change

        with gui.add_folder("Run"):
            self.run = gui.add_button("Run", icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "Speed (events/s)",
                min=0,
                max=200,
                step=1,
                initial_value=sim._speed,
                hint="0 = as fast as the solver goes (frames are still throttled)",
            )
            self.event = gui.add_slider("Event", min=0, max=1, step=1, initial_value=0)
        self.plot_P = gui.add_uplot(
            data=(np.zeros(1), np.zeros(1), np.full(1, np.nan)),
            series=(
                vu.Series(label="w (1e-3 in)"),
                vu.Series(label="P (lbf)", stroke="#1f4e9c", width=2),
                vu.Series(
                    label="shown",
                    stroke="#d7141e",
                    width=3,
                    points=vu.Series_Points(show=True, size=9, fill="#d7141e"),
                ),
            ),
            title="Load P vs displacement w",
            scales=_scales(1.0),
            aspect=1.6,
            padding=(12, 24, 0, 0),
        )
        self.plot_E = gui.add_uplot(
            data=(np.zeros(1), np.zeros(1), np.zeros(1), np.full(1, np.nan)),
            series=(
                vu.Series(label="w (1e-3 in)"),
                vu.Series(label="W_f (1e-3 lbf in)", stroke="#2a7d2a", width=2),
                vu.Series(label="released", stroke="#d58a00", width=2),
                vu.Series(
                    label="shown",
                    stroke="#d7141e",
                    width=0,
                    points=vu.Series_Points(show=True, size=9, fill="#d7141e"),
                ),
            ),
            title="Fracture energy W_f and energy released vs w",
            scales=_scales(1.0),
            aspect=1.6,
            padding=(12, 24, 0, 0),
        )
        sc = sim.scene
        p = sc["particles"]
        self._width0 = sc["specimen"]["width"]  # the scene file's width ("auto" or a number)
        with gui.add_folder("Specimen"):
            self.gradation = gui.add_dropdown(
                "Gradation", options=("paper1987", "fuller"), initial_value=p["gradation"]
            )
            fuller = p["gradation"] == "fuller"
            self.d_max = gui.add_slider(
                "d_max (in)",
                min=0.6,
                max=3.0,
                step=0.05,
                initial_value=p["d_max"],
                disabled=not fuller,
            )
            self.d_min = gui.add_slider(
                "d_min (in)",
                min=0.2,
                max=1.5,
                step=0.05,
                initial_value=p["d_min"],
                disabled=not fuller,
            )
            self.q = gui.add_slider(
                "Fuller q",
                min=0.1,
                max=1.5,
                step=0.05,
                initial_value=p["q"],
                disabled=not fuller,
            )
            self.beta = gui.add_slider(
                "beta", min=1.05, max=1.6, step=0.01, initial_value=sc["interfaces"]["beta"]
            )
            self.notch = gui.add_slider(
                "Notch depth (in)", min=0.0, max=10.0, step=0.25, initial_value=sc["notch"]["depth"]
            )
            self.seed = gui.add_number("Seed", initial_value=p["seed"], min=0, step=1)
        with gui.add_folder("Legend"):
            gui.add_html(legend_html())
        with gui.add_folder("Export"):
            self.csv = gui.add_button("Curve (CSV)", icon=viser.Icon.DOWNLOAD)
            self.svg = gui.add_button("Picture (SVG)", icon=viser.Icon.DOWNLOAD)
            self.png = gui.add_button("Screenshot (PNG)", icon=viser.Icon.CAMERA)
        self._wire()

    # -- callbacks ---------------------------------------------------------------------------
    def _wire(self) -> None:
        sim = self.sim
        self.run.on_click(lambda _: sim.run())
        self.pause.on_click(lambda _: sim.pause())
        self.step.on_click(lambda _: sim.step())
        self.reset.on_click(lambda _: sim.reset())

        self.speed.on_update(lambda _: sim.set_speed(self.speed.value))

        @self.event.on_update
        def _(e: viser.GuiEvent) -> None:
            if e.client is not None:
                self._event_touched = time.monotonic()
                sim.show(int(self.event.value))

        self._bind(self.beta, "interfaces.beta", float)
        self._bind(self.notch, "notch.depth", float)
        self._bind(self.seed, "particles.seed", int)
        self._bind(self.d_max, "particles.d_max", float)
        self._bind(self.d_min, "particles.d_min", float)
        self._bind(self.q, "particles.q", float)
        self.gradation.on_update(self._on_gradation)

        self.csv.on_click(self._send(lambda f: ("rigidint_curve.csv", export.curve_csv(f))))
        self.svg.on_click(
            self._send(lambda f: ("rigidint_picture.svg", export.picture_svg(f).encode()))
        )

        @self.png.on_click
        def _(e: viser.GuiEvent) -> None:
            if e.client is None:
                return
            try:
                img = e.client.get_render(720, 720, transport_format="png", timeout=10.0)
            except Exception as exc:  # a client that left or cannot render
                e.client.add_notification("Screenshot failed", str(exc), auto_close_seconds=5)
                return
            e.client.send_file_download(
                "rigidint_view.png", export.png_bytes(img), save_immediately=True
            )

    def _on_gradation(self, e: viser.GuiEvent) -> None:
        """A preset; a Fuller grading needs a fixed width (the paper's is "auto": take the one
        packed now); switching back restores the scene file's width."""
        g = self.gradation.value
        sc = self.sim.scene
        if sc.get("particles.gradation") != g:
            changes: dict[str, Any] = {"particles.gradation": g}
            frame = self.sim.last_frame
            if g == "fuller" and sc.get("specimen.width") == "auto" and frame is not None:
                changes["specimen.width"] = round(frame.spec.packing.width, 2)
            if g == "paper1987" and self._width0 == "auto":
                changes["specimen.width"] = "auto"
            if not self._apply(e, changes, self.gradation):
                return  # (put back, which called this again)
        for h in (self.d_max, self.d_min, self.q):
            h.disabled = g != "fuller"

    def _bind(self, handle, key: str, cast: Callable[[Any], Any]) -> None:
        @handle.on_update
        def _(e: viser.GuiEvent) -> None:
            self._apply(e, {key: cast(handle.value)}, handle)

    def _apply(self, e: viser.GuiEvent, changes: dict[str, Any], handle) -> bool:
        """Ask for the changed scene; if invalid, tell that browser and put ``handle`` back."""
        try:
            self.sim.update_scene(**changes)
            return True
        except RigidintError as exc:
            self.sim.note_error(str(exc))
            if e.client is not None:
                e.client.add_notification(
                    "Not applied", str(exc), auto_close_seconds=6, color="red"
                )
            handle.value = self.sim.scene.get(next(iter(changes)))
            return False

    def _send(self, make: Callable[[Frame], tuple[str, bytes]]):
        def cb(e: viser.GuiEvent) -> None:
            frame = self.sim.last_frame
            if e.client is None or frame is None:
                return
            name, data = make(frame)
            e.client.send_file_download(name, data, save_immediately=True)

        return cb

    # -- from the worker ---------------------------------------------------------------------
    def update(self, frame: Frame) -> None:
        live = self.sim.info()
        info = dict(frame.info, running=live.get("running", False))
        error = live.get("error", "")
        if live.get("reverts", 0) != self._last.get("reverts", 0):
            self._last["reverts"] = live["reverts"]
            self.sync_inputs()
        text = status_markdown(info, error)
        if text != self._last.get("status"):
            self.status.content = text
            self._last["status"] = text
        n = len(frame.history)
        if self.event.max != max(n, 1):
            self.event.max = max(n, 1)
        # a frame drawn while a browser moves the slider must not move it back (the browser
        # would send that value as its own)
        touched = time.monotonic() - self._event_touched < EVENT_HOLD_S
        if self.event.value != frame.shown and not touched:
            self.event.value = frame.shown
        key = (frame.generation, n, frame.shown)
        if key != self._last.get("plots"):
            self._last["plots"] = key
            P = curve_data(frame)
            E = energy_data(frame)
            for plot, data, name in ((self.plot_P, P, "P"), (self.plot_E, E, "E")):
                top = nice_ceiling(1.05 * max(float(np.nanmax(d)) for d in data[1:]))
                if self._last.get(name) != top:
                    self._last[name] = top
                    plot.scales = _scales(top)
                plot.data = data

    def sync_inputs(self) -> None:
        """Put the scene inputs back to the scene asked for (after a build that failed)."""
        sc = self.sim.scene
        for handle, k in (
            (self.beta, "interfaces.beta"),
            (self.notch, "notch.depth"),
            (self.seed, "particles.seed"),
            (self.gradation, "particles.gradation"),
            (self.d_max, "particles.d_max"),
            (self.d_min, "particles.d_min"),
            (self.q, "particles.q"),
        ):
            if handle.value != sc.get(k):
                handle.value = sc.get(k)  # its callback sees no change: nothing rebuilds
