"""A normal (non-editable) wheel carries the templates and the scenarios, and works outside the source tree."""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROBE = """
import pathlib, sys
import modelgen as mg
assert pathlib.Path(mg.__file__).is_relative_to(pathlib.Path(sys.argv[1])), mg.__file__
m = mg.Model("probe")
x = m.var("x", 2, lb=0, init=1)
m.minimize(mg.sum(x ** 2))
m.subject_to("c", x[0] + x[1] >= 1)
nlmap = mg.write_nl(m, pathlib.Path(sys.argv[2]) / "probe", comments=True)
from modelgen.nl.listing import listing
text = listing(mg.read_nl(nlmap.nl_path))
assert "minimize obj:" in text and "c:" in text, text
from modelgen.cli import main
assert main(["show", str(nlmap.nl_path)]) == 0
print("ok")
"""


def _source_copy(target: Path) -> Path:
    """The files a wheel is built from, copied so that the build leaves the work tree untouched."""
    target.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, target / name)
    for name in ("modelgen", "templates"):
        shutil.copytree(REPO / name, target / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    return target


def test_wheel_install_renders_templates(tmp_path):
    wheels = tmp_path / "wheels"
    source = _source_copy(tmp_path / "source")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels), str(source)],
                   check=True, cwd=tmp_path)
    wheel = next(wheels.glob("modelgen-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "modelgen/templates/nl_header.j2" in names and "modelgen/templates/listing.txt.j2" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)], check=True)
    out = subprocess.run([sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(site)!r}); exec({PROBE!r})", str(site), str(tmp_path)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "ok"
