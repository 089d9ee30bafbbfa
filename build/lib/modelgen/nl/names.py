"""Instance names for ``.row``/``.col`` files and ``#`` comments: ``x[2,0]`` in AMPL's style."""
from __future__ import annotations

import numpy as np

from ..model.model import Model

STR = np.dtypes.StringDType()


def instance_names(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Names of every instance of an indexed entity, in C order."""
    if not shape:
        return np.asarray([name], dtype=STR)
    grids = np.indices(shape).reshape(len(shape), -1)
    text = grids[0].astype(STR)
    for axis in grids[1:]:
        text = np.strings.add(np.strings.add(text, ","), axis.astype(STR))
    return np.strings.add(np.strings.add(f"{name}[", text), "]")


def column_names(model: Model) -> np.ndarray:
    """Variable names in the model's flat order."""
    parts = [instance_names(v.name, v.shape) for v in model.variables.values()]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=STR)


def row_names(model: Model, lay) -> np.ndarray:
    """Constraint names in .nl order, then objective names (the ``.row`` file's content)."""
    parts = [instance_names(name, body.shape) for name, body, _ in lay.families]
    parts.append(np.asarray([o.name for o in model.objectives], dtype=STR))
    return np.concatenate(parts)


def read_names(path) -> list[str] | None:
    """The lines of a ``.row``/``.col`` file, or None when it does not exist."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read().splitlines()
    except FileNotFoundError:
        return None
