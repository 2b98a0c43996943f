"""Ensembles on Dask: many random realizations of one scene, one table, summary plots.

``rigidint sweep SCENE --seeds 0:100 [--set table.key=v1,v2,...] --out DIR`` runs every
combination of the parameter values with every seed as one Dask task, on a ``LocalCluster`` (one
single-threaded worker process per core) or on an existing scheduler (``--scheduler``).

``DIR/results.csv`` has one row per realization, appended (and flushed) as each task finishes, so
an interruption keeps what is done and a second run of the same command computes only what is
missing (key: the ``--set`` values and the seed). A realization that raises is a row with status
``error`` and its message; a task that never came back (a worker died) is ``lost`` and runs again on
resume. ``DIR/sweep.json`` records the scene, so that a resume cannot mix two scenes in one table.
At the end the table is rewritten sorted, one row per key, and the plots are drawn from it.

Dask and matplotlib are imported inside functions: the solver imports without them.
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import RigidintError
from ..scene import SCHEMA, Scene, parse_value

RESULTS = "results.csv"
MANIFEST = "sweep.json"
SCATTER_PNG = "sweep_scatter.png"
SIZE_EFFECT_PNG = "sweep_size_effect.png"

#: result columns after the ``--set`` keys and ``seed``; lengths in in, loads in lbf, energies
#: in lbf*in, time in s; width/height/thickness are the specimen's actual dimensions
RESULT_COLUMNS = (
    "generated",
    "kept",
    "interfaces",
    "events",
    "P_peak",
    "w_peak",
    "W_f",
    "energy_released",
    "fpz_width",
    "fpz_width_dmax",
    "width",
    "height",
    "thickness",
    "stop_reason",
    "time_s",
    "status",
    "error",
)
#: statuses a resume skips ("lost" runs again; "error" too with --retry-errors)
FINAL = ("ok", "error")

Params = dict[str, Any]  # "table.key" -> value, one combination
Key = tuple[str, ...]  # the table cells of the --set values, then the seed


# ---------------------------------------------------------------------------------------------
# the plan: parameter values x seeds


@dataclass(frozen=True)
class Axis:
    """One ``--set``: a key (or keys that change together) and its steps, in the order given."""

    keys: tuple[str, ...]  # "table.key", ...
    steps: tuple[tuple[Any, ...], ...]  # one value per key at each step


@dataclass(frozen=True)
class Plan:
    """What to run: the base scene, the axes of the ``--set`` values, the seeds."""

    scene: Scene
    axes: tuple[Axis, ...]
    seeds: tuple[int, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The ``--set`` keys: the first columns of the table."""
        return tuple(k for ax in self.axes for k in ax.keys)

    @property
    def columns(self) -> tuple[str, ...]:
        return (*self.names, "seed", *RESULT_COLUMNS)

    def tasks(self) -> list[tuple[Params, int]]:
        """The product of the axes (outer, in order) and the seeds (inner)."""
        out = []
        for combo in itertools.product(*(ax.steps for ax in self.axes)):
            values = [v for step in combo for v in step]
            params = dict(zip(self.names, values, strict=True))
            out.extend((params, s) for s in self.seeds)
        return out

    def keys(self) -> set[Key]:
        return {key_of(p, s) for p, s in self.tasks()}


def key_of(params: Params, seed: int) -> Key:
    return (*(cell(v) for v in params.values()), str(seed))


def row_key(row: dict[str, str], plan: Plan) -> Key:
    """The key of a table row (its cells)."""
    return tuple(row[c] for c in (*plan.names, "seed"))


def parse_seeds(text: str) -> tuple[int, ...]:
    """``0:100`` (start:stop, stop excluded, like range), ``0:100:10``, ``3``, ``1,5,9:12``."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if ":" in part:
                bounds = [int(b) for b in part.split(":")]
                if len(bounds) not in (2, 3):
                    raise ValueError
                seeds.extend(range(*bounds))
            else:
                seeds.append(int(part))
        except ValueError:
            raise RigidintError(
                f"--seeds: {text!r} is not a seed list; use start:stop (e.g. 0:100), "
                "start:stop:step, or integers separated by commas"
            ) from None
    if not seeds:
        raise RigidintError(f"--seeds: {text!r} gives no seeds (stop is excluded: 0:100 is 0..99)")
    if min(seeds) < 0:
        raise RigidintError(f"--seeds: seeds must be >= 0, got {min(seeds)}")
    if len(set(seeds)) != len(seeds):
        raise RigidintError(f"--seeds: {text!r} repeats a seed")
    return tuple(seeds)


def split_values(text: str) -> list[str]:
    """Split a comma list, but not inside [..], {..} or quotes: ``[0.02, 0.1],[0.03, 0.1]``."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def parse_sets(items: Iterable[str]) -> tuple[Axis, ...]:
    """``--set`` strings -> axes; values are TOML values.

    ``table.key=v1,v2,...`` sweeps one key; ``a.x+b.y=[x1,y1],[x2,y2]`` changes keys together
    (e.g. a geometrically similar series: ``specimen.height+specimen.width+notch.depth``).
    """
    axes: list[Axis] = []
    seen: set[str] = set()
    for item in items:
        lhs, sep, text = item.partition("=")
        if not sep or not text.strip():
            raise RigidintError(f"--set: {item!r} must be table.key=v1,v2,...")
        keys = tuple(k.strip() for k in lhs.split("+"))
        floats = [_check_key(k, seen) for k in keys]
        steps = []
        for raw in split_values(text):
            if not raw:
                raise RigidintError(f"--set: {item!r} has an empty value")
            v = parse_value(raw)
            if len(keys) == 1:
                step = (v,)
            elif isinstance(v, list) and len(v) == len(keys):
                step = tuple(v)
            else:
                raise RigidintError(
                    f"--set: {lhs} changes {len(keys)} keys together: each value must be a list "
                    f"of {len(keys)}, e.g. [{', '.join(['1'] * len(keys))}]; got {raw}"
                )
            steps.append(tuple(_canonical(x, f) for x, f in zip(step, floats, strict=True)))
        if len({tuple(cell(x) for x in st) for st in steps}) != len(steps):
            raise RigidintError(f"--set: {item!r} repeats a value")
        axes.append(Axis(keys, tuple(steps)))
    return tuple(axes)


def _check_key(key: str, seen: set[str]) -> bool:
    """Check a ``--set`` key; whether the scene holds floats there."""
    table, _, name = key.partition(".")
    if table not in SCHEMA:
        raise RigidintError(f"--set: unknown table [{table}] (tables: {', '.join(SCHEMA)})")
    if name not in SCHEMA[table]:
        raise RigidintError(
            f"--set: unknown key {key} (keys of [{table}]: {', '.join(SCHEMA[table])})"
        )
    if key == "particles.seed":
        raise RigidintError("--set: particles.seed is what --seeds sweeps; use --seeds")
    if key in seen:
        raise RigidintError(f"--set: {key} is given twice; list its values once, v1,v2,...")
    seen.add(key)
    return float in SCHEMA[table][name][0]


def _canonical(v: Any, floats: bool) -> Any:
    """Integers as floats where the scene holds floats, so that 20 and 20.0 are one key."""
    if isinstance(v, list):
        return [_canonical(x, True) for x in v]
    if floats and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    return v


def cell(v: Any) -> str:
    """A value as it stands in the table (TOML-like, floats exact): also the resume key."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(repr(x) if isinstance(x, str) else cell(x) for x in v) + "]"
    return str(v)


# ---------------------------------------------------------------------------------------------
# one realization: the Dask task


def realize(scene: Scene, params: Params, seed: int) -> dict[str, Any]:
    """Run one realization (on a worker); its table row. Errors are caught and recorded."""
    from ..api import Simulation

    t0 = time.perf_counter()
    row: dict[str, Any] = {**params, "seed": seed}
    try:
        sc = scene.with_values(**params, **{"particles.seed": seed})
        sim = Simulation(sc)
        sim.run()
        s = sim.summary()
        c = s["counts"]
        fpz = _process_zone(sim)
        row.update(
            generated=c["generated"],
            kept=c["kept"],
            interfaces=c["interfaces"],
            events=c["events"],
            P_peak=s["peak"]["P"],
            w_peak=s["peak"]["w"],
            W_f=s["final"]["W_f"],
            energy_released=s["final"]["energy_released"],
            fpz_width=fpz[0],
            fpz_width_dmax=fpz[1],
            width=s["specimen"]["width"],
            height=s["specimen"]["height"],
            thickness=sc["specimen"]["thickness"],
            stop_reason=s["stop_reason"],
            status="ok",
            error="",
        )
    except Exception as e:  # recorded in the row (status "error"); the other realizations go on
        row.update(status="error", error=_message(e))
    row["time_s"] = time.perf_counter() - t0
    return row


def _process_zone(sim: Any) -> tuple[float | None, float | None]:
    """(width in in, width / d_max) of the final state's process zone, as ``rigidint report``
    measures it at instant 5 (``rigidint.studies.fpz``); empty where too few cracks make a band."""
    from . import fpz

    spec, eng = sim.specimen, sim.engine
    d_max = fpz.largest_diameter(sim.scene, spec)
    zone = fpz.process_zone(spec, eng.history, d_max)
    width, width_dmax = float(zone.width), float(zone.width_dmax)
    if not math.isfinite(width):  # too few cracks for a band
        return None, None
    return width, width_dmax


def _message(e: BaseException) -> str:
    text = str(e) if isinstance(e, RigidintError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


# ---------------------------------------------------------------------------------------------
# the table in DIR


class ResultTable:
    """``DIR/results.csv``: read what is there, append rows as they come, rewrite sorted."""

    def __init__(self, out: Path, plan: Plan):
        self.path = out / RESULTS
        self.columns = plan.columns
        self.nkeys = len(plan.names) + 1
        self.rows: dict[Key, dict[str, str]] = {}  # the last row of each key wins
        self._fh: Any = None
        if self.path.exists():
            self._read()

    def _read(self) -> None:
        with open(self.path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = tuple(next(reader, ()))
            if header and header != self.columns:
                raise RigidintError(
                    f"--out: {self.path} has the columns of another sweep "
                    f"({', '.join(header[: header.index('seed') if 'seed' in header else 3])}); "
                    f"this one sets ({', '.join(self.columns[: self.nkeys - 1]) or 'nothing'}): "
                    "use another --out"
                )
            for cells in reader:
                # a torn last line (killed mid-write) has too few cells or no final status
                if len(cells) != len(self.columns):
                    continue
                row = dict(zip(self.columns, cells, strict=True))
                if row["status"] in (*FINAL, "lost"):
                    self.rows[tuple(cells[: self.nkeys])] = row

    def done(self, retry_errors: bool = False) -> set[Key]:
        keep = ("ok",) if retry_errors else FINAL
        return {k for k, r in self.rows.items() if r["status"] in keep}

    def append(self, row: dict[str, Any]) -> None:
        cells = [cell(row.get(c)) for c in self.columns]
        if self._fh is None:
            fresh = not self.path.exists() or self.path.stat().st_size == 0
            self._fh = open(self.path, "a", newline="", encoding="utf-8")
            if fresh:
                self._write(self.columns)
            elif not self._ends_with_newline():
                self._fh.write("\n")
        self._write(cells)
        self.rows[tuple(cells[: self.nkeys])] = dict(zip(self.columns, cells, strict=True))

    def _write(self, cells: Iterable[str]) -> None:
        csv.writer(self._fh, lineterminator="\n").writerow(cells)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def _ends_with_newline(self) -> bool:
        with open(self.path, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            return fh.read(1) == b"\n"

    def compact(self) -> None:
        """Rewrite the table sorted, one row per key (atomically)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if not self.rows:
            return
        tmp = self.path.with_name(f".{RESULTS}.{os.getpid()}.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(self.columns)
            for k in sorted(self.rows, key=_sort_key):
                w.writerow([self.rows[k][c] for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)


def _sort_key(key: Key) -> tuple:
    out = []
    for c in key:
        try:
            out.append((0, float(c), ""))
        except ValueError:
            out.append((1, 0.0, c))
    return tuple(out)


def _check_manifest(out: Path, plan: Plan) -> None:
    """DIR/sweep.json names the scene; a resume with another scene is refused."""
    values = plan.scene.as_dict()
    values["particles"].pop("seed")
    current = json.loads(json.dumps(values))
    path = out / MANIFEST
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))["values"]
        except (OSError, ValueError, KeyError, TypeError):
            raise RigidintError(
                f"--out: {path} is not a sweep manifest; use another --out"
            ) from None
        for t, keys in current.items():
            if not isinstance(keys, dict):  # [[supports]]: compared whole
                if old.get(t, []) != keys:
                    raise RigidintError(
                        f"--out: {out} holds a sweep of another scene ([[{t}]] differ); "
                        "use another --out"
                    )
                continue
            for k, v in keys.items():
                if old.get(t, {}).get(k) != v:
                    raise RigidintError(
                        f"--out: {out} holds a sweep of another scene ({t}.{k} was "
                        f"{old.get(t, {}).get(k)!r}, is {v!r}); use another --out"
                    )
        return
    manifest = {
        "scene": plan.scene.source,
        "title": plan.scene.title,
        "values": current,
        "rigidint": __version__,
    }
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# running it


@dataclass(frozen=True)
class Outcome:
    total: int  # tasks in the plan
    skipped: int  # already in DIR
    computed: int  # rows written by this run
    errors: int  # rows of this plan that are not ok (error or lost; this run or before)
    interrupted: bool


def run_sweep(
    plan: Plan,
    out: str | Path,
    client: Any,
    *,
    retry_errors: bool = False,
    on_row: Callable[[dict[str, Any], int, int], None] | None = None,
) -> Outcome:
    """Run the plan's missing tasks on ``client`` (a ``distributed.Client``), rows into ``out``.

    ``on_row(row, done, todo)`` is called after each row is on disk. Ctrl-C (KeyboardInterrupt)
    writes the tasks that have finished, cancels the rest and returns ``interrupted=True``.
    """
    from distributed import as_completed

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RigidintError(f"--out: {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    _check_manifest(out, plan)
    table = ResultTable(out, plan)
    done = table.done(retry_errors)
    tasks = plan.tasks()
    todo = [(p, s) for p, s in tasks if key_of(p, s) not in done]
    futures: dict[Any, tuple[Params, int]] = {}
    recorded: set[Any] = set()
    interrupted = False

    def record(fut: Any) -> None:
        params, seed = futures[fut]
        if fut.status == "finished":
            row = fut.result()
        else:  # the task itself failed: a worker died or could not run it
            try:
                msg = _message(fut.exception())
            except Exception as e:
                msg = _message(e)
            row = {**params, "seed": seed, "status": "lost", "error": msg}
        recorded.add(fut)
        table.append(row)
        if on_row:
            on_row(row, len(recorded), len(todo))

    try:
        tag = uuid.uuid4().hex[:8]
        for i, (params, seed) in enumerate(todo):
            fut = client.submit(realize, plan.scene, params, seed, key=f"rigidint-{tag}-{i}")
            futures[fut] = (params, seed)
        for fut in as_completed(list(futures)):
            if fut.status != "cancelled":
                record(fut)
    except KeyboardInterrupt:
        interrupted = True
        for fut in futures:
            if fut not in recorded and fut.status == "finished":
                try:
                    record(fut)
                except Exception:
                    continue
        client.cancel([f for f in futures if f not in recorded])
    finally:
        table.compact()
    keys = plan.keys()
    errors = sum(1 for k, r in table.rows.items() if k in keys and r["status"] != "ok")
    return Outcome(len(tasks), len(tasks) - len(todo), len(recorded), errors, interrupted)


def local_cluster(workers: int | None = None) -> Any:
    """A ``LocalCluster``: one single-threaded worker process per core, BLAS single-threaded.

    The worker processes ignore SIGINT, so that Ctrl-C reaches only this process, which then
    saves what has finished before it closes the cluster.
    """
    from distributed import LocalCluster

    n = workers or len(os.sched_getaffinity(0))
    env = {k: "1" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
            env=env,
        )
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


# ---------------------------------------------------------------------------------------------
# summary: statistics and plots from the table


def read_results(path: str | Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def swept(rows: list[dict[str, str]]) -> list[str]:
    """The ``--set`` columns that take more than one value among the rows.

    A column that follows an earlier one value for value (keys changed together) is left out.
    """
    if not rows:
        return []
    names = list(rows[0])[: list(rows[0]).index("seed")]
    out: list[str] = []
    for n in names:
        k = len({r[n] for r in rows})
        if k > 1 and not any(
            len({(r[m], r[n]) for r in rows}) == k == len({r[m] for r in rows}) for m in out
        ):
            out.append(n)
    return out


#: what the summary reports: column -> (label, unit)
QUANTITIES = {
    "P_peak": ("peak load P", "lbf"),
    "W_f": ("W_f", "lbf in"),
    "fpz_width_dmax": ("process-zone width", "d_max"),
}


def column(rows: list[dict[str, str]], name: str) -> Any:
    """(n,) float array of a result column; NaN where the cell is empty."""
    import numpy as np

    return np.array([float(r[name]) if r[name] else np.nan for r in rows])


def mean_std(a: Any) -> tuple[float, float, int]:
    """(mean, sample std with n - 1, n) over the finite entries; NaN where undefined."""
    import numpy as np

    a = a[np.isfinite(a)]
    n = len(a)
    mean = float(a.mean()) if n else math.nan
    return mean, float(a.std(ddof=1)) if n > 1 else math.nan, n


def statistics(
    rows: list[dict[str, str]],
) -> list[tuple[dict[str, str], int, dict[str, tuple[float, float, int]]]]:
    """Per combination of the swept values: (values, n ok, {column: (mean, std, n)}).

    Over the rows with status ok, for each of QUANTITIES; std is the sample standard deviation.
    """
    names = swept(rows)
    groups: dict[tuple, list[dict[str, str]]] = {}
    for r in rows:
        if r["status"] == "ok":
            groups.setdefault(tuple(r[n] for n in names), []).append(r)
    return [
        (
            dict(zip(names, k, strict=True)),
            len(groups[k]),
            {q: mean_std(column(groups[k], q)) for q in QUANTITIES},
        )
        for k in sorted(groups, key=_sort_key)
    ]


def plot_summary(out: str | Path) -> list[Path]:
    """PNGs in ``out`` from its results.csv: the scatter, and the size effect if size is swept.

    Scatter of each of QUANTITIES (the process-zone width where measured) against each swept
    value with mean ± std per value, or against the seed with histograms if nothing is swept.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(out)
    rows = [r for r in read_results(out / RESULTS) if r["status"] == "ok"]
    if not rows:
        return []
    names = swept(rows)
    ys = {q: column(rows, q) for q in QUANTITIES}
    ys = {q: y for q, y in ys.items() if np.isfinite(y).any()}
    labels = {q: f"{QUANTITIES[q][0]} ({QUANTITIES[q][1]})" for q in ys}
    title = f"{len(rows)} realizations"
    if (out / MANIFEST).exists():
        scene_title = json.loads((out / MANIFEST).read_text(encoding="utf-8")).get("title")
        title = f"{scene_title}\n{title}" if scene_title else title
    nq = len(ys)
    if names:
        fig, axes = plt.subplots(len(names), nq, figsize=(5 * nq, 3.6 * len(names)), squeeze=False)
        for ax_row, name in zip(axes, names, strict=True):
            x, ticks = _positions([r[name] for r in rows])
            jitter = (np.random.default_rng(0).random(len(rows)) - 0.5) * 0.02 * _span(x)
            for ax, (q, y) in zip(ax_row, ys.items(), strict=True):
                ax.scatter(x + jitter, y, s=12, alpha=0.5, label="realizations")
                xs = np.unique(x)
                ms = np.array([mean_std(y[x == v])[:2] for v in xs])
                ax.errorbar(
                    xs,
                    ms[:, 0],
                    np.nan_to_num(ms[:, 1]),
                    fmt="o-",
                    color="k",
                    capsize=4,
                    label="mean ± std",
                )
                ax.set_xlabel(name)
                ax.set_ylabel(labels[q])
                if ticks:
                    ax.set_xticks(range(len(ticks)), ticks)
                ax.grid(alpha=0.3)
            ax_row[0].legend(fontsize=8)
    else:
        seeds = np.array([int(r["seed"]) for r in rows])
        fig, axes = plt.subplots(2, nq, figsize=(5 * nq, 7), squeeze=False)
        for col, (q, y) in enumerate(ys.items()):
            m, sd, n = mean_std(y)
            axes[0, col].scatter(seeds, y, s=12)
            axes[0, col].axhline(m, color="k", lw=1)
            axes[0, col].set_xlabel("seed")
            axes[0, col].set_ylabel(labels[q])
            axes[0, col].set_title(f"mean {m:.4g} ± {sd:.3g} (std, n = {n})", fontsize=10)
            axes[0, col].grid(alpha=0.3)
            finite = y[np.isfinite(y)]
            axes[1, col].hist(finite, bins=max(5, int(np.sqrt(len(finite)))), edgecolor="k")
            axes[1, col].axvline(m, color="k", lw=1)
            axes[1, col].set_xlabel(labels[q])
            axes[1, col].set_ylabel("realizations")
    fig.suptitle(title)
    fig.tight_layout()
    files = [out / SCATTER_PNG]
    fig.savefig(files[0], dpi=110)
    plt.close(fig)

    size = next((n for n in ("specimen.height", "specimen.width") if n in names), None)
    if size:
        files.append(_plot_size_effect(out / SIZE_EFFECT_PNG, rows, size))
    return files


def _plot_size_effect(path: Path, rows: list[dict[str, str]], size: str) -> Path:
    """sigma_N = P_peak / (width * thickness) against the specimen size D, log-log."""
    import matplotlib.pyplot as plt
    import numpy as np

    D = np.array([float(r[size.split(".")[1]]) for r in rows])  # the actual dimension
    sigma = np.array(
        [float(r["P_peak"]) / (float(r["width"]) * float(r["thickness"])) for r in rows]
    )
    key = np.array([float(r[size]) for r in rows])  # the swept (nominal) value
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.scatter(D, sigma, s=12, alpha=0.5, label="realizations")
    levels = np.unique(key)
    Dm = np.array([D[key == v].mean() for v in levels])
    sm = np.array([sigma[key == v].mean() for v in levels])
    ax.plot(Dm, sm, "o-", color="k", label="mean per size")
    if len(levels) > 1:
        ax.plot(Dm, sm[0] * (Dm / Dm[0]) ** -0.5, "--", color="gray", label="slope -1/2 (LEFM)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"specimen size D = {size.split('.')[1]} (in)")
    ax.set_ylabel("nominal strength σ_N = P_peak / (width t) (psi)")
    ax.set_title(f"size effect, {len(rows)} realizations")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _positions(values: list[str]) -> tuple[Any, list[str]]:
    """x positions: the numbers, or category indices (with their tick labels)."""
    import numpy as np

    try:
        return np.array([float(v) for v in values]), []
    except ValueError:
        cats = sorted(set(values), key=lambda v: _sort_key((v,)))
        return np.array([cats.index(v) for v in values], float), cats


def _span(x: Any) -> float:
    s = float(x.max() - x.min())
    return s if s > 0 else 1.0


def check_workers(client: Any) -> None:
    """The workers that are there run this rigidint version (they import it to run a task)."""
    if not client.scheduler_info()["workers"]:
        print(
            f"sweep: no workers yet at {client.scheduler.address}; waiting for "
            "`dask worker` to join",
            file=sys.stderr,
            flush=True,
        )
        return
    found = client.run(_rigidint_version, on_error="return")
    for worker, v in found.items():
        if v != __version__:
            what = f"rigidint {v}" if isinstance(v, str) else f"no rigidint ({_message(v)})"
            raise RigidintError(
                f"--scheduler: worker {worker} has {what}, this machine rigidint {__version__}; "
                "install the same rigidint where the workers run"
            )


def _rigidint_version() -> str:
    return __version__
