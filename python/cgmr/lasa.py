"""The LASA Handwriting Dataset, read from its original ``.mat`` files.

The files are not shipped with cgmr (their licence forbids it). ``load`` finds them as the
Rust crates and the ``cgmr`` command line do: the folder given, else the folder named by
the environment variable ``CGMR_LASA_DIR``, else the cache (``$CGMR_LASA_CACHE``, or
``~/.cache/cgmr/lasa`` and its platform equivalents).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterator, List, Optional, Union

from ._cgmr import LASA_MOTIONS, Demonstration, lasa_find_dir, lasa_load

__all__ = ["MOTIONS", "LasaMotion", "find_dir", "load"]

#: The 30 motions, in the dataset's order.
MOTIONS: List[str] = list(LASA_MOTIONS)


@dataclass(frozen=True)
class LasaMotion:
    """One LASA motion: its name, the file's time step ``dt`` and its demonstrations.

    Iterating over it (or ``len``, indexing) goes over the demonstrations, so
    ``cgmr.learn(motion)`` works.
    """

    name: str
    dt: float
    demos: List[Demonstration]

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self.demos)

    def __len__(self) -> int:
        return len(self.demos)

    def __getitem__(self, index: int) -> Demonstration:
        return self.demos[index]


def find_dir(dir: Optional[Union[str, os.PathLike]] = None) -> str:
    """The folder of LASA files that ``load`` would read (raises ``cgmr.FileError``)."""
    return str(lasa_find_dir(dir))


def load(name: str, dir: Optional[Union[str, os.PathLike]] = None) -> LasaMotion:
    """Loads motion ``name`` (one of ``MOTIONS``), from ``dir`` or the usual places.

    Raises ``cgmr.FileError`` when no folder is found or the file is missing,
    ``cgmr.InputError`` for an unknown name or a malformed file.
    """
    motion_name, dt, demos = lasa_load(name, dir)
    return LasaMotion(motion_name, dt, demos)
