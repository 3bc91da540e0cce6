"""The project's data files, shipped as package data and found through :mod:`importlib.resources`.

Nothing here is found by a path relative to a checkout: an installed wheel (``pip install .``)
carries ``assets/coupled_finger/`` (the ROS package: ``package.xml``, ``CMakeLists.txt``, one
URDF and its STL meshes per parameter set) inside the ``assets`` package, and
:func:`coupled_finger_package` returns it as a real directory whatever the installation (a
folder, or a zip archive whose files are extracted once into a temporary directory that is
removed at exit). This module imports only the standard library: the core
(:mod:`kinematics.export`) uses it too.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
from importlib import resources
from importlib.abc import Traversable
from pathlib import Path

#: The coupled finger's ROS package (a folder inside this package).
COUPLED_FINGER_PACKAGE = "coupled_finger"
#: Its parameter sets: one folder each, holding ``coupled_finger.urdf`` and ``meshes/``.
COUPLED_FINGER_SETS = ("table_i", "table_ii")

_extracted: dict[str, Path] = {}
_lock = threading.Lock()


def files() -> Traversable:
    """The ``assets`` package's resources (``importlib.resources.files``)."""
    return resources.files(__name__)


def _copy_tree(source: Traversable, target: Path) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for child in source.iterdir():
        if child.is_dir():
            _copy_tree(child, target / child.name)
        else:
            (target / child.name).write_bytes(child.read_bytes())


def resource_dir(name: str) -> Path:
    """A folder of this package as a directory on the file system.

    A plain installation (a folder in site-packages, an editable install, a checkout) gives
    the folder itself; a zipped one gives a copy extracted once per process into a temporary
    directory (removed at exit). Tools that read files by path (yourdfpy, which finds a URDF's
    meshes next to it) need a real directory.

    Raises:
        FileNotFoundError: no such folder in the package.
    """
    resource = files().joinpath(name)
    if not resource.is_dir():
        raise FileNotFoundError(f"the assets package has no folder {name!r} ({resource})")
    if isinstance(resource, Path):
        return resource
    with _lock:
        if name not in _extracted:
            root = Path(tempfile.mkdtemp(prefix="fingerviz-assets-"))
            atexit.register(shutil.rmtree, root, True)
            _copy_tree(resource, root / name)
            _extracted[name] = root / name
        return _extracted[name]


def coupled_finger_package() -> Path:
    """The coupled finger's ROS package ``coupled_finger/`` as a directory."""
    path = resource_dir(COUPLED_FINGER_PACKAGE)
    if not (path / "package.xml").is_file():
        raise FileNotFoundError(f"{path} has no package.xml: the assets are incomplete")
    return path


def coupled_finger_urdf(parameter_set: str = "table_i") -> Path:
    """The committed URDF of one parameter set (``table_i`` or ``table_ii``), as a file path
    whose folder holds its meshes.

    Raises:
        ValueError: an unknown parameter set.
        FileNotFoundError: the URDF is missing from the installation.
    """
    if parameter_set not in COUPLED_FINGER_SETS:
        raise ValueError(
            f"parameter_set must be one of {COUPLED_FINGER_SETS}; got {parameter_set!r}"
        )
    path = coupled_finger_package() / parameter_set / "coupled_finger.urdf"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is not a file: the assets are incomplete")
    return path


__all__ = [
    "COUPLED_FINGER_PACKAGE",
    "COUPLED_FINGER_SETS",
    "coupled_finger_package",
    "coupled_finger_urdf",
    "files",
    "resource_dir",
]
