"""Data files shipped inside the package (rover URDFs), found with :mod:`importlib.resources`.

>>> from wtim_gym.assets import ROVERS, rover_urdf
>>> with rover_urdf("husky") as path:          # a real file path for pybullet.loadURDF
...     body = p.loadURDF(str(path), flags=p.URDF_USE_INERTIA_FROM_FILE)   # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

__all__ = ["ROVERS", "rover_urdf", "rover_urdf_text"]

#: Names of the shipped rovers (``wtim_gym/assets/rovers/<name>.urdf``).
ROVERS: tuple[str, ...] = ("husky", "mer", "mer_inch", "ugv8")


def _resource(name: str):
    if name not in ROVERS:
        raise ValueError(f"unknown rover {name!r}; shipped rovers: {', '.join(ROVERS)}")
    return resources.files(__name__).joinpath("rovers", f"{name}.urdf")


@contextlib.contextmanager
def rover_urdf(name: str) -> Iterator[Path]:
    """Context manager yielding a filesystem path to the shipped URDF of rover ``name``.

    The path is valid inside the ``with`` block (a temporary copy when the package is zipped).
    """
    with resources.as_file(_resource(name)) as path:
        yield Path(path)


def rover_urdf_text(name: str) -> str:
    """The URDF of rover ``name`` as text."""
    return _resource(name).read_text(encoding="utf-8")
