"""Writing a run's outputs (CSV and JSON) into an output folder that is replaced as a whole.

``OutputDir`` stages every file in a hidden folder next to ``--out`` (inside it where ``--out``
is a mount point or its parent is on another device, or not writable), and only when all are
written and synced does the staged folder replace ``--out``: a run that fails, is interrupted
before it writes, or meets a full disk leaves the previous results as they were, and a run never
leaves its files beside another run's. Only a rigidint output (a folder whose ``.rigidint.json``
lists every file in it) is replaced; a folder holding anything else is refused unless
``replace_any`` (``--replace-any``); a folder that holds the run's own inputs (its scene file,
its particle file) is refused always. A staging folder left by a killed run is removed the next
time (and a previous output it had moved aside is put back).
"""

from __future__ import annotations

import errno
import json
import math
import os
import secrets
import shutil
import socket
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RigidintError
from ..model.specimen import Specimen
from ..solve.events import Event
from ..version import __version__


def _fmt(v: float) -> str:
    return repr(float(v))


def write_particles(path: Path, spec: Specimen) -> None:
    """id, the centre (x, y; and z in 3D), r, kept."""
    p = spec.packing
    three = p.dim == 3
    with open(path, "w", newline="") as fh:
        fh.write("id,x,y,z,r,kept\n" if three else "id,x,y,r,kept\n")
        for k in range(p.n):
            xyz = ",".join(_fmt(v) for v in p.x[k])
            fh.write(f"{k},{xyz},{_fmt(p.r[k])},{int(spec.kept[k])}\n")


def write_interfaces(path: Path, spec: Specimen) -> None:
    """One row per interface: its particles, centre and normal (with z in 3D), area (2D: length),
    gap, stiffnesses and strength."""
    net, nid = spec.network, spec.network_id
    d = spec.dim
    cols = [
        spec.i,
        spec.j,
        *(net.c[nid, k] for k in range(d)),
        *(net.n[nid, k] for k in range(d)),
        net.A[nid],
        net.h[nid],
        spec.kn,
        spec.kt,
        spec.strength,
    ]
    head = "cx,cy,cz,nx,ny,nz" if d == 3 else "cx,cy,nx,ny"
    with open(path, "w", newline="") as fh:
        fh.write(f"id,i,j,{head},A,h,kn,kt,R\n")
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
    """Strict JSON: a NaN or an infinity (a quantity that is undefined here) is written null."""
    with open(path, "w") as fh:
        json.dump(_finite(data), fh, indent=2, sort_keys=False, allow_nan=False)
        fh.write("\n")


def _finite(o: Any) -> Any:
    """``o`` with numpy values as Python ones and non-finite floats as None, recursively."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, (np.ndarray, np.integer, np.floating)):
        return _finite(_json_default(o))
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


#: written into every output folder: what wrote it (so that a rerun may replace it as a whole)
MARKER = ".rigidint.json"
_STAGE = "rigidint-stage"
_OLD = "rigidint-old"


def _host() -> str:
    return "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:40] or "host"


def _name(tag: str) -> str:
    """``{tag}.{pid}.{random}.{host}``: a killed run's folder is known by its pid and host."""
    return f"{tag}.{os.getpid()}.{secrets.token_hex(4)}.{_host()}"


def _owner_gone(name: str, tag: str) -> bool:
    """Whether ``name`` ends in a ``_name(tag)`` of a process of this host that has ended."""
    head, sep, rest = name.rpartition(f"{tag}.")
    parts = rest.split(".", 2)
    if not sep or len(parts) != 3 or not parts[0].isdigit() or parts[2] != _host():
        return False
    try:
        os.kill(int(parts[0]), 0)
    except ProcessLookupError:
        return True
    except (PermissionError, OverflowError):
        return False
    return False


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def _entries(folder: Path) -> list[str]:
    return sorted(e.name for e in folder.iterdir() if _STAGE not in e.name)


#: folders of the kernel's own (virtual files): never an output folder
SYSTEM = tuple(Path(p) for p in ("/proc", "/sys", "/dev"))


def check_out(out: str | Path) -> Path:
    """``--out`` as an absolute path; refused: empty, the current folder or one above it, the
    home folder, a symlink that does not resolve (a loop), and /proc, /sys, /dev."""
    text = os.fspath(out)
    if not text.strip():
        raise RigidintError("--out: must name a folder, got an empty string")
    if "\x00" in text:
        raise RigidintError("--out: a path cannot hold a NUL character")
    target = Path(os.path.abspath(text))
    try:
        if os.path.lexists(target) and target.is_symlink():
            target = target.resolve(strict=True)
        real = target.resolve()  # where it lands, symlinks above it followed
    except (OSError, RuntimeError) as e:  # a symlink loop
        why = getattr(e, "strerror", None) or "a symlink loop"
        raise RigidintError(f"--out: {text} cannot be resolved ({why})") from None
    for system in SYSTEM:
        if real == system or system in real.parents:
            raise RigidintError(
                f"--out: {text} is under {system}, the system's own files; name a folder for "
                "the outputs"
            )
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents or target == Path.home().resolve():
        raise RigidintError(
            f"--out: {text} is the current folder, one above it, or the home folder; name a "
            "folder for the outputs"
        )
    return target


def output_files(folder: Path) -> set[str] | None:
    """The files a rigidint output folder's ``.rigidint.json`` lists (itself included); None
    when ``folder`` holds no readable marker (it is not a rigidint output)."""
    try:
        with open(folder / MARKER, encoding="utf-8") as fh:
            files = json.load(fh)["files"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return {*files, MARKER}


class OutputDir:
    """An output folder written as a whole: stage the files, then replace ``out`` with them.

    ``path(name)`` is where to write a file; ``commit()`` puts the files in place (and a
    ``.rigidint.json`` naming them); ``discard()`` drops them, leaving ``out`` as it was.
    ``replace_any``: replace a folder that holds other things than a rigidint output (deleted).
    ``inputs``: the files the run reads (scene, particles): an ``out`` that holds one of them
    is refused, whatever else is given.
    """

    def __init__(
        self,
        out: str | Path,
        *,
        replace_any: bool = False,
        inputs: tuple[str | Path, ...] = (),
        command: str = "run",
    ):
        self.out = Path(out)
        self.target = check_out(out)
        self.command = command
        parent = self.target.parent
        if os.path.lexists(self.target) and not self.target.is_dir():
            raise RigidintError(f"--out: {out} exists and is not a directory")
        self._check_inputs(inputs)
        #: folders above ``out`` that this run created (removed again if it writes nothing)
        self._made: list[Path] = []
        if not parent.is_dir():
            self._make_parents(parent)
        try:
            self._clean_stale()
            exists = self.target.is_dir()
            if exists:
                self._check_replaceable(replace_any)
            sibling = os.access(parent, os.W_OK | os.X_OK) and (
                not exists or os.stat(parent).st_dev == os.stat(self.target).st_dev
            )
        except OSError as e:
            self.discard()
            raise RigidintError(f"--out: cannot use {out}: {e.strerror or e}") from None
        if not sibling and not (exists and os.access(self.target, os.W_OK | os.X_OK)):
            self.discard()
            raise RigidintError(
                f"--out: cannot write in {parent if not exists else out} (no permission, or a "
                "read-only file system)"
            )
        #: True: stage next to out and swap folders; False: stage inside out (a mount point)
        self.sibling = sibling
        base = parent if sibling else self.target
        prefix = f".{self.target.name}." if sibling else "."
        self.tmp = base / (prefix + _name(_STAGE))
        try:
            self.tmp.mkdir()
        except OSError as e:
            self.discard()
            raise RigidintError(f"--out: cannot write in {base}: {e.strerror or e}") from None

    def _check_inputs(self, inputs: tuple[str | Path, ...]) -> None:
        real = self.target.resolve()
        for f in inputs:
            if not f:
                continue
            try:
                where = Path(f).resolve()
            except (OSError, RuntimeError):
                continue
            if real in where.parents:
                raise RigidintError(
                    f"--out: {self.out} holds this run's input {where}, which replacing the "
                    "folder would delete; name another folder for the outputs"
                )

    def _check_replaceable(self, replace_any: bool) -> None:
        names = _entries(self.target)
        listed = output_files(self.target)
        other = [n for n in names if listed is None or n not in listed]
        if not names or not other or replace_any:
            return
        shown = ", ".join(other[:4]) + (", ..." if len(other) > 4 else "")
        what = "that are not a rigidint output" if listed is None else "its output does not list"
        raise RigidintError(
            f"--out: {self.out} holds files {what} ({shown}); give a new or empty folder, or "
            "--replace-any to delete them and replace the folder as a whole"
        )

    def _clean_stale(self) -> None:
        """Remove staging folders of killed runs; put back an output one had moved aside."""
        parent, name = self.target.parent, self.target.name
        try:
            around = [e for e in parent.iterdir() if e.name.startswith(f".{name}.rigidint-")]
            inside = (
                [e for e in self.target.iterdir() if e.name.startswith(f".{_STAGE}.")]
                if self.target.is_dir()
                else []
            )
        except OSError:
            return
        for e in around:
            if _owner_gone(e.name, _OLD) and not os.path.lexists(self.target):
                os.rename(e, self.target)  # killed between the two renames of a commit
        for e in [*around, *inside]:
            if os.path.lexists(e) and (_owner_gone(e.name, _STAGE) or _owner_gone(e.name, _OLD)):
                shutil.rmtree(e, ignore_errors=True)

    def path(self, name: str) -> Path:
        return self.tmp / name

    def commit(self) -> None:
        """Sync the staged files, then replace ``out`` with them."""
        try:
            self._commit()
        except OSError as e:
            self.discard()
            what = e.filename or self.out
            raise RigidintError(
                f"--out: cannot write {what}: {e.strerror or e}; the previous {self.out} is kept"
            ) from None

    def _commit(self) -> None:
        files = sorted(f.name for f in self.tmp.iterdir())
        marker: dict[str, Any] = {
            "written_by": f"rigidint {__version__}",
            "command": self.command,
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "files": files,
        }
        with open(self.tmp / MARKER, "w", encoding="utf-8") as fh:
            json.dump(marker, fh, indent=2)
            fh.write("\n")
        for f in self.tmp.rglob("*"):  # files, and those of folders such as vtk/
            if f.is_dir():
                _fsync_dir(f)
                continue
            with open(f, "rb+") as fh:
                os.fsync(fh.fileno())
        if self.sibling:
            try:
                self._swap()
                return
            except OSError as e:  # out became a mount point, or moved: stage inside it
                if e.errno not in (errno.EXDEV, errno.EBUSY, errno.ENOTEMPTY, errno.EEXIST):
                    raise
                inside = self.target / ("." + _name(_STAGE))
                self.target.mkdir(exist_ok=True)
                shutil.copytree(self.tmp, inside)
                shutil.rmtree(self.tmp)
                self.tmp, self.sibling = inside, False
        self._replace_inside()

    def _swap(self) -> None:
        """out -> a hidden folder, the staged folder -> out, then the hidden folder removed."""
        parent = self.target.parent
        if not os.path.lexists(self.target):
            os.rename(self.tmp, self.target)
        else:
            os.chmod(self.tmp, os.stat(self.target).st_mode & 0o7777)  # keep out's permissions
            old = parent / f".{self.target.name}.{_name(_OLD)}"
            os.rename(self.target, old)
            try:
                os.rename(self.tmp, self.target)
            except OSError:
                os.rename(old, self.target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        _fsync_dir(parent)

    def _replace_inside(self) -> None:
        """Staged inside out (out is a mount point): old entries out, the staged files in."""
        for name in _entries(self.target):
            _remove(self.target / name)
        for f in self.tmp.iterdir():
            os.replace(f, self.target / f.name)
        self.tmp.rmdir()
        _fsync_dir(self.target)

    def discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        for d in reversed(self._made):  # the folders made for out, innermost first, if empty
            try:
                d.rmdir()
            except OSError:
                break
        self._made = []

    def _make_parents(self, parent: Path) -> None:
        """Create the missing folders above ``out`` (as ``mkdir -p``), remembering which."""
        missing = []
        d = parent
        while not d.exists():
            missing.append(d)
            d = d.parent
        if not d.is_dir():
            raise RigidintError(f"--out: {d} is not a folder")
        try:
            for m in reversed(missing):
                m.mkdir()
                self._made.append(m)
        except OSError as e:
            self.discard()
            raise RigidintError(
                f"--out: cannot create {e.filename or parent}: {e.strerror or e}"
            ) from None
