"""``rigidint report SCENE --out DIR``: the paper's results for a scene (Figs. 3a, 3b, 4-8).

Writes, atomically into DIR:

- ``fig3a.png/.svg``: the load P against the top displacement w, the sawtooth of the event-by-event
  algorithm, with the secant lines through the origin at the five instants (numbered);
- ``fig3b.png/.svg``: the fracture energy W_f (paper) and the energy released by the structure;
- ``fig4.png`` .. ``fig8.png`` (and .svg): the interface forces above 40, 60 and 80 % of strength
  (dotted, dashed, solid center-to-center segments, as in the paper) and the cracks (wavy lines)
  at instants 1..5 (see ``rigidint.instants`` for the rules), with the process-zone band;
- ``report.md`` and ``report.json``: the numbers, the rules and the process-zone definition;
- with ``--seeds A:B``: ``fpz_seeds.csv`` and ``fig9.png/.svg``, the process-zone width over seeds.

matplotlib (the ``report`` extra) is imported inside the functions: the solver stays headless.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RigidintError
from ..io.outputs import OutputDir, write_json
from ..model.cells import crack_lines, force_levels, particle_cells, polyline_segments
from ..model.specimen import Specimen
from ..scene import Scene
from ..solve.engine import Engine
from .fpz import (
    FRACTION,
    InstantZone,
    SeedStudy,
    crack_direction,
    largest_diameter,
    nan_stats,
    run_instants,
)
from .instants import DECLINE, PLATEAU, TAIL
from .seeds import parse_seeds  # noqa: F401  (the one seed grammar, shared with sweep)

FIG_DPI = 150
FONT_SIZE = 10
FIGURES = ("fig3a", "fig3b", "fig4", "fig5", "fig6", "fig7", "fig8")
SEED_FRACTIONS = (0.5, 0.8, 0.9)  # band fractions reported over seeds at instant 5


# -- the data ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunResult:
    """A finished run of a scene with its instants."""

    scene: Scene
    spec: Specimen
    engine: Engine
    d_max: float  # in
    zones: list[InstantZone]
    seconds: float  # build + run


def run(scene: Scene) -> RunResult:
    from ..api import Simulation

    t0 = time.perf_counter()
    sim = Simulation(scene)
    sim.run()
    spec, eng = sim.specimen, sim.engine
    if not eng.history:
        raise RigidintError(
            "report: the run has no crack events (no interface in tension); nothing to draw"
        )
    d_max = largest_diameter(scene, spec)
    zones = run_instants(spec, eng, d_max)
    return RunResult(scene, spec, eng, d_max, zones, time.perf_counter() - t0)


# -- figures -----------------------------------------------------------------------------------


def _figure(w: float, h: float):
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    fig = Figure(figsize=(w, h), layout="constrained")
    return fig, fig.add_subplot()


def _style():
    import matplotlib

    return matplotlib.rc_context(
        {
            "font.size": FONT_SIZE,
            "axes.titlesize": FONT_SIZE + 1,
            "axes.labelsize": FONT_SIZE,
            "legend.fontsize": FONT_SIZE - 1,
            "xtick.labelsize": FONT_SIZE - 1,
            "ytick.labelsize": FONT_SIZE - 1,
            "svg.fonttype": "none",
            "svg.hashsalt": "rigidint",
        }
    )


def _save(fig, out: OutputDir, name: str, dpi: int) -> list[str]:
    fig.savefig(out.path(f"{name}.png"), dpi=dpi)
    fig.savefig(out.path(f"{name}.svg"), metadata={"Date": None})
    return [f"{name}.png", f"{name}.svg"]


def sawtooth(history) -> np.ndarray:
    """(2k+1, 2): the load path (0,0), (w1, P_peak1), (w1, P_after1), (w2, P_peak2), ..."""
    pts = [(0.0, 0.0)]
    for ev in history:
        pts += [(ev.w, ev.P_peak), (ev.w, ev.P_after)]
    return np.array(pts)


def fig_load(res: RunResult):
    """Fig. 3a: P-w sawtooth with secant lines through the origin at the instants."""
    hist = res.engine.history
    P_max, w_pk = res.engine.peak
    fig, ax = _figure(6.5, 4.2)
    path = sawtooth(hist)
    ax.plot(path[:, 0] * 1e3, path[:, 1], color="black", lw=1.0, label="load path (sawtooth)")
    w_end = max(ev.w for ev in hist) * 1.04
    for z in res.zones:
        ins = z.instant
        k = ins.P / ins.w
        ax.plot(
            [0, w_end * 1e3], [0, k * w_end], ls="--", lw=0.8, color="0.45", zorder=1
        )  # secant line: the current unloading diagram
        ax.plot(ins.w * 1e3, ins.P, "o", ms=5, mfc="white", mec="black", zorder=3)
        ax.annotate(
            str(ins.number),
            (ins.w * 1e3, ins.P),
            xytext=(4, 6),
            textcoords="offset points",
            fontsize=FONT_SIZE + 1,
            fontweight="bold",
        )
    ax.plot([], [], ls="--", lw=0.8, color="0.45", label="secant (unloading) line at instant")
    ax.set_xlim(0, w_end * 1e3)
    ax.set_ylim(0, P_max * 1.12)
    ax.set_xlabel("top displacement w (10$^{-3}$ in)")
    ax.set_ylabel(f"load P (lbf, thickness {res.spec.thickness:g} in)")
    ax.set_title(f"Load-displacement diagram (peak {P_max:.0f} lbf at w = {w_pk:.3g} in)")
    ax.legend(loc="upper right", frameon=False)
    return fig


def fig_energy(res: RunResult):
    """Fig. 3b: W_f (paper) and the energy released by the structure, against w."""
    hist = res.engine.history
    fig, ax = _figure(6.5, 4.2)
    # snap-back makes w_c go back and forth: plot against the largest w reached so far
    w = np.maximum.accumulate(np.array([0.0] + [ev.w for ev in hist])) * 1e3
    Wf = np.array([0.0] + [ev.W_f for ev in hist])
    rel = np.array([0.0] + [ev.energy_released for ev in hist])
    ax.step(w, Wf, where="post", color="black", lw=1.3, label="$W_f$: interface energy (paper)")
    ax.step(
        w,
        rel,
        where="post",
        color="0.4",
        ls="--",
        lw=1.3,
        label="energy released (secant triangles)",
    )
    for z in res.zones:
        e = z.instant.event
        ax.annotate(
            str(z.instant.number),
            (w[e], Wf[e]),
            xytext=(-4, 8),
            textcoords="offset points",
            fontsize=FONT_SIZE + 1,
            fontweight="bold",
        )
    ax.set_xlim(0, w.max() * 1.04)
    ax.set_ylim(0, max(Wf.max(), rel.max()) * 1.1)
    ax.set_xlabel("largest top displacement reached so far, max w (10$^{-3}$ in)")
    ax.set_ylabel("energy (lbf in)")
    ax.set_title("Energy dissipated by fracturing")
    ax.legend(loc="upper left", frameon=False)
    return fig


def fig_instant(res: RunResult, z: InstantZone, cells: list[np.ndarray]):
    """Figs. 4-8: cells, forces at 40/60/80 % of strength, cracks and the process-zone band."""
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.lines import Line2D

    spec, eng, ins = res.spec, res.engine, z.instant
    st = eng.state_at(ins.event, before=ins.before)
    p = spec.packing
    W, H = p.width, p.height
    fig, ax = _figure(6.0, 6.0 * min(1.6, max(0.6, H / W)) + 0.7)
    live = [cells[k] for k in np.flatnonzero(st.active)]
    ax.add_collection(
        PolyCollection(live, facecolors="0.88", edgecolors="0.7", linewidths=0.3, zorder=0)
    )
    left = [cells[k] for k in np.flatnonzero(spec.kept & ~st.active)]
    if left:
        ax.add_collection(
            PolyCollection(
                left, facecolors="white", edgecolors="0.6", linewidths=0.3, hatch="///", zorder=0
            )
        )
    x = p.x
    styles = [(":", 1.3, "40-60 %"), ("--", 1.1, "60-80 %"), ("-", 1.5, "> 80 %")]
    for ids, (ls, lw, _) in zip(force_levels(st.ratio, st.cracked, st.gone), styles, strict=True):
        if len(ids):
            seg = np.stack([x[spec.i[ids]], x[spec.j[ids]]], axis=1)
            ax.add_collection(LineCollection(seg, colors="black", linestyles=ls, linewidths=lw))
    cr = np.flatnonzero(st.cracked)
    if len(cr):
        ax.add_collection(
            LineCollection(
                polyline_segments(crack_lines(spec, cr)), colors="#b2182b", linewidths=1.4
            )
        )
    zone = z.zone
    if math.isfinite(zone.width):
        span = H if crack_direction(spec)[1] else W  # the band runs along the mean crack
        ed = zone.edges(-0.05 * span, 1.05 * span)
        ax.add_collection(
            LineCollection(ed, colors="#2166ac", linestyles="-.", linewidths=1.0, zorder=4)
        )
    n = spec.notch
    if n.depth > 0:
        seg = n.segment(W, H)
        ax.plot(seg[:, 0], seg[:, 1], color="black", lw=3, solid_capstyle="butt")
    ax.plot([0, W, W, 0, 0], [0, 0, H, H, 0], color="black", lw=0.8)
    ax.set_xlim(-0.02 * W, 1.02 * W)
    ax.set_ylim(-0.02 * H, 1.02 * H)
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    P_max = eng.peak[0]
    state = "before its cracks" if ins.before else "after its cracks"
    fig.suptitle(
        f"Instant {ins.number} ({ins.name}): event {ins.event}, {state}\n"
        f"w = {ins.w / eng.peak[1]:.2f} w$_{{peak}}$, P = {ins.P:.0f} lbf "
        f"({100 * ins.P / P_max:.0f} % of max), {z.cracked} cracked",
        fontsize=FONT_SIZE,
    )
    handles = [
        Line2D([], [], color="black", ls=ls, lw=lw, label=f"$Q_n/R_v$ {lab}")
        for ls, lw, lab in styles
    ]
    handles.append(Line2D([], [], color="#b2182b", lw=1.4, label="crack"))
    if math.isfinite(zone.width):
        handles.append(
            Line2D(
                [],
                [],
                color="#2166ac",
                ls="-.",
                lw=1.0,
                label=f"{100 * zone.fraction:.0f} % band: {zone.width_dmax:.1f} d$_{{max}}$",
            )
        )
    fig.legend(handles=handles, loc="outside lower center", ncol=3, frameon=False)
    return fig


def fig_seeds(study: SeedStudy):
    """Fig. 9: process-zone width at each instant over seeds, mean and standard deviation."""
    fig, ax = _figure(6.5, 4.0)
    k = np.arange(1, 6)
    for row in study.width_dmax:
        ax.plot(k, row, "o", ms=3.5, color="0.6", mfc="none")
    ax.errorbar(
        k, study.mean(), yerr=study.std(), fmt="s-", color="black", capsize=4, label="mean ± s.d."
    )
    ax.axhline(3.0, color="#2166ac", ls="--", lw=1.0, label="paper, instant 5: about 3 d$_{max}$")
    ax.plot([], [], "o", ms=3.5, color="0.6", mfc="none", label=f"{len(study.seeds)} seeds")
    ax.set_xticks(k, [f"{i}" for i in k])
    ax.set_xlabel("instant")
    ax.set_ylabel(f"process-zone width ({100 * FRACTION:.0f} % band) / d$_{{max}}$")
    ax.set_ylim(0, None)
    ax.set_title("Width of the band of cracked interfaces")
    ax.legend(loc="upper left", frameon=False)
    return fig


# -- the report --------------------------------------------------------------------------------


def write_report(
    res: RunResult, out: OutputDir, study: SeedStudy | None = None, dpi: int = FIG_DPI
) -> dict[str, Any]:
    """All figures and report.md / report.json into ``out``; returns the numbers."""
    t0 = time.perf_counter()
    files: list[str] = []
    with _style():
        for name, make in (("fig3a", fig_load), ("fig3b", fig_energy)):
            files += _save(make(res), out, name, dpi)
        cells = particle_cells(res.spec)
        for z in res.zones:
            files += _save(fig_instant(res, z, cells), out, f"fig{3 + z.instant.number}", dpi)
        if study is not None:
            files += _save(fig_seeds(study), out, "fig9", dpi)
    numbers = summarize(res, study)
    numbers["timings"] = {"run_s": res.seconds, "figures_s": time.perf_counter() - t0}
    if study is not None:
        with open(out.path("fpz_seeds.csv"), "w") as fh:
            fh.write(
                "seed,events,P_peak,P5_over_Pmax,cracks_to_separate_5,"
                + ",".join(f"width{k}_dmax" for k in range(1, 6))
                + "\n"
            )
            for s, row, pk, fr, sep, ne in zip(
                study.seeds,
                study.width_dmax,
                study.P_peak,
                study.P_final_ratio,
                study.to_separate,
                study.events,
                strict=True,
            ):
                fh.write(
                    f"{s},{ne},{float(pk)!r},{float(fr)!r},{sep},"
                    + ",".join(repr(float(v)) for v in row)
                    + "\n"
                )
        files.append("fpz_seeds.csv")
    write_json(out.path("report.json"), numbers)
    with open(out.path("report.md"), "w", encoding="utf-8") as fh:
        fh.write(markdown(numbers, files))
    return numbers


def summarize(res: RunResult, study: SeedStudy | None = None) -> dict[str, Any]:
    spec, eng = res.spec, res.engine
    hist = eng.history
    P_max, w_pk = eng.peak
    final = hist[-1]
    out: dict[str, Any] = {
        "title": res.scene.title,
        "scene": res.scene.source,
        "seed": res.scene["particles"]["seed"],
        "counts": {
            "particles": spec.n_generated,
            "kept": spec.n_kept,
            "interfaces": spec.m,
            "cut_by_notch": int(spec.cut.sum()),
            "events": len(hist),
            "cracked": int(sum(len(ev.cracked) for ev in hist)),
            "left": int(sum(len(ev.left) for ev in hist)),
        },
        "specimen": {"width": spec.packing.width, "height": spec.packing.height},
        "d_max": res.d_max,
        # the mean crack path the process zone is measured across
        "crack_path": "x = a + b y" if crack_direction(spec)[1] else "y = a + b x",
        "stop_reason": eng.stop_reason,
        "peak": {"P": P_max, "w": w_pk},
        "final": {
            "w": final.w,
            "w_over_peak": final.w / w_pk,
            "P_after": final.P_after,
            "W_f": final.W_f,
            "energy_released": final.energy_released,
        },
        "instants": [
            {
                "number": z.instant.number,
                "name": z.instant.name,
                "event": z.instant.event,
                "state": "before" if z.instant.before else "after",
                "rule_reached": z.instant.reached,
                "w": z.instant.w,
                "w_over_peak": z.instant.w / w_pk,
                "P": z.instant.P,
                "P_over_max": z.instant.P / P_max,
                "cracked": z.cracked,
                "fpz_width": z.zone.width,
                "fpz_width_dmax": z.zone.width_dmax,
                "cracks_to_separate": z.to_separate,
            }
            for z in res.zones
        ],
    }
    if study is not None:
        out["seeds"] = {
            "seeds": list(study.seeds),
            "width_dmax_mean": study.mean().tolist(),
            "width_dmax_std": study.std().tolist(),
            "width_defined_in": study.count().tolist(),
            "w_over_peak_mean": nan_stats(study.w_over_peak)[0].tolist(),
            "w_over_peak_std": nan_stats(study.w_over_peak)[1].tolist(),
            "P_over_max_mean": nan_stats(study.P_over_max)[0].tolist(),
            "P_over_max_std": nan_stats(study.P_over_max)[1].tolist(),
            "P_peak_mean": float(np.mean(study.P_peak)),
            "P_peak_std": float(np.std(study.P_peak, ddof=1)) if len(study.seeds) > 1 else None,
            "P5_over_Pmax": study.P_final_ratio.tolist(),
            "cracks_to_separate_5": study.to_separate.tolist(),
            "separated_at_5": int(np.sum(study.to_separate == 0)),
            "width5_by_fraction": {
                f"{100 * f:.0f}%": [float(x) for x in nan_stats(v)]
                for f, v in study.final_by_fraction.items()
            },
        }
    return out


def _f(v: float, fmt: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _pm(mean, std) -> str:
    return " | ".join(f"{_f(m, '.2f')} ± {_f(sd, '.2f')}" for m, sd in zip(mean, std, strict=True))


def markdown(num: dict[str, Any], files: list[str]) -> str:
    c, pk, fin = num["counts"], num["peak"], num["final"]
    lines = [
        f"# Report: {num['title'] or Path(num['scene']).name}",
        "",
        f"Scene `{Path(num['scene']).name}`, seed {num['seed']}; specimen "
        f"{num['specimen']['width']:.3f} x {num['specimen']['height']:.3f} in; "
        f"d_max = {num['d_max']:g} in.",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| particles (kept / generated) | {c['kept']} / {c['particles']} |",
        f"| interfaces (cut by the notch) | {c['interfaces']} ({c['cut_by_notch']}) |",
        f"| events, cracked interfaces, particles that left | {c['events']}, {c['cracked']}, "
        f"{c['left']} |",
        f"| stop rule | {num['stop_reason']} |",
        f"| peak load P_max | {pk['P']:.1f} lbf at w = {pk['w']:.4e} in |",
        f"| final w, P | {fin['w']:.4e} in ({fin['w_over_peak']:.2f} w_peak), "
        f"{fin['P_after']:.1f} lbf ({100 * fin['P_after'] / pk['P']:.0f} % of P_max) |",
        f"| W_f (sum of R_v^2 / 2k_n over cracks) | {fin['W_f']:.4g} lbf in |",
        f"| energy released (secant triangles) | {fin['energy_released']:.4g} lbf in |",
        f"| run / figures | {num['timings']['run_s']:.2f} s / "
        f"{num['timings']['figures_s']:.2f} s |",
        "",
        "## Instants (Figs. 4-8)",
        "",
        "| # | rule | event | state | w / w_peak | P (lbf) | P / P_max | cracked | "
        "FPZ width (in) | FPZ / d_max | cracks to separate |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for ins in num["instants"]:
        rule = ins["name"] + ("" if ins["rule_reached"] else " (target not reached: lowest)")
        lines.append(
            f"| {ins['number']} | {rule} | {ins['event']} | {ins['state']} | "
            f"{ins['w_over_peak']:.2f} | {ins['P']:.1f} | {ins['P_over_max']:.2f} | "
            f"{ins['cracked']} | {_f(ins['fpz_width'])} | {_f(ins['fpz_width_dmax'])} | "
            f"{ins['cracks_to_separate']} |"
        )
    lines += [
        "",
        f"Rules: 1 = the first event at P_max, before its cracks; 2 = the last event with "
        f"P_peak >= {PLATEAU} P_max; 3 = the first later event with P_peak <= {DECLINE} P_max; "
        f"4 = the first later event with P_peak <= {TAIL} P_max (if none: the later event with the "
        "lowest P_peak before the last); 2-4 before their cracks; 5 = the last event, after its "
        "cracks.",
        "",
        f"**Process-zone width**: the least-squares line {num['crack_path']} through the "
        "centers of the cracked interfaces is the mean crack path; the width is the shortest "
        "band parallel to it (measured perpendicular to it) that holds "
        f"{100 * FRACTION:.0f} % of the cracked interfaces, in units of d_max. "
        "**Cracks to separate**: the fewest intact interfaces whose cracking would leave no "
        "path of intact interfaces from the bottom to the top (a minimum cut); 0 = a "
        "continuous crack crosses the specimen (the load then goes through the shear springs "
        "of cracked interfaces, which stay elastic).",
    ]
    if "seeds" in num:
        s = num["seeds"]
        n = len(s["seeds"])
        lines += [
            "",
            f"## Over {n} seeds ({s['seeds'][0]}..{s['seeds'][-1]})",
            "",
            "| instant | 1 | 2 | 3 | 4 | 5 |",
            "|---|---|---|---|---|---|",
            "| FPZ width / d_max, mean | "
            + " | ".join(_f(v, ".2f") for v in s["width_dmax_mean"])
            + " |",
            "| s.d. | " + " | ".join(_f(v, ".2f") for v in s["width_dmax_std"]) + " |",
            "| seeds with a width | " + " | ".join(str(v) for v in s["width_defined_in"]) + " |",
            "| w / w_peak | " + _pm(s["w_over_peak_mean"], s["w_over_peak_std"]) + " |",
            "| P / P_max | " + _pm(s["P_over_max_mean"], s["P_over_max_std"]) + " |",
            "",
            f"Peak load {s['P_peak_mean']:.0f} ± {_f(s['P_peak_std'], '.0f')} lbf; at instant 5 "
            f"P / P_max = {np.mean(s['P5_over_Pmax']):.2f} ± "
            f"{np.std(s['P5_over_Pmax'], ddof=1) if n > 1 else 0:.2f}; a continuous crack "
            f"(0 cracks to separate) in {s['separated_at_5']} of {n} seeds.",
            "",
            "Instant-5 width / d_max by band fraction (mean ± s.d.): "
            + ", ".join(
                f"{k}: {m:.2f} ± {sd:.2f}" for k, (m, sd) in s["width5_by_fraction"].items()
            )
            + ".",
        ]
    figs = [f for f in files if f.endswith(".png")]
    lines += ["", "## Figures", ""] + [f"![{f[:-4]}]({f})" for f in figs] + [""]
    return "\n".join(lines)
