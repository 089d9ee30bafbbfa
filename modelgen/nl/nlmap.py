"""The map from a model's names and indices to .nl positions, saved beside the written files."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class NLMap:
    """Where each model variable and constraint went in a written .nl file.

    ``var_perm[j]`` is the model flat index of .nl column ``j``; ``con_perm[i]`` the model flat index
    of .nl row ``i``. ``variables``/``constraints`` give each array's ``(start, shape)`` in the model.
    Model variables that are not in the file (fixed ones, written as constants, and ones used
    nowhere) are ``absent``, with the values they keep in ``absent_values``.
    """

    nl_path: Path
    row_path: Path | None
    col_path: Path | None
    binary: bool
    var_perm: np.ndarray
    con_perm: np.ndarray
    n_objs: int
    variables: dict[str, tuple[int, tuple[int, ...]]] = field(default_factory=dict)
    constraints: dict[str, tuple[int, tuple[int, ...]]] = field(default_factory=dict)
    objectives: list[str] = field(default_factory=list)
    absent: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    absent_values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_vars(self) -> int:
        """Variables in the file."""
        return len(self.var_perm)

    @property
    def n_model_vars(self) -> int:
        """Variables of the model, absent ones included."""
        return len(self.var_perm) + len(self.absent)

    @property
    def n_cons(self) -> int:
        return len(self.con_perm)

    @classmethod
    def from_layout(cls, model, lay, nl_path, row_path, col_path, binary) -> "NLMap":
        return cls(
            Path(nl_path), row_path and Path(row_path), col_path and Path(col_path), binary,
            lay.var_perm, lay.con_perm, len(model.objectives),
            {v.name: (v.start, v.shape) for v in model.variables.values()},
            {f.name: (f.start, f.shape) for f in model.constraints.values()},
            [o.name for o in model.objectives], lay.absent, lay.absent_values,
        )

    def to_model_order(self, nl_values: np.ndarray, kind: str = "var") -> np.ndarray:
        """Values in .nl order (as a .sol has them) rearranged into the model's flat order; absent
        variables take their fixed or initial values."""
        if kind != "var":
            out = np.empty(len(self.con_perm))
            out[self.con_perm] = nl_values
            return out
        out = np.empty(self.n_model_vars)
        out[self.var_perm] = nl_values
        out[self.absent] = self.absent_values
        return out

    def save(self, path: str | Path) -> None:
        """Write the map as JSON."""
        data = {
            "nl_path": str(self.nl_path),
            "row_path": self.row_path and str(self.row_path),
            "col_path": self.col_path and str(self.col_path),
            "binary": self.binary,
            "var_perm": self.var_perm.tolist(),
            "con_perm": self.con_perm.tolist(),
            "n_objs": self.n_objs,
            "variables": {k: [s, list(sh)] for k, (s, sh) in self.variables.items()},
            "constraints": {k: [s, list(sh)] for k, (s, sh) in self.constraints.items()},
            "objectives": self.objectives,
            "absent": self.absent.tolist(),
            "absent_values": self.absent_values.tolist(),
        }
        Path(path).write_text(json.dumps(data))

    @classmethod
    def load(cls, path: str | Path) -> "NLMap":
        """Read a map written by :meth:`save`."""
        d = json.loads(Path(path).read_text())
        return cls(
            Path(d["nl_path"]), d["row_path"] and Path(d["row_path"]), d["col_path"] and Path(d["col_path"]),
            d["binary"], np.asarray(d["var_perm"], dtype=np.int64), np.asarray(d["con_perm"], dtype=np.int64),
            d["n_objs"],
            {k: (s, tuple(sh)) for k, (s, sh) in d["variables"].items()},
            {k: (s, tuple(sh)) for k, (s, sh) in d["constraints"].items()},
            d["objectives"], np.asarray(d.get("absent", []), dtype=np.int64),
            np.asarray(d.get("absent_values", []), dtype=float),
        )
