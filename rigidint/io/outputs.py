"""Writing a run's outputs (CSV and JSON), atomically."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RigidintError
from ..model.specimen import Specimen
from ..solve.events import Event


def _fmt(v: float) -> str:
    return repr(float(v))


def write_particles(path: Path, spec: Specimen) -> None:
    p = spec.packing
    with open(path, "w", newline="") as fh:
        fh.write("id,x,y,r,kept\n")
        for k in range(p.n):
            fh.write(
                f"{k},{_fmt(p.x[k, 0])},{_fmt(p.x[k, 1])},{_fmt(p.r[k])},{int(spec.kept[k])}\n"
            )


def write_interfaces(path: Path, spec: Specimen) -> None:
    net, nid = spec.network, spec.network_id
    cols = [
        spec.i,
        spec.j,
        net.c[nid, 0],
        net.c[nid, 1],
        net.n[nid, 0],
        net.n[nid, 1],
        net.A[nid],
        net.h[nid],
        spec.kn,
        spec.kt,
        spec.strength,
    ]
    with open(path, "w", newline="") as fh:
        fh.write("id,i,j,cx,cy,nx,ny,A,h,kn,kt,R\n")
        for e in range(spec.m):
            vals = [str(int(cols[0][e])), str(int(cols[1][e]))] + [_fmt(c[e]) for c in cols[2:]]
            fh.write(f"{e}," + ",".join(vals) + "\n")


def write_events(path: Path, events: Iterable[Event]) -> None:
    with open(path, "w", newline="") as fh:
        fh.write("event,w,P_peak,P_after,W_f,energy_released,cracked,left\n")
        for ev in events:
            fh.write(
                f"{ev.index},{_fmt(ev.w)},{_fmt(ev.P_peak)},{_fmt(ev.P_after)},{_fmt(ev.W_f)},"
                f"{_fmt(ev.energy_released)},{' '.join(map(str, ev.cracked))},"
                f"{' '.join(map(str, ev.left))}\n"
            )


def write_json(path: Path, data: dict[str, Any]) -> None:
    with open(path, "w") as fh:
        json.dump(data, fh, indent=2, sort_keys=False, default=_json_default)
        fh.write("\n")


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


class OutputDir:
    """Files go to a hidden sibling folder first and move into place only on success."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise RigidintError(f"--out: {out} exists and is not a directory")
        parent = self.out.resolve().parent
        if not parent.is_dir():
            raise RigidintError(f"--out: the parent folder {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise RigidintError(f"--out: cannot write in {parent}")
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.", dir=parent))

    def path(self, name: str) -> Path:
        return self.tmp / name

    def commit(self) -> None:
        self.out.mkdir(exist_ok=True)
        for f in self.tmp.iterdir():
            os.replace(f, self.out / f.name)
        self.tmp.rmdir()

    def discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
