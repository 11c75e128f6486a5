"""The package manifests against the packages' imports, as rosdep and colcon rely on them.

Each ament_python package's modules are parsed (ast, every ``import`` at any depth, so a lazy
import inside a function counts too); each import outside the standard library maps to one
rosdep key through :data:`ROSDEP_KEYS` (a ROS package's key is its own name). The manifest's
``<depend>`` / ``<exec_depend>`` entries must be exactly those keys, apart from the few
runtime-only entries in :data:`RUNTIME_ONLY` (imported by name from data, not by an import
statement). ``setup.py`` is the build script (ament_python brings setuptools), not scanned.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import ROOT

#: Import name (the top-level module, or the dotted name of a namespace package's part) ->
#: rosdep key; None: nothing to declare.
ROSDEP_KEYS: dict[str, str | None] = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "numba": "python3-numba",
    "lz4": "python3-lz4",
    "zstandard": "python3-zstandard",
    # PyPI only: rosdep's pip keys
    "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip",
    "distributed": "python3-distributed-pip",
    "pyarrow": "python3-pyarrow-pip",
}
#: ROS packages outside the workspace the code imports (their rosdep key is their name).
ROS_PACKAGES = {
    "rclpy",
    "builtin_interfaces",
    "diagnostic_msgs",
    "geometry_msgs",
    "rcl_interfaces",
    "rosgraph_msgs",
    "std_msgs",
    "type_description_interfaces",
}
#: Manifest entries no import statement shows, with the reason.
RUNTIME_ONLY = {
    # recorder.py, replay.py and visitor.py import the graph's message types by topic type
    "ebooster_tools": {"std_msgs", "diagnostic_msgs"},
}

SRC = ROOT / "src"
WORKSPACE = {p.parent.name for p in SRC.glob("*/package.xml")}
NAMESPACE_PACKAGES = {"backports"}


def _python_packages() -> list[Path]:
    out = []
    for xml in sorted(SRC.glob("*/package.xml")):
        build = ET.parse(xml).getroot().findtext("export/build_type")
        if build == "ament_python":
            out.append(xml.parent)
    return out


def imports(package: Path) -> dict[str, str]:
    """Import name -> the first file importing it, over the package's modules."""
    found: dict[str, str] = {}
    for path in sorted((package / package.name).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
                if node.module in NAMESPACE_PACKAGES:  # from backports import zstd
                    names = [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                top = ".".join(parts[:2]) if parts[0] in NAMESPACE_PACKAGES else parts[0]
                found.setdefault(top, str(path.relative_to(package.parent)))
    return found


def rosdep_key(name: str) -> str | None:
    """The manifest entry an import needs (None: standard library or the package itself)."""
    if name.split(".")[0] in sys.stdlib_module_names:
        return None
    if name in WORKSPACE or name in ROS_PACKAGES:
        return name
    if name in ROSDEP_KEYS:
        return ROSDEP_KEYS[name]
    raise KeyError(name)


def required_keys(package: Path) -> tuple[dict[str, str], list[str]]:
    """rosdep key -> the file needing it, and the imports no table knows."""
    keys: dict[str, str] = {}
    unmapped = []
    for name, where in imports(package).items():
        try:
            key = rosdep_key(name)
        except KeyError:
            unmapped.append(f"{name} ({where})")
            continue
        if key is not None and key != package.name:
            keys.setdefault(key, where)
    return keys, unmapped


def declared(package: Path) -> set[str]:
    root = ET.parse(package / "package.xml").getroot()
    return {(e.text or "").strip() for tag in ("depend", "exec_depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", _python_packages(), ids=lambda p: p.name)
def test_manifest_declares_exactly_what_the_package_imports(package: Path) -> None:
    keys, unmapped = required_keys(package)
    assert not unmapped, f"imports without a rosdep key in ROSDEP_KEYS / ROS_PACKAGES: {unmapped}"
    have = declared(package)
    missing = {k: where for k, where in keys.items() if k not in have}
    assert not missing, f"{package.name}/package.xml lacks <exec_depend> for {missing}"
    extra = have - set(keys) - RUNTIME_ONLY.get(package.name, set())
    assert not extra, f"{package.name}/package.xml declares what nothing imports: {sorted(extra)}"


def test_every_python_package_is_checked() -> None:
    names = {p.name for p in _python_packages()}
    assert names == WORKSPACE - {"ebooster_msgs"}  # the messages: ament_cmake, no Python


def test_an_undeclared_import_is_found(tmp_path: Path) -> None:
    """The check on a package whose module imports scipy lazily and numpy, declaring numpy."""
    pkg = tmp_path / "demo_pkg"
    (pkg / "demo_pkg").mkdir(parents=True)
    (pkg / "demo_pkg" / "core.py").write_text(
        "import os\nimport numpy as np\n\n\ndef f():\n    from scipy import signal\n"
        "    return signal\n"
    )
    (pkg / "package.xml").write_text(
        '<package format="3"><name>demo_pkg</name>'
        "<exec_depend>python3-numpy</exec_depend>"
        "<export><build_type>ament_python</build_type></export></package>"
    )
    keys, unmapped = required_keys(pkg)
    assert unmapped == []
    assert set(keys) == {"python3-numpy", "python3-scipy"}
    assert set(keys) - declared(pkg) == {"python3-scipy"}
    (pkg / "demo_pkg" / "core.py").write_text("import somethingnew\n")
    assert required_keys(pkg) == ({}, ["somethingnew (demo_pkg/demo_pkg/core.py)"])
