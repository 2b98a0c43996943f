"""One staged pipeline, each stage a pure function of the one before.

    Scene -> Packing (specimen size, gradation, seed) -> Network (beta) -> Specimen (notch,
    material) -> Engine

``Pipeline`` remembers the inputs of each stage and re-runs a stage only when its own inputs (or
an earlier stage) changed: beta re-runs Network and after, the notch only Specimen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .engine import Engine
from .events import StopRules
from .gradation import Gradation
from .io import read_particles
from .network import Network, build_network
from .packing import Packing, pack
from .scene import Scene
from .specimen import TENSION, Material, Notch, Specimen, Support, build_specimen


def packing_key(scene: Scene) -> tuple:
    s, p = scene["specimen"], scene["particles"]
    if p["file"]:
        return ("file", p["file"], s["width"], s["height"])
    return (
        s["width"],
        s["height"],
        p["gradation"],
        p["seed"],
        p["d_min"],
        p["d_max"],
        p["q"],
        p["aggregate_fraction"],
        tuple(p["gap"]),
    )


def gradation(scene: Scene) -> Gradation:
    """The scene's size distribution."""
    p = scene["particles"]
    fraction = p["aggregate_fraction"]
    return Gradation(
        p["gradation"], p["d_min"], p["d_max"], p["q"], None if fraction == "auto" else fraction
    )


def make_packing(scene: Scene) -> Packing:
    s, p = scene["specimen"], scene["particles"]
    width = None if s["width"] == "auto" else s["width"]
    if p["file"]:
        return read_particles(p["file"], width, s["height"])
    return pack(gradation(scene), width, s["height"], p["seed"], tuple(p["gap"]))


def make_specimen(scene: Scene, packing: Packing, network: Network) -> Specimen:
    n, m = scene["notch"], scene["material"]
    notch = Notch(
        n["depth"],
        None if n["y"] == "auto" else n["y"],
        n["edge"],
        None if n["x"] == "auto" else n["x"],
    )
    sups = tuple(
        Support(
            e["region"] if isinstance(e["region"], str) else tuple(e["region"]),
            e["ux"],
            e["uy"],
            e["rotation"],
            e["anchor"],
        )
        for e in scene["supports"]
    )
    material = Material(m["E"], m["G"], m["ft"])
    thickness = scene["specimen"]["thickness"]
    return build_specimen(packing, network, material, notch, thickness, sups or TENSION)


def stop_rules(scene: Scene) -> StopRules:
    r = scene["run"]
    return StopRules(
        max_events=r["max_events"] or None,
        w_max=r["w_max"] or None,
        w_max_over_peak=r["w_max_over_peak"] or None,
        stop_load_ratio=r["stop_load_ratio"] or None,
    )


def make_engine(scene: Scene, spec: Specimen, engine: str | None = None) -> Engine:
    r = scene["run"]
    return Engine(spec, stop_rules(scene), engine or r["engine"], batch_tol=r["batch_tol"])


@dataclass
class Pipeline:
    """Cached stages; ``specimen(scene)`` re-runs only what the change affects."""

    _keys: dict[str, Any] | None = None
    _packing: Packing | None = None
    _network: Network | None = None
    _specimen: Specimen | None = None
    runs: dict[str, int] | None = None  # how often each stage ran (for tests and the status)

    def __post_init__(self) -> None:
        self._keys = {}
        self.runs = {"packing": 0, "network": 0, "specimen": 0}

    def specimen(self, scene: Scene) -> Specimen:
        keys = self._keys
        assert keys is not None and self.runs is not None
        pk = packing_key(scene)
        if self._packing is None or keys.get("packing") != pk:
            self._packing, self._network, self._specimen = make_packing(scene), None, None
            keys["packing"] = pk
            self.runs["packing"] += 1
        nk = scene["interfaces"]["beta"]
        if self._network is None or keys.get("network") != nk:
            self._network, self._specimen = build_network(self._packing, nk), None
            keys["network"] = nk
            self.runs["network"] += 1
        sk = (
            tuple(scene["notch"].values()),
            tuple(scene["material"].values()),
            scene["specimen"]["thickness"],
            repr(scene["supports"]),
        )
        if self._specimen is None or keys.get("specimen") != sk:
            self._specimen = make_specimen(scene, self._packing, self._network)
            keys["specimen"] = sk
            self.runs["specimen"] += 1
        return self._specimen

    @property
    def packing(self) -> Packing | None:
        return self._packing

    @property
    def network(self) -> Network | None:
        return self._network


def build(scene: Scene) -> Specimen:
    """Scene -> Specimen, all stages."""
    return Pipeline().specimen(scene)
