"""modelgen: AMPL-style models in numpy, written as .nl files for any AMPL solver.

The pipeline: model -> .nl -> solver -> .sol -> results (-> trajectories, checks and plots).
"""
from .errors import ModelError, ModelgenError, ModelWarning, NLFormatError
from .model.expr import (Expr, abs_ as abs, acos, acosh, asin, asinh, atan, atan2, atanh, cos, cosh, dot, exp,
                         log, log10, sin, sinh, sqrt, sum_ as sum, tan, tanh)
from .model.arrays import concatenate, stack, where
from .model.model import Model, VarArray
from .nl.evaluate import evaluate_constraints, evaluate_objective
from .nl.nlmap import NLMap
from .nl.reader import NLProblem, read_nl
from .nl.writer import NLSuffix, write_nl
from .solvers import Result, Status, solve

__all__ = [
    "Expr", "Model", "ModelError", "ModelWarning", "ModelgenError", "NLFormatError", "NLMap", "NLProblem", "NLSuffix", "VarArray", "abs", "acos",
    "acosh", "asin", "asinh", "atan", "atan2", "atanh", "concatenate", "cos", "cosh", "dot", "exp", "log", "log10", "sin",
    "Result", "Status", "sinh", "solve", "sqrt", "stack", "sum", "tan", "tanh", "where", "evaluate_constraints", "evaluate_objective", "read_nl", "write_nl",
]
