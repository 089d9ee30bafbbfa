"""Errors that modelgen reports to users: each says what is wrong and where."""


class ModelgenError(Exception):
    """Base class of every error modelgen raises on purpose."""


class ModelError(ModelgenError):
    """The model is invalid: an undefined variable, a NaN coefficient, an infinite constant, ..."""


class ModelWarning(UserWarning):
    """A model that is valid but probably not what was meant: an initial value or a fixing outside the bounds."""


class NLFormatError(ModelgenError):
    """An .nl file could not be read: the message names the file, the line or offset and the problem."""

    def __init__(self, path: str, where: str, problem: str):
        self.path, self.where, self.problem = path, where, problem
        super().__init__(f"{path}: {where}: {problem}")


class SolFormatError(ModelgenError):
    """A .sol file could not be read: the message names the file, the line or byte offset and the problem."""

    def __init__(self, path: str, where: str, problem: str):
        self.path, self.where, self.problem = path, where, problem
        super().__init__(f"{path}: {where}: {problem}")


class SolMismatchError(SolFormatError):
    """A .sol file is well formed but belongs to another problem (its counts differ from the .nl's)."""


class SolverError(ModelgenError):
    """An AMPL solver could not be run to a usable result."""


class SolverNotFoundError(SolverError):
    """The solver executable does not exist; the message says how to build or name one."""


class SolverOptionError(SolverError):
    """A solver option is malformed (options are written ``key=value``)."""


class SolverFailedError(SolverError):
    """The solver crashed, was killed, or wrote no .sol; the message keeps the end of its log."""


class SolverTimeoutError(SolverFailedError):
    """The solver ran past the wall-clock limit and was stopped."""


class RunDirError(ModelgenError):
    """The run folder cannot be created or written (permissions, disk full)."""


class ScenarioError(ModelgenError):
    """A scenario file is missing, unreadable or invalid; the message names the file and field."""


class PlotsUnavailable(ModelgenError):
    """matplotlib (the ``plots`` extra) is not installed."""
