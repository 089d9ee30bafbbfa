"""modelgen: AMPL-style models in numpy, written as .nl files for any AMPL solver.

The pipeline: model -> .nl -> solver -> .sol -> results (-> trajectories, checks and plots).

The names below are imported when first used, so that ``modelgen`` on the command line starts (and
answers Ctrl-C) before numpy and scipy are loaded.
"""
import importlib

_EXPORTS = {
    "modelgen.errors": ("ModelError", "ModelWarning", "ModelgenError", "NLFormatError"),
    "modelgen.model.expr": ("Expr", "acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cos", "cosh",
                            "dot", "exp", "log", "log10", "sin", "sinh", "sqrt", "tan", "tanh"),
    "modelgen.model.arrays": ("concatenate", "stack", "where"),
    "modelgen.model.model": ("Model", "VarArray"),
    "modelgen.nl.evaluate": ("evaluate_constraints", "evaluate_objective"),
    "modelgen.nl.nlmap": ("NLMap",),
    "modelgen.nl.reader": ("NLProblem", "read_nl"),
    "modelgen.nl.writer": ("NLSuffix", "write_nl"),
    "modelgen.solvers": ("Result", "Status", "solve"),
}
# modelgen.abs and modelgen.sum: in modelgen.model.expr they have other names, so as not to hide the builtins
_RENAMED = {"abs": ("modelgen.model.expr", "abs_"), "sum": ("modelgen.model.expr", "sum_")}
_WHERE = {name: (module, name) for module, names in _EXPORTS.items() for name in names} | _RENAMED

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> object:
    if name not in _WHERE:
        raise AttributeError(f"module 'modelgen' has no attribute {name!r}")
    module, attribute = _WHERE[name]
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
