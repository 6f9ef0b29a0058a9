"""The exceptions of twip. Every one is a :class:`Error`; each is also the built-in exception
a caller would catch for its kind, and every one pickles (so gymnasium's async vector env and
``concurrent.futures`` carry it across processes with its message).

- :class:`ScenarioError` (also ``ValueError``): a scenario that is not valid, naming the file
  and key;
- :class:`ArgumentError` (also ``ValueError``): an argument's value, naming the argument;
  :class:`ArgumentTypeError` (also ``TypeError``): an argument of the wrong type;
- :class:`LogError` (also ``ValueError``): a robot's log that cannot be right (``identify``),
  naming the line or the column;
- :class:`NumericalError` (also ``ArithmeticError``): a computation that failed;
- :class:`FileError` (also ``OSError``): a file that cannot be read or written;
  :class:`MissingFileError` (also ``FileNotFoundError``): one that is not there;
  :class:`OutputError`: an output path refused before any work (the same file as an input).
"""

from __future__ import annotations


class Error(Exception):
    """An error of twip, with the library's message (which file, key or argument, and why)."""


class ScenarioError(Error, ValueError):
    """A scenario file or text that does not describe a valid scenario."""


class ArgumentError(Error, ValueError):
    """An argument whose value twip refuses; the message names the argument."""


class ArgumentTypeError(ArgumentError, TypeError):
    """An argument of the wrong type; the message names the argument."""


class LogError(Error, ValueError):
    """A robot's log that cannot be right: a missing column, a cell that is not a number, time
    that does not increase, ticks off the period, too few ticks."""


class NumericalError(Error, ArithmeticError):
    """A numerical computation that did not succeed."""


class FileError(Error, OSError):
    """A file that cannot be read or written."""


class MissingFileError(FileError, FileNotFoundError):
    """A file that is not there."""


class OutputError(FileError):
    """An output path refused before any work."""


__all__ = ["ArgumentError", "ArgumentTypeError", "Error", "FileError", "LogError",
           "MissingFileError", "NumericalError", "OutputError", "ScenarioError"]
