"""The package as a user installs it: a built wheel in a fresh venv, used from another folder."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_in_the_tree_is_listed_in_pyproject():
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "rigidint").rglob("__init__.py")
    }
    assert found | {"rigidint.gallery", "rigidint_app"} == listed


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, bin dir, a working folder outside the repo) of a venv holding the built wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
         "-w", str(tmp / "dist"), str(ROOT)],
        check=True,
    )  # fmt: skip
    (wheel,) = (tmp / "dist").glob("rigidint-*.whl")
    # the dependencies come from this interpreter's site-packages; rigidint only from the wheel
    venv.create(tmp / "venv", system_site_packages=True, with_pip=False)
    py = tmp / "venv" / "bin" / "python"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "-q",
            "--no-deps",
            str(wheel),
        ],
        check=True,
    )
    work = tmp / "elsewhere"
    work.mkdir()
    return py, wheel, work


def test_wheel_has_no_top_level_app_and_ships_the_scenes(installed):
    _, wheel, _ = installed
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"rigidint", "rigidint_app"}
    assert "rigidint/gallery/paper1987.toml" in names
    assert "rigidint/gallery/lattice.csv" in names  # a file a packaged scene names


def _run(py: Path, work: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(py), "-m", "rigidint", *args], cwd=work, capture_output=True, text=True, timeout=300
    )


def test_installed_cli_runs_scenes_by_name_from_any_folder(installed):
    py, _, work = installed
    where = subprocess.run(
        [str(py), "-c", "import rigidint, rigidint_app; print(rigidint.__file__)"],
        cwd=work, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert str(ROOT) not in where.stdout  # the wheel's copy, not the source tree
    listed = _run(py, work, "scenes")
    assert listed.returncode == 0
    names = [line.split()[0] for line in listed.stdout.splitlines()]
    assert {"paper1987", "three_point_bending", "lattice"} <= set(names)
    r = _run(py, work, "run", "paper1987", "--set", "run.max_events=3", "--out", "o")
    assert r.returncode == 0, r.stderr
    s = json.loads((work / "o" / "summary.json").read_text())
    assert s["counts"]["events"] == 3 and s["counts"]["interfaces"] > 500
    r = _run(py, work, "run", "lattice", "--set", "run.max_events=1", "--out", "lat")
    assert r.returncode == 0, r.stderr  # its particle file is found beside the packaged scene
    r = _run(py, work, "run", "no_such_scene", "--out", "x")
    assert r.returncode == 2 and "packaged scene" in r.stderr and not (work / "x").exists()
