"""Hostile and careless input, generated: scene mutations, --set values and particle CSVs.

Each variant is invalid by construction and must meet the contract: exit status 2, one line on
stderr that names the parameter at fault, no traceback, nothing written (no --out folder, no
hidden staging folder). Most run in this process through the CLI's main() (fast); a few run as
real processes. CI runs a bounded, derandomized set; ``-m slow`` runs at least 500 variants.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rigidint.cli.main import main
from rigidint.model.gradation import Gradation
from rigidint.model.packing import pack
from rigidint.scene import SCHEMA

CI_EXAMPLES = 60  # per family, derandomized: about 180 variants in CI
SLOW_EXAMPLES = 250  # per family with -m slow: 750 variants

BASE = {
    "specimen": {"width": "auto", "height": 16.0, "thickness": 1.0},
    "material": {"E": 2.84e6, "G": 1.42e6, "ft": 355.0},
    "interfaces": {"beta": 1.2},
    "notch": {"depth": 4.0},
    "particles": {"gradation": "paper1987", "seed": 0},
    "run": {"max_events": 2},
}
#: keys whose every negative value, or non-finite one, is refused (notch.x only matters for a
#: bottom notch, so a left-notched scene may hold any value there)
RANGED = [
    f"{t}.{k}"
    for t, keys in SCHEMA.items()
    for k, (types, _) in keys.items()
    if float in types or int in types
    if f"{t}.{k}" != "notch.x"
]


def _str(v: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's, once non-ASCII is written as itself)."""
    return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_str(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml(scene: dict) -> str:
    lines = []
    for t, keys in scene.items():
        if t == "supports":
            for entry in keys:
                lines.append("[[supports]]")
                lines += [f"{k} = {toml_value(v)}" for k, v in entry.items()]
            continue
        lines.append(f"[{t}]")
        lines += [f"{_str(k)} = {toml_value(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def contract(argv: list[str], tmp: Path, names: tuple[str, ...] = ()) -> str:
    """Run main(argv + --out tmp/out) here; assert the contract; the error line."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([*argv, "--out", str(tmp / "out"), "--quiet"])
        except SystemExit as e:
            rc = e.code
    text = err.getvalue()
    assert rc == 2, (argv, rc, text)
    assert text.startswith("rigidint: error: ") and text.count("\n") == 1, (argv, text)
    assert "Traceback" not in text and out.getvalue() == ""
    assert not (tmp / "out").exists()
    assert not [p for p in tmp.iterdir() if p.name.startswith(".")], list(tmp.iterdir())
    if names:
        assert any(n in text for n in names), (argv, text)
    return text


def fuzz(strategy, check, n: int, derandomize: bool) -> None:
    @settings(
        max_examples=n,
        deadline=None,
        derandomize=derandomize,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(strategy)
    def run(case):
        with tempfile.TemporaryDirectory() as d:
            check(case, Path(d))

    run()


# -- values of the wrong kind, out of range, or nested ----------------------------------------

texts = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=20)
finite = st.floats(allow_nan=False, allow_infinity=False)
anything = st.recursive(
    st.none().map(lambda _: "none") | st.booleans() | finite | st.integers() | texts,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(texts, inner, max_size=2),
    max_leaves=6,
)


def wrong_kind(types: tuple[type, ...]):
    """A value none of ``types`` accepts ("auto" excluded where a string is allowed)."""

    def bad(v) -> bool:
        if isinstance(v, bool):
            return bool not in types
        if isinstance(v, (int, float)):
            return not any(t in types for t in (int, float)) or (
                isinstance(v, float) and int in types and float not in types
            )
        if isinstance(v, str):
            return str not in types or (v != "auto" and any(t in types for t in (int, float)))
        if isinstance(v, list):
            return list not in types
        return True  # a table

    return anything.filter(bad)


@st.composite
def scene_mutation(draw):
    """(scene dict, the parameters a message may name)."""
    scene = json.loads(json.dumps(BASE))
    kind = draw(st.sampled_from(["type", "range", "unknown", "supports", "deep", "nonfinite"]))
    if kind in ("type", "range", "nonfinite"):
        name = draw(
            st.sampled_from(
                RANGED if kind != "type" else [f"{t}.{k}" for t in SCHEMA for k in SCHEMA[t]]
            )
        )
        t, k = name.split(".")
        types = SCHEMA[t][k][0]
        if kind == "type":
            v = draw(wrong_kind(types))
        elif kind == "range":
            v = -draw(st.floats(min_value=1e-300, max_value=1e300))
            v = int(min(v, -1)) if float not in types else v
        else:
            v = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        scene.setdefault(t, {})[k] = v
        return scene, (name,)
    if kind == "unknown":
        t = draw(st.sampled_from([*SCHEMA, "bogus"]))
        k = draw(
            st.from_regex(r"[a-z_]{1,12}", fullmatch=True).filter(
                lambda k: k not in SCHEMA.get(t, {})
            )
        )
        scene.setdefault(t, {})[k] = draw(finite)
        return scene, (f"{t}.{k}", f"[{t}]")
    if kind == "supports":
        entry = draw(
            st.fixed_dictionaries(
                {},
                optional={
                    "region": st.one_of(texts, st.lists(finite, max_size=5), st.booleans()),
                    "ux": texts,
                    "uy": texts,
                    "rotation": st.sampled_from(["free", "fixed"]),
                    "anchor": st.one_of(st.booleans(), finite),
                    "bogus": finite,
                },
            )
        )
        scene["supports"] = [entry]
        return scene, ("supports",)
    depth = draw(st.integers(7, 3000))
    scene["particles"]["gap"] = "DEEP"
    return (scene, depth), ("particles.gap", "scene")


def check_scene(case, tmp: Path) -> None:
    scene, names = case
    if isinstance(scene, tuple):  # a nesting too deep for any emitter: written by hand
        scene, depth = scene
        text = toml(scene).replace('"DEEP"', "[" * depth + "0.1" + "]" * depth)
    else:
        text = toml(scene)
    if (
        "supports" in scene
        and all(scene["supports"][0].get(c) in ("load", "-load", None) for c in ("ux", "uy"))
        and isinstance(scene["supports"][0].get("region"), list)
    ):
        return  # rarely valid by chance: not this test's business
    f = tmp / "s.toml"
    f.write_text(text, encoding="utf-8")
    contract(["run", str(f)], tmp, names)


@st.composite
def set_value(draw):
    """A --set argument: a wrong kind or range for a key, or a malformed assignment."""
    kind = draw(st.sampled_from(["type", "range", "text", "syntax"]))
    names = [f"{t}.{k}" for t in SCHEMA for k in SCHEMA[t]]
    if kind == "syntax":
        lhs = draw(
            st.one_of(texts.filter(lambda s: "=" not in s), st.sampled_from(["beta", "x.", ".y"]))
        )
        rhs = draw(texts)
        arg = draw(st.sampled_from([lhs, f"{lhs}={rhs}"]))
        if "." in arg.partition("=")[0] and arg.partition("=")[0].strip() in names:
            arg = arg.partition("=")[0]  # no value: still malformed
        return arg, ("--set", "scene:")
    name = draw(st.sampled_from(RANGED if kind == "range" else names))
    t, k = name.split(".")
    types = SCHEMA[t][k][0]
    if kind == "type":
        return f"{name}={toml_value(draw(wrong_kind(types)))}", (name,)
    if kind == "range":
        v = -draw(st.floats(min_value=1e-300, max_value=1e300))
        return f"{name}={toml_value(int(min(v, -1)) if float not in types else v)}", (name,)
    # free text, no digits (so never a valid number) and never a valid choice for a string key
    text = draw(
        st.text(st.characters(codec="ascii", categories=["L", "P", "Zs"]), min_size=1, max_size=15)
    )
    allowed = {"auto", "left", "bottom", "paper1987", "fuller", "reference", "lowrank", "cholmod"}
    if text.strip().strip("'\"") in allowed or (str in types and not text.strip()):
        text = "~" + text
    return f"{name}={text}", (name,)


def check_set(case, tmp: Path) -> None:
    arg, names = case
    contract(["run", "lattice", "--set", arg], tmp, names)


# -- particle CSVs ---------------------------------------------------------------------------

_P = pack(Gradation(), None, 16.0, 3)
ROWS = [f"{x!r},{y!r},{r!r}" for (x, y), r in zip(_P.x.tolist(), _P.r.tolist(), strict=True)]
DEFECTS = [
    "nan", "inf", "radius", "word", "header", "overlap", "outside", "few", "latin1", "utf16",
    "nul", "short", "empty", "quote",
]  # fmt: skip


@st.composite
def particle_csv(draw):
    """(bytes of a CSV with one defect, the defect)."""
    defect = draw(st.sampled_from(DEFECTS))
    rows = list(ROWS)
    k = draw(st.integers(0, len(rows) - 1))
    x, y, r = rows[k].split(",")
    if defect in ("nan", "inf"):
        cell = draw(st.sampled_from(["nan", "inf", "-inf", "NaN", "Infinity"]))
        parts = [x, y, r]
        parts[draw(st.integers(0, 2))] = cell
        rows[k] = ",".join(parts)
    elif defect == "radius":
        rows[k] = f"{x},{y},{-draw(st.floats(0, 1e300))!r}"
    elif defect == "word":
        rows[k] = f"{x},{draw(st.from_regex(r'[a-z]{1,8}', fullmatch=True))},{r}"
    elif defect == "overlap":
        j = draw(st.integers(0, len(rows) - 1).filter(lambda j: j != k))
        rows[j] = rows[k]
    elif defect == "outside":
        rows[k] = f"{x},{-draw(st.floats(1e-6, 1e6))!r},{r}"
    elif defect == "few":
        rows = rows[: draw(st.integers(0, 1))]
    elif defect == "short":
        rows[k] = f"{x},{y}"
    elif defect == "quote":
        rows[k] = f'"{x},{y},{r}'
    header = "x,y,r"
    if defect == "header":
        header = ",".join(draw(st.permutations(["x", "y", "q"])))
    text = "\n".join([header, *rows]) + "\n"
    if defect == "empty":
        text = draw(st.sampled_from(["", "\n", "x,y,r\n"]))
    data = text.encode()
    if draw(st.booleans()) and defect not in ("utf16",):
        data = b"\xef\xbb\xbf" + data  # a BOM never changes the verdict
    if defect == "latin1":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.sampled_from([b"\xe9", b"\xff", b"\x80\x80"])) + data[at:]
    elif defect == "utf16":
        data = text.encode(draw(st.sampled_from(["utf-16", "utf-16-le", "utf-16-be"])))
    elif defect == "nul":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + b"\x00" + data[at:]
    return data, defect


def check_csv(case, tmp: Path) -> None:
    data, _ = case
    f = tmp / "p.csv"
    f.write_bytes(data)
    contract(["run", "paper1987", "--particles", str(f)], tmp, ("particles.file",))


FAMILIES = {"scene": (scene_mutation(), check_scene), "set": (set_value(), check_set),
            "csv": (particle_csv(), check_csv)}  # fmt: skip


@pytest.mark.parametrize("family", FAMILIES)
def test_hostile_input_meets_the_contract(family):
    strategy, check = FAMILIES[family]
    fuzz(strategy, check, CI_EXAMPLES, derandomize=True)


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILIES)
def test_hostile_input_meets_the_contract_many(family):
    strategy, check = FAMILIES[family]
    fuzz(strategy, check, SLOW_EXAMPLES, derandomize=False)


# -- a few as real processes -----------------------------------------------------------------


def _fifo(tmp: Path) -> list[str]:
    os.mkfifo(tmp / "pipe.toml")
    return ["run", str(tmp / "pipe.toml")]


def _utf16(tmp: Path) -> list[str]:
    (tmp / "s.toml").write_text(toml(BASE), encoding="utf-16")
    return ["run", str(tmp / "s.toml")]


def _deep(tmp: Path) -> list[str]:
    (tmp / "s.toml").write_text("[particles]\ngap = " + "[" * 2000 + "]" * 2000 + "\n")
    return ["run", str(tmp / "s.toml")]


REAL = {
    "fifo scene": (_fifo, "scene"),
    "utf-16 scene": (_utf16, "scene"),
    "nested 2000 deep": (_deep, "scene"),
    "/dev/zero particles": (lambda _: ["run", "paper1987", "--particles", "/dev/zero"],
                            "particles.file"),
    "beta 16": (lambda _: ["run", "paper1987", "--set", "interfaces.beta=16"], "interfaces.beta"),
    "height 1e308": (lambda _: ["run", "paper1987", "--set", "specimen.height=1e308"],
                     "specimen.height"),
}  # fmt: skip


@pytest.mark.parametrize("case", REAL)
def test_a_real_process_meets_the_contract(tmp_path, case):
    make, name = REAL[case]
    argv = make(tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "rigidint", *argv, "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and name in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and "Warning" not in res.stderr
    assert not (tmp_path / "out").exists()
