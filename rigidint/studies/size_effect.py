"""Bažant's size-effect law fitted to a series of similar specimens (docs/mechanics.md, 5c).

``sigma_N = B f_t / sqrt(1 + D / D0)``, with ``sigma_N = P_peak / (W t)`` and D the specimen's
size. The fit is over the mean ``sigma_N`` of each size: Bažant's own linear regression,
``(f_t / sigma_N)^2 = 1 / B^2 + D / (B^2 D0)`` (a straight line in D), gives the start, and least
squares on ``sigma_N`` itself gives (B, D0); R2 is measured on ``sigma_N``,
``1 - SS_res / SS_tot`` over the means. A series whose strength does not fall has no fit.

From a sweep's table (``rigidint sweep ... --out DIR``; docs/mechanics.md gives the recipe):

    python -m rigidint.studies.size_effect DIR [--ft 355] [--constants SCENE]
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..errors import RigidintError


@dataclass(frozen=True)
class SizeEffectFit:
    """Bažant's law over the mean nominal strength per size."""

    D: np.ndarray  # (k,) in: the sizes
    sigma: np.ndarray  # (k,) psi: mean sigma_N per size
    sem: np.ndarray  # (k,) psi: its standard error (NaN for one realization)
    n: np.ndarray  # (k,) realizations per size
    ft: float  # psi: the f_t that B is relative to
    B: float
    D0: float  # in
    R2: float

    def law(self, D: np.ndarray) -> np.ndarray:
        """(len(D),) psi: the fitted sigma_N."""
        return _law(np.asarray(D, float), self.ft, self.B, self.D0)


def _law(D: np.ndarray, ft: float, B: float, D0: float) -> np.ndarray:
    return B * ft / np.sqrt(1 + D / D0)


def fit(D: np.ndarray, sigma: np.ndarray, ft: float) -> SizeEffectFit:
    """Fit Bažant's law to realizations (D (n,) in, sigma_N (n,) psi), through the mean per size."""
    D = np.asarray(D, float)
    sigma = np.asarray(sigma, float)
    sizes = np.unique(D)
    if len(sizes) < 3:
        raise RigidintError(f"size effect: need at least 3 sizes, got {len(sizes)}")
    n = np.array([np.sum(D == d) for d in sizes])
    mean = np.array([sigma[D == d].mean() for d in sizes])
    sem = np.array(
        [
            sigma[D == d].std(ddof=1) / np.sqrt(k) if k > 1 else np.nan
            for d, k in zip(sizes, n, strict=True)
        ]
    )
    # Bažant's linear regression: (f_t / sigma_N)^2 = 1 / B^2 + D / (B^2 D0)
    Y = (ft / mean) ** 2
    slope, icpt = np.polyfit(sizes, Y, 1)
    if icpt <= 0 or slope <= 0:
        raise RigidintError(
            "size effect: sigma_N does not fall with D (the regression's slope or intercept is "
            "not positive): no fit"
        )
    # then least squares on sigma_N itself, where R2 is measured, from the regression's (B, D0)
    x0 = np.log([1 / np.sqrt(icpt), icpt / slope])
    res = least_squares(lambda x: _law(sizes, ft, *np.exp(x)) - mean, x0, xtol=1e-15, ftol=1e-15)
    B, D0 = (float(v) for v in np.exp(res.x))
    ss_tot = float(np.sum((mean - mean.mean()) ** 2))
    R2 = 1 - float(np.sum(res.fun**2)) / ss_tot if ss_tot > 0 else 0.0
    return SizeEffectFit(sizes, mean, sem, n, float(ft), B, D0, R2)


def sweep_rows(out: Path, size: str = "height") -> tuple[np.ndarray, np.ndarray]:
    """(D, sigma_N) of the ok rows of a sweep's results.csv: D its ``size`` column as built."""
    path = Path(out) / "results.csv"
    if not path.is_file():
        raise RigidintError(f"size effect: no results.csv in {out}")
    with path.open(encoding="utf-8", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("status") == "ok"]
    if not rows:
        raise RigidintError(f"size effect: no ok rows in {path}")
    D = np.array([float(r[size]) for r in rows])
    sigma = np.array(
        [float(r["P_peak"]) / (float(r["width"]) * float(r["thickness"])) for r in rows]
    )
    return D, sigma


def bands(out: Path, size: str = "height") -> str:
    """The mean 90 % energy band (fpz_width_dmax) per size of a sweep's ok rows."""
    with (Path(out) / "results.csv").open(encoding="utf-8", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("status") == "ok"]
    D = np.array([float(r[size]) for r in rows])
    w = np.array([float(r["fpz_width_dmax"]) if r["fpz_width_dmax"] else np.nan for r in rows])
    cells = []
    for d in np.unique(D):
        v = w[(D == d) & np.isfinite(w)]
        m = f"{v.mean():.2f}" if len(v) else "-"
        cells.append(f"D = {d:g}: {m} ({len(v)} of {int(np.sum(D == d))})")
    return "90 % energy band (d_max): " + ", ".join(cells)


def report(f: SizeEffectFit) -> str:
    lines = ["D (in) | n | sigma_N mean (psi) | s.e. | law"]
    for d, k, s, e, m in zip(f.D, f.n, f.sigma, f.sem, f.law(f.D), strict=True):
        lines.append(f"{d:g} | {k} | {s:.1f} | {e:.1f} | {m:.1f}")
    lines.append(f"B = {f.B:.4f}, D0 = {f.D0:.2f} in, R2 = {f.R2:.3f} (f_t = {f.ft:g} psi)")
    if len(f.D) > 3 and np.all(np.isfinite(f.sem)) and np.all(f.sem > 0):
        lines += ["against the standard errors:"] + [
            "  " + c.line() for c in chi2_fits(f.D, f.sigma, f.sem)
        ]
    return "\n".join(lines)


@dataclass(frozen=True)
class Chi2Fit:
    """A law fitted to the mean sigma_N per size, weighted by their standard errors."""

    name: str
    params: tuple[float, ...]
    chi2: float  # sum of ((mean - law) / se)^2 over the sizes
    dof: int  # sizes minus parameters
    p: float  # the chance of a chi2 this large or larger if the law were true

    def line(self) -> str:
        return f"{self.name}: chi2 = {self.chi2:.2f} on {self.dof} dof, p = {self.p:.3g}"


#: the laws compared with Bazant's: name -> (model(D, *params), start(D, sigma))
LAWS: dict[str, tuple[Callable[..., Any], Callable[..., Any]]] = {
    "Bazant: s0 / sqrt(1 + D / D0)": (
        lambda D, s0, D0: s0 / np.sqrt(1 + D / D0),
        lambda D, s: (float(s.max()) * 1.2, float(np.median(D))),
    ),
    "straight line: a + b D": (
        lambda D, a, b: a + b * D,
        lambda D, s: tuple(float(c) for c in np.polyfit(D, s, 1)[::-1]),
    ),
    "power law: A D^-m": (
        lambda D, A, m: A * D ** (-m),
        lambda D, s: (float(s[0] * D[0] ** 0.2), 0.2),
    ),
    # Carpinteri's multifractal scaling law (MFSL): sigma_N = f_t sqrt(1 + l_ch / D)
    "Carpinteri MFSL: ft sqrt(1 + lch / D)": (
        lambda D, ft, lch: ft * np.sqrt(1 + np.abs(lch) / D),
        lambda D, s: (float(s.min()) * 0.8, float(np.median(D))),
    ),
    "no size effect: s0": (
        lambda D, s0: s0 + 0 * D,
        lambda D, s: (float(s.mean()),),
    ),
}


def chi2_fits(D: np.ndarray, mean: np.ndarray, se: np.ndarray) -> list[Chi2Fit]:
    """Each of LAWS fitted to the means by weighted least squares (weights 1 / se), with chi2 and
    its p-value on (sizes - parameters) degrees of freedom. Needs a finite, positive se per size
    and more sizes than each law's parameters."""
    from scipy.stats import chi2 as chi2_dist

    D, mean, se = (np.asarray(a, float) for a in (D, mean, se))
    if not (np.all(np.isfinite(se)) and np.all(se > 0)):
        raise RigidintError("size effect: every size needs a positive standard error (2+ runs)")
    out = []
    for name, (model, start) in LAWS.items():
        x0 = np.asarray(start(D, mean), float)
        if len(D) <= len(x0):
            raise RigidintError(f"size effect: {name} needs more than {len(x0)} sizes")
        res = least_squares(lambda q, model=model: (model(D, *q) - mean) / se, x0, method="lm")
        c2 = float(np.sum(res.fun**2))
        dof = len(D) - len(x0)
        out.append(
            Chi2Fit(name, tuple(float(q) for q in res.x), c2, dof, float(chi2_dist.sf(c2, dof)))
        )
    return out


@dataclass(frozen=True)
class LatticeConstants:
    """The lattice's own material constants, measured on D x D specimens of a scene."""

    E: float  # psi: P0 H / (W t) of the unnotched specimen (P0: initial secant stiffness)
    ft: float  # psi: peak P / (W t) of the unnotched specimen
    G_F: float  # lbf/in: energy released to separation per ligament area (notch D / 4)

    @property
    def l_ch(self) -> float:
        """in: Hillerborg's characteristic length E G_F / f_t^2."""
        return self.E * self.G_F / self.ft**2


def lattice_constants(scene: str, D: float, seeds: list[int]) -> LatticeConstants:
    """Mean over ``seeds`` of the lattice's E, f_t (unnotched D x D, run past its peak to a
    third of it) and G_F (notched D / 4, run to separation)."""
    from ..api import Simulation, load_scene
    from .energy import budget

    E, ft, G = [], [], []
    for s in seeds:
        base = {"specimen.width": D, "specimen.height": D, "particles.seed": s}
        sim = Simulation(load_scene(scene, base | {"notch.depth": 0.0, "run.stop_load_ratio": 0.3}))
        ev = sim.run()
        t = sim.specimen.thickness
        E.append(sim.engine.P0 * D / (D * t))
        ft.append(max(e.P_peak for e in ev) / (D * t))
        over = {"notch.depth": D / 4, "run.stop_load_ratio": 0.0, "run.max_events": 100000}
        sim = Simulation(load_scene(scene, base | over))
        sim.run()
        if sim.stop_reason != "separated":
            raise RigidintError(f"seed {s}: the notched run stopped by {sim.stop_reason}")
        b = budget(sim.engine)
        G.append(b.released / b.ligament)
    return LatticeConstants(float(np.mean(E)), float(np.mean(ft)), float(np.mean(G)))


def figure(f: SizeEffectFit, path: Path, title: str = "") -> None:
    """log-log sigma_N against D: the means with their standard errors as error bars, and each
    law of LAWS fitted against them (chi2_fits), written to ``path`` (PNG)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fits = chi2_fits(f.D, f.sigma, f.sem)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    ax.errorbar(f.D, f.sigma, yerr=f.sem, fmt="ko", capsize=3, label="mean ± s.e.")
    Dd = np.geomspace(f.D.min() * 0.8, f.D.max() * 1.25, 200)
    for c, (name, (model, _)) in zip(fits, LAWS.items(), strict=True):
        ax.plot(
            Dd,
            model(Dd, *c.params),
            label=f"{name.split(':')[0]}: chi2 {c.chi2:.1f}/{c.dof}, p {c.p:.2g}",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(f.D, [f"{d:g}" for d in f.D], minor=False)
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.ScalarFormatter())
    ax.set_xlabel("D (in)")
    ax.set_ylabel("sigma_N = P_peak / (D t) (psi)")
    ax.set_title(title or f"size effect, n = {', '.join(str(int(k)) for k in f.n)} a size")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigidint.studies.size_effect")
    ap.add_argument("out", help="a sweep's output folder (holds results.csv)")
    ap.add_argument("--ft", type=float, default=355.0, help="f_t of the scene, psi")
    ap.add_argument("--size", default="height", help="the results column that is D")
    ap.add_argument(
        "--constants", metavar="SCENE", help="measure the lattice's E, f_t, G_F, l_ch on SCENE"
    )
    ap.add_argument("--figure", metavar="PNG", help="also draw the means, error bars and fits")
    ap.add_argument(
        "--sizes", metavar="LO:HI", default="", help="fit only the sizes D with LO <= D <= HI (in)"
    )
    a = ap.parse_args(argv)
    try:
        if a.constants:
            c = lattice_constants(a.constants, 16.0, list(range(5)))
            print(
                f"lattice (D = 16 in, seeds 0-4): E = {c.E:.4g} psi, f_t = {c.ft:.4g} psi, "
                f"G_F = {c.G_F:.4g} lbf/in, l_ch = {c.l_ch:.3g} in"
            )
        D, sigma = sweep_rows(Path(a.out), a.size)
        if a.sizes:
            lo, _, hi = a.sizes.partition(":")
            try:
                keep = (D >= float(lo or "-inf")) & (D <= float(hi or "inf"))
            except ValueError:
                raise RigidintError(
                    f"--sizes: LO:HI in inches, e.g. 8:64, got {a.sizes!r}"
                ) from None
            D, sigma = D[keep], sigma[keep]
        f = fit(D, sigma, a.ft)
        print(report(f))
        if a.figure:
            figure(f, Path(a.figure))
        print(bands(Path(a.out), a.size))
    except RigidintError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
