"""
The one error family of the tools: a problem a user can fix, told in one line.

For any of them ``stewart-dynamics`` prints ``stewart-dynamics VERB: error: <message>`` and exits
2: :class:`~stewart_dynamics.bags.BagError` (a bag),
:class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` (a parameter file),
:class:`LiveError` (no node answering, the node exited) and the command line's own errors.
"""

__all__ = ['ToolError', 'LiveError']


class ToolError(Exception):
    """A user-facing problem with the input or the environment: a one-line message."""


class LiveError(ToolError):
    """A live run failed: no node answering, two answering, the node exited, a refused result."""
